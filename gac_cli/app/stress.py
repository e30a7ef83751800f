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
from gac_cli.errors import GacError, UnknownNameError
from gac_cli.nearest.tracker import NearestPoseTracker
from gac_cli.pose import Pose
from gac_cli.quaternion import jq
from gac_cli.robot.ik import solve_ik
from gac_cli.robot.model import RobotModel
from gac_cli.sim.run import SimulationResult, simulate
from gac_cli.sim.sensors import SensorFaults, Spike
from gac_cli.task.model import TaskModel
from gac_cli.typing import Array

#: a case that must "recover" passes when the tool is back inside the tube this long after the push ended, s
RECOVERY_TIME_S = 1.0
PUSH_START_S = 0.05  #: every push starts here, s
RELEASE_S = 0.65  #: and ends here (the hand lets go), s
DURATION_S = 1.7  #: length of a case, s (RECOVERY_TIME_S after the push ends, and a little more)
RAMP_S = 0.1  #: rise time of a ramp, s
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
    dirs = []
    for tangents, block in ((np.array(lin).T, A[:3, :3]), (np.array(ang).T, A[3:, 3:])):
        N = _normal_space(tangents)
        if N.shape[1] == 0:
            N = np.eye(3)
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
    return Directions(u, a, 1.0 / float(u @ A[:3, :3] @ u), 1.0 / float(a @ A[3:, 3:] @ a))


# ------------------------------------------------------------------------------ the hand


def profile(kind: str, frequency_hz: float | None = None) -> Callable[[float], float]:
    """Push amplitude over time, in [-1, 1]: ``step``, ``ramp`` (up and down in :data:`RAMP_S`), ``kick``,
    ``square`` (+-1 at ``frequency_hz``) or ``none``; the push lasts from :data:`PUSH_START_S` to :data:`RELEASE_S`."""
    t0, t1 = PUSH_START_S, RELEASE_S
    if kind == "step":
        return lambda t: 1.0 if t0 <= t < t1 else 0.0
    if kind == "ramp":  # up and down over RAMP_S (gentle both ways)
        return lambda t: max(0.0, min(1.0, (t - t0) / RAMP_S, (t1 - t) / RAMP_S))
    if kind == "kick":
        return lambda t: 1.0 if t0 <= t < t0 + KICK_S else 0.0
    if kind == "square":
        f = float(frequency_hz or 5.0)
        return lambda t: (1.0 if math.sin(2.0 * math.pi * f * (t - t0)) >= 0.0 else -1.0) if t0 <= t < t1 else 0.0
    if kind == "none":
        return lambda t: 0.0
    raise UnknownNameError("push profile", kind, ("step", "ramp", "kick", "square", "none"))


class PushHand:
    """A scripted hand: ``force_N`` along ``u`` and ``torque_Nm`` about ``a`` times ``shape(t)``.

    With ``gradient`` the force follows the gradient of psi (the direction of
    ``p - pd(sigma*)`` on the world's task, and the torque that of ``eps_e``)
    as soon as the error is measurable (10 um, 1e-6), ``u`` and ``a`` before.
    Implements the operator protocol of :mod:`gac_cli.sim.run`.
    """

    def __init__(
        self,
        task: TaskModel,
        shape: Callable[[float], float],
        dirs: Directions,
        force_N: float = 0.0,
        torque_Nm: float = 0.0,
        gradient: bool = False,
    ):
        self.task, self.shape, self.dirs = task, shape, dirs
        self.force_N, self.torque_Nm, self.gradient = force_N, torque_Nm, gradient
        self.tracker: NearestPoseTracker | None = None
        self.segments = 0
        self.progress = 0.0

    def start_segment(self, t: float, path: Any, tool: Pose, *, rotation_weight: float = 1.0) -> None:
        """A new phase: follow its gradient from here."""
        self.tracker = NearestPoseTracker(self.task.phases[self.segments], anchor=np.concatenate((tool.p, tool.Q)))
        self.segments += 1

    def wrench(self, t: float, tool: Pose, tool_velocity: Array) -> Array:
        """The hand's wrench [f; m] on the tool, world frame."""
        s = self.shape(t)
        w = np.zeros(6)
        if s == 0.0:
            return w
        u, a = self.dirs.u, self.dirs.a
        if self.gradient and self.tracker is not None:
            sol = self.tracker.update(tool)
            if sol.success and sol.error is not None:
                e = sol.error
                ep, eo = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
                u = e[:3] / ep if ep > 1e-5 else u
                a = e[3:] / eo if eo > 1e-6 else a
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

    def as_dict(self) -> dict[str, Any]:
        """JSON shape (docs/cli.md)."""
        return {
            "controller": self.controller,
            "outcome": self.outcome,
            "status": self.status,
            "recovery_s": self.recovery_s,
            "frequency_hz": self.frequency_hz,
            "wall_time_s": self.wall_time_s,
            **self.safety.as_dict(),
        }


@dataclass
class CaseReport:
    """A case and every controller's result on it."""

    case: StressCase
    requirement: str  #: "hold" (resistible and renderable: psi* < 1 and passive) or "recover"
    torque_ratio: float  #: static max_i |g_i - (J^T f)_i| / tau_limit_i at the start pose (resistible: <= 1)
    render_ratio: float  #: share of the safe barrier's static capacity the push needs (renderable: <= 1)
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


def static_torque_ratio(robot: RobotModel, q0: Array, case: StressCase, dirs: Directions) -> float:
    """``max_i |g_i - (J^T f)_i| / tau_limit_i`` for the case's largest wrench f (both signs for a square wave)."""
    J = robot.jacobian(q0)
    g = robot.gravity(q0)
    f = np.concatenate((case.force_N * dirs.u, case.torque_Nm * dirs.a))
    signs = (1.0, -1.0) if case.profile == "square" else (1.0,)
    return max(float(np.max(np.abs(g - s * (J.T @ f)) / robot.tau_limit)) for s in signs)


def render_ratio(task: TaskModel, robot: RobotModel, q0: Array, case: StressCase, dirs: Directions) -> float:
    """Share of the safe barrier's static capacity the case's largest wrench needs at the start pose.

    :meth:`~gac_cli.controllers.gac.GACController.hold_ratio` for the case's
    delay (steps, kicks and square waves count as sudden, a square wave's jump
    as twice its amplitude): above 1, no barrier the loop can render holds the
    push inside the tube.
    """
    gac = make_controller("gac", robot, delay_cycles=case.delay_cycles)
    x0 = robot.fk(q0)
    gac.start_phase(task.phases[0], np.concatenate((x0.p, x0.Q)))
    f = np.concatenate((case.force_N * dirs.u, case.torque_Nm * dirs.a))
    if case.profile == "square":
        f = 2.0 * f  # each reversal is a jump of twice the amplitude
    return (
        gac.hold_ratio(q0, f, sudden=case.profile in ("step", "kick", "square"))
        if hasattr(gac, "hold_ratio")
        else math.nan
    )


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
) -> SimulationResult:
    robot = RobotModel.load(task.spec.robot.model, task.tool)
    ctrl = make_controller(controller, robot, delay_cycles=delay)
    return simulate(task, ctrl, operator=hand, duration=duration, q0=q0, delay_cycles=delay, sensors=sensors)


def run_case(task: TaskModel, case: StressCase, controller: str, dirs: Directions, requirement: str) -> CaseResult:
    """One controller on one case, judged by ``requirement`` ("hold" or "recover")."""
    t0 = time.perf_counter()
    robot = RobotModel.load(task.spec.robot.model, task.tool)
    q_init = np.radians(task.spec.robot.q0_deg)
    q0 = start_pose(task, robot, q_init, dirs, case.start_psi) if case.start_psi is not None else None
    freq = case.frequency_hz
    hand = PushHand(task, profile(case.profile, freq), dirs, case.force_N, case.torque_Nm, case.gradient)
    sensors = case.sensors  # simulate() resets it: the same random stream every run
    res = _simulate(task, controller, hand, case.delay_cycles, sensors, q0, DURATION_S)
    sm = compute_safety(res)
    log = res.log
    outside = np.flatnonzero(log.psi >= 1.0)
    release = (
        case.recover_from_s if case.recover_from_s is not None else 0.0 if case.start_psi is not None else RELEASE_S
    )
    recovery = 0.0 if len(outside) == 0 else max(0.0, float(log.t[outside[-1]] + log.dt - release))
    complete = len(log) == int(round(DURATION_S / log.dt))
    if requirement == "hold":
        ok = complete and sm.max_psi < 1.0 and sm.passivity_residual_J <= PASSIVITY_TOLERANCE_J
    else:
        ok = complete and sm.ends_inside and recovery <= RECOVERY_TIME_S
    return CaseResult(controller, sm, res.status, "pass" if ok else "FAIL", recovery, freq, time.perf_counter() - t0)


def run_stress(
    task: TaskModel,
    controllers: Sequence[str] = DEFAULT_CONTROLLERS,
    cases: Sequence[StressCase] | None = None,
    progress: Callable[[str, str], None] | None = None,
    delay_cycles: int | None = None,
) -> StressReport:
    """Every case under every controller (the first phase of ``task``).

    ``delay_cycles``: the actuation delay of every case that does not set its
    own (the ``delay*`` cases); None: the LWR4+ FRI loop's.
    """
    t0 = time.perf_counter()
    robot = RobotModel.load(task.spec.robot.model, task.tool)
    q0 = np.radians(task.spec.robot.q0_deg)
    dirs = worst_directions(task, robot, q0)
    reports = []
    for case in library_cases() if cases is None else cases:
        if delay_cycles is not None and not case.name.startswith("delay"):
            case = replace(case, delay_cycles=delay_cycles)
        ratio = static_torque_ratio(robot, q0, case, dirs)
        render = render_ratio(task, robot, q0, case, dirs)
        if case.requirement is not None:
            requirement = case.requirement
        elif case.start_psi is not None:
            requirement = "hold" if case.start_psi < 1.0 else "recover"
        else:
            requirement = "hold" if ratio <= 1.0 and render <= 1.0 else "recover"
        rep = CaseReport(case, requirement, ratio, render)
        for name in controllers:
            if progress is not None:
                progress(case.name, name)
            rep.results.append(run_case(task, case, name, dirs, requirement))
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


__all__ = [
    "DEFAULT_CONTROLLERS",
    "RECOVERY_TIME_S",
    "CaseReport",
    "CaseResult",
    "Directions",
    "PushHand",
    "StressCase",
    "StressReport",
    "excursions",
    "library_cases",
    "run_stress",
    "select_cases",
    "worst_directions",
]
