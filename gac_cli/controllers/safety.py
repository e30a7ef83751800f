"""The safety layer: what keeps a sampled, delayed 1 kHz loop safe (docs/safety.md).

Theorem 1 is a continuous-time result. A real arm samples at 1 kHz, holds the
torque for a cycle, applies it :data:`~gac_cli.controllers.base.FRI_DELAY_CYCLES`
late, has torque limits and sometimes delivers a bad sample. This module
holds the pieces the controllers use against that, each small enough to test
on its own:

* :class:`Flag`: what the layer did in a cycle (logged per cycle);
* :class:`MeasurementGuard`: rejects samples that are not physically
  plausible (NaN, a joint jump beyond what the speed limits allow in one
  cycle and the measured velocities do not explain), holds the last good
  sample, and latches a safe stop (gravity and damping only) after a run of
  them;
* :func:`render_bound`: the discrete stability bound of a sampled spring
  with zero-order hold and ``d`` cycles of delay, ``K T^2 / m <= kappa(d)``;
* :class:`BarrierShape`: the barrier potential ``V(rho)`` of (14), (17) with
  its stiffness bounded by :func:`render_bound` at the current operational-
  space inertia and its slope bounded by the joint torque limits (the
  continuation beyond the bound is also the recovery law outside the tube);
* :class:`PassivityObserver`: the time-domain passivity observer/controller
  of Hannaford & Ryu (2002) on the closed loop, with a bounded reserve;
* :func:`limit_torque`: the commanded torque kept within the joint limits.

Notation (docs/safety.md): ``rho = sqrt(psi*)`` is the normalised distance
to the task (1 on the tube's boundary); with ``g = M6 e* = grad psi`` (12),
``grad rho = g / (2 rho)``. The paper's potential is ``V = 1/2 k T(psi)^2``
(Remark 3) with ``T = ln(1/(1 - psi))`` (14), and its force (17) is
``-V_rho grad rho = -k T J_T M6 e*``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntFlag
from functools import cached_property, lru_cache

import numpy as np

from gac_cli.typing import Array


class Flag(IntFlag):
    """What a controller's cycle did besides its plain law (bits of ``CycleInfo.flags``)."""

    OUTSIDE = 1  #: psi* >= 1: the recovery law acted (safe GAC)
    CAPPED = 2  #: the barrier's stiffness reached the render bound (psi* above psi_c)
    SLOPE = 4  #: the barrier force reached what the joint torque limits allow
    PASSIVITY = 8  #: the passivity controller dissipated energy the loop had generated
    REJECTED = 16  #: the sample was implausible: the last good one was used
    SAFE_STOP = 32  #: safe stop: gravity compensation and damping only
    SOLVER = 64  #: the nearest-pose solver failed this cycle (safe stop for the cycle)
    TORQUE = 128  #: the commanded torque was limited to the joint limits
    UNDEFINED = 256  #: the paper's law is undefined here (psi* >= 1 or not finite): safe stop
    ERROR = 512  #: an exception inside the law was caught (safe stop for the cycle)


#: flags that mean the safety layer changed what the plain law would have done
ACTED = (
    Flag.OUTSIDE
    | Flag.CAPPED
    | Flag.SLOPE
    | Flag.PASSIVITY
    | Flag.REJECTED
    | Flag.SAFE_STOP
    | Flag.SOLVER
    | Flag.TORQUE
)


def all_finite(x: Array) -> bool:
    """Whether every entry of the float array ``x`` is finite.

    A finite sum means finite entries (a NaN or an infinity makes the sum
    NaN or infinite), so the usual case is one Python sum of ``x.tolist()``:
    about 2.4k instructions against numpy's ``isfinite(x).all()`` 11.7k
    (valgrind), three times a cycle, about 6 % of a paper's-law cycle
    (bench/instructions.py). A sum that is not finite (a non-finite entry,
    or huge finite ones that overflow) is decided by numpy.
    """
    return math.isfinite(sum(x.tolist())) or bool(np.isfinite(x).all())


# --------------------------------------------------------------------------- measurements


class MeasurementGuard:
    """Plausibility of each sample, last good sample, safe-stop latch.

    A sample ``(q, qdot)`` is rejected when it has a non-finite value, or when
    a joint's position jumped by more than it can move in one cycle at its
    speed limit (``jump_factor * qdot_limit * dt``) *beyond what the measured
    velocities explain*: since the last good sample ``n`` cycles ago the
    joint must have moved between ``n dt`` times the smaller and the larger of
    the two measured velocities, give or take ``n`` such steps (a motion with
    a monotone velocity in between does; the trapezoid rule of a real
    encoder and the semi-implicit step of MuJoCo both lie in that range). A
    real fast motion is explained by its own velocities; a position spike or
    a glitch in one joint is not. (A corrupted velocity alone widens the
    range and is not caught.) The controller then uses the last good sample.
    ``bad_run`` rejected samples in a row latch a safe stop; after that, a
    sample that agrees with the previous one (the same test over one cycle)
    is accepted again (the measurement is back, wherever the arm went), and
    ``good_run`` good samples in a row release the stop.

    Args:
        qdot_limit: joint speed limits, rad/s (N,).
        dt: control period, s.
    """

    def __init__(
        self,
        qdot_limit: Array,
        dt: float,
        *,
        jump_factor: float = 1.0,
        bad_run: int = 5,
        good_run: int = 20,
    ):
        self.dt = float(dt)
        self.step_limit = (jump_factor * np.asarray(qdot_limit, float) * dt).tolist()  #: rad per elapsed cycle
        self.bad_run, self.good_run = bad_run, good_run
        self.reset()

    def reset(self) -> None:
        """Forget the last good sample (the next finite one is accepted)."""
        self.q_good: Array | None = None
        self.qdot_good: Array | None = None
        self._good: tuple[list[float], list[float]] | None = None  # q_good, qdot_good as floats
        self._last: tuple[list[float], list[float]] | None = None  # the previous raw sample, if finite
        self.since_good = 0  #: cycles since the last good sample
        self.bad_streak = 0
        self.good_streak = 0
        self.stopped = False  #: the safe stop is latched
        self.rejected = 0  #: samples rejected so far

    def _consistent(self, q: list[float], v: list[float], q0: list[float], v0: list[float], n: int) -> bool:
        h = n * self.dt
        for a, b, va, vb, lim in zip(q, q0, v, v0, self.step_limit):
            lo, hi = (va, vb) if va <= vb else (vb, va)
            if not h * lo - n * lim <= a - b <= h * hi + n * lim:
                return False
        return True

    def _follows(self, qs: list[float], vs: list[float], finite: bool) -> bool:
        """:meth:`plausible` of a sample already converted to floats (``finite``: all of it is)."""
        if not finite:
            return False
        if self._good is None:
            return True
        return self._consistent(qs, vs, self._good[0], self._good[1], self.since_good)

    def plausible(self, q: Array, qdot: Array) -> bool:
        """Whether ``(q, qdot)`` can follow the last good sample (see the class docstring)."""
        qs, vs = q.tolist(), qdot.tolist()
        return self._follows(qs, vs, all(map(math.isfinite, qs)) and all(map(math.isfinite, vs)))

    def check(self, q: Array, qdot: Array) -> tuple[Array | None, Array | None, bool]:
        """``(q, qdot, fresh)`` to use this cycle: the sample if plausible (fresh), else the last good one.

        ``q`` is None when no good sample was ever seen. The sample is converted
        to floats once per cycle and the good one is kept as floats too.
        """
        self.since_good += 1
        qs, vs = q.tolist(), qdot.tolist()
        finite = all(map(math.isfinite, qs)) and all(map(math.isfinite, vs))
        ok = self._follows(qs, vs, finite)
        if not ok and finite and self.bad_streak >= self.bad_run and self._last is not None:
            ok = self._consistent(qs, vs, self._last[0], self._last[1], 1)  # the measurement is back
        self._last = (qs, vs) if finite else None
        if ok:
            self.q_good, self.qdot_good = q, qdot
            self._good = (qs, vs)
            self.since_good = 0
            self.bad_streak = 0
            self.good_streak += 1
            if self.stopped and self.good_streak >= self.good_run:
                self.stopped = False
            return q, qdot, True
        self.rejected += 1
        self.bad_streak += 1
        self.good_streak = 0
        if self.bad_streak >= self.bad_run:
            self.stopped = True
        return self.q_good, self.qdot_good, False


# --------------------------------------------------------------------------- render bound


def _sampled_spring_radius(a: float, b: float, delay: int) -> float:
    """Spectral radius of a unit mass under ``u_k = -a x_{k-d} - b v_{k-d}`` with zero-order hold, T = 1.

    Exact discretisation of ``xdd = u`` over one period: ``x+ = x + v + u/2``, ``v+ = v + u``;
    the state carries the ``d`` commands not yet applied.
    """
    n = 2 + delay
    F = np.zeros((n, n))
    F[0, 0] = F[0, 1] = F[1, 1] = 1.0
    gain = np.array([-a, -b])
    if delay == 0:
        F[0, :2] += 0.5 * gain
        F[1, :2] += gain
    else:
        F[0, 2], F[1, 2] = 0.5, 1.0  # the oldest queued command acts now
        for j in range(delay - 1):
            F[2 + j, 3 + j] = 1.0
        F[n - 1, :2] = gain
    return float(np.max(np.abs(np.linalg.eigvals(F))))


def _best_damping(a: float, delay: int) -> tuple[float, float]:
    """``(radius, b)``: the damping ``b = B T / m`` in [0, 4] that makes the loop decay fastest (golden section)."""
    lo, hi = 0.0, 4.0
    g = (math.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = _sampled_spring_radius(a, x1, delay), _sampled_spring_radius(a, x2, delay)
    for _ in range(60):
        if f1 <= f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - g * (hi - lo)
            f1 = _sampled_spring_radius(a, x1, delay)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + g * (hi - lo)
            f2 = _sampled_spring_radius(a, x2, delay)
    b = 0.5 * (lo + hi)
    return _sampled_spring_radius(a, b, delay), b


#: the decay per cycle the render bound asks of the loop's fastest mode (radius of the sampled loop)
RENDER_RADIUS = 0.9


@lru_cache(maxsize=16)
def render_bound(delay: int, radius: float = RENDER_RADIUS) -> tuple[float, float]:
    """``(kappa, beta)``: the largest ``K T^2 / m`` a sampled loop can render, and the damping it needs.

    A mass ``m`` under a virtual spring ``K`` and damper ``B`` computed from
    the state sampled every ``T`` and applied, held, ``delay`` periods later
    (velocity measured, as on the LWR4+) decays only if ``B > K T (delay + 1/2)``
    roughly (the hold and the delay turn the spring into negative damping;
    Colgate & Schenkel 1997 give ``b > K T / 2 + B`` for the undelayed wall
    with a backward-difference velocity). Even with the best damping the
    loop is stable only for ``K T^2 / m`` below a bound that shrinks fast
    with the delay. ``kappa`` is the largest ``K T^2 / m`` for which some
    damping ``B`` makes the spectral radius of the exact discrete loop at most
    ``radius``; ``beta = B T / m`` is that damping. Measured values
    (radius 0.9): delay 0: 3.61, 1: 0.164, 2: 0.043, 3: 0.016.
    """
    lo, hi = 0.0, 8.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if _best_damping(mid, delay)[0] <= radius:
            lo = mid
        else:
            hi = mid
    return lo, _best_damping(lo, delay)[1]


# --------------------------------------------------------------------------- the barrier


def paper_potential(psi: float, k: float) -> tuple[float, float, float]:
    """``(V, V_rho, V_rhorho)`` of the paper's barrier ``V = 1/2 k T(psi)^2`` (14), Remark 3, at ``rho = sqrt(psi)``.

    ``V_rho = 2 rho k T J_T`` (so ``-V_rho grad rho`` is (17)'s ``-k T J_T M6 e*``),
    ``V_rhorho = 2 k T J_T + 4 psi k J_T^2 (1 + T)``; valid for ``0 <= psi < 1``.
    """
    T = -math.log1p(-psi)  # (14)
    J = 1.0 / (1.0 - psi)  # (15)
    return 0.5 * k * T * T, 2.0 * math.sqrt(psi) * k * T * J, 2.0 * k * T * J + 4.0 * psi * k * J * J * (1.0 + T)


#: the barrier is continued at constant stiffness from here at the latest (psi*), even for a heavy arm
PSI_CONTINUE_MAX = 0.98


def secant_knee_psi(k: float, P_max: float) -> float:
    """The psi where the paper's ``V_psi = k T J`` reaches ``P_max``, at most :data:`PSI_CONTINUE_MAX` (Newton).

    ``k T(psi) J(psi)`` is convex and increasing, with derivative ``k J^2 (1 + T)``.
    """
    psi = PSI_CONTINUE_MAX
    if k * -math.log1p(-psi) / (1.0 - psi) <= P_max:
        return psi
    for _ in range(60):
        T = -math.log1p(-psi)
        J = 1.0 / (1.0 - psi)
        step = (k * T * J - P_max) / (k * J * J * (1.0 + T))
        psi = max(psi - step, 0.0)
        if step < 1e-13 * max(psi, 1e-300) or psi == 0.0:
            break
    return psi


def knee_psi(k: float, K_max: float) -> float:
    """The psi where the paper's ``V_rhorho`` reaches ``K_max`` (:func:`paper_potential`), at most :data:`PSI_CONTINUE_MAX`.

    ``V_rhorho(psi) = 2 k T J + 4 psi k J^2 (1 + T)`` is convex and increasing,
    so Newton's method from the right end converges monotonically; its
    derivative is ``6 k J^2 (1 + T) + 4 psi k J^3 (3 + 2 T)``.
    """
    psi = PSI_CONTINUE_MAX
    if paper_potential(psi, k)[2] <= K_max:
        return psi
    for _ in range(60):
        T = -math.log1p(-psi)
        J = 1.0 / (1.0 - psi)
        f = 2.0 * k * T * J + 4.0 * psi * k * J * J * (1.0 + T) - K_max
        df = 6.0 * k * J * J * (1.0 + T) + 4.0 * psi * k * J**3 * (3.0 + 2.0 * T)
        step = f / df
        psi = max(psi - step, 0.0)
        if step < 1e-13 * max(psi, 1e-300) or psi == 0.0:
            break
    return psi


def _rho_where(f: Callable[[float], float], target: float, hi: float) -> float:
    """The rho in [0, hi] where the increasing function ``f(rho)`` reaches ``target`` (bisection, 1e-12)."""
    lo = 0.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if f(mid) < target:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12:
            break
    return 0.5 * (lo + hi)


@dataclass(frozen=True)
class BarrierShape:
    """The safe barrier potential ``V(rho)`` of one cycle: the paper's, with bounded stiffness and force.

    * ``rho <= rho_c``: the paper's ``V = 1/2 k T(rho^2)^2`` (14), Remark 3,
      as long as its stiffness along grad rho ``V_rhorho`` is at most
      ``K_max`` and its secant ``V_psi = V_rho / (2 rho)`` (the stiffness it
      gives the directions across grad rho) at most ``P_max``;
    * ``rho > rho_c``: continued with the constant stiffness
      ``K_c = min(V_rhorho(rho_c), 2 P_max)``: ``V_rho = S_c + K_c (rho - rho_c)``
      (the secant then tends to ``K_c / 2 <= P_max``). This is also the
      recovery law outside the tube (``rho >= 1``), where the paper's law is
      undefined;
    * the slope ``V_rho`` never exceeds ``S_max`` (the torque limits): beyond
      ``rho_s`` the force is constant.

    ``rho_c = inf`` means the stiffness bound does not bind up to ``sqrt(PSI_CONTINUE_MAX)``
    at this cycle; it is then only computed when ``rho`` gets there.
    """

    k: float  #: barrier gain of (17)
    K_max: float  #: largest stiffness d^2V/drho^2 along grad rho the loop can render at this cycle, J
    S_max: float  #: largest slope dV/drho the joint torque limits allow, J
    P_max: float = math.inf  #: largest secant stiffness dV/dpsi = V_rho / (2 rho) across grad rho, J

    @cached_property
    def knee(self) -> tuple[float, float, float, float]:
        """``(rho_c, V_c, S_c, K_c)``: where the paper's stiffness reaches ``K_max`` (or the continuation limit)."""
        psi_c = min(knee_psi(self.k, self.K_max), secant_knee_psi(self.k, self.P_max))
        V_c, S_c, K_c = paper_potential(psi_c, self.k)
        # beyond the knee the secant V_rho / (2 rho) tends to K_c / 2: keep it within P_max as well
        return math.sqrt(psi_c), V_c, S_c, min(K_c, 2.0 * self.P_max)

    def _knee(self) -> tuple[float, float, float, float]:
        return self.knee

    def _paper_ok(self, rho: float, S: float, K: float) -> bool:
        """The paper's potential is within the render bounds at ``rho`` (below the knee)."""
        return K <= self.K_max and rho * rho <= PSI_CONTINUE_MAX and (rho == 0.0 or S <= 2.0 * rho * self.P_max)

    def evaluate(self, rho: float) -> tuple[float, float, int]:
        """``(V, V_rho, flags)`` at ``rho >= 0``: energy (J), slope (J), and which bounds acted (:class:`Flag`)."""
        flags = 0
        if rho < 1.0:
            V, S, K = paper_potential(rho * rho, self.k)
            if self._paper_ok(rho, S, K):
                if S <= self.S_max:
                    return V, S, 0
                return self._slope_capped(rho, flags)
        rho_c, V_c, S_c, K_c = self._knee()
        if rho > rho_c:
            flags |= Flag.CAPPED
            d = rho - rho_c
            V, S = V_c + S_c * d + 0.5 * K_c * d * d, S_c + K_c * d
        else:  # rho >= 1 only reaches here beyond the knee, so this is the paper's region below it
            V, S, _ = paper_potential(rho * rho, self.k)
        if S <= self.S_max:
            return V, S, flags
        return self._slope_capped(rho, flags)

    def _slope_capped(self, rho: float, flags: int) -> tuple[float, float, int]:
        """Beyond ``rho_s`` (slope ``S_max``): ``V = V(rho_s) + S_max (rho - rho_s)``."""
        rho_c, V_c, S_c, K_c = self._knee()
        if self.S_max <= S_c:
            rho_s = _rho_where(lambda r: paper_potential(r * r, self.k)[1], self.S_max, rho_c)
            V_s = paper_potential(rho_s * rho_s, self.k)[0]
        else:
            rho_s = rho_c + (self.S_max - S_c) / K_c
            d = rho_s - rho_c
            V_s = V_c + S_c * d + 0.5 * K_c * d * d
        if rho_s > rho_c:
            flags |= Flag.CAPPED
        return V_s + self.S_max * (rho - rho_s), self.S_max, flags | Flag.SLOPE

    def stiffness(self, rho: float) -> float:
        """``d^2V/drho^2`` of this shape at ``rho >= 0``, J (0 where the slope bound holds the force constant)."""
        if rho < 1.0:
            _, S, K = paper_potential(rho * rho, self.k)
            if self._paper_ok(rho, S, K):
                return K if S <= self.S_max else 0.0
        rho_c, _, S_c, K_c = self._knee()
        if rho <= rho_c:
            _, S, K = paper_potential(rho * rho, self.k)
            return K if S <= self.S_max else 0.0
        return K_c if S_c + K_c * (rho - rho_c) <= self.S_max else 0.0


def slope_limit(gravity: Array, a: Array, tau_limit: Array, margin: float = 0.95) -> float:
    """Largest ``s >= 0`` with ``|g_i - s a_i| <= margin tau_limit_i`` on every joint (``a = J^T grad rho``), J.

    The barrier's static joint torque is ``-V_rho J^T grad rho``; with this
    slope bound it stays within the limits together with gravity compensation.
    Returns 0 when gravity alone uses the whole margin of a joint the barrier needs.
    """
    s = math.inf
    for gi, ai, li in zip(gravity.tolist(), a.tolist(), tau_limit.tolist()):
        if ai == 0.0:
            continue
        room = margin * li + (gi if ai > 0 else -gi)
        s = min(s, max(room, 0.0) / abs(ai))
    return s


def free_hessian(m_hat: Array, tangents: Array | None) -> Array:
    """The Hessian of psi* in the pose when sigma* follows the tool along the task: ``Mh - Mh T (T^T Mh T)^-1 T^T Mh``.

    ``Mh = diag(m_hat)`` is the Hessian of psi at a fixed sigma; ``tangents``
    (6, m') are the task's directions ``[dpd/dsigma; omega_d/dsigma]`` in which
    sigma* is free to follow (none: the fixed-sigma Hessian). Along them psi*
    does not grow (to second order for a straight task), so the barrier has
    no stiffness there.
    """
    Mh = np.diag(m_hat)
    if tangents is None or tangents.size == 0:
        return Mh
    MT = Mh @ tangents
    return Mh - MT @ np.linalg.solve(tangents.T @ MT, MT.T)


def operational_space(J: Array, M: Array, m_hat: Array, tangents: Array | None = None) -> tuple[Array, float]:
    """``(A, beta)``: ``A = J M^-1 J^T = Lambda(q)^-1`` and ``beta``, the largest eigenvalue of ``A H*``.

    ``H*`` is :func:`free_hessian` (the fixed-sigma ``diag(m_hat)`` without
    ``tangents``); ``beta`` bounds ``w^T H* w / (w^T A^-1 w)``, the squared
    frequency per unit secant stiffness dV/dpsi the barrier can give any
    direction (docs/safety.md).
    """
    A = J @ np.linalg.solve(M, J.T)
    L = np.linalg.cholesky(A)
    beta = float(np.linalg.eigvalsh(L.T @ free_hessian(m_hat, tangents) @ L)[-1])
    return A, beta


# --------------------------------------------------------------------------- passivity


class PassivityObserver:
    """Time-domain passivity observer/controller (Hannaford & Ryu 2002) on the closed loop, bounded reserve.

    The observed energy is what entered through the ports (the measured
    external wrench times the tool velocity) minus the growth of the
    storage ``V = 1/2 qdot^T M qdot + V_barrier`` (Remark 3), accumulated
    cycle by cycle and capped at ``reserve_J`` (so a long dissipative past
    cannot hide a later burst: Ferraguti et al. 2013 bound their tank the
    same way). A negative value means the sampled loop has generated energy;
    the passivity controller then adds the mass-proportional joint damping
    ``-(c/T) M qdot`` that dissipates it over the next cycle,
    ``c = min(c_max, -E / (2 KE))`` (removing a share ``c`` of the velocity in
    every direction: stable for ``c < 1`` with one cycle of delay). It acts
    once the deficit exceeds ``deadband_J`` (the observer's own round-off and
    estimation error; a fifth of the run metrics' passivity tolerance).
    """

    def __init__(self, reserve_J: float = 0.05, c_max: float = 0.3, deadband_J: float = 1e-3):
        self.reserve_J, self.c_max, self.deadband_J = reserve_J, c_max, deadband_J
        self.reset()

    def reset(self) -> None:
        """Start a new observation (no previous sample)."""
        self.energy = 0.0  #: observed energy, J (<= reserve_J)
        self._prev: tuple[float, Array, Array] | None = None  # storage, wrench, velocity of the last cycle

    def update(self, storage: float, wrench: Array, velocity: Array, dt: float) -> float:
        """Observe one cycle; returns the energy deficit to dissipate, J (0 while within the dead band)."""
        if self._prev is not None:
            V0, w0, v0 = self._prev
            port = 0.25 * dt * float((w0 + wrench) @ (v0 + velocity))  # trapezoid on the measured port
            if math.isfinite(port) and math.isfinite(storage):
                self.energy = min(self.reserve_J, self.energy + port - (storage - V0))
        self._prev = (storage, wrench, velocity)
        return -self.energy if self.energy < -self.deadband_J else 0.0

    def damping(self, deficit: float, kinetic: float) -> float:
        """The damping share ``c`` that dissipates ``deficit`` J from ``kinetic`` J in one cycle (<= c_max)."""
        if deficit <= 0.0 or kinetic <= 0.0:
            return 0.0
        return min(self.c_max, deficit / (2.0 * kinetic))


# --------------------------------------------------------------------------- torque


def limit_torque(base: Array, task: Array, tau_limit: Array) -> tuple[Array, bool]:
    """``base + s task`` with the largest ``s`` in [0, 1] that keeps every joint within ``tau_limit``.

    ``base`` (gravity compensation) is kept; the rest is scaled as a whole, so
    the task wrench keeps its direction (a per-joint clip would turn it).
    Joints that gravity alone takes past the limit are clipped. Returns the
    torque and whether it was limited.
    """
    tau = base + task
    if np.all(np.abs(tau) <= tau_limit):
        return tau, False
    s = 1.0
    for b, t, lim in zip(base.tolist(), task.tolist(), tau_limit.tolist()):
        if abs(b + t) > lim and t != 0.0:
            target = math.copysign(lim, t)
            s = min(s, max(0.0, (target - b) / t))
    tau = np.clip(base + s * task, -tau_limit, tau_limit)
    return tau, True
