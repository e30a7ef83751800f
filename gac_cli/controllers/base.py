"""One controller interface, shaped like a real FRI loop.

Each 1 kHz cycle a controller gets what the arm's interface measures
(:class:`FRIState`: q, qdot and the external wrench at the tool) and
returns joint torques, gravity compensation included (the real LWR4+ does
this itself; the simulated plant does not). It computes everything else
from its own pinocchio model (:class:`~gac_cli.robot.model.RobotModel`)
and never reads the simulator, so the same object could drive a real arm.

Task-space controllers implement :meth:`Controller.task_wrench`; the base
class maps it to joints as in Remark 3: ``tau = J(q)^T uT - Dq qdot + g(q)``.

**The control path never raises.** :meth:`Controller.command` returns a
finite torque within the joint limits for any input (NaN, inf, a failed
nearest-pose solve, psi* >= 1, an exception inside a law) and says what
happened in :attr:`CycleInfo.flags` (:class:`~gac_cli.controllers.safety.Flag`).
With the safety layer on (the default, docs/safety.md) implausible samples
are rejected by a :class:`~gac_cli.controllers.safety.MeasurementGuard`; the
safe stop is gravity compensation plus mass-proportional joint damping.
"""

from __future__ import annotations

import math
import operator
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from gac_cli.controllers.safety import Flag, MeasurementGuard, all_finite
from gac_cli.nearest.tracker import NearestPoseTracker
from gac_cli.pose import Pose
from gac_cli.robot.model import RobotModel
from gac_cli.task.model import PhaseModel
from gac_cli.typing import Array

FRI_PERIOD_S = 1e-3  #: control period of the LWR4+ Fast Research Interface, s

#: Actuation delay of the LWR4+ FRI loop, in control cycles. The KRC sends the
#: measured state once per cycle and the remote PC "has to instantaneously send
#: a reply message after the reception of each package" (T. Kroeger, Fast
#: Research Interface Library for the KUKA LWR IV, Stanford, introduction); the
#: KRC uses the reply in its next cycle, so a torque computed from the state
#: measured at t_k acts from t_k + T on (docs/safety.md, "The plant").
FRI_DELAY_CYCLES = 1

#: share of the joint velocity the safe stop removes per cycle, as ``-(c/T) M(q) qdot``
SAFE_STOP_DAMPING = 0.1


@dataclass
class FRIState:
    """What a torque-controlled arm reports each cycle."""

    t: float  #: s
    q: Array  #: joint positions, rad (N,)
    qdot: Array  #: joint velocities, rad/s (N,)
    wrench_ext: Array  #: measured external wrench at the tool, [f; m] world, N and Nm (6,)


class CycleInfo(NamedTuple):
    """What a controller computed in its last cycle (for logs and metrics)."""

    pose: Pose
    velocity: Array  #: [v; omega] world (6,)
    sigma: Array  #: nearest sigma* (m,)
    psi: float  #: psi* (6); NaN when the solve failed or no plausible sample was seen
    position_error_m: float
    angle_error_rad: float
    task_wrench: Array  #: uT (6,)
    flags: int = 0  #: what else happened (:class:`~gac_cli.controllers.safety.Flag` bits)
    torque_demand: float = 0.0  #: max_i |tau_i| / tau_limit_i of the torque before the limits


class Controller(ABC):
    """A joint-torque controller for one task (phases switch through :meth:`start_phase`).

    Args:
        robot: the controller's own model of the arm.
        solver: nearest-pose solver name (None: each phase's).
        safety: the safety layer (docs/safety.md): None follows each phase's
            ``gains.safety`` (default on), True/False forces it.
        delay_cycles: the actuation delay of the loop the controller runs in,
            cycles (default :data:`FRI_DELAY_CYCLES`); the safe GAC bounds its
            stiffness for it.
        dt: control period, s.
    """

    name = "controller"

    def __init__(
        self,
        robot: RobotModel,
        solver: str | None = None,
        *,
        safety: bool | None = None,
        delay_cycles: int = FRI_DELAY_CYCLES,
        dt: float = FRI_PERIOD_S,
    ):
        self.robot = robot
        self.solver = solver
        self.safety_setting = safety
        self.safety = True if safety is None else bool(safety)  #: the layer is on in the current phase
        self.delay_cycles = int(delay_cycles)
        self.dt = float(dt)
        self.phase: PhaseModel | None = None
        self.tracker: NearestPoseTracker | None = None
        self.info: CycleInfo | None = None
        self.Dq = np.zeros(robot.nq)
        self._joint_damping = False
        self._nearest_done_s = 0.0  # nearest-pose time of the phases before the current one
        self.guard = MeasurementGuard(robot.qdot_limit, self.dt)
        self.errors = 0  #: exceptions caught on the control path
        self.last_error = ""  #: the message of the last one
        self._flags = 0
        self._demand = 0.0

    @property
    def nearest_time_s(self) -> float:
        """Wall time spent in nearest-pose solves over every phase so far, s."""
        current = self.tracker.elapsed_s if self.tracker is not None else 0.0
        return self._nearest_done_s + current

    def start_phase(self, phase: PhaseModel, anchor: Array, sigma0: Array | None = None) -> None:
        """Begin a phase, anchored at the pose ``anchor`` = [p; Q] where it starts (p0b, Q0b of VI.B)."""
        self.phase = phase
        if self.tracker is not None:
            self._nearest_done_s += self.tracker.elapsed_s
        self.tracker = NearestPoseTracker(phase, solver=self.solver, anchor=anchor)
        self.tracker.reset(phase.sigma0 if sigma0 is None else sigma0)
        self.Dq = np.broadcast_to(np.asarray(phase.spec.gains.Dq, float), (self.robot.nq,)).copy()
        self.safety = bool(phase.spec.gains.safety) if self.safety_setting is None else bool(self.safety_setting)
        self.on_phase(phase)
        self._joint_damping = bool(np.any(self.Dq != 0.0))

    def on_phase(self, phase: PhaseModel) -> None:  # noqa: B027  (an optional hook, not abstract)
        """Hook for subclasses: reset per-phase state."""

    # ----------------------------------------------------------------- the cycle

    def command(self, state: FRIState) -> Array:
        """Joint torques for this cycle, Nm (N,), gravity compensation included (Remark 3); never raises.

        The result is finite and within the model's joint torque limits; what
        happened is in :attr:`info` (``flags``, ``torque_demand``).
        """
        self._flags = 0
        self._demand = 0.0  # a law that limits its own torque records its demand before the limits here
        q = np.asarray(state.q, float)
        qdot = np.asarray(state.qdot, float)
        try:
            if self.safety:
                q_use, qdot_use, fresh = self.guard.check(q, qdot)
                if not fresh:
                    self._flags |= Flag.REJECTED
                if q_use is None or qdot_use is None:  # nothing plausible seen yet: hold still as best we can
                    return self._stopped(q, qdot, state, fresh=False)
                if self.guard.stopped:
                    return self._stopped(q_use, qdot_use, state, fresh=fresh)
                q, qdot = q_use, qdot_use
            elif not (all_finite(q) and all_finite(qdot)):
                self._flags |= Flag.UNDEFINED
                return self._stopped(q, qdot, state, fresh=False)
            tau = self.control(state.t, q, qdot, np.asarray(state.wrench_ext, float))
        except Exception as exc:
            self.errors += 1
            self.last_error = f"t = {state.t:.3f} s: {type(exc).__name__}: {exc}"
            self._flags |= Flag.ERROR
            return self._stopped(q, qdot, state, fresh=False)
        return self._limited(tau, q)

    def control(self, t: float, q: Array, qdot: Array, wrench: Array) -> Array:
        """The law of one cycle from a plausible sample: Remark 3's ``J^T uT - Dq qdot + g`` by default."""
        cycle = self._nearest(q, qdot)
        if cycle is None:
            return self._stop_torque(q, qdot)
        pose, jac, v, sol = cycle
        u = self.task_wrench(pose, v, sol)
        self.info = self._info(pose, v, sol.sigma, sol.psi, u, sol.position_error_m, sol.angle_error_rad)
        return self._joint_torque(jac, u, q, qdot)

    def _nearest(self, q: Array, qdot: Array) -> tuple[Pose, Array, Array, Any] | None:
        """The cycle's tool pose, Jacobian, twist ``v = J qdot`` [m/s, rad/s] and nearest pose (33).

        None when the nearest-pose solve failed: the cycle is flagged
        ``SOLVER`` and its info recorded, and the caller stops safely.
        """
        pose, jac = self.robot.kinematics(q)
        v = jac @ qdot
        if self.tracker is None:
            raise RuntimeError("start_phase() must be called before command()")
        sol = self.tracker.update(pose)
        if not sol.success:
            self._flags |= Flag.SOLVER
            self.info = self._info(pose, v, sol.sigma, math.nan, np.zeros(6))
            return None
        return pose, jac, v, sol

    def _joint_torque(self, jac: Array, u: Array, q: Array, qdot: Array) -> Array:
        """Remark 3: ``tau = J^T uT + g(q) - Dq qdot`` [Nm] (the joint damping where it is on)."""
        tau = jac.T @ u + self.robot.gravity(q)
        if self._joint_damping:
            tau -= self.Dq * qdot
        return tau

    @abstractmethod
    def task_wrench(self, pose: Pose, velocity: Array, nearest: Any) -> Array:
        """Task-space wrench uT [f; m] (6,), world frame, at the tool."""

    # ------------------------------------------------------------------ helpers

    def _info(
        self,
        pose: Pose,
        v: Array,
        sigma: Array,
        psi: float,
        u: Array,
        position_error: float = math.nan,
        angle_error: float = math.nan,
    ) -> CycleInfo:
        return CycleInfo(pose, v, sigma, psi, position_error, angle_error, u, self._flags)

    def _stop_torque(self, q: Array, qdot: Array, fresh: bool = True) -> Array:
        """Safe stop: gravity compensation and ``-(c/T) M qdot`` (only with a fresh, plausible velocity)."""
        tau = self.robot.gravity(q)
        if fresh and np.isfinite(qdot).all():
            tau -= (SAFE_STOP_DAMPING / self.dt) * (self.robot.mass_matrix(q) @ qdot)
        return tau

    def _stopped(self, q: Array, qdot: Array, state: FRIState, *, fresh: bool) -> Array:
        """A safe-stop cycle (from the last good sample when there is one); sets :attr:`info`."""
        self._flags |= Flag.SAFE_STOP
        if not np.isfinite(q).all():
            q_hold = self.guard.q_good
            if q_hold is None:
                self.info = self._placeholder_info()
                return np.zeros(self.robot.nq)
            q, qdot, fresh = q_hold, np.zeros_like(q_hold), False
        tau = self._stop_torque(q, qdot, fresh)
        try:
            pose, jac = self.robot.kinematics(q)
            v = jac @ qdot if np.isfinite(qdot).all() else np.zeros(6)
        except Exception:
            pose, v = Pose(np.full(3, math.nan), np.full(4, math.nan)), np.zeros(6)
        sigma = self.tracker.sigma if self.tracker is not None else np.zeros(0)
        self.info = self._info(pose, v, sigma, math.nan, np.zeros(6))
        return self._limited(tau, q)

    def _placeholder_info(self) -> CycleInfo:
        sigma = self.tracker.sigma if self.tracker is not None else np.zeros(0)
        nan = math.nan
        return CycleInfo(Pose(np.full(3, nan), np.full(4, nan)), np.zeros(6), sigma, nan, nan, nan, np.zeros(6))

    def _limited(self, tau: Array, q: Array) -> Array:
        """The torque within the joint limits (non-finite entries: gravity compensation); records the demand.

        The demand ``max_i |tau_i| / limit_i`` is taken on the 7 floats: the same
        IEEE operations as numpy's ``max(abs(tau) / limit)`` at a fifth of the
        cost (about 6 % of a paper's-law cycle, bench/instructions.py).
        """
        lim = self.robot.tau_limit
        if not all_finite(tau):
            self._flags |= Flag.UNDEFINED
            tau = self.robot.gravity(q) if all_finite(q) else np.zeros(self.robot.nq)
        demand = max(map(operator.truediv, map(abs, tau.tolist()), lim.tolist()))
        if demand > 1.0:
            self._flags |= Flag.TORQUE
            tau = np.clip(tau, -lim, lim)
        demand = max(demand, self._demand)
        info = self.info
        if info is not None:  # the law's info with the cycle's final flags and demand
            self.info = CycleInfo(*info[:7], int(self._flags), demand)
        return tau

    # ------------------------------------------------------------------- energy

    def potential_energy(self, psi: float | None = None) -> float:
        """Energy stored by the controller itself, J (0 for GC).

        ``psi``: the psi* of the pose at which to evaluate a potential that is
        a function of psi* (the plant's true pose, for the passivity check);
        None: the controller's own last cycle. Controllers whose stored energy
        is internal state (DC's bristles) ignore it.
        """
        return 0.0

    def storage(self, q: Array, qdot: Array) -> float:
        """Storage function of the closed loop, J: kinetic energy plus the controller's stored energy."""
        return self.robot.kinetic_energy(q, qdot) + self.potential_energy()
