"""``gac compare``: the paper's experiments on a population of simulated subjects.

Every subject runs the task under every controller, paired: the same
subject parameters and the same random streams under each controller (the
operator model never sees which controller runs). For each metric the
paired t-test of Section VI is computed (:func:`gac_cli.analysis.statistics.paired_test`):
t, d.f. = N - 1, p, effect size = mean difference / s.d. of differences
(= t / sqrt(N)) and the direction, as in Tables II and III. Subjects who
did not complete (time limit, or the person gave up: ``abandoned``) count
with their time, as the paper does. ``operator`` names the simulated
person's model (``gac_cli.sim.human.OPERATORS``); :func:`robustness`
compares the tests of one experiment run under several models.
"""

from __future__ import annotations

import csv
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from gac_cli.analysis.metrics import UNITS, compute_metrics
from gac_cli.analysis.statistics import PairedTest, paired_test
from gac_cli.app.output import dump_json, write_atomic
from gac_cli.sim.human import DEFAULT_OPERATOR

#: Metrics of each experiment's table (Table II: cutting; Table III: folding).
EXPERIMENT_METRICS: dict[str, list[str]] = {
    "cutting": ["mean_position_error_m", "mean_angle_error_rad", "energy_J", "duration_s"],
    "folding": ["path_length_m", "rotation_path_rad", "energy_J", "duration_s"],
}
DEFAULT_METRICS = EXPERIMENT_METRICS["cutting"]
ALL_METRICS = list(UNITS)
LABELS = {
    "mean_position_error_m": "mean ||e_p||",
    "mean_angle_error_rad": "mean theta_e",
    "energy_J": "E",
    "duration_s": "T_f",
    "path_length_m": "d_p",
    "rotation_path_rad": "d_o",
}
#: metrics drawn on a log axis in the boxplots (as Fig. 5a, 5b)
LOG_METRICS = ("mean_position_error_m", "mean_angle_error_rad")


@dataclass
class RunRecord:
    """What one (subject, controller) run contributes to the comparison."""

    subject: int
    controller: str
    completed: bool
    status: str
    metrics: dict[str, float]
    x: np.ndarray = field(repr=False)  #: tool pose every 10 ms (n, 7)
    phase: np.ndarray = field(repr=False)
    switch_times: list[float] = field(default_factory=list)
    wall_time_s: float = 0.0


@dataclass
class Comparison:
    """All runs and the paired tests."""

    task: str
    controllers: list[str]
    subjects: int
    seed: int
    records: list[RunRecord]
    tests: list[PairedTest]
    metrics: list[str]
    wall_time_s: float = 0.0
    operator: str = DEFAULT_OPERATOR  #: the operator model the subjects were simulated with

    def completed(self) -> dict[str, int]:
        """Number of subjects who completed, per controller."""
        return {c: sum(r.completed for r in self.records if r.controller == c) for c in self.controllers}

    def abandoned(self) -> dict[str, int]:
        """Number of subjects who gave up, per controller."""
        return {c: sum(r.status == "abandoned" for r in self.records if r.controller == c) for c in self.controllers}

    def values(self, metric: str, controller: str) -> np.ndarray:
        """Per-subject values of one metric (ordered by subject)."""
        rs = sorted((r for r in self.records if r.controller == controller), key=lambda r: r.subject)
        return np.array([r.metrics[metric] for r in rs])

    def as_dict(self) -> dict[str, Any]:
        """JSON shape of ``gac compare --json``."""
        return {
            "task": self.task,
            "operator": self.operator,
            "subjects": self.subjects,
            "seed": self.seed,
            "controllers": self.controllers,
            "completed": self.completed(),
            "abandoned": self.abandoned(),
            "metrics": [
                {
                    "metric": t.metric,
                    "unit": t.unit,
                    "means": t.means,
                    "t_stat": t.t_stat,
                    "dof": t.dof,
                    "p_value": t.p_value,
                    "effect_size": t.effect_size,
                    "result": t.result,
                    "pair": [self.controllers[0], c],
                }
                for t, c in zip(self.tests, self._pairs())
            ],
            "runs": [
                {
                    "subject": r.subject,
                    "controller": r.controller,
                    "completed": r.completed,
                    "status": r.status,
                    "metrics": r.metrics,
                }
                for r in sorted(self.records, key=lambda r: (r.subject, self.controllers.index(r.controller)))
            ],
            "wall_time_s": self.wall_time_s,
        }

    def _pairs(self) -> list[str]:
        return [c for c in self.controllers[1:] for _ in self.metrics]


def _run_one(
    task_path: str,
    controller: str,
    subject: int,
    n_subjects: int,
    seed: int,
    duration: float | None,
    operator: str = DEFAULT_OPERATOR,
    backend: str = "python",
) -> RunRecord:
    """Worker: one simulated run (top-level so process pools can pickle it)."""
    from gac_cli.sim.human import sample_population
    from gac_cli.sim.run import simulate

    task = _cached_task(task_path)
    subj = sample_population(n_subjects, seed)[subject]
    ctrl: Any = controller
    if backend != "python":  # the task's exported library (generated and compiled once per process)
        from gac_cli.export.controller import make_backend_controller

        ctrl = make_backend_controller(task, controller, backend)
    res = simulate(task, ctrl, subj, operator=operator, seed=seed, duration=duration)
    m = compute_metrics(res).as_dict()
    return RunRecord(
        subject,
        controller,
        res.completed,
        res.status,
        m,
        res.log.x[::10].copy(),
        res.log.phase[::10].copy(),
        res.switch_times,
        res.wall_time_s,
    )


_TASKS: dict[str, Any] = {}


def _cached_task(path: str) -> Any:
    from gac_cli.task.model import load_task

    if path not in _TASKS:
        _TASKS[path] = load_task(path)
    return _TASKS[path]


def run_comparison(
    task_path: str | Path,
    task_name: str,
    controllers: Sequence[str],
    subjects: int = 17,
    seed: int = 0,
    jobs: int | None = None,
    duration: float | None = None,
    all_metrics: bool = False,
    progress: Callable[[RunRecord], None] | None = None,
    operator: str = DEFAULT_OPERATOR,
    backend: str = "python",
) -> Comparison:
    """Run every subject under every controller and compute the paired tests (first controller vs each other).

    ``operator`` is the simulated person's model (a name of ``gac_cli.sim.human.OPERATORS``); ``backend``
    where the controllers run: ``python`` or ``c`` (the task's exported library, docs/export.md).
    """
    t0 = time.perf_counter()
    jobs = jobs or os.cpu_count() or 1
    work = [
        (str(task_path), c, i, subjects, seed, duration, operator, backend)
        for i in range(subjects)
        for c in controllers
    ]
    records: list[RunRecord] = []
    if jobs == 1:
        for w in work:
            r = _run_one(*w)
            records.append(r)
            if progress:
                progress(r)
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futs = [pool.submit(_run_one, *w) for w in work]
            for f in as_completed(futs):
                r = f.result()
                records.append(r)
                if progress:
                    progress(r)
    records.sort(key=lambda r: (r.subject, list(controllers).index(r.controller)))
    metrics = ALL_METRICS if all_metrics else EXPERIMENT_METRICS.get(task_name, DEFAULT_METRICS)
    comp = Comparison(task_name, list(controllers), subjects, seed, records, [], list(metrics), operator=operator)
    for other in controllers[1:]:
        for m in metrics:
            a = comp.values(m, controllers[0])
            b = comp.values(m, other)
            comp.tests.append(paired_test(m, UNITS[m], controllers[0], a, other, b))
    comp.wall_time_s = time.perf_counter() - t0
    return comp


def robustness(comparisons: Sequence[Comparison]) -> list[dict[str, Any]]:
    """For each test (pair and metric), whether its direction and significance hold under every model, some, or none.

    ``comparisons`` are one experiment (same task, controllers, subjects,
    seed) run under different operator models. A test holds under a model
    when its result there is a significant direction (``A<B``, ``A>B``);
    ``holds`` is ``every`` when all models give the same significant result,
    ``none`` when none gives a significant one, ``some`` otherwise; ``result``
    is the significant result most models give, ``mixed`` when opposite
    directions tie, ``-`` when there is none.
    """
    if not comparisons:
        return []
    out = []
    for k, test in enumerate(comparisons[0].tests):
        results = {c.operator: c.tests[k].result for c in comparisons}
        significant = [r for r in results.values() if r != "-"]
        counts = {r: significant.count(r) for r in significant}
        top = [r for r, n in counts.items() if n == max(counts.values())]
        best = "-" if not top else top[0] if len(top) == 1 else "mixed"
        if significant and significant.count(best) == len(results):
            holds = "every"
        elif significant:
            holds = "some"
        else:
            holds = "none"
        out.append(
            {
                "metric": test.metric,
                "pair": [comparisons[0].controllers[0], comparisons[0]._pairs()[k]],
                "results": results,
                "result": best,
                "holds": holds,
            }
        )
    return out


def write_csv(comp: Comparison, path: str | Path) -> Path:
    """Per-subject CSV: one row per (subject, controller) with every metric."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with p.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["subject", "controller", "completed", "status", *ALL_METRICS])
        for r in comp.records:
            w.writerow([r.subject, r.controller, int(r.completed), r.status, *[r.metrics[m] for m in ALL_METRICS]])
    return p


def representative_subjects(comp: Comparison, k: int = 2) -> list[int]:
    """Subjects whose paired difference in the first metric is closest to the median (Fig. 10's 'representative')."""
    a = comp.values(comp.metrics[0], comp.controllers[0])
    b = comp.values(comp.metrics[0], comp.controllers[1])
    d = a - b
    order = np.argsort(np.abs(d - np.median(d)))
    return sorted(int(i) for i in order[:k])


def write_outputs(comp: Comparison, task: Any, out: str | Path) -> dict[str, Any]:
    """``subjects.csv``, the figures and ``comparison.json`` in ``out``; returns the JSON data (docs/cli.md)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(comp, out / "subjects.csv")
    data = comp.as_dict()
    data["figures"] = [str(p) for p in write_figures(comp, task, out)]
    write_atomic(out / "comparison.json", dump_json(data))
    return data


def write_figures(comp: Comparison, task: Any, out: str | Path) -> list[Path]:
    """Boxplots (Fig. 5/9) and the representative subjects' paths (Fig. 10)."""
    from gac_cli.analysis.plots import boxplots, paths_figure

    out = Path(out)
    panels = [(LABELS.get(m, m), UNITS[m], {c: comp.values(m, c) for c in comp.controllers}) for m in comp.metrics]
    files = [
        boxplots(
            panels,
            out / "boxplots.png",
            f"{comp.task}: {comp.subjects} simulated subjects",
            [LABELS.get(m, m) for m in LOG_METRICS],
        )
    ]
    subj = representative_subjects(comp)
    runs: dict[str, list[Any]] = {}
    for c in comp.controllers:
        runs[c] = []
        for s in subj:
            r = next(r for r in comp.records if r.controller == c and r.subject == s)
            runs[c].append(SimpleNamespace(subject=s, log=SimpleNamespace(x=r.x, phase=r.phase)))
    files.append(
        paths_figure(task, runs, out / "paths.png", f"{comp.task}: translational paths of two representative subjects")
    )
    return files
