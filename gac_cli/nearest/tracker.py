"""The nearest pose (11) for a control loop: one object per phase, one call per cycle.

::

    tracker = NearestPoseTracker(phase, solver="auto", anchor=anchor)   # anchor = [p; Q] where the phase began
    tracker.reset(sigma0)                                               # s(0) = sigma0
    sol = tracker.update(pose)        # every cycle; pose = Pose or [px, py, pz, qw, qx, qy, qz]
    sol.sigma, sol.psi                # sigma* in the window, psi* (6)
    sol.pd, sol.Qd, sol.error         # xd(sigma*), e* = [p - pd; JQd^T (Q - Qd)] (12), (33)

Per cycle the tracker flips the measured Q so that ``Q . Qd(sigma_prev) >= 0``
with the Qd it computed in the previous cycle (double cover, docs/design.md
"Conventions"), builds the window ``[max(lo, s_prev - alpha), min(hi, s_prev + alpha)]``
in Python floats, solves with the chosen solver and reads psi, pd, Qd and
e* at the solution from the same packed evaluation the solver ended on
(``fast``) or from one more evaluation (``closed``). No numpy call and no
CasADi call is made on the ``fast``/``closed`` path except building the
result arrays; see ``bench/nearest.py`` for the cost (a few microseconds).

On failure (non-finite pose, no convergence) the result has
``success=False``, a ``message``, ``psi`` and ``error`` NaN, ``sigma``,
``pd`` and ``Qd`` of the previous solution, and the tracker keeps the
previous sigma and Qd, so the next good pose resumes from there.

One tracker is one state (sigma_prev, Qd_prev) with its own buffers:
use one per control loop (thread).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from gac_cli.nearest.base import NearestPoseProblem, NearestPoseSolution
from gac_cli.nearest.closed import ClosedForm, closed_form_available
from gac_cli.nearest.evaluators import make_evaluator
from gac_cli.nearest.newton import MESSAGES as NEWTON_MESSAGES
from gac_cli.nearest.newton import OK, projected_newton
from gac_cli.pose import Pose
from gac_cli.task.model import PhaseModel

TRACKER_SOLVERS = ("auto", "closed", "fast", "ipopt")
TRACK_POSE_NOT_FINITE, TRACK_PSI_NOT_FINITE, TRACK_LEFT_WINDOW = 4, 5, 6  #: gac_track's own statuses (newton.c)


def resolve_solver(phase: PhaseModel, solver: str | None) -> str:
    """The concrete solver name for ``solver`` (None: the phase's ``nearest.solver``; ``auto``: closed if available)."""
    name = solver or phase.spec.nearest.solver
    if name not in TRACKER_SOLVERS:
        raise ValueError(f"unknown solver '{name}'; valid: {', '.join(TRACKER_SOLVERS)}")
    if name == "auto":
        return "closed" if closed_form_available(phase)[0] else "fast"
    if name == "closed":
        ok, why = closed_form_available(phase)
        if not ok:
            raise ValueError(f"phase '{phase.name}' has no closed-form nearest pose: {why}; use solver 'fast'")
    return name


class NearestPoseTracker:
    """Warm-started nearest pose (11) along one phase.

    Args:
        phase: the phase model.
        solver: ``"fast"``, ``"closed"``, ``"auto"`` (closed where available,
            else fast), ``"ipopt"`` (slow reference) or None (the phase's
            ``nearest.solver``).
        anchor: [p; Q] (7) where the phase began; required when the phase
            uses ``anchor_p``/``anchor_Q``, zeros otherwise.
        sigma0: start parameters (default the phase's ``initial``).
        backend: evaluation backend, ``"compiled"`` or ``"casadi"`` (default:
            compiled when a C compiler works; see :mod:`.evaluators`).
        native: run the projected Newton in C when the evaluator is
            compiled (default); False forces the Python loop (for tests).

    Attributes:
        solver: the concrete solver name in use.
        elapsed_s: total wall time spent in :meth:`update`, s.
        calls, failures: counts of :meth:`update` calls and failed solves.
        last: the last result (None before the first update).
    """

    def __init__(
        self,
        phase: PhaseModel,
        solver: str | None = None,
        anchor: Any = None,
        sigma0: Any = None,
        backend: str | None = None,
        max_iterations: int | None = None,
        tolerance: float | None = None,
        native: bool = True,
    ):
        self.phase = phase
        self.native = native
        self.solver = resolve_solver(phase, solver)
        self.m = phase.m
        self.layout = phase.layout
        self.max_iterations = max_iterations or phase.spec.nearest.max_iterations
        self.tolerance = tolerance or phase.spec.nearest.tolerance
        self._box_lo = phase.lower.tolist()
        self._box_hi = phase.upper.tolist()
        self._alpha = phase.alpha.tolist()
        self.evaluator = make_evaluator(phase, backend)
        # the fast solver on a compiled evaluator runs a whole cycle in C (gac_track in newton.c)
        self._track = self.evaluator.track if (self.solver == "fast" and native) else None
        if self._track is not None:
            self.evaluator.tracker_state.tol = self.tolerance
            self.evaluator.tracker_state.max_it = self.max_iterations
        self._closed: ClosedForm | None = None
        self._ipopt: Any = None
        if self.solver == "ipopt":
            from gac_cli.nearest.ipopt import IpoptSolver

            self._ipopt = IpoptSolver(phase)
        if anchor is None:
            if phase.anchor_used:
                raise ValueError(
                    f"phase '{phase.name}' uses anchor_p/anchor_Q: give the anchor pose [p; Q] where it began"
                )
            anchor = np.zeros(7)
        self.elapsed_s = 0.0
        self.calls = 0
        self.failures = 0
        self.last: NearestPoseSolution | None = None
        self._sigma: list[float] = []
        self._pd: list[float] = []
        self._qd: list[float] = []
        self.reset(phase.sigma0 if sigma0 is None else sigma0, anchor)

    # ------------------------------------------------------------------ state
    @property
    def sigma(self) -> np.ndarray:
        """Current sigma (the previous cycle's sigma*), a copy."""
        return np.array(self._sigma)

    @property
    def anchor(self) -> np.ndarray:
        """The anchor pose [p; Q] (7), a copy."""
        return np.array(self._anchor)

    @property
    def pd(self) -> np.ndarray:
        """pd at the current sigma."""
        return np.array(self._pd)

    @property
    def Qd(self) -> np.ndarray:
        """Qd at the current sigma (the sign reference of the next update)."""
        return np.array(self._qd)

    def reset(self, sigma0: Any = None, anchor: Any = None) -> None:
        """Restart at ``sigma0`` (default: the phase's initial sigma); optionally change the anchor."""
        ph, m = self.phase, self.m
        if anchor is not None:
            a = np.asarray(anchor, dtype=float).reshape(-1)
            if a.shape != (7,) or not np.all(np.isfinite(a)):
                raise ValueError(f"the anchor is a finite 7-vector [p; Q], got {np.asarray(anchor).tolist()}")
            self._anchor = a.tolist()
            self.evaluator.z[m + 7 : m + 14] = self._anchor
            if self.solver == "closed":
                self._closed = ClosedForm(ph, a)
        s = np.asarray(ph.sigma0 if sigma0 is None else sigma0, dtype=float).reshape(-1)
        if s.shape != (m,):
            raise ValueError(f"sigma0 has {s.size} values; phase '{ph.name}' has {m} ({', '.join(ph.sigma_names)})")
        if not (np.all(s >= ph.lower) and np.all(s <= ph.upper)):
            raise ValueError(f"sigma0 {s.tolist()} is outside the sigma box [{ph.lower.tolist()}, {ph.upper.tolist()}]")
        ev, lay = self.evaluator, self.layout
        ev.z[0:m] = s.tolist()
        ev.z[m : m + 7] = [0.0] * 7
        ev.run()
        pd, qd = ev.out[lay.pd : lay.pd + 3], ev.out[lay.qd : lay.qd + 4]
        if not all(math.isfinite(v) for v in pd + qd):
            raise ValueError(f"xd(sigma0) is not finite for phase '{ph.name}' (anchor {self._anchor})")
        self._sigma, self._pd, self._qd = s.tolist(), pd, qd
        if self._track is not None:
            ev.tracker_state.sigma[:] = self._sigma
            ev.tracker_state.qd[:] = qd
        self.last = None

    # ------------------------------------------------------------------ cycle
    def update(self, pose: Any) -> NearestPoseSolution:
        """sigma* of (11) for the measured ``pose`` (Pose or 7-vector), warm-started at the previous sigma*."""
        t0 = time.perf_counter()
        if self._track is not None and isinstance(pose, Pose):
            sol = self._update_native(pose)
            self.calls += 1
            self.last = sol
            self.elapsed_s += time.perf_counter() - t0
            return sol
        if isinstance(pose, Pose):
            p, q = pose.p, pose.Q
            try:
                x = p.tolist() + q.tolist()
            except AttributeError:  # lists
                x = [float(v) for v in p] + [float(v) for v in q]
            if len(x) != 7:
                raise ValueError(f"a pose has 3 + 4 numbers, got {len(x)}")
        else:
            x = np.asarray(pose, dtype=float).reshape(7).tolist()
        qd = self._qd
        if x[3] * qd[0] + x[4] * qd[1] + x[5] * qd[2] + x[6] * qd[3] < 0.0:
            x[3], x[4], x[5], x[6] = -x[3], -x[4], -x[5], -x[6]
        m, sp = self.m, self._sigma
        ev = self.evaluator
        ev.z[m : m + 7] = x
        if m == 1:
            a0 = self._alpha[0]
            lo = [max(self._box_lo[0], sp[0] - a0)]
            hi = [min(self._box_hi[0], sp[0] + a0)]
        else:
            lo = [max(self._box_lo[i], sp[i] - self._alpha[i]) for i in range(m)]
            hi = [min(self._box_hi[i], sp[i] + self._alpha[i]) for i in range(m)]
        it, msg = 0, ""
        if not math.isfinite(sum(x)):  # any NaN/inf (or absurd 1e308 magnitudes)
            sol = self._failure(0, f"the pose is not finite: {x}", x)
        elif self.solver == "fast":
            s, it, status, msg = projected_newton(ev, sp, lo, hi, self.tolerance, self.max_iterations, self.native)
            sol = self._package(s, x, lo, hi, it, msg) if status == OK else self._failure(it, msg, x)
        elif self.solver == "closed":
            s = list(sp)
            if self._closed.solve(x, s, lo, hi):  # type: ignore[union-attr]
                ev.z[0:m] = s  # type: ignore[assignment]  # ctypes arrays take floats
                ev.run()
                sol = self._package(s, x, lo, hi, 0, "")
            else:  # free orientation clipped by the window
                s, it, status, msg = projected_newton(ev, sp, lo, hi, self.tolerance, self.max_iterations, self.native)
                msg = ("exact angles outside the window; solved by projected Newton " + msg).strip()
                sol = self._package(s, x, lo, hi, it, msg) if status == OK else self._failure(it, msg, x)
        else:  # ipopt, through the one-off problem (slow reference)
            prob = NearestPoseProblem(
                self.phase, Pose(np.array(x[:3]), np.array(x[3:])), np.array(sp), np.array(self._anchor)
            )
            prob.x = np.array(x)  # already sign-aligned with the tracker's Qd reference
            r = self._ipopt.solve(prob)
            if r.success:
                s = r.sigma.tolist()
                ev.z[0:m] = s
                ev.run()
                sol = self._package(s, x, lo, hi, r.iterations, r.message)
            else:
                sol = self._failure(r.iterations, r.message, x)
        self.calls += 1
        self.last = sol
        self.elapsed_s += time.perf_counter() - t0
        return sol

    def _update_native(self, pose: Pose) -> NearestPoseSolution:
        """One cycle of the fast solver in C (``gac_track``): the same steps as :meth:`update`'s Python path.

        Structural speed-up: the pose check, sign flip, window, Newton and the
        errors of (33) are one ctypes call without argument conversion; the
        solution is then one copy of the evaluator's output (pd, Qd, e*) and
        two of its input (sigma*, the pose as used), ~6 us less glue per cycle
        than converting each field.
        """
        m, ev = self.m, self.evaluator
        z = ev.z_np
        z[m : m + 3] = pose.p
        z[m + 3 : m + 7] = pose.Q
        status = self._track()  # type: ignore[misc]
        st = ev.tracker_state
        if status not in (0, 3):
            x = ev.z[m : m + 7]  # as used: Q flipped to the sign of the previous Qd
            if status == TRACK_POSE_NOT_FINITE:
                return self._failure(0, f"the pose is not finite: {x}", x)
            if status == TRACK_LEFT_WINDOW:
                return self._failure(st.iters, f"sigma {ev.z[0:m]} left the window [{st.lo[:]}, {st.hi[:]}]", x)
            if status == TRACK_PSI_NOT_FINITE:
                return self._failure(st.iters, "psi is not finite at the solution", x)
            return self._failure(st.iters, NEWTON_MESSAGES[status].format(n=st.iters), x)
        lay = self.layout
        block = ev.out_np[lay.pd : lay.e + 6].copy()  # pd, Qd, e* are contiguous: one copy, three views
        sigma, x_used = z[0:m].copy(), z[m : m + 7].copy()
        pd, qd = block[0:3], block[3:7]
        self._sigma, self._pd, self._qd = sigma.tolist(), pd.tolist(), qd.tolist()
        msg = "" if status == 0 else "iteration limit reached; nearly converged"
        return NearestPoseSolution(
            sigma, ev.out[0], st.position_error, st.angle_error, self.solver, st.iters, True, msg,
            pd, qd, block[7:13], x_used,
        )  # fmt: skip

    def _package(
        self, s: list[float], x: list[float], lo: list[float], hi: list[float], it: int, msg: str
    ) -> NearestPoseSolution:
        """The result from the evaluator's output at s (which must hold eval_fun at s)."""
        m = self.m
        for i in range(m):
            if not lo[i] <= s[i] <= hi[i]:  # False for NaN too
                return self._failure(it, f"sigma {s} left the window [{lo}, {hi}]", x)
        out, lay = self.evaluator.out, self.layout
        psi = out[0]
        if not math.isfinite(psi):
            return self._failure(it, "psi is not finite at the solution", x)
        pd = out[lay.pd : lay.pd + 3]
        qd = out[lay.qd : lay.qd + 4]
        e0, e1, e2, e3, e4, e5 = out[lay.e : lay.e + 6]
        pe = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        eta = abs(x[3] * qd[0] + x[4] * qd[1] + x[5] * qd[2] + x[6] * qd[3])
        ang = 2.0 * math.atan2(math.sqrt(e3 * e3 + e4 * e4 + e5 * e5), eta)
        self._sigma, self._pd, self._qd = s, pd, qd
        block = self.evaluator.out_np[lay.pd : lay.e + 6].copy()  # pd, Qd, e* are contiguous: one copy, three views
        return NearestPoseSolution(
            np.array(s), psi, pe, ang, self.solver, it, True, msg, block[0:3], block[3:7], block[7:13], np.array(x)
        )

    def _failure(self, it: int, msg: str, x: list[float]) -> NearestPoseSolution:
        self.failures += 1
        nan = float("nan")
        return NearestPoseSolution(
            np.array(self._sigma), nan, nan, nan, self.solver, it, False, msg,
            np.array(self._pd), np.array(self._qd), np.full(6, nan), np.array(x),
        )  # fmt: skip

    def __repr__(self) -> str:
        return f"NearestPoseTracker(phase={self.phase.name!r}, solver={self.solver!r}, backend={self.evaluator.backend!r}, sigma={self._sigma})"
