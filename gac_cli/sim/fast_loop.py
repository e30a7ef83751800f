"""A guided run's loop in C (``loop.c``): one call runs cycles of controller, person, plant and log until an event.

:func:`fast_loop_refusal` says whether a :class:`~gac_cli.sim.run.GuidedRun` can run in C, and
:class:`FastLoop` runs it: ``gac_loop_run`` does what :meth:`GuidedRun.step` does, cycle after cycle,
and returns to Python only at an event (a person's decision, the library's phase check, a phase
switch, a progress report, a full log, the end), where this module does what the Python loop
does at that point and lets the C loop go on. The same operations on the same doubles: the log
equals the Python loop's bit for bit (``tests/test_fast_loop.py``).

The run can go to C when every per-cycle part has a C twin: the controller is a task's exported
library (``--backend c``, :class:`~gac_cli.export.controller.CController`, which offers
``native_port``), the person's arm is the C operator cycle (:mod:`gac_cli.sim.operator_native`),
the plant steps in C (:mod:`gac_cli.sim.native`) without torque noise, ripple or jitter, the
world is the controller's model, no sensor faults, no gravity the controller does not compensate,
the environment's objects are spheres and planes, and no hook but the run's log watches the
cycles. Otherwise the run takes the Python loop, and :func:`fast_loop_refusal` says why (the
run logs it once per reason). ``GAC_LOOP_BACKEND=python`` asks for the Python loop.
"""

from __future__ import annotations

import ctypes
import functools
import logging
import math
import os
from importlib import resources
from typing import TYPE_CHECKING, Any, Protocol, cast

import numpy as np

from gac_cli.codegen import load_c_library
from gac_cli.controllers.safety import Flag
from gac_cli.pose import Pose
from gac_cli.sim.environment import Plane, Sphere
from gac_cli.sim.native import _mujoco_build_args
from gac_cli.sim.plant import PlantState
from gac_cli.task.switch import ContactForce, SigmaThreshold

if TYPE_CHECKING:
    from gac_cli.sim.operator_native import NativeCompliantOperator
    from gac_cli.sim.run import GuidedRun


class NativeController(Protocol):
    """A controller whose cycle the loop in C can run (:class:`~gac_cli.export.controller.CController`)."""

    def native_port(self) -> dict[str, Any]: ...

    def loop_phase(self) -> tuple[int, int, int, int, Any]: ...

    def loop_check_switch(self, got: int) -> None: ...

    def sync_from_loop(self, cycles: int) -> None: ...


log = logging.getLogger("gac.loop")

#: the environment variable that asks for the Python loop ("python")
BACKEND_ENV = "GAC_LOOP_BACKEND"

MAX_NQ, MAX_M, MAX_DELAY, MAX_ENV, MAX_WINDOW = 32, 16, 64, 8, 4096  #: loop.c's GAC_LOOP_MAX_*
#: gac_loop_run's return codes
CONTROLLER_PHASE, OPERATOR, SWITCH, PROGRESS, LOG_FULL = 1, 2, 3, 4, 5
END_COMPLETED, END_DECLARED, END_TIME, END_ABANDONED, END_TORQUE, END_STATE = 10, 11, 12, 13, 14, 15
STAGE_END_OF_CYCLE = 4
ENV_SPHERE, ENV_PLANE = 1, 2
PROGRESS_EVERY = 500  #: cycles between progress reports (GuidedRun.run's)

_D, _I, _LL, _VP = ctypes.c_double, ctypes.c_int, ctypes.c_longlong, ctypes.c_void_p
_DP, _IP = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)


class _Env(ctypes.Structure):
    _fields_ = [("kind", _I), ("a", _D * 3), ("n", _D * 3), ("radius", _D), ("stiffness", _D), ("damping", _D)]


class _LoopStruct(ctypes.Structure):
    """The ctypes twin of ``gac_loop`` in loop.c (same fields, same order; the size is checked)."""

    _fields_ = [
        ("nq", _I), ("m_max", _I), ("delay", _I), ("n_env", _I), ("window", _I), ("flag_torque", _I),
        ("dt", _D), ("settle_time", _D), ("settle_speed", _D), ("settle_rate", _D),
        ("n_max", _LL), ("progress_every", _LL),
        ("env", _Env * MAX_ENV),
        ("ctrl_step", _VP), ("ctrl_ctx", _VP), ("ctrl_in", _VP), ("ctrl_out", _VP), ("kinematics", _VP),
        ("in_t", _VP), ("in_q", _VP), ("in_qdot", _VP), ("in_wext", _VP), ("in_wcon", _VP),
        ("out_ints", _VP), ("out_tau_total", _VP), ("out_sigma", _VP), ("out_psi5", _VP),
        ("kin", _D * (7 + 6 * MAX_NQ + MAX_NQ * MAX_NQ + MAX_NQ)),
        ("op_cycle", _VP), ("op", _VP), ("op_wrench", _VP),
        ("op_abandoned", _VP), ("op_touching", _VP), ("op_touched", _VP), ("op_has_segment", _VP), ("op_u", _VP),
        ("op_events", _I), ("op_done", _VP), ("op_has_done_since", _VP), ("op_done_since", _VP), ("op_look_s", _VP),
        ("op_last_t", _VP),
        ("separate_world", _I), ("m_world", _I), ("world_track", _VP), ("world_state", _VP),
        ("world_z", _VP), ("world_out", _VP), ("world_pe", _VP), ("world_ang", _VP),
        ("world_last_sigma", _D * MAX_M), ("w_sigma", _D * MAX_M), ("w_psi", _D), ("w_pe", _D), ("w_ang", _D),
        ("world_calls", _LL), ("world_failures", _LL),
        ("plant_step", _VP), ("plant_lowpass", _VP), ("plant", _VP),
        ("p_tau", _VP), ("p_wop", _VP), ("p_wenv", _VP), ("p_out", _VP), ("p_excess", _VP), ("energy", _VP),
        ("sim_time", _VP),
        ("c_phase", _I), ("expected", _I), ("ctrl_cycles", _I), ("ctrl_watch", _I), ("ctrl_obj", _Env),
        ("phase", _I), ("m", _I), ("last_phase", _I),
        ("switch_kind", _I), ("switch_index", _I), ("switch_above", _I), ("switch_object", _I),
        ("switch_threshold", _D),
        ("goal_p", _D * 3), ("goal_Q", _D * 4), ("tol_p", _D), ("tol_a", _D),
        ("k", _LL),
        ("stage", _I), ("done", _I), ("completed", _I), ("has_settle", _I), ("saturated_in", _I),
        ("settle_since", _D),
        ("q", _D * MAX_NQ), ("qdot", _D * MAX_NQ), ("p", _D * 3), ("Q", _D * 4), ("v", _D * 6),
        ("w_env", _D * 6), ("w_ext", _D * 6),
        ("queue", (_D * MAX_NQ) * MAX_DELAY), ("queue_head", _I),
        ("ring_p", (_D * 3) * MAX_WINDOW), ("ring_Q", (_D * 4) * MAX_WINDOW), ("ring_n", _I), ("ring_head", _I),
        ("tau_cmd", _D * MAX_NQ), ("tau_act", _D * MAX_NQ), ("w_op", _D * 6), ("storage", _D),
        ("steps", _LL), ("saturated_steps", _LL), ("velocity_limit_steps", _LL), ("position_limit_steps", _LL),
        ("max_position_excess", _D),
        ("n", _LL), ("cap", _LL),
        ("log_t", _VP), ("log_q", _VP), ("log_qdot", _VP), ("log_tau", _VP), ("log_x", _VP), ("log_v", _VP),
        ("log_sigma", _VP), ("log_psi", _VP), ("log_pe", _VP), ("log_ang", _VP),
        ("log_wop", _VP), ("log_wenv", _VP), ("log_storage", _VP), ("log_demand", _VP), ("log_work", _VP),
        ("log_phase", _VP), ("log_saturated", _VP), ("log_flags", _VP),
        ("log_msigma", _VP), ("log_mpsi", _VP), ("log_mpe", _VP), ("log_mang", _VP),
        ("t_controller", _D), ("t_operator", _D), ("t_plant", _D), ("t_world", _D),
    ]  # fmt: skip


@functools.cache
def _library() -> tuple[Any, str]:
    """(the loaded loop library, '') or (None, why not); built and checked once per process."""
    _, why = _mujoco_build_args()  # the same platform and compiler conditions as the plant's step
    if why:
        return None, why
    src = resources.files("gac_cli.sim").joinpath("loop.c").read_text(encoding="utf-8")
    lib, info = load_c_library("loop", src)
    if lib is None:
        return None, info
    if lib.gac_loop_size() != ctypes.sizeof(_LoopStruct):
        return None, f"{info}: struct size {lib.gac_loop_size()} != the binding's {ctypes.sizeof(_LoopStruct)}"
    lib.gac_loop_run.argtypes = [ctypes.POINTER(_LoopStruct)]
    lib.gac_loop_run.restype = ctypes.c_int
    return lib, ""


def _address(a: np.ndarray) -> int:
    if not a.flags.c_contiguous:
        raise ValueError("the loop writes into C-contiguous arrays only")
    return int(a.ctypes.data)


def _env(obj: Any) -> _Env:
    """An environment object as loop.c's gac_env (a Sphere or a Plane; fast_loop_refusal checks the kinds)."""
    e = _Env()
    if type(obj) is Sphere:
        e.kind, e.a[:], e.radius, e.stiffness = ENV_SPHERE, obj.center.tolist(), obj.radius, obj.stiffness
    else:
        e.kind, e.a[:], e.n[:] = ENV_PLANE, obj.point.tolist(), obj.normal.tolist()
        e.stiffness, e.damping = obj.stiffness, obj.damping
    return e


def _world_in_c(run: GuidedRun) -> bool:
    """Every phase of the world's task has a tracker that runs in C (the fast solver on a compiled evaluator)."""
    from gac_cli.nearest.tracker import NearestPoseTracker

    anchor = np.concatenate((run.state.tool.p, run.state.tool.Q))
    return all(NearestPoseTracker(ph, anchor=anchor)._track is not None for ph in run.world.phases) and all(
        ph.m <= MAX_M for ph in run.world.phases
    )


def fast_loop_refusal(run: GuidedRun) -> str | None:
    """Why ``run`` cannot take the loop in C, in words (None: it can)."""
    from gac_cli.sim.log import LogRecorder
    from gac_cli.sim.operator_native import NativeCompliantOperator

    if os.environ.get(BACKEND_ENV, "") == "python":
        return f"{BACKEND_ENV}=python"
    plant, ctrl = run.plant, run.controller
    reasons = (
        (not hasattr(ctrl, "native_port"), "the controller runs in Python (--backend c runs it in C)"),
        (
            not isinstance(run.operator, NativeCompliantOperator),
            f"the person is a Python object ({type(run.operator).__name__}), not the C operator cycle",
        ),
        (run._separate_world and not _world_in_c(run), "the world's nearest pose has no C tracker here"),
        (run.sensors is not None, "sensor faults sit between the plant and the controller"),
        (run._disturbed, "the drives' noise or ripple, or gravity the controller does not compensate"),
        (plant._jitter > 0, "the actuation delay jitters"),
        (plant._native is None, "the plant's step runs in Python"),
        (plant.substeps != 1, "the plant takes substeps"),
        (any(type(h) is not LogRecorder for h in run.hooks), "a run hook watches every cycle"),
        (any(type(o) not in (Sphere, Plane) for o in plant.environment), "an environment object without a C twin"),
        (len(plant.environment) > MAX_ENV, f"more than {MAX_ENV} environment objects"),
        (plant.robot.nq > MAX_NQ, f"more than {MAX_NQ} joints"),
        (max(ph.m for ph in run.world.phases) > MAX_M, f"a phase with more than {MAX_M} sigma"),
        (plant.delay_cycles > MAX_DELAY, f"a delay of more than {MAX_DELAY} cycles"),
        (run._poses.maxlen is not None and run._poses.maxlen > MAX_WINDOW, "a settle window too long"),
    )
    for refused, why in reasons:
        if refused:
            return why
    return _library()[1] or None


class FastLoop:
    """:meth:`GuidedRun.run` in C for a run :func:`fast_loop_refusal` accepts (call right after ``run.reset()``)."""

    def __init__(self, run: GuidedRun, progress_every: int = 0):
        lib, why = _library()
        if lib is None:
            raise RuntimeError(why)
        self.lib, self.run = lib, run
        L = self.L = _LoopStruct()
        plant = run.plant
        ctrl = cast(NativeController, run.controller)
        op = cast("NativeCompliantOperator", run.operator)
        nq = plant.robot.nq
        L.nq, L.m_max, L.delay, L.n_env = nq, max(ph.m for ph in run.world.phases), plant.delay_cycles, 0
        from gac_cli.sim.run import SETTLE_RATE_RAD_S, SETTLE_SPEED_M_S, SETTLE_TIME_S

        L.window = int(run._poses.maxlen or 0)
        L.flag_torque = int(Flag.TORQUE)
        L.dt, L.settle_time, L.settle_speed, L.settle_rate = run.dt, SETTLE_TIME_S, SETTLE_SPEED_M_S, SETTLE_RATE_RAD_S
        L.n_max, L.progress_every = run.n_max, progress_every
        for i, obj in enumerate(plant.environment):
            L.env[i] = _env(obj)
        L.n_env = len(plant.environment)
        self._objects = {o.name: i for i, o in reversed(list(enumerate(plant.environment)))}  # the first of a name
        # the controller
        port = ctrl.native_port()
        if port["nq"] != nq:
            raise RuntimeError(f"the controller's library has {port['nq']} joints, the plant {nq}")
        L.ctrl_step, L.ctrl_ctx, L.ctrl_in, L.ctrl_out = port["step"], port["ctx"], port["in"], port["out"]
        L.kinematics = port["kinematics"]
        for f in (
            "in_t",
            "in_q",
            "in_qdot",
            "in_wext",
            "in_wcon",
            "out_ints",
            "out_tau_total",
            "out_sigma",
            "out_psi5",
        ):
            setattr(L, f, port[f])
        self._ints = np.ctypeslib.as_array(ctypes.cast(port["out_ints"], _IP), shape=(8,))
        # the person
        from gac_cli.sim.operator_native import _library as operator_library

        s = op.struct
        base = ctypes.addressof(s)
        S = type(s)
        L.op_cycle = ctypes.cast(operator_library()[0].gac_operator_cycle, _VP).value
        L.op = base
        L.op_wrench = base + S.w_out.offset
        L.op_abandoned, L.op_has_segment, L.op_u = (base + S.abandoned.offset, base + S.has_segment.offset,
                                                   base + S.u.offset)  # fmt: skip
        if getattr(op, "sense_contact", None) is not None:
            L.op_touching, L.op_touched = base + S.touching.offset, base + S.touched.offset
        for f in ("done", "has_done_since", "done_since", "look_s", "last_t"):  # the person's word, from the struct
            setattr(L, f"op_{f}", base + getattr(S, f).offset)
        # the plant
        c = plant._native
        assert c is not None  # fast_loop_refusal: the plant steps in C
        ps = c._struct
        pbase = ctypes.addressof(ps)
        P = type(ps)
        from gac_cli.sim.native import _library as plant_library

        plib = plant_library()[0]
        L.plant_step, L.plant = ctypes.cast(plib.gac_plant_step, _VP).value, pbase
        if plant._lowpass is not None:
            L.plant_lowpass = ctypes.cast(plib.gac_plant_lowpass, _VP).value
        L.p_tau, L.p_wop, L.p_wenv = pbase + P.tau.offset, pbase + P.w_op.offset, pbase + P.w_env.offset
        L.p_out, L.p_excess = pbase + P.out.offset, pbase + P.excess.offset
        L.energy = _address(plant._energy)
        for i, tau in enumerate(plant._queue):  # the commands not yet acting, oldest first
            L.queue[i][:nq] = np.asarray(tau, float).tolist()
        L.queue_head = 0
        L.steps, L.saturated_steps = plant.steps, plant.saturated_steps
        L.velocity_limit_steps, L.position_limit_steps = plant.velocity_limit_steps, plant.position_limit_steps
        L.max_position_excess = plant.max_position_excess_rad
        # the state the next cycle starts from
        st = run._state
        L.q[:nq], L.qdot[:nq] = st.q.tolist(), st.qdot.tolist()
        L.p[:], L.Q[:], L.v[:] = st.tool.p.tolist(), st.tool.Q.tolist(), st.tool_velocity.tolist()
        L.w_env[:], L.w_ext[:] = st.wrench_env.tolist(), st.wrench_ext.tolist()
        L.k, L.stage, L.has_settle = run._k, 0, 0
        self._log_arrays()
        self._to_c()

    # ------------------------------------------------------------------ sync

    def _log_arrays(self) -> None:
        """Point the loop at the recorder's arrays (after a reset or a reallocation)."""
        rec, L = self.run.recorder, self.L
        rec._pack()  # nothing is kept as objects while the loop writes the arrays
        if self.run._separate_world and rec._model_is_world:  # the controller's own errors apart (LogRecorder._pack)
            for name in ("model_sigma", "model_psi", "model_position_error", "model_angle_error"):
                world = rec._arrays[name.removeprefix("model_")]
                rec._arrays[name] = np.empty_like(world)
                rec._arrays[name][: rec._n] = world[: rec._n]
            rec._model_is_world = False
        a = rec._arrays
        L.n, L.cap = rec._n, len(a["t"])
        names = {"t": "log_t", "q": "log_q", "qdot": "log_qdot", "tau": "log_tau", "x": "log_x", "v": "log_v",
                 "sigma": "log_sigma", "psi": "log_psi", "position_error": "log_pe", "angle_error": "log_ang",
                 "wrench_operator": "log_wop", "wrench_env": "log_wenv", "storage": "log_storage",
                 "torque_demand": "log_demand", "disturbance_work": "log_work", "phase": "log_phase",
                 "saturated": "log_saturated", "flags": "log_flags"}  # fmt: skip
        if not rec._model_is_world:
            names |= {"model_sigma": "log_msigma", "model_psi": "log_mpsi", "model_position_error": "log_mpe",
                      "model_angle_error": "log_mang"}  # fmt: skip
        for key, field in names.items():
            setattr(L, field, _address(a[key]))

    def _to_c(self) -> None:
        """The phase-dependent fields, from the run, the controller and the person (after Python acted)."""
        run, L = self.run, self.L
        ctrl = cast(NativeController, run.controller)
        c_phase, expected, cycles, m, watched = ctrl.loop_phase()
        L.c_phase, L.expected, L.ctrl_cycles, L.m = c_phase, expected, cycles, m
        L.ctrl_watch = int(watched is not None)
        if watched is not None:
            L.ctrl_obj = _env(watched)
        L.phase, L.last_phase = run._phase, int(run._last_phase)
        sw = run._switch
        L.switch_kind = 0
        if isinstance(sw, SigmaThreshold):
            L.switch_kind, L.switch_index, L.switch_above, L.switch_threshold = 1, sw.index, int(sw.above), sw.threshold
        elif isinstance(sw, ContactForce):
            L.switch_kind, L.switch_object, L.switch_threshold = 2, self._objects.get(sw.object, -1), sw.force_N
        elif sw is not None:
            raise RuntimeError(f"a switch the loop in C does not know: {type(sw).__name__}")
        L.separate_world = int(run._separate_world)
        if run._separate_world:  # the world's tracker of this phase (a new one at every phase)
            tracker = run._world_tracker
            ev, st = tracker.evaluator, tracker.evaluator.tracker_state
            track: Any = tracker._track
            L.world_track = ctypes.cast(track.func, _VP).value
            L.world_state = track.args[0]
            L.world_z, L.world_out = ctypes.addressof(ev.z), ctypes.addressof(ev.out)
            T = type(st)
            L.world_pe = ctypes.addressof(st) + T.position_error.offset
            L.world_ang = ctypes.addressof(st) + T.angle_error.offset
            L.m_world = tracker.m
            L.world_last_sigma[: tracker.m] = list(tracker._sigma)
            self._world = tracker
        plan = run.world_phase.spec.operator
        goal = run.path.goal
        L.goal_p[:], L.goal_Q[:] = goal.p.tolist(), goal.Q.tolist()
        L.tol_p = plan.goal_tolerance_m if plan else 0.005
        L.tol_a = math.radians(plan.goal_tolerance_deg if plan else 3.0)

    def _from_c(self) -> None:
        """The run, the controller and the plant as the Python loop would have left them."""
        run, L = self.run, self.L
        nq = L.nq
        run._k = int(L.k)
        run._settle_since = float(L.settle_since) if L.has_settle else None
        run.recorder._n = int(L.n)
        cast(NativeController, run.controller).sync_from_loop(int(L.ctrl_cycles))
        plant = run.plant
        plant.steps, plant.saturated_steps = int(L.steps), int(L.saturated_steps)
        plant.velocity_limit_steps, plant.position_limit_steps = (
            int(L.velocity_limit_steps),
            int(L.position_limit_steps),
        )
        plant.max_position_excess_rad = float(L.max_position_excess)
        d = L.delay
        plant._queue.clear()
        for i in range(d):
            plant._queue.append(np.array(L.queue[(L.queue_head + i) % d][:nq], float))
        w_env = np.array(L.w_env[:], float)
        plant._w_env = w_env
        tau = np.array(L.tau_act[:nq], float)
        run._state = PlantState(
            float(plant.data.time), np.array(L.q[:nq], float), np.array(L.qdot[:nq], float),
            Pose(np.array(L.p[:], float), np.array(L.Q[:], float)), np.array(L.v[:], float), w_env.copy(),
            False, np.array(L.w_ext[:], float), tau,
        )  # fmt: skip
        run._t_controller += L.t_controller
        run._t_operator += L.t_operator
        run._t_plant += L.t_plant
        run._t_world += L.t_world
        if run._separate_world:  # the world tracker's own account, as its update() would have kept it
            tracker = self._world
            tracker.calls += int(L.world_calls)
            tracker.failures += int(L.world_failures)
            tracker.elapsed_s += L.t_world
            tracker._sigma = list(L.world_last_sigma[: tracker.m])
            L.world_calls = L.world_failures = 0
        L.t_controller = L.t_operator = L.t_plant = L.t_world = 0.0

    # ------------------------------------------------------------------ the loop

    def run_to_end(self, progress: Any = None) -> None:
        """Cycles until the run ends; ``progress(t)`` at every report (``progress_every``)."""
        run, L, step = self.run, self.L, self.lib.gac_loop_run
        ref = ctypes.byref(L)
        op = cast("NativeCompliantOperator", run.operator)
        ctrl = cast(NativeController, run.controller)
        while True:
            code = step(ref)
            if code == OPERATOR:
                op.resolve(int(L.op_events), L.k * run.dt)
            elif code == CONTROLLER_PHASE:
                ctrl.sync_from_loop(int(L.ctrl_cycles))
                ctrl.loop_check_switch(int(self._ints[2]))
                self._to_c()
            elif code == PROGRESS:
                if progress is not None:
                    progress(L.k * run.dt)
            elif code == LOG_FULL:
                rec = run.recorder
                rec._n = int(L.n)
                rec._reserve(max(1, len(rec._arrays["t"])))
                self._log_arrays()
            elif code == SWITCH:
                self._from_c()
                run._next_phase(run._k * run.dt)
                self._to_c()
            elif code >= END_COMPLETED:
                self._from_c()
                self._end(code)
                return
            else:
                raise RuntimeError(f"gac_loop_run returned {code}")

    def _end(self, code: int) -> None:
        run, L = self.run, self.L
        if code == END_COMPLETED:
            run.completed = True
            run._end("completed")
        elif code == END_DECLARED:
            run._end("declared done")
        elif code == END_TIME:
            run._end("time limit")
        elif code == END_ABANDONED:
            run._end("abandoned")
        elif code == END_TORQUE:
            tau = [float(x) for x in L.tau_act[: L.nq]]
            run._end(f"diverged: plant: non-finite commanded torque at t={run.plant.data.time:.4f} s: {tau}")
        else:
            run._end(f"diverged: plant: simulation diverged at t={run.plant.data.time:.4f} s")


__all__ = ["BACKEND_ENV", "FastLoop", "fast_loop_refusal"]
