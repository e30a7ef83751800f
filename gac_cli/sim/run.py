"""A guided run: a (simulated) person guides the simulated LWR4+ along a task.

:class:`GuidedRun` is the environment loop, in the style of dm_control's
``control.Environment``: :meth:`~GuidedRun.reset`, then
:meth:`~GuidedRun.step` once per 1 kHz control cycle until
:attr:`~GuidedRun.done`, with hooks (:mod:`gac_cli.sim.hooks`) for
recording, phase switches and the end. :func:`simulate` is the thin
function over it that most callers want.

Two task descriptions take part, and they may differ:

* the **world** (``task``): the true geometry. The operator perceives it and
  aims at it, its environment objects act on the tool, and the error metrics
  are measured against it;
* the **model** (``model``, default the world): what the controller knows.
  The controller's nearest pose, psi* and control law use it; phase switches
  are decided by it (the robot switches its own constraint: a sigma switch
  reads the controller's sigma*, a contact switch the measured force).

Each cycle of :meth:`GuidedRun.step`:

1. the controller reads the FRI-like state (t, q, qdot, measured external
   wrench; through the sensor faults when there are any,
   :mod:`gac_cli.sim.sensors`) and returns joint torques (gravity
   compensation included). It never raises and always returns a torque:
   what it did (the safety layer's actions, a safe stop, psi* >= 1) is in
   the log's ``flags``; psi* >= 1 does not end the run;
2. the operator reads the tool pose and velocity (what a person sees) and
   returns the wrench of its hand at the tool;
3. when the model is not the world, or the controller's measurement is not
   the truth, the nearest pose on the world's task is found at the TRUE pose
   (for the errors that are reported), and the stored energy of the
   passivity check is the controller's at the true psi*;
4. the MuJoCo plant applies the torques (after its actuation delay), the
   hand and the environment objects for one period;
5. phase switches re-anchor the next phase of both model and world at the
   current pose (p0b, Q0b of VI.B) and start the operator's next segment;
   the run ends when the world's goal of the last phase is reached and the
   tool has settled (``completed``), at the time limit (``time limit``),
   when the person gives up (``abandoned``: an operator whose ``abandoned``
   is true), or when the plant's state is no longer finite (``diverged:
   ...``), keeping every cycle logged, the last one included.
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple, Protocol, cast

import numpy as np

from gac_cli.controllers import ControllerSpec, build_controller
from gac_cli.controllers.base import Controller, CycleInfo, FRIState
from gac_cli.controllers.safety import Flag
from gac_cli.errors import GacError, NumericalError
from gac_cli.nearest.evaluators import make_evaluator
from gac_cli.nearest.tracker import NearestPoseTracker
from gac_cli.robot.arm import interface_of, task_robot
from gac_cli.robot.model import FRI_PERIOD_S, RobotModel
from gac_cli.sim.environment import objects_from_spec
from gac_cli.sim.faults import Faults
from gac_cli.sim.hooks import RunHook
from gac_cli.sim.human import (
    DEFAULT_OPERATOR,
    Operator,
    SubjectParams,
    default_subject,
    sample_population,
)
from gac_cli.sim.human.viewing import viewing_of
from gac_cli.sim.log import LogRecorder, RunLog
from gac_cli.sim.operator_native import make_operator as make_native_or_python_operator
from gac_cli.sim.path import SampledPath
from gac_cli.sim.plant import FRI_DELAY_CYCLES, Plant, PlantState
from gac_cli.sim.sensors import SensorFaults
from gac_cli.task.model import PhaseModel, TaskModel
from gac_cli.task.switch import switch_of
from gac_cli.typing import Array

if TYPE_CHECKING:
    from gac_cli.sim.metrics import Metrics, SafetyMetrics

log = logging.getLogger("gac.run")

DT = FRI_PERIOD_S  #: the default arm's period (the LWR4+ FRI loop's), s; a run takes its arm's (interface_of)
SETTLE_SPEED_M_S = 0.01  #: the tool counts as settled below this speed...
SETTLE_RATE_RAD_S = 0.05  #: ...and this angular rate...
SETTLE_TIME_S = 0.3  #: ...held for this long at the goal
#: ...or, when the tool vibrates in place (torque noise), its mean velocity over this window is below them, s
SETTLE_WINDOW_S = 0.1

#: Flag.TORQUE as a plain int for the per-cycle test: an ``&`` with an IntFlag member runs enum's Python code
#: (8.7k instructions against ~50, valgrind; about 2 % of a paper's-law cycle, bench/instructions.py)
_TORQUE = int(Flag.TORQUE)


class Tracking(Protocol):
    """The nearest-pose figures of a cycle (a controller's CycleInfo or a NearestPoseSolution)."""

    @property
    def sigma(self) -> Array: ...

    @property
    def psi(self) -> float: ...

    @property
    def position_error_m(self) -> float: ...

    @property
    def angle_error_rad(self) -> float: ...


class Cycle(NamedTuple):
    """What one control cycle computed (handed to the hooks' ``on_cycle``)."""

    t: float  #: time at the start of the cycle, s
    phase: int  #: phase index
    state: PlantState  #: the measured state the cycle started from
    tau: Array  #: commanded joint torques, Nm
    wrench_operator: Array  #: the hand's wrench [f; m] on the tool, world
    model: Tracking  #: the controller's nearest pose on its model
    world: Tracking  #: the nearest pose on the world's task (``model`` itself when they are the same task)
    storage: float  #: kinetic energy + the controller's stored energy at the cycle's start, J, from the TRUE state
    saturated: bool  #: the torque was at a joint limit (clipped by the plant or limited by the controller)
    flags: int = 0  #: what the controller's cycle did (:class:`~gac_cli.controllers.safety.Flag` bits)
    torque_demand: float = 0.0  #: the controller's max_i |tau_i| / tau_limit_i before its torque limits
    disturbance_work: float = 0.0  #: work of the disturbances on the arm up to the cycle's start, J (sim.faults)


class PersonReport(NamedTuple):
    """The person's own account of the run's end, kept apart from the run's completion test.

    ``gac simulate --json`` prints it under ``person``; ``gac compare`` counts it per controller.
    """

    believed_done_s: float | None  #: when the person first believed they were at the last phase's goal [s]
    declared_done: bool  #: the person said they were done (the run ended on their word)
    abandon_reason: str | None  #: why the person gave up, in words (None: they did not)
    threshold_m: float  #: the person's perceptual threshold at the last goal: position [m]...
    threshold_rad: float  #: ...and angle [rad]

    def as_dict(self) -> dict[str, object]:
        """JSON-ready."""
        return self._asdict()


def person_report(operator: object, phases: int) -> PersonReport | None:
    """The :class:`PersonReport` of an operator that keeps one (the corrective model), else None.

    ``phases``: the task's number of phases; a belief of being done counts only in the last one.
    """
    done_at = getattr(operator, "done_at", None)
    if done_at is None:
        return None
    last = done_at[phases - 1] if len(done_at) >= phases else None
    thr = getattr(operator, "done_threshold", (0.0, 0.0))
    return PersonReport(
        None if last is None else float(last),
        bool(getattr(operator, "declared_done", False)) and len(done_at) >= phases,
        getattr(operator, "abandon_reason", None),
        float(thr[0]),
        float(thr[1]),
    )


@dataclass
class SimulationResult:
    """Outcome of one run."""

    task: str
    controller: str
    subject: int | None
    seed: int
    completed: bool
    status: str  #: "completed", "declared done", "time limit", "abandoned", or "diverged: ..."
    log: RunLog
    switch_times: list[float] = field(default_factory=list)
    phase_names: list[str] = field(default_factory=list)
    wall_time_s: float = 0.0
    timing: dict[str, float] = field(
        default_factory=dict
    )  #: seconds per part: plant, controller, nearest, operator, world
    saturated_steps: int = 0
    model: str = ""  #: name of the controller's task model (the task's own name when it is the world)
    speed_limit_steps: int = 0  #: steps that ended with a joint speed above its limit (the plant's count)
    position_limit_steps: int = 0  #: steps that ended with a joint past its position limit
    max_position_excess_rad: float = 0.0  #: the largest distance past a joint position limit, rad
    controller_errors: int = 0  #: exceptions caught on the control path (a safe stop each)
    rejected_samples: int = 0  #: measurements the controller rejected as implausible
    delay_cycles: int = 0  #: the plant's actuation delay, cycles
    #: psi(x0, sigma0) of the world's first phase at the start pose, as ``gac validate`` checks it (>= 1: outside)
    start_psi: float = 0.0
    #: what the person believed at the end (their own judgement, next to the run's completion test)
    person: PersonReport | None = None
    loop: str = "python"  #: where the cycles ran: "c" (sim/loop.c, bit for bit the Python loop's) or "python"

    @property
    def metrics(self) -> Metrics:
        """The paper's metrics of this run (:func:`~gac_cli.sim.metrics.compute_metrics`): errors, E, d_p, d_o,
        T_f, max psi*, the passivity residual; what ``gac simulate --json`` prints under ``metrics``."""
        from gac_cli.sim.metrics import compute_metrics

        return compute_metrics(self)

    @property
    def safety(self) -> SafetyMetrics:
        """What docs/safety.md reports of this run (:func:`~gac_cli.sim.metrics.compute_safety`)."""
        from gac_cli.sim.metrics import compute_safety

        return compute_safety(self)

    @property
    def passive(self) -> bool | None:
        """Whether the run passed the passivity check (None: no data), as ``gac simulate`` reports it."""
        from gac_cli.sim.metrics import is_passive

        return is_passive(self.metrics, self.safety.storage_undefined_cycles)

    def summary(self) -> str:
        """A few lines a person reads: status, T_f, the errors, E, max psi* and the passivity verdict."""
        m = self.metrics
        who = f"subject {self.subject}" if self.subject is not None else "a given operator"
        passive = {True: "passive", False: "NOT passive", None: "passivity: no data"}[self.passive]
        return (
            f"{self.task}, {self.controller}, {who}: {self.status} after {m.duration_s:.2f} s\n"
            f"  mean |e_p| {m.mean_position_error_m * 1e3:.3g} mm, mean theta_e {m.mean_angle_error_rad:.3g} rad, "
            f"E {m.energy_J:.3g} J, d_p {m.path_length_m:.3g} m, d_o {m.rotation_path_rad:.3g} rad\n"
            f"  max psi* {m.max_psi:.3g} ({'inside' if m.max_psi < 1.0 else 'LEFT'} the tube), {passive} "
            f"(residual {m.passivity_residual_J:.2g} J)"
        )


class GuidedRun:
    """One guided run, cycle by cycle.

    Args:
        task: the world (see the module docstring).
        controller: a :class:`~gac_cli.controllers.base.Controller` for ``model``.
        operator: the person's hand (:class:`Operator` protocol).
        model: the controller's task model; None means the world's task.
        duration: time limit, s (default: the world's ``simulation.duration_s``).
        q0: initial joints, rad (default: the world's ``robot.q0_deg``).
        hooks: extra run hooks, called after the built-in log recorder.
        dt: control period, s.
        delay_cycles: the plant's actuation delay in cycles (default
            :data:`~gac_cli.sim.plant.FRI_DELAY_CYCLES`, the LWR4+ FRI loop's).
        sensors: measurement faults between the plant and the controller
            (:class:`~gac_cli.sim.sensors.SensorFaults`); None: the controller
            reads the true state. The operator and the reported errors always
            use the true state, and the passivity check the true psi*.
        faults: the loop's conditions (:class:`~gac_cli.sim.faults.Faults`):
            the plant's (payload, torque noise and ripple, friction, a delay
            beyond ``delay_cycles`` and jitter, the control period, which
            replaces ``dt``) and sensor faults after those of ``sensors``. The
            controller's model errors are applied where it is built
            (:func:`simulate`); the run only accounts for the gravity it does not
            compensate.
    """

    def __init__(
        self,
        task: TaskModel,
        controller: Controller,
        operator: Operator,
        *,
        model: TaskModel | None = None,
        duration: float | None = None,
        q0: Array | None = None,
        hooks: Sequence[RunHook] = (),
        dt: float = DT,
        delay_cycles: int | None = None,
        sensors: SensorFaults | None = None,
        faults: Faults | None = None,
    ):
        self.world = task
        self.model = task if model is None else model
        if len(self.model.phases) != len(self.world.phases):
            raise GacError(
                f"the controller's model '{self.model.name}' has {len(self.model.phases)} phases, "
                f"the world's task '{self.world.name}' {len(self.world.phases)}: they must match"
            )
        self.controller = controller
        self.operator = operator
        #: the screen the person sees the world's task through (its ``viewing:``; None: directly, docs/viewing.md)
        self.viewing = viewing_of(task.spec)
        set_viewing = getattr(operator, "set_viewing", None)
        if set_viewing is not None and self.viewing is not None:
            set_viewing(self.viewing)
        self.faults = faults if faults is not None else Faults()
        plant_faults = self.faults.plant
        self.dt = float(plant_faults.period_s if plant_faults.period_s is not None else dt)
        # one period for the whole loop: the controller and the person must run at the plant's (the arm's) period
        for part, obj in (("controller", controller), ("operator", operator)):
            period = getattr(obj, "dt", None)
            if period is not None and float(period) != self.dt:
                raise GacError(
                    f"the {part} runs every {float(period):g} s but the loop every {self.dt:g} s (the arm's "
                    "interface period, robot.model.ARMS): build it with dt equal to the arm's period"
                )
        self.duration = float(duration if duration is not None else task.spec.simulation.duration_s)
        self.n_max = int(round(self.duration / self.dt))
        self.q_init = np.radians(task.spec.robot.q0_deg) if q0 is None else np.asarray(q0, float)
        self.recorder = LogRecorder()
        self.hooks: list[RunHook] = [self.recorder, *hooks]
        told = FRI_DELAY_CYCLES if delay_cycles is None else delay_cycles
        if told + plant_faults.extra_delay_cycles < 0:
            raise GacError(
                f"the plant's delay would be {told + plant_faults.extra_delay_cycles} cycles: the controller is told "
                f"{told}, the fault delay={plant_faults.extra_delay_cycles} (the plant's delay must be >= 0)"
            )
        self.plant = Plant(
            task_robot(task),
            objects_from_spec(task.spec.environment),
            dt=self.dt,
            delay_cycles=told + plant_faults.extra_delay_cycles,
            faults=plant_faults,
        )
        for ph in (*self.model.phases, *self.world.phases):  # compile/load evaluators now, not inside the loop
            make_evaluator(ph)
        self.sensors = self.faults.sensor_set(self.dt, sensors)
        self._separate_world = self.model is not self.world
        #: any sensor model may hand the controller something else than the truth (whatever it says of itself):
        #: the true psi* then needs trackers of its own
        self._truth = self.sensors is not None
        #: the controller's gravity is not the arm's (a payload, a wrong model): its work is a disturbance's
        self._gravity_gap = plant_faults.payload_kg > 0.0 or getattr(controller.robot, "model_errors", None) is not None
        self._disturbed = self._gravity_gap or plant_faults.torque_disturbance
        self._t_controller = self._t_operator = self._t_world = self._t_plant = 0.0
        #: the loop that ran the cycles: "c" (gac_cli.sim.fast_loop, from :meth:`run`) or "python" (:meth:`step`)
        self.loop = "python"
        #: an operator that tells a wall from a guide is told of every contact (None: it is not, or nothing to touch)
        self._sense_contact: Callable[[bool], None] | None = (
            getattr(operator, "sense_contact", None) if self.plant.environment else None
        )

    # ------------------------------------------------------------------ state

    @property
    def phase_index(self) -> int:
        """Index of the current phase."""
        return self._phase

    @property
    def phase(self) -> PhaseModel:
        """The controller's current phase (of its model)."""
        return self.model.phases[self._phase]

    @property
    def world_phase(self) -> PhaseModel:
        """The world's current phase."""
        return self.world.phases[self._phase]

    @property
    def state(self) -> PlantState:
        """The measured state the next cycle starts from."""
        return self._state

    @property
    def t(self) -> float:
        """Time at the start of the next cycle, s."""
        return self._k * self.dt

    @property
    def done(self) -> bool:
        """The run has ended (see :attr:`status`)."""
        return self._done

    # ------------------------------------------------------------------ loop

    def reset(self) -> PlantState:
        """Back to time 0 at ``q0``, first phase anchored at the start pose; returns the start state."""
        self._state = self.plant.reset(self.q_init)
        self._k = 0
        self._phase = 0
        self._done = False
        self.status = "time limit"
        self.completed = False
        self.switch_times: list[float] = []
        self._settle_since: float | None = None
        self._poses: deque[tuple[Array, Array]] = deque(maxlen=max(1, int(round(SETTLE_WINDOW_S / self.dt))) + 1)
        self._t_controller = self._t_operator = self._t_world = self._t_plant = 0.0
        self._nearest_before = self.controller.nearest_time_s
        self._errors_before = self.controller.errors
        self._rejected_before = self.controller.guard.rejected
        if self.sensors is not None:
            self.sensors.reset()
        self._gap0 = self._uncompensated_potential(self._state) if self._gravity_gap else 0.0
        self._begin_phase(0.0)
        for h in self.hooks:
            h.on_reset(self)
        return self._state

    def _begin_phase(self, t: float) -> None:
        tool = self._state.tool
        anchor = np.concatenate((tool.p, tool.Q))
        self._switch = switch_of(self.phase)  # the condition that ends this phase (None: the last one)
        self._last_phase = self._phase == len(self.world.phases) - 1
        self.controller.start_phase(self.phase, anchor)
        if self._separate_world or self._truth:  # the world's nearest pose at the TRUE tool pose
            self._world_tracker = NearestPoseTracker(self.world_phase, anchor=anchor)
        if self._separate_world and self._truth:  # and the controller's model's, for its true stored energy
            self._model_truth = NearestPoseTracker(self.phase, anchor=anchor)
        self.path = SampledPath(self.world_phase, anchor)
        plan = self.world_phase.spec.operator  # the person perceives the world's task
        self.operator.start_segment(t, self.path, tool, rotation_weight=plan.rotation_weight if plan else 1.0)

    def step(self) -> bool:
        """Run one control cycle; returns :attr:`done`."""
        if self._done:
            return True
        t, state, ctrl = self._k * self.dt, self._state, self.controller
        c0 = time.perf_counter()
        packet = FRIState(t, state.q, state.qdot, state.wrench_ext) if self.sensors is None else None
        tau = ctrl.command(packet if packet is not None else self.sensors.measure(t, state))  # type: ignore[union-attr]
        c1 = time.perf_counter()
        if self._sense_contact is not None:  # the person sees and feels the tool touch the environment
            self._sense_contact(bool(state.wrench_env.any()))
        w_op = self.operator.wrench(t, state.tool, state.tool_velocity)
        c2 = time.perf_counter()
        if getattr(self.operator, "abandoned", False):  # the person gave up: the run ends here, counted with its time
            return self._end("abandoned")
        model_info = cast(CycleInfo, ctrl.info)  # set by every command()
        world: Tracking = self._world_tracker.update(state.tool) if self._separate_world or self._truth else model_info
        storage = self.plant.kinetic + ctrl.potential_energy(self._true_model_psi(state, world))
        work = self._disturbance_work(state) if self._disturbed else 0.0
        c3 = time.perf_counter()
        flags = model_info.flags
        limited = bool(flags & _TORQUE)
        try:
            new = self.plant.step(tau, w_op)
        except NumericalError as exc:
            demand = model_info.torque_demand
            cycle = Cycle(t, self._phase, state, tau, w_op, model_info, world, storage, limited, flags, demand, work)
            for h in self.hooks:
                h.on_cycle(self, cycle)
            return self._end(f"diverged: {exc}")
        c4 = time.perf_counter()
        self._t_controller += c1 - c0
        self._t_operator += c2 - c1
        self._t_world += c3 - c2
        self._t_plant += c4 - c3
        saturated = new.saturated or limited
        demand = model_info.torque_demand
        cycle = Cycle(t, self._phase, state, tau, w_op, model_info, world, storage, saturated, flags, demand, work)
        for h in self.hooks:
            h.on_cycle(self, cycle)
        self._state = new
        self._k += 1
        self._poses.append((new.tool.p, new.tool.Q))
        t_next = self._k * self.dt
        if self._switch is not None and self._switch_holds(model_info.sigma, new):
            self._next_phase(t_next)
        elif self._last_phase and self.operator.progress > 0.9 and self._at_goal(new):
            self._settle_since = t if self._settle_since is None else self._settle_since
            if t - self._settle_since >= SETTLE_TIME_S:
                self.completed = True
                return self._end("completed")
        else:
            self._settle_since = None
        if self._last_phase and getattr(self.operator, "declared_done", False):  # the person says they are done
            self.completed = self._at_goal(new)
            return self._end("completed" if self.completed else "declared done")
        if self._k >= self.n_max:
            return self._end("time limit")
        return False

    def _next_phase(self, t: float) -> None:
        """The switch held in the cycle that ended at ``t``: the next phase begins (anchored at the state now)."""
        self._phase += 1
        self.switch_times.append(t)
        self._begin_phase(t)
        self._settle_since = None
        for h in self.hooks:
            h.on_phase_switch(self, t, self._phase)

    def _uncompensated_potential(self, state: PlantState) -> float:
        """``U = PE_true - PE_model`` at the state the plant is in, J: the potential of the gravity left uncompensated."""
        return self.plant.potential - self.controller.robot.potential_energy(state.q)

    def _disturbance_work(self, state: PlantState) -> float:
        """Work of the disturbances on the arm from the start to ``state`` (the current one), J (sim.faults).

        The drives' noise and ripple (the plant's count) and the uncompensated
        gravity, ``-(U - U0)`` with :meth:`_uncompensated_potential`.
        """
        work = self.plant.disturbance_work
        if self._gravity_gap:
            work += self._gap0 - self._uncompensated_potential(state)
        return work

    def _true_model_psi(self, state: PlantState, world: Tracking) -> float | None:
        """psi* of the TRUE tool pose on the controller's model (None: the controller's own value is the true one)."""
        if not self._truth:
            return None
        if not self._separate_world:
            return float(world.psi)
        return float(self._model_truth.update(state.tool).psi)

    def _end(self, status: str) -> bool:
        self.status = status
        self._done = True
        for h in self.hooks:
            h.on_end(self, status)
        return True

    def run(self, progress: Callable[[float], None] | None = None) -> None:
        """Reset, then step until done; ``progress(t)`` is called every 0.5 s of simulated time.

        The cycles run in C (:mod:`gac_cli.sim.fast_loop`: the same log, bit for bit) when every
        per-cycle part has a C twin, else :meth:`step` by :meth:`step`; why not is logged once
        per reason (:attr:`loop` says which loop ran).
        """
        from gac_cli.sim.fast_loop import PROGRESS_EVERY, FastLoop, fast_loop_refusal

        self.reset()
        why = fast_loop_refusal(self)
        self.loop = "c" if why is None else "python"
        if why is None:
            FastLoop(self, PROGRESS_EVERY if progress is not None else 0).run_to_end(progress)
            return
        # gac's own scripted hands (gac stress) know they are Python: said at INFO, as a choice of the user is
        _say_python_loop(why, chosen=type(self.operator).__module__.startswith("gac_cli.app."))
        while not self.step():
            if progress is not None and self._k % 500 == 0:
                progress(self.t)

    # ------------------------------------------------------------- checks

    def _switch_holds(self, sigma: Array, state: PlantState) -> bool:
        """The current phase's switch condition (its task file ``switch`` block), on the controller's model."""
        sw = self._switch
        if sw is None:
            return False
        force = 0.0
        if sw.watches is not None:
            found = [o for o in self.plant.environment if o.name == sw.watches]  # the same objects the plant applies
            if not found:
                return False
            force = float(np.linalg.norm(found[0].wrench(state.tool, state.tool_velocity)[:3]))
        return sw.holds(sigma, force)

    def _at_goal(self, state: PlantState) -> bool:
        """The tool is within the plan's goal tolerances of the world's goal pose, and settled."""
        plan = self.world_phase.spec.operator
        tol_p = plan.goal_tolerance_m if plan else 0.005
        tol_a = math.radians(plan.goal_tolerance_deg if plan else 3.0)
        goal = self.path.goal
        if math.dist(state.tool.p, goal.p) > tol_p:
            return False
        if 2.0 * math.acos(min(1.0, abs(float(state.tool.Q @ goal.Q)))) > tol_a:
            return False
        v = state.tool_velocity
        if math.hypot(*v[:3]) < SETTLE_SPEED_M_S and math.hypot(*v[3:]) < SETTLE_RATE_RAD_S:
            return True
        return self._still_on_average()

    def _still_on_average(self) -> bool:
        """The tool's mean velocity over the last :data:`SETTLE_WINDOW_S` is below the settle thresholds.

        What a person sees as still: a tool that only vibrates in place (the
        drives' torque noise at 1 kHz) is settled although its instantaneous
        velocity never is.
        """
        poses = self._poses
        if len(poses) < poses.maxlen:  # type: ignore[operator]
            return False
        (p0, Q0), (p1, Q1) = poses[0], poses[-1]
        window = (len(poses) - 1) * self.dt
        angle = 2.0 * math.acos(min(1.0, abs(float(Q0 @ Q1))))
        return math.dist(p0, p1) < SETTLE_SPEED_M_S * window and angle < SETTLE_RATE_RAD_S * window

    # ------------------------------------------------------------- result

    def result(self, seed: int = 0, subject: int | None = None) -> SimulationResult:
        """The run's log and outcome."""
        ctrl = self.controller
        log = self.recorder.log(self.dt, self.plant.robot.nq, max(ph.m for ph in self.world.phases))
        timing = {"controller": self._t_controller, "operator": self._t_operator, "plant": self._t_plant}
        timing["nearest"] = ctrl.nearest_time_s - self._nearest_before
        if self._separate_world:
            timing["world"] = self._t_world
        return SimulationResult(
            task=self.world.name,
            controller=ctrl.name,
            subject=subject,
            seed=seed,
            completed=self.completed,
            status=self.status,
            log=log,
            switch_times=list(self.switch_times),
            phase_names=[p.name for p in self.world.phases],
            timing=timing,
            saturated_steps=int(log.saturated.sum()),
            model=self.model.name,
            speed_limit_steps=self.plant.velocity_limit_steps,
            position_limit_steps=self.plant.position_limit_steps,
            max_position_excess_rad=self.plant.max_position_excess_rad,
            controller_errors=ctrl.errors - self._errors_before,
            rejected_samples=ctrl.guard.rejected - self._rejected_before,
            delay_cycles=self.plant.delay_cycles,
            start_psi=start_psi(self.world, self.q_init, self.plant.robot),
            person=person_report(self.operator, len(self.world.phases)),
            loop=self.loop,
        )


_said: set[str] = set()


def _say_python_loop(why: str, chosen: bool = False) -> None:
    """Log once per reason that a run's cycles run in Python (at INFO where the user, or gac, chose Python)."""
    if why in _said:
        return
    _said.add(why)
    chosen = chosen or why.startswith(("the controller runs in Python", "GAC_LOOP_BACKEND", "GAC_OPERATOR_BACKEND"))
    log.log(
        logging.INFO if chosen else logging.WARNING, "the run's loop runs in Python (slower, the same results): %s", why
    )


def start_psi(task: TaskModel, q0: Array | None = None, robot: RobotModel | None = None) -> float:
    """``psi(FK(q0), sigma0)`` of the first phase anchored at the start pose: the check ``gac validate`` makes.

    At 1 or more the start is outside the tube (validate rejects the task);
    ``q0`` defaults to the task's ``robot.q0_deg``.
    """
    robot = task_robot(task) if robot is None else robot
    q = np.radians(task.spec.robot.q0_deg) if q0 is None else np.asarray(q0, float)
    x = robot.fk(q)
    x0 = np.concatenate((x.p, x.Q))
    ph = task.phases[0]
    if float(x0[3:] @ ph.desired(ph.sigma0, x0).Q) < 0:
        x0[3:] *= -1
    return float(ph.psi(ph.sigma0, x0, x0))


def simulate(
    task: TaskModel,
    controller: str | Controller,
    subject: SubjectParams | int | None = None,
    *,
    model: TaskModel | None = None,
    operator: Operator | str | None = None,
    seed: int = 0,
    duration: float | None = None,
    q0: Array | None = None,
    progress: Callable[[float], None] | None = None,
    hooks: Sequence[RunHook] = (),
    delay_cycles: int | None = None,
    sensors: SensorFaults | None = None,
    faults: Faults | None = None,
) -> SimulationResult:
    """Run one guided task and return its log; never raises for divergence (the status says it).

    Args:
        task: the world: the true task the operator perceives and aims at, its
            environment objects, and the reference of the error metrics.
        controller: ``gac``, ``gc``, ``dc`` or a :class:`~gac_cli.controllers.base.Controller`
            (built for ``model``).
        subject: the simulated person: a :class:`SubjectParams`, or an index ``i``
            with the meaning of ``gac simulate --subject i``: subject ``i`` of the
            population of ``seed`` (``sample_population(i + 1, seed)[i]``);
            default subject 0 of the default population.
        model: the controller's task model (default: ``task``). When it differs,
            the log carries the errors against ``task`` under the usual names and the
            controller's own under ``model_*``.
        operator: any object with the operator protocol (``start_segment``, ``wrench``,
            ``progress``), or the name of a model of ``gac_cli.sim.human.OPERATORS`` to build
            for ``subject``; None builds the default model (``DEFAULT_OPERATOR``, ``corrective``).
        seed: recorded in the result (the subject's own streams come from ``subject``).
        duration: time limit, s (default: the task's ``simulation.duration_s``).
        q0: initial joints, rad (default: the task's ``robot.q0_deg``).
        progress: called with the simulated time every 0.5 s.
        hooks: extra run hooks (:mod:`gac_cli.sim.hooks`), e.g. a video's frame recorder.
        delay_cycles: the actuation delay the controller is told, cycles (default: the LWR4+ FRI
            loop's, one); a controller built here from its name is told it, and the plant delays
            by it plus ``faults.plant.extra_delay_cycles``.
        sensors: measurement faults between the plant and the controller (default: none).
        faults: the loop's conditions (:class:`~gac_cli.sim.faults.Faults`, :func:`~gac_cli.sim.faults.parse_faults`):
            the plant's, the controller model's (applied to a controller built here from its name;
            a controller passed as an object must have been built on ``faults.model.apply(robot)``)
            and sensor faults (after ``sensors``).
    """
    wall0 = time.perf_counter()
    own_model = task if model is None else model
    interface = interface_of(task)  # the arm's period and delay, declared once (robot.model.ARMS)
    delay = interface.delay_cycles if delay_cycles is None else delay_cycles
    subject = _subject(subject, seed)
    faults = faults if faults is not None else Faults()
    dt = faults.plant.period_s if faults.plant.period_s is not None else interface.period_s
    if isinstance(controller, str):
        robot = faults.model.apply(task_robot(own_model))
        controller = build_controller(ControllerSpec(controller, delay_cycles=delay, dt=dt), robot)
    elif faults.model.active and getattr(controller.robot, "model_errors", None) != (
        faults.model.gravity_scale,
        faults.model.inertia_scale,
    ):
        raise GacError(
            "simulate: faults.model describes a wrong controller model, but the controller object was not built on "
            "it: pass the controller by name, or build it on faults.model.apply(robot)"
        )
    if operator is None or isinstance(operator, str):
        subject = default_subject() if subject is None else subject
        # the person's arm in C where it can be (sim/operator_native.py: the same wrenches, bit for bit)
        operator = make_native_or_python_operator(DEFAULT_OPERATOR if operator is None else operator, subject, dt=dt)
    run = GuidedRun(
        task,
        controller,
        operator,
        model=model,
        duration=duration,
        q0=q0,
        hooks=hooks,
        delay_cycles=delay,
        sensors=sensors,
        faults=faults,
        dt=interface.period_s,
    )
    run.run(progress)
    result = run.result(seed=seed, subject=subject.index if subject is not None else None)
    result.wall_time_s = time.perf_counter() - wall0
    return result


def _subject(subject: object, seed: int) -> SubjectParams | None:
    """``simulate``'s subject: a :class:`SubjectParams`, None, or an index into the population of ``seed``."""
    if subject is None or isinstance(subject, SubjectParams):
        return subject
    if isinstance(subject, bool) or not isinstance(subject, int | np.integer):
        raise TypeError(
            f"simulate: subject must be a SubjectParams (gac_cli.sample_population), an int index as gac simulate "
            f"--subject takes, or None for subject 0; got {type(subject).__name__} {subject!r}"
        )
    if subject < 0:
        raise ValueError(f"simulate: subject index must be >= 0 (got {subject})")
    return sample_population(int(subject) + 1, seed)[int(subject)]


__all__ = ["DT", "Cycle", "GuidedRun", "SimulationResult", "simulate", "start_psi"]
