"""One constrained direction of the barrier in a sampled loop with a low-pass on the commanded torque (libfranka).

The safe GAC's render bound (:func:`gac_cli.controllers.safety.render_table`)
is designed for a loop of pure delay: the command computed from the state of
cycle ``k`` acts, held, from cycle ``k + d``. libfranka adds a first-order
low-pass on the commanded torque (``franka::lowpassFilter``, 100 Hz by
default), which :class:`~gac_cli.controllers.safety.LoopSpec` cannot express.
This is the small discrete model of that loop (docs/export.md, "libfranka"):

* the arm along the barrier's direction: a unit mass (the rates are per
  period and per the direction's inertia, ``1 / (w^T Lambda^-1 w)``, as in
  the render tables) with viscous friction of rate ``c = b T / m``,
  ``xdd = -c xd + u`` integrated exactly over one period with ``u`` held;
* the barrier of the controller told ``told`` cycles of delay at its level 0:
  ``u_k = -kappa x_k - beta v_k`` with ``(kappa, beta)`` the render table's
  ``(K T^2 / m, B T / m)`` at that friction rate (the stiffest barrier the
  controller would render there);
* ``actual`` cycles of actuation delay (a queue of commands), then the filter
  ``y = alpha u + (1 - alpha) y_prev``, ``alpha = T / (T + 1 / (2 pi f_c))``,
  whose output is what the arm gets.

:func:`spectral_radius` is the largest eigenvalue modulus of that linear
loop: below 1 it decays, above 1 the barrier oscillates with a growing
amplitude.
"""

from __future__ import annotations

import math

import numpy as np

from gac_cli.controllers.safety import LoopSpec, render_table
from gac_cli.sim.faults import lowpass_gain


def filter_gain(cutoff_hz: float, period_s: float) -> float:
    """libfranka's ``lowpassFilter`` gain ``T / (T + 1 / (2 pi f_c))`` (1: no filter, at or above 1000 Hz):
    the simulated plant's, :func:`gac_cli.sim.faults.lowpass_gain` (the ``torque-filter`` fault)."""
    return lowpass_gain(cutoff_hz, period_s)


def barrier_gains(told: int, friction: float, level: int = 0) -> tuple[float, float]:
    """``(kappa, beta)`` of the safe GAC told ``told`` cycles at its delay ``level`` (the render table's level 0:
    ``render_table(LoopSpec(told, level))``) at the friction rate ``friction`` and no law damping."""
    return render_table(LoopSpec(told, level))(friction, 0.0)


def loop_matrix(kappa: float, beta: float, actual: int, alpha: float, friction: float = 0.0) -> np.ndarray:
    """The loop's transition matrix over one period, state ``[x, v, u_(k-actual) .. u_(k-1), y]``."""
    c = friction
    if c > 1e-12:
        e = math.exp(-c)
        ad, bd0, bd1 = (1.0 - e) / c, (c - (1.0 - e)) / (c * c), (1.0 - e) / c
    else:
        e, ad, bd0, bd1 = 1.0, 1.0, 0.5, 1.0
    n = 3 + actual
    F = np.zeros((n, n))
    y = n - 1
    # the command that reaches the filter this cycle: the oldest queued one, or this cycle's (actual = 0)
    arriving = np.zeros(n)
    if actual > 0:
        arriving[2] = 1.0
    else:
        arriving[0], arriving[1] = -kappa, -beta
    y_row = alpha * arriving
    y_row[y] += 1.0 - alpha
    F[y] = y_row
    F[0, 0], F[0, 1] = 1.0, ad
    F[0] += bd0 * y_row
    F[1, 1] = e
    F[1] += bd1 * y_row
    for j in range(actual - 1):  # the queue moves on
        F[2 + j, 3 + j] = 1.0
    if actual > 0:
        F[1 + actual, 0], F[1 + actual, 1] = -kappa, -beta  # this cycle's command joins the queue
    return F


def spectral_radius(
    told: int,
    cutoff_hz: float = 100.0,
    *,
    actual: int = 1,
    period_s: float = 1e-3,
    friction: float = 0.0,
    level: int = 0,
) -> float:
    """The spectral radius of the barrier's loop (module docstring): the controller told ``told`` cycles, the arm
    ``actual`` cycles of actuation delay and libfranka's low-pass at ``cutoff_hz``."""
    kappa, beta = barrier_gains(told, friction, level)
    F = loop_matrix(kappa, beta, actual, filter_gain(cutoff_hz, period_s), friction)
    return float(np.max(np.abs(np.linalg.eigvals(F))))


__all__ = ["barrier_gains", "filter_gain", "loop_matrix", "spectral_radius"]
