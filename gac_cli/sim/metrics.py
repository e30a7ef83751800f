"""Task metrics of a run, as the paper defines them (Section VI).

They live with the run (``SimulationResult.metrics``, ``summary()``) and are
importable from :mod:`gac_cli.analysis.metrics` as well, where the analysis
code has always found them.

* errors against the nearest desired pose of the WORLD's task (the true
  geometry): ``mean |e_p|``, ``mean theta_e`` (VI.A) and their maxima; the
  controller's own view against its task model is reported separately
  (``model_*``: they differ only when the controller's model is wrong);
* ``E = integral |v^T F_h| dt`` (VI, the energy exchanged with the user);
* ``d_p = integral |pdot| dt``, ``d_o = integral |omega| dt`` (VI.B);
* ``T_f``: the duration of physical interaction (to completion, or to the
  stop for a run that did not complete: the paper counts those with their
  time);
* ``max psi*`` and ``min_margin = 1 - max psi*``;
* the hand's force ``|F_h|``: its mean and maximum over the run (Section VII
  speaks of the forces a wrong model makes the user apply);
* passivity: the largest amount by which the storage function has grown
  beyond the energy put in through the ports (operator and environment),
  ``max_t [V(t) - V(0) - integral_0^t (F_h + F_env)^T v dt]``, with V from
  the plant's TRUE state (kinetic energy, and the controller's stored energy
  at the true psi*). It is positive only if the implementation is not
  passive (up to time discretisation; see :data:`PASSIVITY_TOLERANCE_J`).
  The work of disturbances (``RunLog.disturbance_work``: the drives' noise
  and ripple, gravity the controller does not compensate; zero in a nominal
  run) counts as that of another port. A run with fewer than two cycles has
  no residual ("no data", NaN). Cycles where V is undefined (the paper's
  potential outside the tube) cannot be checked: the residual is taken over
  the others, and the run is **not passive** whatever it says
  (:func:`is_passive`, ``SafetyMetrics.storage_undefined_cycles``).

:func:`compute_safety` adds what docs/safety.md reports: time outside the
tube and the longest excursion, joint speed and position limit violations,
saturation and torque demand, what the safety layer did.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from gac_cli.controllers.safety import ACTED, Flag
from gac_cli.sim.log import RunLog
from gac_cli.typing import Array

if TYPE_CHECKING:
    from gac_cli.sim.run import SimulationResult

#: Tolerance on the passivity residual, J. A 1 kHz zero-order hold on the
#: control torque and the integrator's splitting leak O(dt) energy per
#: cycle; over a 10-30 s run this stays well below 1 mJ in our runs
#: (docs/simulation.md gives the measured values), so a residual above 5 mJ
#: means a real energy source, not round-off.
PASSIVITY_TOLERANCE_J = 5e-3


class Metrics(NamedTuple):
    """The summary of ``gac simulate`` (units in the names)."""

    duration_s: float
    mean_position_error_m: float
    mean_angle_error_rad: float
    max_position_error_m: float
    max_angle_error_rad: float
    energy_J: float
    path_length_m: float
    rotation_path_rad: float
    max_psi: float
    min_margin: float
    passivity_residual_J: float
    saturated_steps: int
    model_max_psi: float
    model_mean_position_error_m: float
    model_mean_angle_error_rad: float
    mean_hand_force_N: float
    max_hand_force_N: float

    def as_dict(self) -> dict[str, float]:
        """Plain dict, floats and ints only."""
        return {k: (float(v) if isinstance(v, float) else int(v)) for k, v in self._asdict().items()}


UNITS = {
    "duration_s": "s",
    "mean_position_error_m": "m",
    "mean_angle_error_rad": "rad",
    "max_position_error_m": "m",
    "max_angle_error_rad": "rad",
    "energy_J": "J",
    "path_length_m": "m",
    "rotation_path_rad": "rad",
    "max_psi": "",
    "min_margin": "",
    "passivity_residual_J": "J",
    "saturated_steps": "",
    "model_max_psi": "",
    "model_mean_position_error_m": "m",
    "model_mean_angle_error_rad": "rad",
    "mean_hand_force_N": "N",
    "max_hand_force_N": "N",
}


def passivity_residual(log: RunLog) -> float:
    """``max_t [V(t) - V(t0) - W_in(t)]`` with ``W_in`` the port work (trapezoid rule) since ``t0``, J.

    ``t0`` is the first cycle with a defined V (normally 0); the port work is
    that of the hand and the environment plus the disturbances' work
    (``RunLog.disturbance_work``). NaN ("no data") for fewer than two cycles
    or when V is never defined; cycles with an undefined V (NaN) are left out
    of the maximum (count them with :func:`undefined_storage_cycles`: they
    make the run not passive).
    """
    n = len(log.t)
    if n < 2:
        return math.nan
    defined = np.flatnonzero(np.isfinite(log.storage))
    if len(defined) == 0:
        return math.nan
    i0 = int(defined[0])
    f = log.wrench_operator + log.wrench_env
    v = log.v
    # power at the start and end of each cycle, with the force held over the cycle
    p0 = np.einsum("ij,ij->i", f[:-1], v[:-1])
    p1 = np.einsum("ij,ij->i", f[:-1], v[1:])
    w = np.concatenate(([0.0], np.cumsum(0.5 * (p0 + p1) * log.dt)))
    if len(log.disturbance_work) == n:
        w = w + log.disturbance_work
    r = log.storage[i0:] - log.storage[i0] - (w[i0:] - w[i0])
    if np.isnan(r).all():
        return math.nan
    return float(np.nanmax(r))


def undefined_storage_cycles(log: RunLog) -> int:
    """Cycles whose storage V is undefined (NaN: the paper's potential outside the tube): the check cannot hold there."""
    return int(np.count_nonzero(~np.isfinite(log.storage)))


def compute_metrics(result: SimulationResult | RunLog) -> Metrics:
    """All metrics of one run (a :class:`SimulationResult`, or its :class:`RunLog` alone)."""
    log = result if isinstance(result, RunLog) else result.log
    saturated = int(log.saturated.sum()) if isinstance(result, RunLog) else int(result.saturated_steps)
    n = len(log.t)
    if n == 0:
        nan = float("nan")
        return Metrics(0.0, nan, nan, nan, nan, 0.0, 0.0, 0.0, nan, nan, nan, 0, nan, nan, nan, nan, nan)
    v, dt = log.v, log.dt
    power = np.abs(np.einsum("ij,ij->i", v, log.wrench_operator))
    max_psi = _max(log.psi)
    hand = np.linalg.norm(log.wrench_operator[:, :3], axis=1)  # |F_h|, the force of the person's hand
    return Metrics(
        duration_s=float(n * dt),
        mean_position_error_m=_mean(log.position_error),
        mean_angle_error_rad=_mean(log.angle_error),
        max_position_error_m=_max(log.position_error),
        max_angle_error_rad=_max(log.angle_error),
        energy_J=float(np.sum(power) * dt),
        path_length_m=float(np.sum(np.linalg.norm(v[:, :3], axis=1)) * dt),
        rotation_path_rad=float(np.sum(np.linalg.norm(v[:, 3:], axis=1)) * dt),
        max_psi=max_psi,
        min_margin=1.0 - max_psi,
        passivity_residual_J=passivity_residual(log),
        saturated_steps=saturated,
        model_max_psi=_max(log.model_psi),
        model_mean_position_error_m=_mean(log.model_position_error),
        model_mean_angle_error_rad=_mean(log.model_angle_error),
        mean_hand_force_N=_mean(hand),
        max_hand_force_N=_max(hand),
    )


def _max(x: Array) -> float:
    """Largest value, leaving out the cycles without a value (NaN: no nearest pose that cycle)."""
    if np.isnan(x).any():
        return float(np.nanmax(x)) if not np.isnan(x).all() else math.nan
    return float(np.max(x))


def _mean(x: Array) -> float:
    """Mean, leaving out the cycles without a value (NaN)."""
    if np.isnan(x).any():
        return float(np.nanmean(x)) if not np.isnan(x).all() else math.nan
    return float(np.mean(x))


def is_passive(m: Metrics, undefined_cycles: int = 0) -> bool | None:
    """Whether the run passed the passivity check: the residual within :data:`PASSIVITY_TOLERANCE_J` and a storage
    defined in every cycle (``undefined_cycles``: :func:`undefined_storage_cycles`).

    False when some cycle's storage is undefined (there the check cannot hold,
    whatever the other cycles say); None only when there is no data (fewer than
    two cycles, or no cycle with a defined storage and none undefined).
    """
    if undefined_cycles > 0:
        return False
    if math.isnan(m.passivity_residual_J):
        return None
    return bool(m.passivity_residual_J <= PASSIVITY_TOLERANCE_J) and math.isfinite(m.passivity_residual_J)


class SafetyMetrics(NamedTuple):
    """What docs/safety.md reports for a run (psi* against the world's task at the TRUE pose)."""

    max_psi: float  #: the largest true psi* (NaN: no data)
    time_outside_s: float  #: total time with psi* >= 1, s
    excursions: int  #: how many times the tool left the tube
    longest_excursion_s: float  #: the longest stay outside, s (to the end of the run if it never came back)
    ends_inside: bool  #: the run's last cycle is inside the tube
    passivity_residual_J: float  #: as :func:`passivity_residual` (NaN: no data)
    storage_undefined_cycles: int  #: cycles whose storage is undefined (> 0: not passive, :func:`is_passive`)
    disturbance_work_J: float  #: work of the disturbances on the arm over the run (sim.faults), J
    saturated_steps: int  #: cycles with the torque at a joint limit
    max_torque_demand: float  #: the largest max_i |tau_i| / tau_limit_i the controller asked for
    speed_limit_steps: int  #: steps that ended with a joint above its speed limit
    position_limit_steps: int  #: steps that ended with a joint past its position limit
    max_position_excess_rad: float  #: the largest excursion past a position limit, rad
    safety_active_steps: int  #: cycles in which the safety layer changed the plain law
    rejected_samples: int  #: implausible samples the controller replaced by the last good one
    safe_stop_steps: int  #: cycles of safe stop (gravity and damping only)
    controller_errors: int  #: exceptions caught on the control path

    def as_dict(self) -> dict[str, float | int | bool]:
        """Plain dict of floats, ints and bools."""
        return {
            k: (v if isinstance(v, bool) else float(v) if isinstance(v, float) else int(v))
            for k, v in self._asdict().items()
        }


def excursions(psi: Array, dt: float) -> tuple[int, float, float]:
    """``(count, total_s, longest_s)`` of the stretches with ``psi >= 1`` (NaN counts as inside)."""
    out = np.concatenate(([False], psi >= 1.0, [False]))
    edges = np.flatnonzero(np.diff(out.astype(np.int8)))
    starts, ends = edges[::2], edges[1::2]
    lengths = (ends - starts) * dt
    return len(starts), float(lengths.sum()), float(lengths.max()) if len(lengths) else 0.0


def compute_safety(result: SimulationResult) -> SafetyMetrics:
    """The safety figures of one run (:class:`SafetyMetrics`)."""
    log = result.log
    n = len(log.t)
    count, total, longest = excursions(log.psi, log.dt)
    flags = np.asarray(log.flags, dtype=np.int64)
    return SafetyMetrics(
        max_psi=_max(log.psi) if n else math.nan,
        time_outside_s=total,
        excursions=count,
        longest_excursion_s=longest,
        ends_inside=bool(n and not log.psi[-1] >= 1.0),
        passivity_residual_J=passivity_residual(log),
        storage_undefined_cycles=undefined_storage_cycles(log),
        disturbance_work_J=float(log.disturbance_work[-1]) if n and len(log.disturbance_work) == n else 0.0,
        saturated_steps=int(log.saturated.sum()),
        max_torque_demand=float(np.max(log.torque_demand)) if n else 0.0,
        speed_limit_steps=int(result.speed_limit_steps),
        position_limit_steps=int(result.position_limit_steps),
        max_position_excess_rad=float(result.max_position_excess_rad),
        safety_active_steps=int(np.count_nonzero(flags & int(ACTED))),
        rejected_samples=int(result.rejected_samples),
        safe_stop_steps=int(np.count_nonzero(flags & int(Flag.SAFE_STOP))),
        controller_errors=int(result.controller_errors),
    )
