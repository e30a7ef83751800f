"""``gac stress``: scripted hands and faulty loops against a controller (docs/safety.md).

Each case replaces the simulated person with a scripted hand
(:class:`PushHand`) or leaves the tool alone, on the task's first phase, and
may add actuation delay, sensor faults (:mod:`gac_cli.sim.sensors`) or an
unusual start:

* pushes along the task's *worst* direction (the direction normal to the
  path in which the tool is lightest, ``max u^T Lambda^-1 u``; torques about
  the lightest constrained axis): steps, 0.1 s ramps, 10 ms kicks, square
  waves at the loop's ring-down frequency, and ramps that follow the
  gradient of psi;
* sensor noise, stale packets, a spike, NaN samples, 0-3 cycles of actuation
  delay (all with a 30 N push along the gradient);
* starts at psi* = 0.99 and outside the tube, hands off.

A case is *resistible* when the static joint torque that balances its
largest wrench, ``g(q0) - J(q0)^T f``, is within the joint limits at the
start pose; there the controller must keep psi* < 1 and the passivity
residual within tolerance ("hold"). Every other case, and a start outside
the tube, must end back inside the tube within :data:`RECOVERY_TIME_S` of
the end of the push ("recover").
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

import numpy as np

from gac_cli.analysis.metrics import PASSIVITY_TOLERANCE_J, SafetyMetrics, compute_safety, excursions
from gac_cli.controllers import FRI_DELAY_CYCLES, make_controller
from gac_cli.controllers.safety import Flag
from gac_cli.errors import GacError, UnknownNameError
from gac_cli.export.controller import make_backend_controller, resolve_backend
from gac_cli.nearest.tracker import NearestPoseTracker
from gac_cli.pose import Pose
from gac_cli.quaternion import jq, to_matrix
from gac_cli.robot.arm import interface_of, task_robot
from gac_cli.robot.ik import solve_ik
from gac_cli.robot.model import RobotModel
from gac_cli.sim.faults import Faults, parse_faults
from gac_cli.sim.run import SimulationResult, simulate
from gac_cli.sim.sensors import Delay, SensorFaults, Spike, Stale
from gac_cli.task.model import TaskModel
from gac_cli.typing import Array

#: a case that must "recover" passes when the tool is back inside the tube this long after the push ended, s
RECOVERY_TIME_S = 1.0
PUSH_START_S = 0.05  #: every push starts here, s
RELEASE_S = 0.65  #: and ends here (the hand lets go), s
DURATION_S = 1.7  #: length of a case, s (RECOVERY_TIME_S after the push ends, and a little more)
RAMP_S = 0.1  #: rise time of a ramp, s
#: a "report" case may leave a cycle unflagged only while the true psi* is this close above 1 (a sensor fault's error)
REPORT_TOLERANCE = 0.01
KICK_S = 0.01  #: length of a kick, s
DEFAULT_CONTROLLERS = ("gac-paper", "gac")
#: square-wave frequencies: the ring-down frequencies issue 10 measured on cutting and folding (docs/safety.md)
RESONANCE_HZ = (5.3, 10.8)


# ------------------------------------------------------------------------------ geometry


class Directions(NamedTuple):
    """The task's worst push directions at the start pose (world frame)."""

    u: Array  #: unit force direction normal to the path with the least effective mass
    a: Array  #: unit torque axis normal to the path's rotation with the least rotational inertia
    mass_kg: float  #: 1 / (u^T Lambda^-1 u)
    inertia_kgm2: float  #: 1 / (a^T Lambda^-1 a)
    force_normal: Array | None = None  #: orthonormal basis (3, k) of the force directions normal to the path
    torque_normal: Array | None = None  #: orthonormal basis (3, k) of the torque axes normal to its rotation

    def constrained(self, force: Array, torque: Array) -> tuple[Array, Array]:
        """``(f, m)``: unit vectors of ``force`` and ``torque`` projected on the constrained directions
        (the worst ones where the projection vanishes): a push the task leaves free is no threat to the tube."""
        out = []
        for v, basis, worst in ((force, self.force_normal, self.u), (torque, self.torque_normal, self.a)):
            w = basis @ (basis.T @ v) if basis is not None else np.asarray(v, float)
            n = float(np.linalg.norm(w))
            out.append(w / n if n > 1e-9 else worst)
        return out[0], out[1]


def _normal_space(tangents: Array) -> Array:
    """Orthonormal basis (3, k) of the directions normal to the columns of ``tangents`` (3, m)."""
    U, S, _ = np.linalg.svd(tangents)
    r = int(np.sum(S > 1e-9 * max(float(S.max()), 1e-30))) if S.size else 0
    return U[:, r:]


def worst_directions(task: TaskModel, robot: RobotModel, q0: Array) -> Directions:
    """:class:`Directions` of the first phase at ``q0`` (sign: away from sphere centres, else largest entry > 0)."""
    ph = task.phases[0]
    pose, J = robot.kinematics(q0)
    A = J @ np.linalg.solve(robot.mass_matrix(q0), J.T)  # Lambda^-1
    anchor = np.concatenate((pose.p, pose.Q))
    s0 = np.asarray(ph.sigma0, float)
    d0 = ph.desired(s0, anchor)
    lin, ang = [], []
    for i in range(ph.m):
        s1 = s0.copy()
        s1[i] += 1e-6
        d1 = ph.desired(s1, anchor)
        lin.append((d1.p - d0.p) / 1e-6)
        ang.append(2.0 * jq(d0.Q).T @ ((d1.Q - d0.Q) / 1e-6))  # angular rate of Qd per unit sigma (30)
    dirs, bases = [], []
    for tangents, block in ((np.array(lin).T, A[:3, :3]), (np.array(ang).T, A[3:, 3:])):
        N = _normal_space(tangents)
        if N.shape[1] == 0:
            N = np.eye(3)
        bases.append(N)
        _, V = np.linalg.eigh(N.T @ block @ N)
        d = N @ V[:, -1]
        d /= np.linalg.norm(d)
        d = d if d[np.argmax(np.abs(d))] > 0 else -d
        dirs.append(d)
    u, a = dirs
    for obj in task.spec.environment:
        sphere = getattr(obj, "sphere", None)
        if sphere is not None and u @ (pose.p - np.asarray(sphere.center, float)) < 0:
            u = -u
    mass, inertia = 1.0 / float(u @ A[:3, :3] @ u), 1.0 / float(a @ A[3:, 3:] @ a)
    return Directions(u, a, mass, inertia, bases[0], bases[1])


# ------------------------------------------------------------------------------ the hand


#: push profiles: their amplitude over time (:func:`profile`); ``follow`` is a step along the tool's velocity
PROFILES = ("step", "ramp", "kick", "square", "follow", "none")


def profile(
    kind: str,
    frequency_hz: float | None = None,
    onset_s: float = PUSH_START_S,
    release_s: float = RELEASE_S,
    kick_s: float = KICK_S,
) -> Callable[[float], float]:
    """Push amplitude over time, in [-1, 1]: ``step`` (and ``follow``), ``ramp`` (up and down in :data:`RAMP_S`),
    ``kick`` (``kick_s`` long), ``square`` (+-1 at ``frequency_hz``) or ``none``; from ``onset_s`` to ``release_s``."""
    t0, t1 = onset_s, release_s
    if kind in ("step", "follow"):
        return lambda t: 1.0 if t0 <= t < t1 else 0.0
    if kind == "ramp":  # up and down over RAMP_S (gentle both ways)
        return lambda t: max(0.0, min(1.0, (t - t0) / RAMP_S, (t1 - t) / RAMP_S))
    if kind == "kick":
        return lambda t: 1.0 if t0 <= t < t0 + kick_s else 0.0
    if kind == "square":
        f = float(frequency_hz or 5.0)
        return lambda t: (1.0 if math.sin(2.0 * math.pi * f * (t - t0)) >= 0.0 else -1.0) if t0 <= t < t1 else 0.0
    if kind == "none":
        return lambda t: 0.0
    raise UnknownNameError("push profile", kind, PROFILES)


class PushHand:
    """A scripted hand: ``force_N`` along ``u`` and ``torque_Nm`` about ``a`` times ``shape(t)``.

    With ``gradient`` the force follows the gradient of psi (the direction of
    ``p - pd(sigma*)`` on the world's task, and the torque that of ``eps_e``)
    as soon as the error is measurable (10 um, 1e-6), ``u`` and ``a`` before.
    With ``follow`` the force and the torque follow the tool's velocity and
    angular velocity (a push that always does positive work), once they are
    measurable (1 mm/s, 0.01 rad/s). Implements the operator protocol of
    :mod:`gac_cli.sim.run`.
    """

    def __init__(
        self,
        task: TaskModel,
        shape: Callable[[float], float],
        dirs: Directions,
        force_N: float = 0.0,
        torque_Nm: float = 0.0,
        gradient: bool = False,
        follow: bool = False,
    ):
        self.task, self.shape, self.dirs = task, shape, dirs
        self.force_N, self.torque_Nm, self.gradient, self.follow = force_N, torque_Nm, gradient, follow
        self.tracker: NearestPoseTracker | None = None
        self.segments = 0
        self.progress = 0.0

    def start_segment(self, t: float, path: Any, tool: Pose, *, rotation_weight: float = 1.0) -> None:
        """A new phase: follow its gradient from here."""
        self.tracker = NearestPoseTracker(self.task.phases[self.segments], anchor=np.concatenate((tool.p, tool.Q)))
        self.segments += 1

    def _error_directions(self, tool: Pose, u: Array, a: Array) -> tuple[Array, Array]:
        """The directions of the tool's position and orientation error from the task (those of the gradient of
        psi), each kept as given where that error is too small to have one."""
        assert self.tracker is not None
        sol = self.tracker.update(tool)
        if sol.success and sol.error is not None:
            e = sol.error
            ep, eo = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
            u = e[:3] / ep if ep > 1e-5 else u
            a = e[3:] / eo if eo > 1e-6 else a
        return u, a

    def wrench(self, t: float, tool: Pose, tool_velocity: Array) -> Array:
        """The hand's wrench [f; m] on the tool, world frame."""
        s = self.shape(t)
        w = np.zeros(6)
        if s == 0.0:
            return w
        u, a = self.dirs.u, self.dirs.a
        if (self.follow or self.gradient) and self.tracker is not None:
            u, a = self._error_directions(tool, u, a)
        if self.follow and self.tracker is not None:
            # along the error from the task (the gradient of psi), with the sign of the tool's velocity along it:
            # a push that always does positive work on the motion away from and back to the task
            u = u if float(u @ tool_velocity[:3]) >= 0.0 else -u
            a = a if float(a @ tool_velocity[3:]) >= 0.0 else -a
        w[:3] = (s * self.force_N) * u
        w[3:] = (s * self.torque_Nm) * a
        return w


# ------------------------------------------------------------------------------ cases


@dataclass(frozen=True)
class StressCase:
    """One stress case (see the module docstring)."""

    name: str
    description: str
    profile: str = "none"
    force_N: float = 0.0
    torque_Nm: float = 0.0
    gradient: bool = False
    frequency_hz: float | None = None  #: of a square wave
    delay_cycles: int = FRI_DELAY_CYCLES
    sensors: SensorFaults | None = None
    start_psi: float | None = None  #: start this far off the task (along u), hands off
    quick: bool = False  #: in the short subset CI runs
    requirement: str | None = None  #: "recover" forces it (a sensor outage moves to the safe stop by design)
    recover_from_s: float | None = None  #: recovery is timed from here (default: the end of the push; 0 for a start)
    force_dir: tuple[float, float, float] | None = None  #: unit force direction, world (None: the worst, u)
    torque_axis: tuple[float, float, float] | None = None  #: unit torque axis, world (None: the worst, a)
    onset_s: float = PUSH_START_S  #: the push starts here, s
    release_s: float = RELEASE_S  #: and ends here, s
    kick_s: float = KICK_S  #: length of a kick, s
    faults: Faults | None = None  #: the loop's conditions (sim.faults; the controller is told ``delay_cycles``)

    @property
    def extra_delay(self) -> int:
        """Cycles by which the loop can be slower than the controller was told: the faults' extra delay and
        jitter, a measurement delay, and one for stale packets (the controller then acts on an older sample)."""
        extra = 0
        parts: list[Any] = list(self.sensors.parts) if self.sensors is not None else []
        if self.faults is not None:
            extra += self.faults.plant.extra_delay_cycles + self.faults.plant.jitter_cycles
            parts += list(self.faults.sensors)
        for part in parts:
            if isinstance(part, Delay):
                extra += part.cycles
            elif isinstance(part, Stale) and part.active:
                extra += 1
        return extra

    def command_line(self, task: str) -> str:
        """The ``gac stress`` command that runs this case alone (:func:`parse_push`)."""
        push = [self.profile]
        if self.force_N:
            push.append(f"force={self.force_N:.6g}")
        if self.torque_Nm:
            push.append(f"torque={self.torque_Nm:.6g}")
        if self.force_dir is not None:
            push.append("dir=" + ",".join(f"{x:.6g}" for x in self.force_dir))
        if self.torque_axis is not None:
            push.append("axis=" + ",".join(f"{x:.6g}" for x in self.torque_axis))
        if self.gradient:
            push.append("gradient=1")
        if self.frequency_hz is not None:
            push.append(f"freq={self.frequency_hz:.6g}")
        if self.onset_s != PUSH_START_S:
            push.append(f"onset={self.onset_s:.6g}")
        if self.release_s != RELEASE_S:
            push.append(f"release={self.release_s:.6g}")
        if self.kick_s != KICK_S:
            push.append(f"kick={self.kick_s:.6g}")
        line = f"gac stress {task} --controller gac --push '{' '.join(push)}'"
        if self.delay_cycles != FRI_DELAY_CYCLES:
            line += f" --delay {self.delay_cycles}"
        if self.faults is not None and self.faults.specs:
            line += " " + self.faults.describe()
        return line


def _pushed(name: str, description: str, **options: Any) -> StressCase:
    """A case under the 30 N ramp along the gradient of psi (the sensor and delay cases)."""
    return StressCase(name, "30 N gradient ramp, " + description, "ramp", 30.0, gradient=True, **options)


def _sensor_cases() -> list[StressCase]:
    nan = math.nan
    return [
        _pushed("noise", "noise 1e-4 rad, 1e-3 rad/s", sensors=SensorFaults(1e-4, 1e-3)),
        _pushed("stale", "10 % stale packets", sensors=SensorFaults(stale_probability=0.1)),
        _pushed(
            "spike",
            "one 0.01 rad spike on A2 at 0.4 s",
            sensors=SensorFaults(spikes=(Spike(0.4, 1, 0.01),)),
            quick=True,
        ),
        _pushed("nan", "one NaN sample at 0.4 s", sensors=SensorFaults(spikes=(Spike(0.4, 1, nan),))),
        _pushed(
            "outage",
            "20 NaN samples from 0.4 s (a safe stop)",
            sensors=SensorFaults(spikes=tuple(Spike(0.4 + 1e-3 * i, 1, nan) for i in range(20))),
            requirement="recover",
            recover_from_s=0.42,
        ),
    ]


#: the robust set of docs/safety.md: each fault at the size the safe GAC must tolerate (the search draws within)
ROBUST_FAULTS: dict[str, tuple[str, ...]] = {
    "mismatch1": ("delay=1",),
    "mismatch2": ("delay=2",),
    "jitter2": ("jitter=2",),
    "torquenoise": ("torque-noise=1",),
    "gravity+10": ("gravity=1.1",),
    "gravity-10": ("gravity=0.9",),
    "payload1kg": ("payload=1@0,0,0.05",),
    "quantized": ("quantization=1e-4",),
    "bias": ("bias=5,0,0,0,0,0.5",),
}


def _faulted(name: str, specs: tuple[str, ...]) -> StressCase:
    """A case under the 30 N ramp along the gradient with the faults ``specs`` (the controller is told 1 cycle)."""
    return _pushed(name, " ".join(specs), faults=parse_faults(specs))


def library_cases() -> list[StressCase]:
    """The stress set of ``gac stress`` (the order of the tables in docs/safety.md)."""
    cases = [StressCase(f"ramp{f:g}", f"{f:g} N ramp (0.1 s)", "ramp", f) for f in (30.0, 60.0, 100.0)]
    cases += [StressCase("ramp100+10Nm", "100 N + 10 Nm ramp (0.1 s)", "ramp", 100.0, 10.0)]
    cases += [StressCase(f"step{f:g}", f"{f:g} N step", "step", f, quick=f == 60.0) for f in (10.0, 30.0, 60.0, 100.0)]
    cases += [StressCase(f"kick{f:g}", f"{f:g} N for 10 ms", "kick", f) for f in (60.0, 100.0)]
    cases += [StressCase(f"torque{m:g}", f"{m:g} Nm step", "step", 0.0, m) for m in (1.0, 3.0, 10.0)]
    cases += [
        StressCase(f"grad{f:g}", f"{f:g} N ramp along grad psi", "ramp", f, gradient=True) for f in (30.0, 60.0, 100.0)
    ]
    cases += [
        StressCase(f"square100@{f:g}Hz", f"+-100 N square wave at {f:g} Hz", "square", 100.0, frequency_hz=f)
        for f in RESONANCE_HZ
    ]
    cases += _sensor_cases()
    cases += [_pushed(f"delay{d}", f"{d} cycles of actuation delay", delay_cycles=d) for d in (0, 2, 3)]
    cases += [_faulted(name, specs) for name, specs in ROBUST_FAULTS.items()]
    cases += [
        StressCase("start0.99", "start at psi* = 0.99, hands off", start_psi=0.99),
        StressCase("outside", "start outside the tube (psi* = 1.5), hands off", start_psi=1.5, quick=True),
    ]
    return cases


# ------------------------------------------------------------------------------ running


@dataclass
class CaseResult:
    """One controller on one case."""

    controller: str
    safety: SafetyMetrics
    status: str
    outcome: str  #: "pass" or "FAIL" (what the case asked: hold, or recover in time)
    recovery_s: float  #: from the end of the push to the last return inside the tube (0: never left)
    frequency_hz: float | None = None  #: the square wave's frequency (resonance cases)
    wall_time_s: float = 0.0
    backend: str = "python"  #: where the controller ran: ``c`` (the task's exported library) or ``python``

    def as_dict(self) -> dict[str, Any]:
        """JSON shape (docs/cli.md)."""
        return {
            "controller": self.controller,
            "outcome": self.outcome,
            "status": self.status,
            "recovery_s": self.recovery_s,
            "frequency_hz": self.frequency_hz,
            "wall_time_s": self.wall_time_s,
            "backend": self.backend,
            **self.safety.as_dict(),
        }


@dataclass
class CaseReport:
    """A case and every controller's result on it."""

    case: StressCase
    requirement: str  #: "hold" (resistible and renderable: psi* < 1 and passive), "recover" or "report"
    torque_ratio: float  #: static max_i |g_i - (J^T f)_i| / tau_limit_i at the start pose (resistible: <= 1)
    render_ratio: float  #: share of the safe barrier's static capacity the push needs (renderable: <= 1)
    steady_ratio: float = 0.0  #: share of the barrier's energy a steady load releases (steady_energy_ratio)
    results: list[CaseResult] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        """JSON shape (docs/cli.md)."""
        c = self.case
        return {
            "case": c.name,
            "description": c.description,
            "requirement": self.requirement,
            "static_torque_ratio": self.torque_ratio,
            "resistible": self.torque_ratio <= 1.0,
            "render_ratio": self.render_ratio,
            "renderable": self.render_ratio <= 1.0,
            "steady_ratio": self.steady_ratio,
            "delay_cycles": c.delay_cycles,
            "results": [r.as_dict() for r in self.results],
        }


@dataclass
class StressReport:
    """The whole stress run."""

    task: str
    controllers: list[str]
    directions: Directions
    cases: list[CaseReport]
    wall_time_s: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """JSON shape of ``gac stress --json`` (docs/cli.md)."""
        d = self.directions
        return {
            "task": self.task,
            "controllers": self.controllers,
            "worst_direction": d.u,
            "worst_axis": d.a,
            "effective_mass_kg": d.mass_kg,
            "effective_inertia_kgm2": d.inertia_kgm2,
            "passivity_tolerance_J": PASSIVITY_TOLERANCE_J,
            "recovery_time_s": RECOVERY_TIME_S,
            "cases": [c.as_dict() for c in self.cases],
            "passed": {
                n: sum(r.outcome == "pass" for c in self.cases for r in c.results if r.controller == n)
                for n in self.controllers
            },
            "wall_time_s": self.wall_time_s,
        }


def case_wrench(case: StressCase, dirs: Directions) -> Array:
    """The case's largest wrench ``[f; m]`` at full amplitude (its own directions, else the worst ones)."""
    u = dirs.u if case.force_dir is None else np.asarray(case.force_dir, float)
    a = dirs.a if case.torque_axis is None else np.asarray(case.torque_axis, float)
    return np.concatenate((case.force_N * u, case.torque_Nm * a))


GRAVITY = 9.81  #: m/s^2, as in the model files


def gravity_gap(robot: RobotModel, q0: Array, faults: Faults | None) -> tuple[Array, Array]:
    """``(g_true, w)`` at ``q0``: the arm's gravity torque with the faults' payload, and the tool wrench of what the
    controller leaves uncompensated (its model's gravity minus the arm's, as a push at the tool: ``J^T w``)."""
    g = robot.gravity(q0)
    if faults is None:
        return g, np.zeros(6)
    pose, J = robot.kinematics(q0)
    g_true = g.copy()
    m = faults.plant.payload_kg
    if m > 0.0:
        r = to_matrix(pose.Q) @ np.asarray(faults.plant.payload_com_m, float)  # the payload's offset, world
        Jp = J[:3] - np.cross(r, J[3:].T).T  # its point's velocity Jacobian: v + omega x r
        g_true = g_true + Jp.T @ np.array([0.0, 0.0, m * GRAVITY])
    g_model = faults.model.gravity_scale * g
    w = np.asarray(np.linalg.lstsq(J.T, g_model - g_true, rcond=None)[0], float)
    return g_true, w


def gravity_gap_potential(robot: RobotModel, q: Array, faults: Faults | None) -> float:
    """``U_true(q) - U_model(q)``, J: the potential of the gravity the controller leaves uncompensated.

    The arm's gravity with the faults' payload minus the controller model's
    (``gravity_scale`` times the nominal arm's): a conservative field, so the
    energy it can release as the tool moves from ``q0`` to ``q`` is
    ``U(q0) - U(q)`` (it moves the arm downhill in ``U``).
    """
    if faults is None:
        return 0.0
    U = (1.0 - faults.model.gravity_scale) * robot.potential_energy(q)
    m = faults.plant.payload_kg
    if m > 0.0:
        pose = robot.fk(q)
        com = pose.p + to_matrix(pose.Q) @ np.asarray(faults.plant.payload_com_m, float)
        U += m * GRAVITY * float(com[2])
    return U


def promised_level(controller: Any) -> int:
    """The level of the barrier whose capacity a case is promised: the softest, the told delay plus the margin.

    The controller takes it whenever the account of a delay it cannot rule
    out shows a deficit, and a hard push at the told delay can cause one
    (``safety.DelayEstimator``); so the softest level's capacity is all it
    can promise (docs/safety.md, section 5). 0 for a controller without levels.
    """
    return int(getattr(controller, "delay_margin", 0))


def steady_energy_ratio(task: TaskModel, robot: RobotModel, q0: Array, case: StressCase) -> float:
    """Share of the safe barrier's energy ``V(1)`` that the uncompensated gravity can release along the phase.

    The task leaves the tool free along its path, and the barrier only acts
    across it: a steady load (a payload, a wrong gravity model) moves the arm
    along the path, hands off, and what it releases there, ``U(q0) - U(q)``
    (:func:`gravity_gap_potential`) over the phase's poses (:func:`phase_poses`),
    becomes kinetic energy that the barrier may have to stop at the end of
    the path or turn in a curve. Above 1 no barrier the loop can render is
    sure to keep the tool inside while the load acts: the case is "report"
    (the run must say so truthfully and stay passive; nothing else is
    promised, the load never ends). 0 without such a fault.
    """
    faults = case.faults
    if faults is None or (faults.model.gravity_scale == 1.0 and faults.plant.payload_kg == 0.0):
        return 0.0
    gac = make_controller("gac", robot, delay_cycles=case.delay_cycles, dt=interface_of(task).period_s)
    if not hasattr(gac, "hold_ratio"):
        return math.nan
    x0 = robot.fk(q0)
    gac.start_phase(task.phases[0], np.concatenate((x0.p, x0.Q)))
    level = promised_level(gac)
    U0 = gravity_gap_potential(robot, q0, faults)
    worst = 0.0
    for q, sigma in phase_poses(task, robot, q0):
        released = U0 - gravity_gap_potential(robot, q, faults)
        _, w = gravity_gap(robot, q, faults)
        need = math.sqrt(task.phases[0].mp * float(w[:3] @ w[:3]) + 8.0 * task.phases[0].mo * float(w[3:] @ w[3:]))
        if released <= 0.0 or need == 0.0:
            continue
        V1 = need / gac.hold_ratio(q, w, sudden=True, level=level, sigma=sigma)  # the barrier's energy at rho = 1
        worst = max(worst, released / V1)
    return worst


def requirement_for(case: StressCase, torque: float, render: float, steady: float) -> str:
    """What a case must do: "hold", "recover" or "report" (module docstring, docs/safety.md 5)."""
    if case.requirement is not None:
        return case.requirement
    if steady > 1.0:
        return "report"
    if case.start_psi is not None:
        return "hold" if case.start_psi < 1.0 else "recover"
    return "hold" if torque <= 1.0 and render <= 1.0 else "recover"


_POSES: dict[tuple[int, int], list[tuple[Array, Array]]] = {}


def phase_poses(task: TaskModel, robot: RobotModel, q0: Array) -> list[tuple[Array, Array]]:
    """``(q, sigma)`` of the first phase's start and of four poses along it (from sigma0 to the far corner of its
    box, by IK from the start): where a push may find the tool, since the task leaves it free along the path."""
    key = (id(task), hash(np.asarray(q0, float).tobytes()))
    if key in _POSES:
        return _POSES[key]
    ph = task.phases[0]
    x0 = robot.fk(q0)
    anchor = np.concatenate((x0.p, x0.Q))
    s0 = np.asarray(ph.sigma0, float)
    lo, hi = ph.finite_box()  # a side without a bound: 0.5 sigma units beyond sigma0
    far = np.where(s0 - lo <= hi - s0, hi, lo)
    out, q = [(np.asarray(q0, float), s0)], np.asarray(q0, float)
    for share in (0.25, 0.5, 0.75, 1.0):
        s = s0 + share * (far - s0)
        d = ph.desired(s, anchor)
        ik = solve_ik(robot, Pose(d.p, d.Q / np.linalg.norm(d.Q)), q)
        if ik.success and robot.within_limits(ik.q):
            q = ik.q
            out.append((q, s))
    _POSES[key] = out
    return out


def static_torque_ratio(
    robot: RobotModel, q0: Array, case: StressCase, dirs: Directions, task: TaskModel | None = None
) -> float:
    """``max_i |g_i - (J^T f)_i| / tau_limit_i`` for the case's largest wrench f (both signs for a square wave),
    ``g`` the arm's gravity torque (a payload's included); the largest over the phase's poses with ``task``."""
    poses = [q for q, _ in phase_poses(task, robot, q0)] if task is not None else [q0]
    f = case_wrench(case, dirs)
    signs = (1.0, -1.0) if case.profile == "square" else (1.0,)
    worst = 0.0
    for q in poses:
        J = robot.jacobian(q)
        g, _ = gravity_gap(robot, q, case.faults)
        worst = max(worst, max(float(np.max(np.abs(g - s * (J.T @ f)) / robot.tau_limit)) for s in signs))
    return worst


def render_ratio(task: TaskModel, robot: RobotModel, q0: Array, case: StressCase, dirs: Directions) -> float:
    """Share of the safe barrier's static capacity the case's largest wrench needs at the start pose.

    :meth:`~gac_cli.controllers.gac.GACController.hold_ratio` of the softest
    barrier the controller may take, designed for the told delay plus its
    whole margin (the level an unknown delay within the margin, or a hard
    push the observer cannot tell from one, takes it to; a case whose
    :attr:`StressCase.extra_delay` is beyond the margin is promised
    nothing), the largest over the phase's poses
    (:func:`phase_poses`; steps, kicks and square waves count as
    sudden, a square wave's jump as twice its amplitude), plus the share the
    uncompensated gravity of the case's faults takes (a payload, a wrong
    gravity model: a steady push, :func:`gravity_gap`): above 1, no barrier
    the loop can render holds the push inside the tube. A push that follows
    the tool's velocity is an energy source (it always does positive work):
    infinite, it must recover.
    """
    gac = make_controller("gac", robot, delay_cycles=case.delay_cycles, dt=interface_of(task).period_s)
    x0 = robot.fk(q0)
    gac.start_phase(task.phases[0], np.concatenate((x0.p, x0.Q)))
    f = case_wrench(case, dirs)
    if case.profile == "square":
        f = 2.0 * f  # each reversal is a jump of twice the amplitude
    if case.profile == "follow" and case.force_N + case.torque_Nm > 0.0:
        return math.inf  # it always does positive work (negative damping): no capacity holds it, it must recover
    level = promised_level(gac)
    sudden = case.profile in ("step", "kick", "square", "follow")
    rise = RAMP_S if case.profile == "ramp" else None  # a ramp's load factor (hold_ratio)
    if case.extra_delay > getattr(gac, "delay_margin", 0):
        return math.inf  # slower than the controller is designed for: nothing is promised
    if not hasattr(gac, "hold_ratio"):
        return math.nan
    worst = 0.0
    for q, sigma in phase_poses(task, robot, q0):  # wherever along the phase the push finds the tool
        _, w = gravity_gap(robot, q, case.faults)  # the uncompensated gravity pushes too
        ratio = gac.hold_ratio(q, f, sudden=sudden, level=level, sigma=sigma, rise_s=rise)
        if np.any(w):
            ratio += gac.hold_ratio(q, w, level=level, sigma=sigma)
        worst = max(worst, ratio)
    return worst


def start_pose(task: TaskModel, robot: RobotModel, q0: Array, dirs: Directions, psi: float) -> Array:
    """Joints that put the tool ``rm sqrt(psi)`` along ``u`` off the desired start pose xd(sigma0): psi* = ``psi``."""
    ph = task.phases[0]
    x0 = robot.fk(q0)
    d = ph.desired(np.asarray(ph.sigma0, float), np.concatenate((x0.p, x0.Q)))
    Qd = d.Q if float(d.Q @ x0.Q) >= 0.0 else -d.Q
    target = Pose(d.p + ph.rm * math.sqrt(psi) * dirs.u, Qd)
    ik = solve_ik(robot, target, q0, position_tol=1e-9, angle_tol=1e-8)
    if not ik.success:
        raise GacError(f"stress: no joint solution {psi:g} of the tube off the start pose of '{task.name}'")
    return ik.q


def _simulate(
    task: TaskModel,
    controller: str,
    hand: Any,
    delay: int,
    sensors: SensorFaults | None,
    q0: Array | None,
    duration: float,
    faults: Faults | None = None,
    backend: str = "auto",
) -> tuple[SimulationResult, str]:
    """The case's run and the backend it ran on (``auto``: c where the task's library can run the case)."""
    faults = faults if faults is not None else Faults()
    robot = faults.model.apply(task_robot(task))
    dt = faults.plant.period_s if faults.plant.period_s is not None else interface_of(task).period_s
    backend = resolve_backend(backend, task, robot, dt=dt)
    ctrl = make_backend_controller(task, controller, backend, robot, dt=dt, delay_cycles=delay)
    res = simulate(
        task, ctrl, operator=hand, duration=duration, q0=q0, delay_cycles=delay, sensors=sensors, faults=faults
    )
    return res, backend


def run_case(
    task: TaskModel, case: StressCase, controller: str, dirs: Directions, requirement: str, backend: str = "auto"
) -> CaseResult:
    """One controller on one case, judged by ``requirement`` ("hold", "recover" or "report").

    ``backend``: where the controller runs (``auto``: the task's exported C library wherever it can run the
    case, e.g. not with a wrong controller model; ``c``; ``python``, the reference)."""
    t0 = time.perf_counter()
    robot = task_robot(task)
    q_init = np.radians(task.spec.robot.q0_deg)
    q0 = start_pose(task, robot, q_init, dirs, case.start_psi) if case.start_psi is not None else None
    freq = case.frequency_hz
    shape = profile(case.profile, freq, case.onset_s, case.release_s, case.kick_s)
    own = dirs._replace(
        u=dirs.u if case.force_dir is None else np.asarray(case.force_dir, float),
        a=dirs.a if case.torque_axis is None else np.asarray(case.torque_axis, float),
    )
    hand = PushHand(task, shape, own, case.force_N, case.torque_Nm, case.gradient, follow=case.profile == "follow")
    duration = max(DURATION_S, case.release_s + RECOVERY_TIME_S + 0.05)
    res, ran_on = _simulate(task, controller, hand, case.delay_cycles, case.sensors, q0, duration, case.faults, backend)
    sm = compute_safety(res)
    log = res.log
    outside = np.flatnonzero(log.psi >= 1.0)
    release = (
        case.recover_from_s
        if case.recover_from_s is not None
        else 0.0
        if case.start_psi is not None
        else case.release_s
        if case.profile != "kick"
        else case.onset_s + case.kick_s
    )
    recovery = 0.0 if len(outside) == 0 else max(0.0, float(log.t[outside[-1]] + log.dt - release))
    complete = len(log) == int(round(duration / log.dt))
    if requirement == "hold":
        ok = (
            complete
            and sm.max_psi < 1.0
            and sm.passivity_residual_J <= PASSIVITY_TOLERANCE_J
            and sm.storage_undefined_cycles == 0
        )
    elif requirement == "report":
        # a steady load beyond the barrier's energy: every cycle outside the tube is flagged, and the run is passive
        flagged = (log.flags.astype(np.int64) & int(Flag.OUTSIDE)) != 0
        unflagged = int(np.count_nonzero((log.psi >= 1.0 + REPORT_TOLERANCE) & ~flagged))
        ok = complete and unflagged == 0 and sm.passivity_residual_J <= PASSIVITY_TOLERANCE_J
    else:
        ok = complete and sm.ends_inside and recovery <= RECOVERY_TIME_S
    wall = time.perf_counter() - t0
    return CaseResult(controller, sm, res.status, "pass" if ok else "FAIL", recovery, freq, wall, ran_on)


def run_stress(
    task: TaskModel,
    controllers: Sequence[str] = DEFAULT_CONTROLLERS,
    cases: Sequence[StressCase] | None = None,
    progress: Callable[[str, str], None] | None = None,
    delay_cycles: int | None = None,
    faults: Faults | None = None,
    backend: str = "auto",
) -> StressReport:
    """Every case under every controller (the first phase of ``task``).

    ``delay_cycles``: the actuation delay of every case that does not set its
    own (the ``delay*`` cases); None: the LWR4+ FRI loop's. ``faults``: added
    to every case's own (``--fault``). ``backend``: as for :func:`run_case`.
    """
    t0 = time.perf_counter()
    robot = task_robot(task)
    q0 = np.radians(task.spec.robot.q0_deg)
    dirs = worst_directions(task, robot, q0)
    reports = []
    for case in library_cases() if cases is None else cases:
        if delay_cycles is not None and not case.name.startswith("delay"):
            case = replace(case, delay_cycles=delay_cycles)
        if faults is not None and faults.specs:
            case = replace(case, faults=parse_faults(faults.specs, base=case.faults))
        ratio = static_torque_ratio(robot, q0, case, dirs, task)
        render = render_ratio(task, robot, q0, case, dirs)
        steady = steady_energy_ratio(task, robot, q0, case)
        requirement = requirement_for(case, ratio, render, steady)
        rep = CaseReport(case, requirement, ratio, render, steady)
        for name in controllers:
            if progress is not None:
                progress(case.name, name)
            rep.results.append(run_case(task, case, name, dirs, requirement, backend))
        reports.append(rep)
    return StressReport(task.name, list(controllers), dirs, reports, time.perf_counter() - t0)


def markdown_table(data: dict[str, Any]) -> str:
    """The JSON of :meth:`StressReport.as_dict` as the markdown table of docs/safety.md (one row per case)."""
    ctrls = data["controllers"]
    head = ["case", "what", "needs", "torque", "render"]
    for c in ctrls:
        head += [f"{c}: max psi*", "out (s)", "resid (J)", "sat", "limits", "outcome"]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" if i < 3 else "---:" for i in range(len(head))) + "|"]

    def num(x: Any, fmt: str) -> str:
        return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)

    for c in data["cases"]:
        row = [
            c["case"],
            c["description"],
            c["requirement"],
            f"{c['static_torque_ratio']:.2f}",
            f"{c['render_ratio']:.2f}",
        ]
        by = {r["controller"]: r for r in c["results"]}
        for name in ctrls:
            r = by[name]
            psi = r["max_psi"]
            row += [
                num(psi, ".3f") if psi is None or psi < 100 else num(psi, ".3g"),
                f"{r['time_outside_s']:.3f}",
                num(r["passivity_residual_J"], ".2g"),
                str(r["saturated_steps"]),
                f"{r['speed_limit_steps']}/{r['position_limit_steps']}",
                "pass" if r["outcome"] == "pass" else "**FAIL**",
            ]
        lines.append("| " + " | ".join(row) + " |")
    passed = ", ".join(f"{k} {v}/{len(data['cases'])}" for k, v in data["passed"].items())
    lines.append("")
    lines.append(f"Passed: {passed}.")
    return "\n".join(lines)


def parse_push(text: str, name: str = "push") -> StressCase:
    """The case of ``--push 'KIND key=value ...'``: KIND one of :data:`PROFILES`; keys ``force`` (N), ``torque``
    (Nm), ``dir`` and ``axis`` (x,y,z, normalised; default the worst directions), ``gradient`` (0/1), ``freq``
    (Hz), ``onset``, ``release``, ``kick`` (s). Raises :class:`~gac_cli.errors.GacError` naming what is wrong."""
    words = text.split()
    if not words:
        raise GacError(f"--push: expected 'KIND key=value ...' with KIND one of {', '.join(PROFILES)}")
    kind, options = words[0].lower(), words[1:]
    if kind not in PROFILES:
        raise UnknownNameError("push profile", kind, PROFILES)
    keys = ("force", "torque", "dir", "axis", "gradient", "freq", "onset", "release", "kick")
    values: dict[str, Any] = {}
    for word in options:
        key, eq, value = word.partition("=")
        if key not in keys or not eq:
            raise UnknownNameError("push option", key, keys, f"in '{text}' (key=value)")
        try:
            numbers = [float(x) for x in value.split(",")]
        except ValueError:
            raise GacError(f"--push {key}: expected numbers, got '{value}'") from None
        if not all(math.isfinite(x) for x in numbers):
            raise GacError(f"--push {key}: expected finite numbers, got '{value}'")
        if key in ("dir", "axis"):
            v = np.array(numbers)
            if v.shape != (3,) or not np.linalg.norm(v) > 0.0:
                raise GacError(f"--push {key}: expected three numbers, not all zero, got '{value}'")
            values[key] = tuple((v / np.linalg.norm(v)).tolist())
        elif len(numbers) != 1:
            raise GacError(f"--push {key}: expected one number, got '{value}'")
        else:
            values[key] = numbers[0]
    onset, release = values.get("onset", PUSH_START_S), values.get("release", RELEASE_S)
    if not 0.0 <= onset < release <= 30.0:
        raise GacError(f"--push: need 0 <= onset < release <= 30 s (got {onset:g}, {release:g})")
    kick = values.get("kick", KICK_S)
    if not 1e-3 <= kick <= 1.0:
        raise GacError(f"--push kick: expected 0.001 to 1 s, got {kick:g}")
    freq = values.get("freq")
    if kind == "square" and freq is not None and not 0.0 < freq <= 500.0:
        raise GacError(f"--push freq: expected 0 to 500 Hz (the loop's Nyquist frequency), got {freq:g}")
    for key in ("force", "torque"):
        if not 0.0 <= values.get(key, 0.0) <= 1e4:
            raise GacError(f"--push {key}: expected 0 to 1e4, got {values[key]:g}")
    return StressCase(
        name,
        text,
        kind,
        values.get("force", 0.0),
        values.get("torque", 0.0),
        gradient=bool(values.get("gradient", 0.0)),
        frequency_hz=freq,
        force_dir=values.get("dir"),
        torque_axis=values.get("axis"),
        onset_s=onset,
        release_s=release,
        kick_s=kick,
    )


def select_cases(names: Sequence[str] | None = None, quick: bool = False) -> list[StressCase]:
    """The cases named (all when None), or the short CI subset; UnknownNameError for a name that is no case."""
    every = library_cases()
    if quick:
        every = [c for c in every if c.quick]
    if not names:
        return every
    by_name = {c.name: c for c in library_cases()}
    out = []
    for n in names:
        if n not in by_name:
            raise UnknownNameError("stress case", n, list(by_name))
        out.append(by_name[n])
    return out


# ------------------------------------------------------------------------------ faults with the default person


@dataclass
class PersonResult:
    """One controller guiding the whole task with the default simulated person under one set of faults."""

    case: str
    faults: tuple[str, ...]
    controller: str
    status: str
    safety: SafetyMetrics
    duration_s: float
    wall_time_s: float
    backend: str = "python"  #: where the controller ran: ``c`` or ``python``

    @property
    def outcome(self) -> str:
        """``pass``: psi* < 1, residual within tolerance, storage defined in every cycle, the run completed."""
        s = self.safety
        ok = (
            s.max_psi < 1.0
            and s.passivity_residual_J <= PASSIVITY_TOLERANCE_J
            and s.storage_undefined_cycles == 0
            and self.status == "completed"
        )
        return "pass" if ok else "FAIL"

    def as_dict(self) -> dict[str, Any]:
        """JSON shape (docs/cli.md, ``gac stress --person``)."""
        return {
            "case": self.case,
            "faults": list(self.faults),
            "controller": self.controller,
            "status": self.status,
            "outcome": self.outcome,
            "duration_s": self.duration_s,
            "wall_time_s": self.wall_time_s,
            "backend": self.backend,
            **self.safety.as_dict(),
        }


def run_person(
    task: TaskModel,
    controllers: Sequence[str] = DEFAULT_CONTROLLERS,
    faults: dict[str, tuple[str, ...]] | None = None,
    progress: Callable[[str, str], None] | None = None,
    backend: str = "auto",
) -> list[PersonResult]:
    """Each fault set of ``faults`` (default: none, then each of :data:`ROBUST_FAULTS` alone) under each controller,
    the whole task guided by the default person (subject 0 of the default population, the corrective model);
    ``backend`` as for :func:`run_case`."""
    sets = {"nominal": ()} | (ROBUST_FAULTS if faults is None else faults)
    out = []
    for name, specs in sets.items():
        for controller in controllers:
            if progress is not None:
                progress(name, controller)
            t0 = time.perf_counter()
            fs = parse_faults(specs)
            robot = fs.model.apply(task_robot(task))
            dt = fs.plant.period_s if fs.plant.period_s is not None else interface_of(task).period_s
            ran_on = resolve_backend(backend, task, robot, dt=dt)
            ctrl = make_backend_controller(task, controller, ran_on, robot, dt=dt)
            res = simulate(task, ctrl, faults=fs)
            out.append(
                PersonResult(
                    name,
                    tuple(specs),
                    controller,
                    res.status,
                    compute_safety(res),
                    len(res.log) * res.log.dt,
                    time.perf_counter() - t0,
                    ran_on,
                )
            )
    return out


__all__ = [
    "DEFAULT_CONTROLLERS",
    "RECOVERY_TIME_S",
    "ROBUST_FAULTS",
    "CaseReport",
    "CaseResult",
    "Directions",
    "PersonResult",
    "PushHand",
    "StressCase",
    "StressReport",
    "excursions",
    "library_cases",
    "parse_push",
    "run_person",
    "run_stress",
    "select_cases",
    "worst_directions",
]
