"""GAC: the paper's passive virtual-constraint controller (Section V, Remark 3), with its safety layer.

Per cycle, with the nearest pose sigma* (11) and psi* = psi(x, sigma*) (6):

* transformed error (13)-(14): ``eps = T(psi*) = ln(1 / (1 - psi*))``,
  ``J_T = dT/dpsi = 1 / (1 - psi*)``;
* ``e* = [p - pd(sigma*); eps_e]`` with ``eps_e = JQd^T (Q - Qd)`` (33),
  ``M6 = diag(2/mp I3, 1/(2 mo) I3)``, ``mp = rm^2``, ``mo = 1 - cos(theta_m/2)`` (12);
* control force (17): ``uT = -k T(psi*) J_T(psi*) M6 e* - D v``;
* joint torque (Remark 3): ``tau = J^T uT - Dq qdot + g(q)``.

The storage function of Remark 3, ``Vq = 1/2 qdot^T M(q) qdot + 1/2 k T(psi*)^2``,
is what the simulator checks for passivity.

**Safety layer** (on unless a phase's gains say ``safety: off`` or the
controller is built with ``safety=False``; docs/safety.md). In the sampled,
delayed loop it keeps (17) where the loop can render it and changes it only
where it cannot:

* the barrier's stiffness along grad rho, ``d^2V/drho^2``, is bounded by the
  render bound ``kappa(d) / (nu T^2)`` (:func:`~gac_cli.controllers.safety.render_bound`),
  ``nu = grad rho^T Lambda^-1 grad rho`` at the current
  ``Lambda(q)^-1 = J M^-1 J^T``, and its stiffness across, ``dV/dpsi``, by
  ``kappa(d) / (beta T^2)``, ``beta`` the largest eigenvalue of
  ``Lambda^-1 H*`` (:func:`~gac_cli.controllers.safety.operational_space`);
  beyond the knee the potential goes on at a stiffness within both, with
  the damping the bound needs along grad rho. The same continuation is the
  bounded recovery law outside the tube;
* the barrier's force is bounded by what the joint torque limits allow;
* a passivity observer/controller (Hannaford & Ryu 2002) dissipates any
  energy the loop generates, and the damping of Colgate's condition is added
  when the next cycle's predicted leak is not negligible;
* the torque is scaled into the joint limits as a whole (direction kept).

With ``safety`` off the law is (17) exactly; where (17) is undefined
(psi* >= 1, a failed solve) the controller stops safely and flags it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gac_cli.controllers.base import Array, Controller
from gac_cli.controllers.safety import (
    BarrierShape,
    Flag,
    PassivityObserver,
    limit_torque,
    operational_space,
    render_bound,
    slope_limit,
)
from gac_cli.pose import Pose
from gac_cli.quaternion import jq
from gac_cli.robot.model import RobotModel
from gac_cli.task.model import PhaseModel

#: the operational-space inertia is recomputed after this many cycles, or when a joint moved this far (rad)
REFRESH_CYCLES, REFRESH_MOTION_RAD = 10, 0.005
#: the predicted sampling leak of the next cycle above which the damping of Colgate's condition is added, J
LEAK_GATE_J = 1e-4


class GACController(Controller):
    """The GAC law (17) with Remark 3's joint damping; gains from the phase's ``gains`` block."""

    name = "gac"

    def __init__(self, robot: RobotModel, solver: str | None = None, **options: Any):
        super().__init__(robot, solver, **options)
        self.observer = PassivityObserver()
        self._V = 0.0
        self._shape: BarrierShape | None = None

    def on_phase(self, phase: PhaseModel) -> None:
        g = phase.spec.gains
        self.k = float(g.k)  #: barrier gain k
        self.D = np.broadcast_to(np.asarray(g.D, float), (6,)).copy()  #: task damping diag(D), [Ns/m]*3 + [Nms/rad]*3
        #: diagonal of M6 = diag(2/mp I3, 1/(2 mo) I3) (12)
        self.m6 = np.array([2.0 / phase.mp] * 3 + [1.0 / (2.0 * phase.mo)] * 3)
        #: diagonal of the Hessian of psi in the pose [dp; dtheta]: diag(2/mp I3, 1/(4 mo) I3) (docs/safety.md)
        self.m_hat = np.array([2.0 / phase.mp] * 3 + [1.0 / (4.0 * phase.mo)] * 3)
        self.kappa, self.beta = render_bound(self.delay_cycles)
        self._A: Array | None = None
        self._nu_all = 0.0
        self._since_refresh = 0
        self._q_ref: Array | None = None

    # ------------------------------------------------------------------ the laws

    def task_wrench(self, pose: Pose, velocity: Array, nearest: Any) -> Array:
        """``uT = -k T(psi*) J_T(psi*) M6 e* - D v`` (17) [N, Nm], world frame, at the tool (psi* < 1)."""
        psi = float(nearest.psi)
        T = -math.log1p(-psi)  # T(psi) = ln(1 / (1 - psi)) (14), accurate for small psi
        J_T = 1.0 / (1.0 - psi)  # dT/dpsi (15)
        e = nearest.error  # e* = [p - pd; JQd^T (Q - Qd)] (33)
        return -self.k * T * J_T * self.m6 * e - self.D * velocity

    def control(self, t: float, q: Array, qdot: Array, wrench: Array) -> Array:
        """One cycle: the safe law, or (17) exactly with ``safety`` off."""
        cycle = self._nearest(q, qdot)
        if cycle is None:
            return self._stop_torque(q, qdot)
        pose, jac, v, sol = cycle
        psi = float(sol.psi)
        if not self.safety:
            if not psi < 1.0:  # (17) is undefined outside the tube
                self._flags |= Flag.UNDEFINED
                self.info = self._info(pose, v, sol.sigma, psi, np.zeros(6), sol.position_error_m, sol.angle_error_rad)
                self._V = math.nan
                return self._stop_torque(q, qdot)
            u = self.task_wrench(pose, v, sol)
            self.info = self._info(pose, v, sol.sigma, psi, u, sol.position_error_m, sol.angle_error_rad)
            self._V = 0.5 * self.k * math.log1p(-psi) ** 2
            return self._joint_torque(jac, u, q, qdot)
        return self._safe(q, qdot, wrench, pose, jac, v, sol)

    def _safe(self, q: Array, qdot: Array, wrench: Array, pose: Pose, jac: Array, v: Array, sol: Any) -> Array:
        """The safe law (module docstring; docs/safety.md)."""
        psi, e = float(sol.psi), sol.error
        dt = self.dt
        gravity = self.robot.gravity(q)
        M = self.robot.mass_matrix(q)
        A, nu_all = self._operational_space(q, jac, M)
        rho = math.sqrt(max(psi, 0.0))
        grad = self.m6 * e / (2.0 * rho) if rho > 1e-12 else np.zeros(6)  # grad rho = M6 e* / (2 rho)
        nu = float(grad @ A @ grad)  # inverse inertia along grad rho (rho units)
        if nu <= 0.0:
            nu = nu_all  # on the task: the direction the barrier will act in is not known yet
        K_max = self.kappa / (nu * dt * dt)
        a = jac.T @ grad  # joint torque per unit barrier slope
        S_max = slope_limit(gravity, a, self.robot.tau_limit)
        shape = BarrierShape(self.k, K_max, S_max, self.kappa / (2.0 * nu_all * dt * dt))
        V, S, flags = shape.evaluate(rho)
        u = -S * grad - self.D * v  # -V_rho grad rho is (17)'s barrier force where the bounds do not act
        rho_rate = float(grad @ v)
        B = self.beta / (nu * dt) if flags & Flag.CAPPED else 0.0  # the damping the render bound needs, along grad rho
        if rho_rate > 0.0:  # moving out: the leak the hold and the delay will cause in the next cycle (Colgate)
            lag = (self.delay_cycles + 0.5) * dt
            K_next = shape.stiffness(rho + rho_rate * (lag + 0.5 * dt))
            if lag * dt * K_next * rho_rate * rho_rate > LEAK_GATE_J:
                B = max(B, min(lag * K_next, self.beta / (nu * dt)))
                flags |= Flag.PASSIVITY
        if B > 0.0:
            u -= B * rho_rate * grad
        if rho >= 1.0:
            flags |= Flag.OUTSIDE
        kinetic = 0.5 * float(qdot @ M @ qdot)
        c = self.observer.damping(self.observer.update(kinetic + V, wrench, v, dt), kinetic)
        task = jac.T @ u
        if self._joint_damping:
            task -= self.Dq * qdot
        if c > 0.0:
            flags |= Flag.PASSIVITY
            task -= (c / dt) * (M @ qdot)
        self._demand = float(np.max(np.abs(gravity + task) / self.robot.tau_limit))  # before the limits
        tau, limited = limit_torque(gravity, task, self.robot.tau_limit)
        if limited:
            flags |= Flag.TORQUE
        self._flags |= flags
        self._shape, self._V = shape, V
        self.info = self._info(pose, v, sol.sigma, psi, u, sol.position_error_m, sol.angle_error_rad)
        return tau

    def _operational_space(self, q: Array, jac: Array, M: Array) -> tuple[Array, float]:
        """``(Lambda^-1, beta / 2)`` (:func:`operational_space`), recomputed every few cycles or after motion."""
        self._since_refresh += 1
        if (
            self._A is None
            or self._q_ref is None
            or self._since_refresh >= REFRESH_CYCLES
            or float(np.max(np.abs(q - self._q_ref))) > REFRESH_MOTION_RAD
        ):
            self._A, beta = operational_space(jac, M, self.m_hat, self._free_tangents())
            self._nu_all = 0.5 * beta
            self._q_ref, self._since_refresh = q.copy(), 0
        return self._A, self._nu_all

    def hold_ratio(self, q: Array, wrench: Array, sudden: bool = False) -> float:
        """How much of the safe barrier's capacity at ``q`` a push ``wrench`` [f; m] uses (at most 1: it holds).

        The barrier balances ``wrench`` where ``V_rho grad rho = wrench``, which
        needs the slope ``S = sqrt(rm^2 |f|^2 + 8 mo |m|^2)`` (the dual norm of
        the rho metric, docs/safety.md) somewhere inside the tube. The safe
        barrier's largest slope inside the tube is its slope at rho -> 1, under
        the render bound for this loop's delay and the torque limits, in the
        direction of the push: a slowly applied push can be held when
        ``S <= V_rho(1)``. A push applied all at once does the work ``S rho``
        by the time the tool reaches rho; without damping the tool stops inside
        the tube only if ``S <= V(1)`` (``sudden``). Returns ``S`` over that
        capacity. With the safety layer off the paper's barrier is unbounded
        and only the torque limits count. Call after :meth:`start_phase`.
        """
        if self.phase is None:
            raise RuntimeError("start_phase() must be called before hold_ratio()")
        f, m = np.asarray(wrench[:3], float), np.asarray(wrench[3:], float)
        need = math.sqrt(self.phase.mp * float(f @ f) + 8.0 * self.phase.mo * float(m @ m))
        if need == 0.0:
            return 0.0
        grad = np.asarray(wrench, float) / need  # grad rho of the static equilibrium (S grad rho = wrench)
        _, jac = self.robot.kinematics(q)
        A, beta = operational_space(jac, self.robot.mass_matrix(q), self.m_hat, self._free_tangents())
        nu = float(grad @ A @ grad)
        K_max = self.kappa / (nu * self.dt * self.dt) if self.safety else math.inf
        P_max = self.kappa / (beta * self.dt * self.dt) if self.safety else math.inf
        S_max = slope_limit(self.robot.gravity(q), jac.T @ grad, self.robot.tau_limit, margin=1.0)
        if not self.safety:
            return need / S_max if S_max > 0.0 else math.inf
        V1, S1, _ = BarrierShape(self.k, K_max, S_max, P_max).evaluate(1.0 - 1e-9)
        capacity = V1 if sudden else S1
        return need / capacity if capacity > 0.0 else math.inf

    def _free_tangents(self, sigma: Array | None = None) -> Array | None:
        """The task's directions ``[dpd/dsigma; omega_d]`` (6, m') at sigma* in which sigma* is free to follow.

        Components of sigma* at a bound of the phase's box are left out (sigma*
        cannot follow the tool past the end of the task).
        """
        if self.phase is None or self.tracker is None:
            return None
        ph = self.phase
        s = self.tracker.sigma if sigma is None else np.asarray(sigma, float)
        dp, dQ = ph.derivatives(s, self.tracker.anchor)
        Qd = self.tracker.Qd
        cols = []
        for i in range(ph.m):
            if s[i] <= ph.lower[i] + 1e-9 or s[i] >= ph.upper[i] - 1e-9:
                continue
            cols.append(np.concatenate((dp[:, i], 2.0 * (jq(Qd).T @ dQ[:, i]))))
        T = np.array(cols).T if cols else np.zeros((6, 0))
        keep = [j for j in range(T.shape[1]) if np.linalg.norm(T[:, j]) > 1e-12]
        return T[:, keep] if keep else None

    # ------------------------------------------------------------------- energy

    def potential_energy(self, psi: float | None = None) -> float:
        """The task part of Vq (Remark 3), J: ``1/2 k T(psi*)^2``, or the safe barrier's V(rho).

        ``psi``: the psi* at which to evaluate it with this cycle's barrier
        (the plant's true pose, for the passivity check); None: the last
        cycle's own. Outside the tube the paper's potential is undefined (NaN).
        """
        if psi is None:
            return self._V if self.info is not None else 0.0
        if not math.isfinite(psi):
            return math.nan
        if self.safety and self._shape is not None:
            return self._shape.evaluate(math.sqrt(max(psi, 0.0)))[0]
        if psi >= 1.0:
            return math.nan
        return 0.5 * self.k * math.log1p(-psi) ** 2
