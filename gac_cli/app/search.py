"""``gac stress --search``: look for the worst push and fault the safe GAC meets, rather than list them.

A candidate is a push (a force direction and a torque axis in 6-D, their
split, its size, onset and length; the directions are drawn on the sphere
and projected on the ones the task constrains, since a push along the task
is the person's to make; a ramp, a step, a kick, a square wave
from 0.5 Hz to the loop's Nyquist frequency, or a push that follows the
tool's velocity) and a set of faults of the robust set (docs/safety.md,
"Faults"; alone or two or three together, each at a size drawn within the
set). Its size is drawn as a share of the largest push the loop can resist
in that direction (:func:`resistible_scale`: the joint torque limits and
the capacity of the barrier designed for the loop's real delay), mostly
below it (the case must then *hold*: psi* < 1 and a residual within the
tolerance) and sometimes above (it must *recover* within
:data:`~gac_cli.app.stress.RECOVERY_TIME_S`).

The search is random sampling over everything, then CMA-ES (the ``cma``
package, Hansen's reference implementation) over the continuous parameters
of the worst groups found (a push profile with a set of faults), maximising
the score :func:`score` (1 or more: the case fails). Both are seeded, so a
search is reproducible; every case it reports comes with the command line
that runs it alone.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from gac_cli.analysis.metrics import PASSIVITY_TOLERANCE_J
from gac_cli.app.stress import (
    KICK_S,
    RECOVERY_TIME_S,
    CaseReport,
    CaseResult,
    Directions,
    StressCase,
    case_wrench,
    gravity_gap,
    phase_poses,
    render_ratio,
    requirement_for,
    run_case,
    static_torque_ratio,
    steady_energy_ratio,
    worst_directions,
)
from gac_cli.controllers.gac import DELAY_MARGIN
from gac_cli.robot.arm import task_robot
from gac_cli.robot.model import RobotModel
from gac_cli.sim.faults import parse_faults
from gac_cli.task.model import TaskModel
from gac_cli.typing import Array

#: push profiles the search draws
KINDS = ("ramp", "step", "kick", "square", "follow")
#: the continuous parameters of a candidate, each in [0, 1] (see :func:`candidate`)
PARAMETERS = (
    "force_z",
    "force_phi",
    "torque_z",
    "torque_phi",
    "split",
    "size",
    "onset",
    "length",
    "frequency",
    "fault_1",
    "fault_2",
    "fault_3",
)
#: faults the search combines, each a function of a size in [0, 1] to ``--fault`` texts within the robust set
FAULTS: dict[str, Callable[[float], tuple[str, ...]]] = {
    "delay": lambda x: (f"delay={1 + int(x >= 0.5)}",),
    "jitter": lambda x: (f"jitter={1 + int(x >= 0.5)}",),
    "torque-noise": lambda x: (f"torque-noise={x:.3g}",),
    "gravity": lambda x: (f"gravity={0.9 + 0.2 * x:.4g}",),
    "payload": lambda x: (f"payload={x:.3g}@0,0,{0.05 * x:.3g}",),
    "quantization": lambda x: (f"quantization={1e-4 * max(x, 0.01):.3g}",),
    "bias": lambda x: (
        "bias="
        + ",".join(
            f"{v:.3g}"
            for v in (5.0 * math.cos(2 * math.pi * x), 5.0 * math.sin(2 * math.pi * x), 0, 0, 0, 0.5 * (2 * x - 1))
        ),
    ),
}
#: the share of draws whose size is above the resistible one (they must recover)
BEYOND = 0.25
#: the random phase's share of the budget (the rest refines the worst groups with CMA-ES)
RANDOM_SHARE = 0.6


def _within_margin(specs: list[str]) -> list[str]:
    """The fault texts with the jitter cut so that an unmodelled delay and jitter together are within the
    controller's delay margin (the robust set: up to :data:`~gac_cli.controllers.gac.DELAY_MARGIN` cycles
    more than it was told; beyond it nothing is promised, so the search does not look there)."""
    delay = sum(int(t.split("=", 1)[1]) for t in specs if t.startswith("delay="))
    out = []
    for t in specs:
        if t.startswith("jitter="):
            room = DELAY_MARGIN - delay
            if room <= 0:
                continue
            t = f"jitter={min(int(t.split('=', 1)[1]), room)}"
        out.append(t)
    return out


def _unit(z: float, phi: float) -> Array:
    """A unit vector from ``z = cos(polar angle)`` in [-1, 1] and the azimuth ``phi``: uniform on the sphere."""
    r = math.sqrt(max(0.0, 1.0 - z * z))
    return np.array([r * math.cos(phi), r * math.sin(phi), z])


def resistible_scale(task: TaskModel, robot: RobotModel, q0: Array, case: StressCase, dirs: Directions) -> float:
    """The largest factor on the case's wrench it stays resistible: the torque limits and the barrier's capacity.

    :func:`~gac_cli.app.stress.render_ratio` is proportional to the wrench's
    size; the static torque ``g - s J^T w`` is within the limits up to the
    ``s`` where a joint reaches its limit, at every pose of
    :func:`~gac_cli.app.stress.phase_poses`.
    """
    render = render_ratio(task, robot, q0, case, dirs)
    s = 1.0 / render if render > 0.0 else math.inf
    lim = robot.tau_limit
    signs = (1.0, -1.0) if case.profile == "square" else (1.0,)
    for q, _ in phase_poses(task, robot, q0):
        g, _ = gravity_gap(robot, q, case.faults)
        a = robot.jacobian(q).T @ case_wrench(case, dirs)
        for sign in signs:
            for gi, ai, li in zip(g.tolist(), (sign * a).tolist(), lim.tolist()):
                if ai == 0.0:
                    continue
                room = li + (gi if ai > 0 else -gi)  # |g - s a| <= l for s up to (l + sign(a) g) / |a|
                s = min(s, max(room, 0.0) / abs(ai))
    return s


@dataclass(frozen=True)
class Group:
    """What the continuous parameters do not decide: the push profile and the faults combined."""

    kind: str
    faults: tuple[str, ...]  #: names of :data:`FAULTS`

    def describe(self) -> str:
        """``kind + faults`` for tables."""
        return self.kind + ("" if not self.faults else " + " + " + ".join(self.faults))


def candidate(
    task: TaskModel, robot: RobotModel, q0: Array, dirs: Directions, group: Group, x: Sequence[float], name: str
) -> StressCase:
    """The stress case of parameters ``x`` (:data:`PARAMETERS`, each clipped to [0, 1]) in ``group``.

    The size parameter maps [0, 1 - BEYOND) to 5-100 % of :func:`resistible_scale` and
    [1 - BEYOND, 1] to 100-300 %.
    """
    p = dict(zip(PARAMETERS, (min(1.0, max(0.0, float(v))) for v in x)))
    # directions drawn on the sphere, then projected on the ones the task constrains (the task leaves the others free)
    f_dir, t_axis = dirs.constrained(
        _unit(2.0 * p["force_z"] - 1.0, 2.0 * math.pi * p["force_phi"]),
        _unit(2.0 * p["torque_z"] - 1.0, 2.0 * math.pi * p["torque_phi"]),
    )
    # the split between force and torque, each in units of what moves rho (rm |f| against sqrt(8 mo) |m|)
    ph = task.phases[0]
    w = p["split"]
    force, torque = w / ph.rm, (1.0 - w) / math.sqrt(8.0 * ph.mo)
    onset = 0.02 + 0.48 * p["onset"]
    length = 0.01 + 0.79 * p["length"]
    kick = 1e-3 + 19e-3 * p["length"]
    frequency = 0.5 * 1000.0 ** p["frequency"] if group.kind == "square" else None  # 0.5 Hz to 500 Hz (Nyquist)
    specs: list[str] = []
    for i, fault in enumerate(group.faults[:3]):
        specs += FAULTS[fault](p[f"fault_{i + 1}"])
    specs = _within_margin(specs)
    faults = parse_faults(specs) if specs else None
    unit = StressCase(
        name,
        group.describe(),
        group.kind,
        force,
        torque,
        frequency_hz=frequency,
        force_dir=tuple(f_dir.tolist()),
        torque_axis=tuple(t_axis.tolist()),
        onset_s=onset,
        release_s=onset + (kick if group.kind == "kick" else length),
        kick_s=kick if group.kind == "kick" else KICK_S,
        faults=faults,
    )
    top = resistible_scale(task, robot, q0, unit, dirs)
    if not math.isfinite(top):
        top = 1.0 / max(force, torque)
    size = p["size"]
    share = 0.05 + 0.95 * size / (1.0 - BEYOND) if size < 1.0 - BEYOND else 1.0 + 2.0 * (size - (1.0 - BEYOND)) / BEYOND
    return replace(unit, force_N=force * top * share, torque_Nm=torque * top * share)


def score(report: CaseReport) -> float:
    """How badly the safe GAC did, 1 or more a failure: hold ``max(psi*, residual / tolerance)``, recover
    ``recovery / RECOVERY_TIME_S``; 2 for a run that did not end, a storage left undefined, or ends outside."""
    r = report.results[0]
    s = r.safety
    if not r.status or r.status.startswith("diverged"):
        return 2.0
    resid = s.passivity_residual_J / PASSIVITY_TOLERANCE_J if math.isfinite(s.passivity_residual_J) else 0.0
    if report.requirement == "hold":
        worst = max(s.max_psi if math.isfinite(s.max_psi) else 2.0, resid)
        return max(worst, 2.0 if s.storage_undefined_cycles else 0.0)
    if report.requirement == "report":  # truthful and passive is all that is asked
        return max(resid, 0.0 if r.outcome == "pass" else 2.0)
    if not s.ends_inside:
        return 2.0
    return r.recovery_s / RECOVERY_TIME_S


@dataclass
class Evaluation:
    """One candidate the search ran."""

    group: Group
    x: list[float]
    report: CaseReport
    score: float

    @property
    def failed(self) -> bool:
        """The safe GAC did not do what the case required."""
        return self.score >= 1.0


@dataclass
class SearchReport:
    """What a search found (``gac stress --search``)."""

    task: str
    budget: int
    seed: int
    evaluations: list[Evaluation] = field(default_factory=list)
    wall_time_s: float = 0.0

    def worst(self, requirement: str, n: int = 5) -> list[Evaluation]:
        """The ``n`` highest-scoring evaluations with this requirement, worst first."""
        rows = [e for e in self.evaluations if e.report.requirement == requirement]
        return sorted(rows, key=lambda e: -e.score)[:n]

    def as_dict(self) -> dict[str, Any]:
        """JSON shape (docs/cli.md, ``gac stress --search``)."""

        def row(e: Evaluation) -> dict[str, Any]:
            r = e.report.results[0]
            return {
                "group": e.group.describe(),
                "requirement": e.report.requirement,
                "score": e.score,
                "outcome": r.outcome,
                "render_ratio": e.report.render_ratio,
                "static_torque_ratio": e.report.torque_ratio,
                "steady_ratio": e.report.steady_ratio,
                "command": e.report.case.command_line(self.task),
                "max_psi": r.safety.max_psi,
                "passivity_residual_J": r.safety.passivity_residual_J,
                "saturated_steps": r.safety.saturated_steps,
                "recovery_s": r.recovery_s,
            }

        hold, recover, report = self.worst("hold", 5), self.worst("recover", 5), self.worst("report", 3)
        return {
            "task": self.task,
            "budget": self.budget,
            "seed": self.seed,
            "evaluated": len(self.evaluations),
            "hold_cases": sum(e.report.requirement == "hold" for e in self.evaluations),
            "recover_cases": sum(e.report.requirement == "recover" for e in self.evaluations),
            "report_cases": sum(e.report.requirement == "report" for e in self.evaluations),
            "failed": sum(e.failed for e in self.evaluations),
            "worst_hold": [row(e) for e in hold],
            "worst_recover": [row(e) for e in recover],
            "worst_report": [row(e) for e in report],
            "wall_time_s": self.wall_time_s,
        }


def _groups(rng: np.random.Generator) -> Group:
    """A random group: a profile and none, one (most often), two or three faults."""
    kind = KINDS[int(rng.integers(len(KINDS)))]
    n = int(rng.choice([0, 1, 1, 2, 3]))
    names = list(FAULTS)
    chosen = tuple(sorted(rng.choice(names, size=n, replace=False).tolist())) if n else ()
    return Group(kind, chosen)


def search(
    task: TaskModel,
    budget: int = 100,
    seed: int = 0,
    controller: str = "gac",
    progress: Callable[[int, int, float], None] | None = None,
    backend: str = "auto",
) -> SearchReport:
    """Random search then CMA-ES for the cases that go worst for ``controller`` (see the module docstring).

    ``progress(done, budget, worst_score)`` is called after each run; ``backend`` where the controller runs
    (:func:`~gac_cli.app.stress.run_case`).
    """
    import cma  # the search's optimiser (a dependency of gac)

    t0 = time.perf_counter()
    robot = task_robot(task)
    q0 = np.radians(task.spec.robot.q0_deg)
    dirs = worst_directions(task, robot, q0)
    rng = np.random.default_rng(seed)
    report = SearchReport(task.name, budget, seed)

    def evaluate(group: Group, x: Sequence[float]) -> float:
        i = len(report.evaluations)
        case = candidate(task, robot, q0, dirs, group, x, f"search{i}")
        torque = static_torque_ratio(robot, q0, case, dirs, task)
        render = render_ratio(task, robot, q0, case, dirs)
        steady = steady_energy_ratio(task, robot, q0, case)
        requirement = requirement_for(case, torque, render, steady)
        rep = CaseReport(case, requirement, torque, render, steady)
        rep.results.append(run_case(task, case, controller, dirs, requirement, backend))
        value = score(rep)
        report.evaluations.append(Evaluation(group, [float(v) for v in x], rep, value))
        if progress is not None:
            progress(len(report.evaluations), budget, max(e.score for e in report.evaluations))
        return value

    n_random = max(1, int(round(RANDOM_SHARE * budget))) if budget > 1 else budget
    for _ in range(n_random):
        evaluate(_groups(rng), rng.uniform(size=len(PARAMETERS)).tolist())
    # CMA-ES on the worst groups: each refines from its worst point, minimising -score
    left = budget - len(report.evaluations)
    by_group: dict[Group, Evaluation] = {}
    for e in report.evaluations:
        if e.group not in by_group or e.score > by_group[e.group].score:
            by_group[e.group] = e
    starts = sorted(by_group.values(), key=lambda e: -e.score)[:3]
    for k, start in enumerate(starts):
        runs = left // (len(starts) - k)
        if runs < 4:
            continue
        es = cma.CMAEvolutionStrategy(
            start.x, 0.15, {"bounds": [0.0, 1.0], "seed": seed * 1000 + k + 1, "verbose": -9, "popsize": 4}
        )
        done = 0
        while done + 4 <= runs:
            xs = es.ask()
            es.tell(xs, [-evaluate(start.group, x) for x in xs])
            done += 4
        left -= done
    while len(report.evaluations) < budget:  # what CMA-ES could not use (too few runs for a generation)
        evaluate(_groups(rng), rng.uniform(size=len(PARAMETERS)).tolist())
    report.wall_time_s = time.perf_counter() - t0
    return report


def rerun(task: TaskModel, evaluation: Evaluation, controller: str, backend: str = "auto") -> CaseResult:
    """The same case under another controller (the paper's law beside the safe GAC's worst cases)."""
    robot = task_robot(task)
    q0 = np.radians(task.spec.robot.q0_deg)
    dirs = worst_directions(task, robot, q0)
    return run_case(task, evaluation.report.case, controller, dirs, evaluation.report.requirement, backend)


__all__ = ["FAULTS", "KINDS", "PARAMETERS", "Evaluation", "Group", "SearchReport", "candidate", "rerun", "search"]
