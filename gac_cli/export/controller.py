"""The exported C library behind the Controller interface: ``simulate`` runs the code that will run on the arm.

:class:`CController` is a :class:`~gac_cli.controllers.base.Controller` whose
:meth:`~CController.command` is one call of the library's ``NAME_step_q``
(kinematics, nearest pose, law, safety layer, torque limits: all in C), so a
closed-loop run certifies the exported code (``gac simulate --backend c``).

Phase switches happen inside the library, as they would on the arm. The run
still decides them too (:class:`~gac_cli.sim.run.GuidedRun` calls
:meth:`~CController.start_phase` at the end of the cycle in which the
condition held); the library switches at the start of the next cycle from
that cycle's input. The controller checks that both agree and counts a
disagreement in :attr:`switch_mismatches` (and :attr:`errors`), forcing the
run's phase (it never raises on the control path). For a contact switch it
hands the library the wrench of the watched environment object at the tool
pose the library computes (the simulated contact sensor; ``contacts``).
"""

from __future__ import annotations

import ctypes
import logging
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from gac_cli.controllers.base import FRI_DELAY_CYCLES, FRI_PERIOD_S, Controller, CycleInfo, FRIState
from gac_cli.controllers.dissipative import DCParameters
from gac_cli.controllers.factory import NAME_OPTIONS, ControllerSpec, build_controller, register_backend
from gac_cli.errors import GacError, UnknownNameError
from gac_cli.export.binding import ExportedLibrary
from gac_cli.export.generate import DC_VARIANT_CODES
from gac_cli.pose import Pose
from gac_cli.robot.model import RobotModel
from gac_cli.task.model import PhaseModel, TaskModel
from gac_cli.task.switch import switch_of
from gac_cli.typing import Array

log = logging.getLogger("gac.export")
_NAN3, _NAN4 = np.full(3, math.nan), np.full(4, math.nan)
#: where a controller's cycle runs: gac_cli.controllers (Python) or the task's exported C library
BACKENDS = ("python", "c")
#: what the commands take: ``auto`` (their default) is ``c`` wherever the task's library can run the
#: configuration, else ``python`` (said once, with the reason: :func:`resolve_backend`)
BACKEND_CHOICES = ("auto", *BACKENDS)


class CController(Controller):
    """A controller (``gac``, ``gac-paper``, ``gc`` or ``dc``) run by an exported library with kinematics.

    Args:
        library: the loaded library of ``model`` (:func:`gac_cli.export.binding.load`,
            exported ``with_kinematics``).
        robot: the controller's robot model (its limits; the library has its own chain).
        model: the task the library was exported from (its phases, in order).
        controller: which law, as for :func:`~gac_cli.controllers.make_controller`.
        safety, delay_cycles, dt, limits: as for :class:`~gac_cli.controllers.base.Controller`
            (``limits``: its ``tau_limit``, ``qdot_limit``, ``q_margin``, ``wrench_limit`` and
            ``slew_limit``, handed to the library's parameters as well).
        contacts: environment objects by name (``sim.environment.objects_from_spec``):
            the sensor of a phase's contact switch. Without the watched object the
            library sees no contact wrench and only the run's switch acts.
    """

    def __init__(
        self,
        library: ExportedLibrary,
        robot: RobotModel,
        model: TaskModel,
        controller: str = "gac",
        *,
        safety: bool | None = None,
        delay_cycles: int = FRI_DELAY_CYCLES,
        dt: float = FRI_PERIOD_S,
        contacts: Mapping[str, Any] | None = None,
        **limits: Any,
    ):
        super().__init__(robot, None, safety=safety, delay_cycles=delay_cycles, dt=dt, **limits)
        if not library.with_kinematics or library.step_q is None:
            raise GacError(f"library '{library.name}' was exported without kinematics: CController needs step_q")
        if library.phase_count != len(model.phases):
            raise GacError(
                f"library '{library.name}' has {library.phase_count} phases, task '{model.name}' {len(model.phases)}"
            )
        self.name = controller
        self.library = library
        self.model = model
        #: the library's parameters: the controller's name, delay and period, and this object's limits
        params = library.params(
            controller,
            safety=safety,
            delay_cycles=delay_cycles,
            dt=dt,
            tau_limit=self.tau_limit,
            qdot_limit=self.qdot_limit,
            q_margin=self.guard.q_margin,
            wrench_limit=(self.wrench_guard.force_limit_N, self.wrench_guard.moment_limit_Nm),
            slew_limit=self.slew_limit,
        )
        params.q_lower[:], params.q_upper[:] = robot.q_lower.tolist(), robot.q_upper.tolist()
        self.context = library.context(params)
        self._watch: list[Any] = []  # per phase: the object its contact switch watches, or None
        for ph in model.phases:
            sw = switch_of(ph)
            watched = sw.watches if sw is not None else None
            self._watch.append(contacts.get(watched) if watched is not None and contacts else None)
        self._c_phase = -1  # the library's phase
        self._cycles = 0  # cycles run in it
        self._run_phase = -1  # the run's phase
        self._run_anchor = np.zeros(7)
        self._expected: int | None = None  # the phase the library must enter at its next step
        self.switch_mismatches = 0  #: cycles where the library's phase switch disagreed with the run's
        self._energy = 0.0
        self._c_errors = 0
        ctx = self.context
        self._step = ctx.step_q
        self._in, self._out = ctx.input, ctx.output
        self._q, self._qdot, self._wext, self._wcon = ctx.q, ctx.qdot, ctx.wrench_ext, ctx.wrench_contact
        self._ints, self._doubles, self._offsets = ctx.ints, ctx.doubles, ctx.offsets
        self._m = [ph.m for ph in model.phases]

    # ----------------------------------------------------------------- phases

    def start_phase(self, phase: PhaseModel, anchor: Array, sigma0: Array | None = None) -> None:
        """The run begins ``phase`` at ``anchor``: the library's own switch must agree (next step), or it is forced.

        ``sigma0``: where the nearest-pose search starts (None: the phase's initial sigma); given, the phase
        is forced at it (``NAME_start_phase_at``: a task handed over from another controller).
        """
        index = next((i for i, p in enumerate(self.model.phases) if p is phase), None)
        if index is None:
            raise GacError(f"phase '{phase.name}' is not a phase of the library's task '{self.model.name}'")
        self.phase = phase
        self._run_phase, self._run_anchor = index, np.asarray(anchor, float).copy()
        if sigma0 is None and index == self._c_phase + 1 and self._cycles > 0 and self._c_phase >= 0:
            self._expected = index  # the library switches by itself at its next step
            return
        self._force(index, self._run_anchor, sigma0)

    @property
    def phase_anchor(self) -> Array:
        """The anchor ``[p; Q]`` the current phase began at (what another controller taking over needs)."""
        return self._run_anchor.copy()

    def set_dc_parameters(self, dc: DCParameters) -> None:
        """Give the library's DC law these parameters (a fresh context: call before the run)."""
        params = self.context.params
        for name in ("sigma0_t", "sigma0_r", "sigma1_t", "sigma1_r", "sigma2_t", "sigma2_r", "fc", "tau_c",
                     "theta", "d_tr_t", "d_tr_r", "d_min_t", "d_min_r"):  # fmt: skip
            setattr(params.dc, name, float(getattr(dc, name)))
        params.dc.variant = DC_VARIANT_CODES[dc.variant]  # the law's form (docs/dc_baseline.md, Variants)
        self.context = self.library.context(params)
        ctx = self.context
        self._step = ctx.step_q
        self._in, self._out = ctx.input, ctx.output
        self._q, self._qdot, self._wext, self._wcon = ctx.q, ctx.qdot, ctx.wrench_ext, ctx.wrench_contact
        self._ints, self._doubles, self._offsets = ctx.ints, ctx.doubles, ctx.offsets
        self._c_phase, self._cycles, self._expected = -1, 0, None

    def _force(self, index: int, anchor: Array, sigma: Array | None = None) -> None:
        status = self.context.start_phase(index, anchor, sigma)
        if status != 0:
            at = "" if sigma is None else f", sigma {np.asarray(sigma, float).tolist()}"
            raise GacError(
                f"{self.library.name}_start_phase({index}) failed (status {status}): anchor {anchor.tolist()}{at}"
            )
        self._c_phase, self._cycles, self._expected = index, 0, None

    # ------------------------------------------------------------------ cycle

    def command(self, state: FRIState) -> Array:
        """One call of the library's step (kinematics in C); never raises. Returns the torque with gravity.

        The output is read in two copies (its ints, its doubles) and the
        :class:`CycleInfo` is built from views of them: about 2 us of Python
        around the 1 us step (bench/export.py), a fifth of what reading each
        field through ctypes cost.
        """
        self._flags = 0
        self._in.t = state.t
        self._q[:] = state.q
        self._qdot[:] = state.qdot
        self._wext[:] = state.wrench_ext
        watched = self._watch[self._c_phase] if self._c_phase >= 0 else None
        if watched is not None:
            self._wcon[:] = self._contact(watched, state)
        self._step()
        _, flags, phase, _, have_pose, nearest, have_energy, _ = self._ints.tolist()
        if phase != self._c_phase or self._expected is not None:
            self._check_switch(phase)
        self._cycles += 1
        out = self._out
        self._c_errors = int(out.errors)
        self.errors = self._c_errors + self.switch_mismatches
        self.guard.rejected = int(out.rejected)
        raw = self._doubles.copy()
        o = self._offsets
        psi, pe, ang, demand, energy = raw[o["psi"] : o["psi"] + 5].tolist()
        nan = math.nan
        p, Q = (raw[o["p"] : o["p"] + 3], raw[o["Q"] : o["Q"] + 4]) if have_pose else (_NAN3.copy(), _NAN4.copy())
        self.info = CycleInfo(
            Pose(p, Q),
            raw[o["twist"] : o["twist"] + 6],
            raw[o["sigma"] : o["sigma"] + self._m[self._c_phase]],
            psi if nearest else nan,
            pe if nearest else nan,
            ang if nearest else nan,
            raw[o["u"] : o["u"] + 6],
            flags,
            demand,
        )
        self._energy = energy if have_energy else nan
        return raw[o["tau_total"] : o["tau_total"] + self.library.nq]

    def _contact(self, obj: Any, state: FRIState) -> Array:
        """The watched object's wrench at the tool pose and twist the library computes from the measured q.

        The twist ``J qdot`` is summed in joint order on floats (not BLAS's order), as the loop in C
        (``sim/loop.c``) sums it: the two loops then agree bit for bit.
        """
        kin = self.context.kinematics(state.q) if np.isfinite(state.q).all() else None
        if kin is None:
            return np.zeros(6)
        p, Q, J, _, _ = kin
        qdot = np.asarray(state.qdot, float)
        v = np.array([_dot(row, qdot.tolist()) for row in J.tolist()]) if np.isfinite(qdot).all() else np.zeros(6)
        return np.asarray(obj.wrench(Pose(p, Q), v), float)

    # ----------------------------------------------------------------- the loop in C

    def native_port(self) -> dict[str, Any]:
        """What the loop in C (``gac_cli.sim.fast_loop``) needs to run this controller's cycle without Python.

        The addresses of ``NAME_step_q``, ``NAME_kinematics``, the context, its input and output structs and
        the fields of those the loop reads and writes, as ints. Between events the loop counts the cycles in
        the phase itself; :meth:`loop_phase`, :meth:`loop_check_switch` and :meth:`sync_from_loop` keep this
        object's own account in step with it.
        """
        ctx, lib = self.context, self.library
        In, Out = type(ctx.input), type(ctx.output)
        i_at, o_at = ctypes.addressof(ctx.input), ctypes.addressof(ctx.output)
        fn = ctypes.cast
        return {
            "step": fn(lib.step_q, ctypes.c_void_p).value,
            "kinematics": fn(lib.kinematics, ctypes.c_void_p).value,
            "ctx": ctx._ptr,
            "in": i_at,
            "out": o_at,
            "in_t": i_at + In.t.offset,
            "in_q": i_at + In.q.offset,
            "in_qdot": i_at + In.qdot.offset,
            "in_wext": i_at + In.wrench_ext.offset,
            "in_wcon": i_at + In.wrench_contact.offset,
            "out_ints": o_at,
            "out_tau_total": o_at + Out.tau_total.offset,
            "out_sigma": o_at + Out.sigma.offset,
            "out_psi5": o_at + Out.psi.offset,
            "nq": lib.nq,
        }

    def loop_phase(self) -> tuple[int, int, int, int, Any]:
        """``(library phase, expected phase or -1, cycles in it, its sigma's dimension, the object its contact
        sensor watches or None)``: what the loop in C needs of the phase."""
        c = self._c_phase
        watched = self._watch[c] if c >= 0 else None
        return c, -1 if self._expected is None else self._expected, self._cycles, self._m[c] if c >= 0 else 0, watched

    def loop_check_switch(self, got: int) -> None:
        """The loop in C's step ran in the library's phase ``got``: the check of :meth:`command` (never raises)."""
        self._check_switch(got)

    def sync_from_loop(self, cycles: int) -> None:
        """After cycles run by the loop in C: its count of cycles in the phase, and the library's counters."""
        self._cycles = cycles
        out = self._out
        self._c_errors = int(out.errors)
        self.errors = self._c_errors + self.switch_mismatches
        self.guard.rejected = int(out.rejected)

    def _check_switch(self, got: int) -> None:
        """After a step: the library's phase against the run's (the library switched, or should have)."""
        want = self._expected if self._expected is not None else self._c_phase
        self._expected = None
        if got == self._c_phase + 1 and got == want:  # the library switched with the run
            self._c_phase, self._cycles = got, 0
            return
        if got == want:
            return
        self.switch_mismatches += 1
        self.last_error = f"the library is in phase {got}, the run in phase {want}: the run's phase is forced"
        try:
            self._force(self._run_phase, self._run_anchor)
        except GacError as exc:  # never raise on the control path
            self.last_error += f" ({exc})"

    def task_wrench(self, pose: Pose, velocity: Array, nearest: Any) -> Array:  # pragma: no cover - not used
        """Not used: the whole cycle runs in the library."""
        raise NotImplementedError("CController runs the whole cycle in C")

    # ----------------------------------------------------------------- energy

    def potential_energy(self, psi: float | None = None) -> float:
        """The library's stored energy (J): its last cycle's, or its last barrier at ``psi`` (NaN: undefined)."""
        if psi is None:
            return self._energy
        return self.context.stored_energy(psi)


_sources: dict[tuple[int, str | None], tuple[Any, Any]] = {}  # (id(task), solver) -> (weakref to the task, sources)


def library_for(model: TaskModel, solver: str | None = None) -> ExportedLibrary:
    """The loaded library (with kinematics) of ``model``, generated and compiled once per task object and process."""
    import weakref

    from gac_cli.export.binding import load
    from gac_cli.export.generate import generate

    key = (id(model), solver)
    hit = _sources.get(key)
    if hit is None or hit[0]() is not model:
        hit = _sources[key] = (weakref.ref(model), generate(model, with_kinematics=True, solver=solver))
    return load(hit[1])


def make_c_controller(
    model: TaskModel,
    controller: str,
    robot: RobotModel | None = None,
    *,
    solver: str | None = None,
    safety: bool | None = None,
    delay_cycles: int = FRI_DELAY_CYCLES,
    contacts: Mapping[str, Any] | None = None,
    dc: DCParameters | None = None,
) -> CController:
    """A :class:`CController` of ``model``'s exported library for the controller name (``gac``, ``gac-paper``, ``gc``, ``dc``).

    ``contacts``: the environment objects by name (the contact sensor of a contact
    switch; a run's world, when it is not the model); None builds them from
    ``model``'s own environment. ``dc``: the DC law's parameters (None: the paper's).
    """
    from gac_cli.controllers import CONTROLLERS
    from gac_cli.errors import lookup

    key = controller.lower()
    lookup(CONTROLLERS, "controller", key)  # UnknownNameError listing the valid names
    if robot is None:
        robot = RobotModel.load(model.spec.robot.model, model.tool)
    if contacts is None:
        from gac_cli.sim.environment import objects_from_spec

        contacts = {o.name: o for o in objects_from_spec(model.spec.environment)}
    ctrl = CController(
        library_for(model, solver), robot, model, key, safety=safety, delay_cycles=delay_cycles, contacts=contacts
    )
    if dc is not None:
        ctrl.set_dc_parameters(dc)
    return ctrl


def _dot(a: list[float], b: list[float]) -> float:
    """``sum_j a_j b_j`` in index order on floats (what loop.c computes)."""
    s = 0.0
    for x, y in zip(a, b, strict=True):
        s += x * y
    return s


def c_refusal(robot: RobotModel, dt: float) -> str | None:
    """Why the task's exported library cannot run this configuration (None: it can), in words.

    The library runs at a 1 ms period, has the arm's base at the origin and
    computes J, M and g from the arm's own model file: a controller model made
    wrong on purpose (``--fault gravity=``/``inertia=``, :class:`~gac_cli.sim.faults.ModelErrors`)
    would be silently right in C, so it is refused. And it must be compiled.
    """
    from gac_cli.codegen import compiler

    if compiler() is None:
        return "no C compiler (cc, gcc or $CC) is installed"
    if dt != FRI_PERIOD_S:
        return f"the exported C library runs at a 1 ms period, not {dt:g} s"
    if not robot.base_is_origin:
        return (
            "the exported library's kinematic chain has the arm's base at the origin, this arm stands at "
            f"{robot.base.p.tolist()} m (docs/export.md)"
        )
    if robot.model_errors is not None:
        g, i = robot.model_errors
        return (
            f"the controller's model is wrong on purpose (gravity x{g:g}, inertia x{i:g}) and the exported library "
            "computes J, M and g from the arm's own model file"
        )
    return None


_said: set[str] = set()


def resolve_backend(
    backend: str,
    model: TaskModel,
    robot: RobotModel | None = None,
    *,
    dt: float | None = None,
    solver: str | None = None,
) -> str:
    """``backend`` (``auto``, ``python`` or ``c``) as the backend a run of ``model`` uses: ``python`` or ``c``.

    ``auto`` is ``c`` when :func:`c_refusal` has nothing against it and the
    task's library compiles (the compile is cached, so this also prepares the
    library for the runs), else ``python``; a fallback is logged once per
    reason. ``python`` and ``c`` are returned as given (``c`` refuses later,
    with the reason, where it cannot run). UnknownNameError for anything else.
    """
    from gac_cli.robot.arm import interface_of, task_robot

    if backend not in BACKEND_CHOICES:
        raise UnknownNameError("backend", backend, list(BACKEND_CHOICES))
    if backend != "auto":
        return backend
    robot = task_robot(model) if robot is None else robot
    why = c_refusal(robot, interface_of(model).period_s if dt is None else dt)
    if why is None:
        try:
            library_for(model, solver)
        except (GacError, OSError) as exc:
            why = f"the task's library could not be built: {exc}"
    if why is None:
        return "c"
    if why not in _said:
        _said.add(why)
        log.warning("the controller runs in Python (--backend python; slower, the same law): %s", why)
    return "python"


def _c_backend(spec: ControllerSpec, robot: RobotModel, model: TaskModel | None, contacts: Any) -> Controller:
    """The ``c`` backend of :func:`~gac_cli.controllers.factory.build_controller`: the task's exported library."""
    if model is None:
        raise GacError("the c backend compiles the task: build_controller needs the task model")
    why = c_refusal(robot, spec.dt)
    if why is not None:
        raise GacError(f"--backend c cannot run this: {why}; use --backend python")
    safety = NAME_OPTIONS.get(spec.name.lower(), {}).get("safety", spec.safety)
    return make_c_controller(
        model,
        spec.name,
        robot,
        solver=spec.solver,
        safety=safety,
        delay_cycles=spec.delay_cycles,
        contacts=contacts,
        dc=spec.dc,
    )


register_backend("c", _c_backend)


def make_backend_controller(
    model: TaskModel,
    controller: str,
    backend: str = "python",
    robot: RobotModel | None = None,
    *,
    solver: str | None = None,
    contacts: Mapping[str, Any] | None = None,
    dc: DCParameters | None = None,
    dt: float | None = None,
    delay_cycles: int | None = None,
) -> Controller:
    """:func:`~gac_cli.controllers.factory.build_controller` for ``model`` on a backend: ``auto``, ``python`` or ``c``.

    ``auto`` is resolved by :func:`resolve_backend` (``c`` where the library
    can run it). ``dt`` and ``delay_cycles``: the loop the controller is told of
    (None: the arm's interface, :func:`gac_cli.robot.arm.interface_of`; the C
    library runs at 1 ms only). Raises UnknownNameError for another backend or
    controller name.
    """
    from gac_cli.robot.arm import interface_of, task_robot

    if robot is None:
        robot = task_robot(model)
    interface = interface_of(model)
    backend = resolve_backend(backend, model, robot, dt=interface.period_s if dt is None else dt, solver=solver)
    spec = ControllerSpec(
        controller,
        backend=backend,
        dc=dc,
        solver=solver,
        delay_cycles=interface.delay_cycles if delay_cycles is None else delay_cycles,
        dt=interface.period_s if dt is None else dt,
    )
    return build_controller(spec, robot, model, contacts)


__all__ = [
    "BACKENDS",
    "BACKEND_CHOICES",
    "CController",
    "c_refusal",
    "library_for",
    "make_backend_controller",
    "make_c_controller",
    "resolve_backend",
]
