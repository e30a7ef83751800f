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

from gac_cli.controllers.safety import (
    POSITION_MARGIN_RAD,
    STOP_FLAGS,
    WRENCH_LIMIT_N,
    WRENCH_LIMIT_NM,
    Flag,
    MeasurementGuard,
    WrenchGuard,
    all_finite,
)
from gac_cli.nearest.tracker import NearestPoseTracker
from gac_cli.pose import Pose
from gac_cli.robot.model import FRI_DELAY_CYCLES, FRI_PERIOD_S, RobotModel  # the default arm's interface
from gac_cli.task.model import PhaseModel
from gac_cli.typing import Array

#: share of the joint velocity the safe stop removes per cycle, as ``-(c/T) M(q) qdot``
SAFE_STOP_DAMPING = 0.1

#: how much of a transition's step of the controller's own torque (gravity excluded) is taken per cycle and
#: joint (safe-stop entry or release, a phase switch), Nm per cycle: within libfranka's rate limit of
#: 1000 Nm/s, 1 Nm per 1 ms cycle, with 10 % to spare for the law's own change (docs/safety.md, 3.9)
SLEW_LIMIT_NM = 0.9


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
        tau_limit: joint torque limits the command is kept within, Nm (N,);
            None: the model's (``robot.tau_limit``).
        qdot_limit: joint speed limits of the measurement guard, rad/s (N,);
            None: the model's (``robot.qdot_limit``).
        q_margin: how far past the model's position limits a first sample may
            be, rad (:class:`~gac_cli.controllers.safety.MeasurementGuard`).
        wrench_limit: the plausible measured wrench, ``(|f| N, |m| Nm)``
            (:class:`~gac_cli.controllers.safety.WrenchGuard`).
        slew_limit: how much of a transition's step of the controller's own
            torque is taken per cycle and joint, Nm (``math.inf``: no blend;
            docs/safety.md 3.9).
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
        tau_limit: Array | None = None,
        qdot_limit: Array | None = None,
        q_margin: float = POSITION_MARGIN_RAD,
        wrench_limit: tuple[float, float] = (WRENCH_LIMIT_N, WRENCH_LIMIT_NM),
        slew_limit: float = SLEW_LIMIT_NM,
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
        #: joint torque limits of the command, Nm, and speed limits of the guard, rad/s (runtime; the model's by default)
        self.tau_limit = _limits(robot.tau_limit if tau_limit is None else tau_limit, robot.nq, "tau_limit")
        self.qdot_limit = _limits(robot.qdot_limit if qdot_limit is None else qdot_limit, robot.nq, "qdot_limit")
        if not (math.isfinite(q_margin) and q_margin >= 0.0):
            raise ValueError(f"q_margin must be a finite angle >= 0 rad (got {q_margin!r})")
        self.slew_limit = float(slew_limit)  #: Nm per cycle and joint of a transition's step (docs/safety.md 3.9)
        if not self.slew_limit > 0.0:
            raise ValueError(f"slew_limit must be > 0 Nm per cycle (got {slew_limit!r}; math.inf: no limit)")
        self.guard = MeasurementGuard(
            self.qdot_limit, self.dt, q_lower=robot.q_lower, q_upper=robot.q_upper, q_margin=q_margin
        )
        force, moment = (float(v) for v in wrench_limit)
        if not (force > 0.0 and moment > 0.0):
            raise ValueError(f"wrench_limit must be (N > 0, Nm > 0) (got {wrench_limit!r})")
        self.wrench_guard = WrenchGuard(force, moment)
        self.errors = 0  #: exceptions caught on the control path
        self.last_error = ""  #: the message of the last one
        self._flags = 0
        self._demand = 0.0
        # the transition blend (docs/safety.md 3.9): the last cycle's torque and the q its gravity is of (None:
        # no pose), whether it stopped, whether a phase began since, and whether a blend is running
        self._cycle_q: Array | None = None
        self._damped = False  # this cycle's safe stop damps (a fresh, plausible velocity)
        self._last: tuple[Array, Array] | None = None
        self._was_stopped: tuple[bool, bool] = (False, False)  # the last cycle's (stopped, damped)
        self._switched = False
        self._offset: Array | None = None  # the transition's step still to be taken, Nm (None: no blend)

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
        self._switched = True  # a transition: the next command blends from the last one (if there was one)

    @property
    def phase_anchor(self) -> Array | None:
        """The anchor ``[p; Q]`` the current phase began at (None before the first phase)."""
        return None if self.tracker is None else np.asarray(self.tracker.anchor, float).copy()

    def on_phase(self, phase: PhaseModel) -> None:  # noqa: B027  (an optional hook, not abstract)
        """Hook for subclasses: reset per-phase state."""

    # ----------------------------------------------------------------- the cycle

    def command(self, state: FRIState) -> Array:
        """Joint torques for this cycle, Nm (N,), gravity compensation included (Remark 3); never raises.

        The result is finite and within the joint torque limits
        (:attr:`tau_limit`); what happened is in :attr:`info` (``flags``,
        ``torque_demand``). A bad measured wrench is replaced by the last good
        one (flag ``WRENCH``); with the safety layer on, a bad sample by the
        last good one (``REJECTED``), and a transition is blended (``SLEW``,
        :meth:`_blend`).
        """
        self._flags = 0
        self._demand = 0.0  # a law that limits its own torque records its demand before the limits here
        self._cycle_q = None
        self._damped = False
        tau = self._cycle(state)
        try:
            return self._blend(tau)
        except Exception as exc:  # never raise on the control path: the unblended torque
            self.errors += 1
            self.last_error = f"t = {state.t:.3f} s: {type(exc).__name__}: {exc}"
            self._offset = None
            return tau

    def _cycle(self, state: FRIState) -> Array:
        """:meth:`command` before the transition blend."""
        q = np.asarray(state.q, float)
        qdot = np.asarray(state.qdot, float)
        try:
            wrench, good = self.wrench_guard.check(np.asarray(state.wrench_ext, float))
            if not good:
                self._flags |= Flag.WRENCH
            if self.safety:
                q_use, qdot_use, fresh = self.guard.check(q, qdot)
                if not fresh:
                    self._flags |= Flag.REJECTED
                if q_use is None or qdot_use is None:  # nothing plausible seen yet: no torque from this sample
                    return self._stopped(q, qdot, state, fresh=False, usable=False)
                if self.guard.stopped:
                    return self._stopped(q_use, qdot_use, state, fresh=fresh)
                q, qdot = q_use, qdot_use
            elif not (all_finite(q) and all_finite(qdot)):
                self._flags |= Flag.UNDEFINED
                return self._stopped(q, qdot, state, fresh=False)
            tau = self.control(state.t, q, qdot, wrench)
        except Exception as exc:
            self.errors += 1
            self.last_error = f"t = {state.t:.3f} s: {type(exc).__name__}: {exc}"
            self._flags |= Flag.ERROR
            return self._stopped(q, qdot, state, fresh=False)
        return self._limited(tau, q)

    def _blend(self, tau: Array) -> Array:
        """The transition blend (docs/safety.md 3.9): ``tau`` [Nm] with the step of a transition spread over cycles.

        A transition is a safe-stop entry or release (a cycle whose flags are
        in :data:`~gac_cli.controllers.safety.STOP_FLAGS` after one whose are
        not, or the reverse; within a stop, the first cycle whose damping
        acts or the first that has none, :meth:`_stop_torque`) or the first
        cycle of a phase. There the step the controller's own torque
        ``tau - g(q)`` (what an arm that adds gravity itself is sent) would
        make from the last cycle's becomes an offset added to the law's
        torque, and the offset shrinks toward 0 by :attr:`slew_limit` per
        cycle and joint, from the transition's cycle on: the transition
        moves the torque by at most ``slew_limit`` per cycle on top of the
        law's own change, and the blend ends after ``|step| / slew_limit``
        cycles whatever the law does (flag ``SLEW`` while the offset is not
        0). The result is kept within the torque limits. Only with the safety
        layer on, and only from a cycle that had a pose (a placeholder cycle
        with no plausible sample ever ends any blend). A cycle without a
        transition or a running blend, and a transition whose step is within
        ``slew_limit``, is returned unchanged.
        """
        q = self._cycle_q
        stopped = (bool(self._flags & STOP_FLAGS), self._damped)
        event = stopped != self._was_stopped or self._switched
        last = self._last
        self._was_stopped, self._switched = stopped, False
        self._last = None if q is None else (tau, q)
        if q is None or last is None or not self.safety:
            self._offset = None
            return tau
        if event:  # the step this cycle would make from the last one's own torque
            gravity = self.robot.gravity(q)
            offset = (last[0] - self.robot.gravity(last[1])) - (tau - gravity)
        elif self._offset is not None:
            gravity = self.robot.gravity(q)
            offset = self._offset
        else:
            return tau
        s = self.slew_limit
        offset = offset - np.clip(offset, -s, s)  # one cycle's share of the step is taken (exactly 0 within s)
        if not np.any(offset):  # caught up: the law's torque as it is, the blend ends
            self._offset = None
            return tau
        self._offset = offset
        self._flags |= Flag.SLEW
        blended = gravity + ((tau - gravity) + offset)
        lim = self.tau_limit
        if not np.all(np.abs(blended) <= lim):
            self._flags |= Flag.TORQUE
            blended = np.clip(blended, -lim, lim)
        self._last = (blended, q)
        info = self.info
        if info is not None:
            self.info = CycleInfo(*info[:7], int(self._flags), info.torque_demand)
        return blended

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
            self._damped = True  # (a change of it within a stop is a transition: _blend)
        return tau

    def _stopped(self, q: Array, qdot: Array, state: FRIState, *, fresh: bool, usable: bool = True) -> Array:
        """A safe-stop cycle (from the last good sample when there is one); sets :attr:`info`.

        ``usable``: whether ``q`` may be used (False: a sample the guard rejected with no good one before it).
        With nothing usable and no good sample ever, the torque is 0 (no pose, no gravity: the arm's own).
        """
        self._flags |= Flag.SAFE_STOP
        if not usable or not np.isfinite(q).all():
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
        """The info of a cycle with no pose at all (the flags so far)."""
        sigma = self.tracker.sigma if self.tracker is not None else np.zeros(0)
        nan = math.nan
        pose = Pose(np.full(3, nan), np.full(4, nan))
        return CycleInfo(pose, np.zeros(6), sigma, nan, nan, nan, np.zeros(6), int(self._flags))

    def _limited(self, tau: Array, q: Array) -> Array:
        """The torque within the joint limits (non-finite entries: gravity compensation); records the demand.

        The demand ``max_i |tau_i| / limit_i`` is taken on the 7 floats: the same
        IEEE operations as numpy's ``max(abs(tau) / limit)`` at a fifth of the
        cost (about 6 % of a paper's-law cycle, bench/instructions.py).
        """
        lim = self.tau_limit
        self._cycle_q = q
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


def _limits(values: Any, n: int, what: str) -> Array:
    """Per-joint limits as a float array of ``n`` (a scalar: the same for every joint); each finite and > 0."""
    arr = np.broadcast_to(np.asarray(values, float), (n,)).copy()
    if not (np.all(np.isfinite(arr)) and np.all(arr > 0.0)):
        raise ValueError(f"{what} must be {n} finite values > 0 (got {np.asarray(values).tolist()!r})")
    return arr
