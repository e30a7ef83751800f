"""``gac compare``: the paper's experiments on a population of simulated subjects.

Every subject runs the task under every controller, paired: the same
subject parameters and the same random streams under each controller (the
operator model never sees which controller runs). For each metric the
paired t-test of Section VI is computed (:func:`gac_cli.analysis.statistics.paired_test`):
t, d.f. = N - 1, p, effect size = mean difference / s.d. of differences
(= t / sqrt(N)) and the direction, as in Tables II and III. Subjects who
did not complete (time limit, or the person gave up: ``abandoned``) count
with their time, as the paper does. ``operator`` names the simulated
person's model (``gac_cli.sim.human.OPERATORS``); ``dc_variants`` the forms
of DC's law (``gac_cli.controllers.dissipative.DC_VARIANTS``, run as a band:
:func:`run_comparisons` runs the other controllers once and DC once per
variant); :func:`robustness` compares the tests of one experiment run under
several models or variants.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import yaml

from gac_cli.analysis.metrics import PASSIVITY_TOLERANCE_J, UNITS
from gac_cli.analysis.statistics import PairedTest
from gac_cli.app.output import dump_json, write_atomic
from gac_cli.app.study import RunSpec, Study, study_from_text
from gac_cli.app.sweep import execute_all, paired_tests
from gac_cli.controllers.dissipative import DC_VARIANTS, DEFAULT_DC_VARIANT
from gac_cli.errors import GacError, UnknownNameError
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
#: The paper's Tables II and III (Section VI): (result, t, d.f., p, effect size) per metric.
PAPER_TABLES: dict[str, dict[str, tuple[str, float, int, float, float]]] = {
    "cutting": {
        "mean_position_error_m": ("GAC<DC", -10.63, 16, 1.15e-8, -2.5802),
        "mean_angle_error_rad": ("GAC<DC", -13.08, 16, 5.8e-10, -3.1739),
        "energy_J": ("GAC<DC", -4.49, 16, 3.69e-4, -1.0896),
        "duration_s": ("-", -1.82, 16, 0.086, -0.44318),
    },
    "folding": {
        "path_length_m": ("GAC<GC", -6.81, 16, 4.13e-6, -1.6534),
        "rotation_path_rad": ("GAC<GC", -5.62, 16, 3.83e-5, -1.3631),
        "energy_J": ("GAC<GC", -3.67, 16, 0.002, -0.891981),
        "duration_s": ("GAC<GC", -8.51, 16, 2.44e-7, -2.0655),
    },
}
#: the controllers each table compares
PAPER_PAIRS = {"cutting": ("gac", "dc"), "folding": ("gac", "gc")}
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
    #: the person's own account (docs/operator.md, "Done, and giving up"): when they first believed they were
    #: done in the last phase [s] (NaN: never), and why they gave up ("" if they did not)
    believed_done_s: float = float("nan")
    abandon_reason: str = ""
    backend: str = ""  #: where its controller ran: ``c`` (the task's exported library) or ``python``

    @property
    def believed_done(self) -> bool:
        """The person believed, at some time, that they were at the last phase's goal."""
        return not math.isnan(self.believed_done_s)


def _others_text(others: dict[str, dict[str, int]], lead: str) -> str:
    """``"; time limit: GAC 1, DC 2"``: the runs that neither completed nor were abandoned, or ""."""
    kinds = sorted({k for counts in others.values() for k in counts})
    parts = [f"{k}: " + ", ".join(f"{c.upper()} {n[k]}" for c, n in others.items() if n.get(k)) for k in kinds]
    return (lead + "; ".join(parts)) if parts else ""


def _broke(metrics: dict[str, float]) -> bool:
    """A run that left the tube or whose passivity check failed (or could not be made)."""
    psi, residual = metrics.get("max_psi", float("nan")), metrics.get("passivity_residual_J", float("nan"))
    return not psi < 1.0 or not residual <= PASSIVITY_TOLERANCE_J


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
    dc_variant: str = DEFAULT_DC_VARIANT  #: the form of DC's law its runs used (``DC_VARIANTS``)
    #: metrics with nothing to test (round-off or one constant under every controller, or fewer than two pairs)
    untested: list[str] = field(default_factory=list)

    def completed(self) -> dict[str, int]:
        """Number of subjects who completed, per controller."""
        return {c: sum(r.completed for r in self.records if r.controller == c) for c in self.controllers}

    def believed_done(self) -> dict[str, int]:
        """Number of subjects who believed they were at the goal at some time (whatever the run's own test said),
        per controller."""
        return {c: sum(r.believed_done for r in self.records if r.controller == c) for c in self.controllers}

    def unfinished(self) -> list[RunRecord]:
        """The runs that did not complete, in subject then controller order (with why, where the person gave up)."""
        order = {c: i for i, c in enumerate(self.controllers)}
        return sorted((r for r in self.records if not r.completed), key=lambda r: (r.subject, order[r.controller]))

    def abandoned(self) -> dict[str, int]:
        """Number of subjects who gave up, per controller."""
        return {c: sum(r.status == "abandoned" for r in self.records if r.controller == c) for c in self.controllers}

    def other_statuses(self) -> dict[str, dict[str, int]]:
        """Per controller, how many runs ended otherwise than completed or abandoned (``time limit``,
        ``diverged: ...``), so that the counts add up to the subjects."""
        out: dict[str, dict[str, int]] = {}
        for c in self.controllers:
            counts: dict[str, int] = {}
            for r in self.records:
                if r.controller == c and not r.completed and r.status != "abandoned":
                    key = "diverged" if r.status.startswith("diverged") else r.status
                    counts[key] = counts.get(key, 0) + 1
            out[c] = counts
        return out

    def broke_the_tube(self) -> dict[str, int]:
        """Runs of each GAC controller (``gac``, ``gac-paper``) that left the tube (max psi* >= 1) or failed the
        passivity check (residual above the tolerance, or none): what GAC promises, per controller. The other
        controllers promise neither and are not counted."""
        out = {}
        for c in self.controllers:
            if c.startswith("gac"):
                out[c] = sum(_broke(r.metrics) for r in self.records if r.controller == c)
        return out

    def values(self, metric: str, controller: str) -> np.ndarray:
        """Per-subject values of one metric (ordered by subject)."""
        rs = sorted((r for r in self.records if r.controller == controller), key=lambda r: r.subject)
        return np.array([r.metrics[metric] for r in rs])

    def as_dict(self) -> dict[str, Any]:
        """JSON shape of ``gac compare --json`` (``dc_variant`` only when DC is compared)."""
        return {
            "task": self.task,
            "operator": self.operator,
            **({"dc_variant": self.dc_variant} if "dc" in self.controllers else {}),
            "subjects": self.subjects,
            "seed": self.seed,
            "controllers": self.controllers,
            "completed": self.completed(),
            "abandoned": self.abandoned(),
            "believed_done": self.believed_done(),
            "other_statuses": self.other_statuses(),
            "left_tube_or_not_passive": self.broke_the_tube(),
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
                    "pair": [self.controllers[0], self.other(t)],
                }
                for t in self.tests
            ],
            "untested_metrics": self.untested,
            "runs": [
                {
                    "subject": r.subject,
                    "controller": r.controller,
                    "completed": r.completed,
                    "status": r.status,
                    "believed_done_s": None if not r.believed_done else r.believed_done_s,
                    "abandon_reason": r.abandon_reason or None,
                    "metrics": r.metrics,
                }
                for r in sorted(self.records, key=lambda r: (r.subject, self.controllers.index(r.controller)))
            ],
            "backends": self.backends(),
            "wall_time_s": self.wall_time_s,
        }

    def backends(self) -> dict[str, str]:
        """Where each controller ran: ``c``, ``python``, or ``c+python`` when its runs differ (a fallback)."""
        out = {}
        for c in self.controllers:
            found = sorted({r.backend for r in self.records if r.controller == c and r.backend})
            out[c] = "+".join(found) if found else "python"
        return out

    def other(self, test: PairedTest) -> str:
        """The controller ``test`` compares the first one with (the second controller when the test does not say)."""
        fallback = self.controllers[1] if len(self.controllers) > 1 else self.controllers[0]
        return next((c for c in test.means if c != self.controllers[0]), fallback)


def comparison_study(
    task_path: str | Path,
    controllers: Sequence[str],
    subjects: int,
    seed: int,
    duration: float | None,
    operator: str | Sequence[str],
) -> Study:
    """The comparison as a study with no axes: one cell, every subject under every controller (and operator model,
    ``operator`` one name or several)."""
    operators = [operator] if isinstance(operator, str) else list(operator)
    spec = {
        "name": "compare",
        "task": str(Path(task_path).resolve()) if Path(task_path).is_file() else str(task_path),
        "controllers": list(controllers),
        "subjects": int(subjects),
        "seeds": [int(seed)],
        "operators": operators,
        "duration_s": duration,
    }
    text = yaml.safe_dump({k: v for k, v in spec.items() if v is not None}, sort_keys=False)
    return study_from_text(text, "<compare>")


def _record(row: dict[str, Any]) -> RunRecord:
    return RunRecord(
        row["subject"],
        row["controller"],
        bool(row["completed"]),
        row["status"],
        {m: row.get(m, float("nan")) for m in ALL_METRICS},
        np.asarray(row.get("path_x", np.zeros((0, 7)))),
        np.asarray(row.get("path_phase", np.zeros(0, np.int8))),
        list(row.get("switch_times", [])),
        float(row.get("wall_time_s", 0.0)),
        float(row.get("believed_done_s", float("nan"))),
        str(row.get("abandon_reason", "") or ""),
        str(row.get("backend", "")),
    )


def check_dc_variants(names: Sequence[str]) -> list[str]:
    """``names`` as a list of distinct DC variants (``all``: every one, in ``DC_VARIANTS`` order).

    Raises UnknownNameError listing the valid names (``all`` and those of ``DC_VARIANTS``).
    """
    if any(n == "all" for n in names):
        return list(DC_VARIANTS)
    out: list[str] = []
    for n in names:
        if n not in DC_VARIANTS:
            raise UnknownNameError("DC variant", n, [*DC_VARIANTS, "all"])
        if n not in out:
            out.append(n)
    return out or [DEFAULT_DC_VARIANT]


def with_dc_variants(runs: Sequence[RunSpec], variants: Sequence[str]) -> list[RunSpec]:
    """Each ``dc`` run once per variant (the other controllers' runs once): the runs of a band of DC laws.

    With the default variant alone the runs are returned as they are (same ids, same rows); a run of
    another variant gets ``@VARIANT`` appended to its id.
    """
    if list(variants) == [DEFAULT_DC_VARIANT]:
        return list(runs)
    out: list[RunSpec] = []
    for r in runs:
        if r.controller != "dc":
            out.append(r)
            continue
        for v in variants:
            run_id = r.run_id if v == DEFAULT_DC_VARIANT else f"{r.run_id}@{v}"
            out.append(dataclasses.replace(r, run_id=run_id, dc_variant=v))
    return out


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
    backend: str = "auto",
    dc_variant: str = DEFAULT_DC_VARIANT,
) -> Comparison:
    """Run every subject under every controller and compute the paired tests (first controller vs each other).

    This is ``gac sweep`` with no axes (:func:`comparison_study`): the runs go
    through the same executor and run function, and the tests through the same
    pairing (:func:`gac_cli.app.sweep.paired_tests`). ``operator`` is the
    simulated person's model (a name of ``gac_cli.sim.human.OPERATORS``);
    ``backend`` where the controllers run: ``auto`` (``c`` wherever the task's
    exported library can run it, else ``python``), ``python`` or ``c`` (docs/export.md); ``dc_variant`` the form of DC's law
    (a name of ``DC_VARIANTS``; :func:`run_comparisons` runs several at once).
    """
    return run_comparisons(task_path, task_name, controllers, subjects, seed, jobs, duration, all_metrics,
                           progress, [operator], backend, [dc_variant])[0]  # fmt: skip


def run_comparisons(
    task_path: str | Path,
    task_name: str,
    controllers: Sequence[str],
    subjects: int = 17,
    seed: int = 0,
    jobs: int | None = None,
    duration: float | None = None,
    all_metrics: bool = False,
    progress: Callable[[RunRecord], None] | None = None,
    operators: Sequence[str] = (DEFAULT_OPERATOR,),
    backend: str = "auto",
    dc_variants: Sequence[str] = (DEFAULT_DC_VARIANT,),
) -> list[Comparison]:
    """:func:`run_comparison` under each of ``operators`` and ``dc_variants``: one :class:`Comparison` per operator
    model and variant, model by model, each model's in the order of ``dc_variants``.

    All the runs go through one executor (one pool, no idle cores between models).
    The controllers other than ``dc`` run once per model and their runs are
    shared by every variant's comparison (the pairs are the same subject and
    random streams, as in one comparison); ``dc`` runs once per variant. Every
    comparison's ``wall_time_s`` is the whole batch's. Raises UnknownNameError
    for an unknown variant, GacError for a run that could not run.
    """
    t0 = time.perf_counter()
    variants = check_dc_variants(dc_variants)
    persons = list(operators)
    study = comparison_study(task_path, controllers, subjects, seed, duration, persons)
    runs = with_dc_variants([dataclasses.replace(r, backend=backend) for r in study.runs()], variants)
    rows = []
    for _, row in execute_all(runs, jobs=jobs, keep_paths=True):
        if str(row["status"]).startswith("error"):
            raise GacError(f"subject {row['subject']} under {row['controller']}: {row['status']}")
        rows.append(row)
        if progress:
            progress(_record(row))
    order = {c: i for i, c in enumerate(controllers)}
    rank = {v: i for i, v in enumerate(variants)}
    rows.sort(key=lambda r: (r["subject"], order[r["controller"]], rank.get(r.get("dc_variant", ""), 0)))
    metrics = ALL_METRICS if all_metrics else EXPERIMENT_METRICS.get(task_name, DEFAULT_METRICS)
    comps = []
    for person in persons:
        for v in variants:
            mine = [r for r in rows if r["operator"] == person
                    and (r["controller"] != "dc" or r.get("dc_variant", DEFAULT_DC_VARIANT) == v)]  # fmt: skip
            found = paired_tests(mine, 0, list(controllers), metrics)
            tests = [t for _, _, t, _ in found if t is not None]
            untested = sorted({m for _, m, t, n in found if t is None})
            comps.append(Comparison(task_name, list(controllers), subjects, seed, [_record(r) for r in mine],
                                    tests, list(metrics), operator=person, dc_variant=v, untested=untested))  # fmt: skip
    wall = time.perf_counter() - t0
    for comp in comps:
        comp.wall_time_s = wall
    return comps


def by_operator(comp: Comparison) -> str:
    """A comparison's column in :func:`robustness` across operator models: its model's name."""
    return comp.operator


def by_dc_variant(comp: Comparison) -> str:
    """A comparison's column in :func:`robustness` across DC variants: the variant's name."""
    return comp.dc_variant


def by_operator_and_dc_variant(comp: Comparison) -> str:
    """A comparison's column in :func:`robustness` across both: ``MODEL/VARIANT``."""
    return f"{comp.operator}/{comp.dc_variant}"


def _holds(matches: Sequence[bool]) -> str:
    """``every`` when all are true, ``none`` when none is, else ``some``."""
    return "every" if all(matches) else "some" if any(matches) else "none"


def robustness(
    comparisons: Sequence[Comparison], label: Callable[[Comparison], str] = by_operator
) -> list[dict[str, Any]]:
    """For each test (pair and metric), whether its direction and significance hold under every condition, some, or none.

    ``comparisons`` are one experiment (same task, controllers, subjects,
    seed) run under different conditions: operator models, DC variants, or
    both; ``label`` names each one's column (:func:`by_operator`,
    :func:`by_dc_variant`, :func:`by_operator_and_dc_variant`). A test holds
    under a condition when its result there is a significant direction
    (``A<B``, ``A>B``); ``holds`` is ``every`` when all conditions give the
    same significant result, ``none`` when none gives a significant one,
    ``some`` otherwise; ``result`` is the significant result most conditions
    give, ``mixed`` when opposite directions tie, ``-`` when there is none.
    Where the paper has the test (Tables II and III, the same pair),
    ``paper`` is its result and ``paper_holds`` says under how many
    conditions the result is the paper's (``every``, ``some``, ``none``; a
    paper's ``-`` is matched by ``-``); otherwise both are None.
    """
    if not comparisons:
        return []
    out = []
    first = comparisons[0]
    keyed = [{(t.metric, c.other(t)): t for t in c.tests} for c in comparisons]
    for test in first.tests:
        key = (test.metric, first.other(test))
        results = {label(c): k[key].result if key in k else "-" for c, k in zip(comparisons, keyed)}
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
        pair = (first.controllers[0], key[1])
        ref = PAPER_TABLES.get(first.task, {}).get(test.metric) if pair == PAPER_PAIRS.get(first.task) else None
        paper = ref[0] if ref else None
        out.append(
            {
                "metric": test.metric,
                "pair": list(pair),
                "results": results,
                "result": best,
                "holds": holds,
                "paper": paper,
                "paper_holds": None if paper is None else _holds([r == paper for r in results.values()]),
            }
        )
    return out


def markdown_table(comp: Comparison, show_variant: bool = False) -> str:
    """Table II/III of a comparison as Markdown, with the paper's row next to each metric where it has one.

    ``show_variant``: name DC's variant in the closing line (for a band of them, ``--dc-variant all``).
    """
    names = comp.controllers
    paper = PAPER_TABLES.get(comp.task, {})
    head = ["metric", "result", "t", "d.f.", "p", "effect size", *[f"mean {c.upper()}" for c in names], "paper"]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---", "---", *["---:"] * (len(head) - 3), "---"]) + "|"]
    for t in comp.tests:
        label = (LABELS.get(t.metric, t.metric) + (f" ({t.unit})" if t.unit else "")).replace("|", "\\|")
        ref = paper.get(t.metric) if tuple(t.means) == PAPER_PAIRS.get(comp.task) else None
        ref_text = f"{ref[0]}, t = {ref[1]:.2f}, p = {ref[3]:.3g}" if ref else ""
        means = [f"{t.means[c]:.4g}" if c in t.means else "" for c in names]  # a controller not in this pair: blank
        lines.append(
            f"| {label} | {t.result} | {t.t_stat:.2f} | {t.dof} | {t.p_value:.2g} | {t.effect_size:.2f} | "
            + " | ".join(means)
            + f" | {ref_text} |"
        )
    done, gave_up = comp.completed(), comp.abandoned()
    lines.append("")
    lines.append(
        "Completed: " + ", ".join(f"{c.upper()} {done[c]}/{comp.subjects}" for c in names)
        + "; abandoned: " + ", ".join(f"{c.upper()} {gave_up[c]}" for c in names)
        + _others_text(comp.other_statuses(), "; ")
        + f" (operator model `{comp.operator}`"
        + (f", DC variant `{comp.dc_variant}`" if show_variant else "")
        + f", seed {comp.seed})."
    )  # fmt: skip
    broke = comp.broke_the_tube()
    if any(broke.values()):
        lines.append(
            "Left the tube or not passive: " + ", ".join(f"{c.upper()} {n}/{comp.subjects}" for c, n in broke.items())
            + "."
        )  # fmt: skip
    return "\n".join(lines)


def markdown_robustness(summary: Sequence[dict[str, Any]], what: str = "model") -> str:
    """The robustness summary of ``--operator all`` / ``--dc-variant all`` as Markdown.

    ``what`` names a column's condition in the "holds under" cells (``model``, ``variant``, ``condition``);
    where any test is the paper's, two more columns: its result and under how many conditions it holds.
    """
    if not summary:
        return ""
    models = list(summary[0]["results"])
    paper = any(row.get("paper") is not None for row in summary)
    extra = " paper | as the paper under |" if paper else ""
    lines = [
        "| metric | " + " | ".join(models) + " | holds under |" + extra,
        "|---|" + "---|" * len(models) + "---|" + ("---|---|" if paper else ""),
    ]
    for row in summary:
        label = LABELS.get(row["metric"], row["metric"]).replace("|", "\\|")
        cells = " | ".join(row["results"][m] for m in models)
        holds = {"every": f"every {what}", "some": "some", "none": "none"}[row["holds"]]
        line = f"| {label} | {cells} | {holds} ({row['result']}) |"
        if paper:
            ref = row.get("paper")
            as_paper = {"every": f"every {what}", "some": "some", "none": "none"}.get(row.get("paper_holds") or "", "")
            line += f" {ref or ''} | {as_paper} |"
        lines.append(line)
    return "\n".join(lines)


def write_csv(comp: Comparison, path: str | Path) -> Path:
    """Per-subject CSV: one row per (subject, controller) with every metric."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with p.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["subject", "controller", "completed", "status", "believed_done_s", "abandon_reason", *ALL_METRICS])
        for r in comp.records:
            w.writerow(
                [
                    r.subject,
                    r.controller,
                    int(r.completed),
                    r.status,
                    r.believed_done_s,
                    r.abandon_reason,
                    *[r.metrics[m] for m in ALL_METRICS],
                ]
            )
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
