"""``gac sweep``: every run of a study, written as it finishes, then the table, the tests and the figures.

Output folder (``--out``):

* ``manifest.json``: the study's identity (a hash of the study and task texts)
  and its size; a folder holds the results of one study only;
* ``study.yaml``: a copy of the study file;
* ``runs/RUN_ID.json``: one file per finished run, written atomically (a
  temporary file renamed) the moment the run ends. A sweep that is killed and
  started again with the same ``--out`` runs only the missing runs, and its
  final table is the one an uninterrupted sweep gives;
* ``results.csv`` and ``results.parquet`` (Parquet needs ``pyarrow``, in the
  ``cluster`` extra): the tidy table, one row per run in the canonical order
  (cell, seed, operator, subject, controller): every axis value, the run's
  identity, status and every metric (errors against the world's task, the
  controller's own under ``model_*``, the hand forces);
* ``summary.json``: the paired t-tests per cell (the first controller
  against each other one, paired by subject as in ``gac compare``) and, per
  axis, whether the paper's two claims hold (Section VII): errors and forces
  grow with the model error, and the first controller's errors are smaller;
* ``figures/axis_NAME.png``: per axis, each metric against the axis value,
  per controller, with the mean +- 95 % confidence interval and the points,
  and the base cell (the unperturbed task) alongside: a hollow square at the
  axis's base value (0 for a model error, the task's own value for a
  parameter) on a dotted line, or a dashed line at its mean when the base has
  no single value (each subject's own trait).
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import json
import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gac_cli.analysis.metrics import UNITS
from gac_cli.analysis.statistics import PairedTest, paired_test
from gac_cli.app.executors import LongestFirst, make_executor
from gac_cli.app.output import dump_json, to_jsonable, write_atomic
from gac_cli.app.study import BASE, RunSpec, Study, execute, location_of, split_target
from gac_cli.errors import GacError
from gac_cli.task.transform import PHASE_FIELDS
from gac_cli.taskfile.study import ModelConstant, ModelRotation, ModelTranslation

#: metrics tested in each cell and drawn per axis
STUDY_METRICS = [
    "mean_position_error_m",
    "mean_angle_error_rad",
    "max_position_error_m",
    "mean_hand_force_N",
    "max_hand_force_N",
    "energy_J",
    "duration_s",
    "model_max_psi",
]
#: metrics of the claim "errors and forces grow with the model error"
GROWTH_METRICS = ["mean_position_error_m", "mean_angle_error_rad", "mean_hand_force_N"]
#: metrics of the claim "the first controller's errors are smaller"
ERROR_METRICS = ["mean_position_error_m", "mean_angle_error_rad"]
FIGURE_METRICS = ["mean_position_error_m", "mean_angle_error_rad", "mean_hand_force_N", "max_hand_force_N"]
ALPHA = 0.05
ID_COLUMNS = ["run_id", "cell", "varied"]
RUN_COLUMNS = ["seed", "subject", "controller", "operator", "status", "completed"]


@dataclass
class SweepResult:
    """A finished sweep: the rows (canonical order), the tests, the claims and the files written."""

    study: Study
    rows: list[dict[str, Any]]
    tests: list[dict[str, Any]]
    claims: list[dict[str, Any]]
    files: dict[str, str] = field(default_factory=dict)
    ran: int = 0  #: runs made by this call (the others were found in the folder)
    failed: int = 0  #: rows whose status is an error
    wall_time_s: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """The JSON of ``gac sweep --json`` (docs/studies.md)."""
        spec = self.study.spec
        return {
            "study": spec.name,
            "task": self.study.task.name,
            "controllers": spec.controllers,
            "operators": spec.operators,
            "subjects": len(spec.subject_indices),
            "seeds": spec.seeds,
            "cells": len(self.study.cells()),
            "runs": len(self.rows),
            "ran_now": self.ran,
            "failed": self.failed,
            "completed": {
                c: sum(1 for r in self.rows if r["controller"] == c and r.get("completed")) for c in spec.controllers
            },
            "tests": self.tests,
            "claims": self.claims,
            "files": self.files,
            "wall_time_s": self.wall_time_s,
        }


def run_sweep(
    study: Study,
    out: Path,
    *,
    jobs: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int, int], None] | None = None,
    figures: bool = True,
    backend: str = "auto",
) -> SweepResult:
    """Make every missing run of ``study`` into ``out``, then the table, tests, figures and summary.

    ``progress(done, failed, total)`` is called as runs finish (``done`` counts
    the runs found in ``out`` too). ``backend``: where the missing runs' controllers
    run, ``auto`` (``c`` wherever the model's library can run the cell), ``python`` or ``c`` (each row says
    which ran; runs found in ``out`` are kept
    whichever made them). Raises TaskFileError when ``out`` holds the results of
    another study.
    """
    t0 = time.perf_counter()
    runs_dir = prepare_folder(study, out)
    runs = study.runs()
    done = {p.stem for p in runs_dir.glob("*.json")}
    todo = [dataclasses.replace(r, backend=backend) for r in runs if r.run_id not in done]
    failed = sum(1 for p in runs_dir.glob("*.json") if _is_error(json.loads(p.read_text())))
    if progress:
        progress(len(runs) - len(todo), failed, len(runs))
    ran = 0
    for job, row in execute_all(todo, jobs=jobs, scheduler=scheduler):
        write_atomic(runs_dir / f"{job.run_id}.json", json.dumps(to_jsonable(row)))
        ran += 1
        failed += _is_error(row)
        if progress:
            progress(len(runs) - len(todo) + ran, failed, len(runs))
    rows = [json.loads((runs_dir / f"{r.run_id}.json").read_text()) for r in runs]
    result = SweepResult(study, rows, cell_tests(study, rows), axis_claims(study, rows), ran=ran)
    result.failed = sum(_is_error(r) for r in rows)
    result.files = write_tables(study, rows, out)
    if figures:
        result.files.update(write_axis_figures(study, rows, out / "figures"))
    result.wall_time_s = time.perf_counter() - t0
    write_atomic(out / "summary.json", dump_json(result.as_dict()))
    result.files["summary"] = str(out / "summary.json")
    return result


def execute_all(
    runs: Sequence[RunSpec], *, jobs: int | None = None, scheduler: str | None = None, keep_paths: bool = False
) -> Iterator[tuple[RunSpec, dict[str, Any]]]:
    """Every run's ``(spec, row)`` as it finishes, on the executor of ``jobs``/``scheduler`` (:func:`make_executor`).

    The one place runs are executed, for ``gac sweep`` and ``gac compare`` alike: longest expected first
    (:class:`~gac_cli.app.executors.LongestFirst`; runs that differ only by subject are alike, a Python
    controller's cost three times C's, ``bench/simulate.py``), so both cores stay busy to the end.
    """
    if not runs:
        return
    executor = make_executor(jobs, scheduler)
    fn = functools.partial(execute, keep_path=True) if keep_paths else execute
    queue = LongestFirst(list(runs), group=_run_group, prior=lambda r: 3.0 if r.backend == "python" else 1.0)
    try:
        yield from executor.map_unordered(fn, queue)
    finally:
        executor.close()


def _run_group(run: RunSpec) -> tuple[Any, ...]:
    """What a run's wall time is predicted from: the runs of its cell, controller, person and backend."""
    return (run.cell, run.controller, run.operator, run.backend, run.dc_variant)


def _is_error(row: dict[str, Any]) -> bool:
    return str(row.get("status", "")).startswith("error")


def prepare_folder(study: Study, out: Path) -> Path:
    """Create ``out`` (or check it holds this study), write the manifest and the study copy; returns ``out/runs``."""
    out.mkdir(parents=True, exist_ok=True)
    manifest = out / "manifest.json"
    if manifest.exists():
        old = json.loads(manifest.read_text())
        if old.get("key") != study.key:
            raise location_of(
                study.file,
                f"{out} holds the results of another study ('{old.get('study')}', key {old.get('key')}); "
                "give another --out, or remove the folder",
            )
    else:
        info = {"study": study.spec.name, "key": study.key, "runs": len(study.runs()), "task": study.task.name}
        write_atomic(manifest, json.dumps(info, indent=2))
        write_atomic(out / "study.yaml", study.text)
    runs_dir = out / "runs"
    runs_dir.mkdir(exist_ok=True)
    return runs_dir


# ------------------------------------------------------------------ table


def columns(study: Study) -> list[str]:
    """The table's columns: identity, axis values, run, metrics, wall time."""
    return [*ID_COLUMNS, *(a.name for a in study.spec.axes), *RUN_COLUMNS, *UNITS, "wall_time_s"]


def write_tables(study: Study, rows: Sequence[dict[str, Any]], out: Path) -> dict[str, str]:
    """``results.csv`` and, with pyarrow, ``results.parquet``; returns their paths."""
    cols = columns(study)
    files = {}
    tmp = out / ".results.csv.tmp"
    with tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow(["" if r.get(c) is None else r.get(c) for c in cols])
    tmp.replace(out / "results.csv")
    files["csv"] = str(out / "results.csv")
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return files
    table = {c: [_cell_value(r.get(c)) for r in rows] for c in cols}
    pq.write_table(pa.table(table), out / ".results.parquet.tmp")
    (out / ".results.parquet.tmp").replace(out / "results.parquet")
    files["parquet"] = str(out / "results.parquet")
    return files


def _cell_value(v: Any) -> Any:
    return float("nan") if v is None else v


def metric_value(row: dict[str, Any], metric: str) -> float:
    """A row's metric as a float (NaN when the run has none, e.g. an error row)."""
    v = row.get(metric)
    return float("nan") if v is None else float(v)


# ------------------------------------------------------------ statistics


def _pairs(rows: Sequence[dict[str, Any]], cell: int, a: str, b: str, metric: str) -> tuple[np.ndarray, np.ndarray]:
    """Paired values of one metric under controllers a and b in one cell (pairs: seed, operator, subject)."""
    by_key: dict[tuple[Any, ...], dict[str, float]] = {}
    for r in rows:
        if r["cell"] == cell and r["controller"] in (a, b):
            by_key.setdefault((r["seed"], r["operator"], r["subject"]), {})[r["controller"]] = metric_value(r, metric)
    xa, xb = [], []
    for v in by_key.values():
        if a in v and b in v and math.isfinite(v[a]) and math.isfinite(v[b]):
            xa.append(v[a])
            xb.append(v[b])
    return np.array(xa), np.array(xb)


def paired_tests(
    rows: Sequence[dict[str, Any]], cell: int, controllers: Sequence[str], metrics: Sequence[str]
) -> list[tuple[str, str, PairedTest | None, int]]:
    """``(other, metric, test, n)`` for the first controller against each other one in one cell.

    The pairs are the same seed, operator model and subject under both
    controllers; pairs where either value is not finite are left out; the test
    is None with fewer than two pairs. ``gac sweep`` and ``gac compare`` both
    test through here, so their pairing and statistics are one.
    """
    first, *others = controllers
    out = []
    for other in others:
        for metric in metrics:
            a, b = _pairs(rows, cell, first, other, metric)
            testable = len(a) >= 2 and not degenerate(a, b)
            t = paired_test(metric, UNITS[metric], first, a, other, b, alpha=ALPHA) if testable else None
            out.append((other, metric, t, len(a)))
    return out


#: values below this magnitude (in the metrics' SI units: m, rad, J, s) are round-off, not a measurement
ROUND_OFF = 1e-12


def degenerate(a: np.ndarray, b: np.ndarray) -> bool:
    """Nothing to test: every value is round-off (a free orientation's theta_e, 1e-16 under both controllers),
    or both samples are one and the same constant. The test is then left out (``None``), not reported."""
    both = np.concatenate((a, b))
    return bool(np.all(np.abs(both) <= ROUND_OFF) or np.all(both == both[0]))


def cell_tests(study: Study, rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per cell and metric, the paired t-test of the first controller against each other one."""
    first = study.spec.controllers[0]
    out = []
    for cell in study.cells():
        for other, metric, t, n in paired_tests(rows, cell.index, study.spec.controllers, STUDY_METRICS):
            entry: dict[str, Any] = {"cell": cell.index, "varied": cell.varied, **cell.values,
                                     "metric": metric, "pair": [first, other], "n": n}  # fmt: skip
            if t is not None:
                entry.update(means=t.means, t_stat=t.t_stat, dof=t.dof, p_value=t.p_value,
                             effect_size=t.effect_size, result=t.result)  # fmt: skip
            out.append(to_jsonable(entry))
    return out


def axis_magnitude(axis: Any, value: Any) -> float | None:
    """How large a model error an axis value is (m or degrees); None for a parameter axis."""
    if isinstance(axis, (ModelTranslation, ModelRotation)):
        return 0.0 if value is None else abs(float(value))
    if isinstance(axis, ModelConstant):
        return None
    return None


def axis_claims(study: Study, rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per model-error axis: do errors and forces grow with the error, and is the first controller better?

    Growth: the least-squares slope of each metric against the error's size
    over the runs of the axis and the base cell, per controller; it holds
    when the slope is positive with p < 0.05 (scipy.stats.linregress).
    Better: the cells of the axis where the first controller's error is
    smaller than the other's with p < 0.05 (paired t-test).
    """
    from scipy import stats

    spec = study.spec
    first, *others = spec.controllers
    cells = study.cells()
    tests = {(t["cell"], t["metric"], t["pair"][1]): t for t in cell_tests(study, rows)}
    out = []
    for axis in spec.axes:
        if axis_magnitude(axis, None) is None:
            continue
        on_axis = [c for c in cells if c.varied in (axis.name, BASE)] if spec.combine == "one-at-a-time" else cells
        size = {c.index: axis_magnitude(axis, c.values.get(axis.name)) for c in on_axis}
        growth = []
        for ctrl in spec.controllers:
            for metric in GROWTH_METRICS:
                pts = [(size[r["cell"]], metric_value(r, metric)) for r in rows
                       if r["cell"] in size and r["controller"] == ctrl]  # fmt: skip
                pts = [(x, y) for x, y in pts if x is not None and math.isfinite(y)]
                entry: dict[str, Any] = {"controller": ctrl, "metric": metric, "n": len(pts)}
                if len({x for x, _ in pts}) >= 2:
                    fit = stats.linregress([x for x, _ in pts], [y for _, y in pts])
                    entry.update(slope=float(fit.slope), p_value=float(fit.pvalue),
                                 holds=bool(fit.slope > 0 and fit.pvalue < ALPHA))  # fmt: skip
                growth.append(entry)
        better = []
        for other in others:
            for metric in ERROR_METRICS:
                axis_cells = [c for c in on_axis if c.varied != BASE]
                ok = [c.index for c in axis_cells
                      if tests.get((c.index, metric, other), {}).get("result") == f"{first.upper()}<{other.upper()}"]  # fmt: skip
                better.append({"pair": [first, other], "metric": metric, "cells": len(axis_cells), "holds_in": len(ok),
                               "holds": len(ok) == len(axis_cells) and bool(axis_cells)})  # fmt: skip
        out.append(to_jsonable({
            "axis": axis.name,
            "kind": axis.kind,
            "grows": growth,
            "grows_holds": all(g.get("holds", False) for g in growth),
            "first_better": better,
            "first_better_holds": all(b["holds"] for b in better),
        }))  # fmt: skip
    return out


# ---------------------------------------------------------------- figures


@dataclass
class AxisFigure:
    """What one axis's figure draws (``figures/axis_NAME.png``): the swept cells and the base cell."""

    axis: str
    #: per metric and controller, the (axis value, metric) of every run of the swept cells
    series: dict[str, dict[str, list[tuple[float, float]]]]
    #: per metric and controller, the metric of every run of the base cell (empty when there is none: a grid)
    base: dict[str, dict[str, list[float]]]
    base_x: float | None  #: the axis's value in the base cell (None: no single value, see :func:`axis_base_value`)
    base_label: str  #: the legend's name for the base


def axis_base_value(study: Study, axis: Any) -> tuple[float | None, str]:
    """The value an axis keeps in the base cell, and a label for it: (None, label) when it has no single number.

    A model error's base is 0 (the model is the task); a ``model_constant``'s and an
    ``environment.OBJECT.FIELD``'s the task file's value; ``gains.k`` and the other phase fields the
    phases' value (when every phase has the same); ``dc.FIELD`` DC's default; ``operator.TRAIT`` the
    subjects' value when they all share it (else each keeps their own: no single x).
    """
    name = getattr(axis, "target", getattr(axis, "constant", axis.name))

    def scalar(v: Any) -> float | None:
        return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) else None

    if isinstance(axis, (ModelTranslation, ModelRotation)):
        return 0.0, "base: no model error"
    task = study.task
    if isinstance(axis, ModelConstant):
        c = scalar(task.spec.constants.get(axis.constant))
        return c, f"base: the task's {name}" + ("" if c is None else f" = {c:g}")
    try:
        group, key = split_target(axis.target, task)
    except GacError:  # a study that loaded has valid targets
        return None, "base"
    v: float | None = None
    what = f"the task's {name}"
    if group == "phase":
        head, _, rest = key.partition(".")
        field_path = key if key in PHASE_FIELDS else rest
        phases = task.spec.phases if field_path == key else [ph for ph in task.spec.phases if ph.name == head]
        section, fld = field_path.split(".")
        values = {scalar(getattr(getattr(ph, section), fld)) for ph in phases}
        v = values.pop() if len(values) == 1 else None
        if v is None and len(phases) > 1:
            what = f"each phase's own {name}"
    elif group == "dc":
        from gac_cli.controllers.dissipative import DCParameters

        v, what = scalar(getattr(DCParameters(), key)), f"DC's default {key}"
    elif group == "operator":
        from gac_cli.sim.human import sample_population

        n = max(study.spec.subject_indices) + 1
        values = {scalar(getattr(subj, key)) for seed in study.spec.seeds for subj in sample_population(n, seed)
                  if subj.index in study.spec.subject_indices}  # fmt: skip
        v = values.pop() if len(values) == 1 else None
        what = f"every subject's {key}" if v is not None else f"each subject's own {key}"
    else:
        obj, _, fld = key.partition(".")
        for item in task.spec.environment:
            spec = next(iter(item.model_dump().values()))
            if spec.get("name") == obj:
                v = scalar(spec.get(fld))
    return v, f"base: {what}" + ("" if v is None else f" = {v:g}")


def axis_figures_data(study: Study, rows: Sequence[dict[str, Any]]) -> list[AxisFigure]:
    """Per axis with numeric values, the data of its figure: the swept cells' runs and the base cell's.

    One-at-a-time: the cells that vary the axis, and the base cell at the axis's base value
    (:func:`axis_base_value`). Grid: every cell at its value of the axis; there is no base cell, the
    base value is marked only.
    """
    spec = study.spec
    cells = study.cells()
    out = []
    for axis in spec.axes:
        if spec.combine == "one-at-a-time":
            swept = [c for c in cells if c.varied == axis.name]
            base_cells = [c.index for c in cells if c.varied == BASE]
        else:
            swept, base_cells = list(cells), []
        xs: dict[int, float] = {}
        for c in swept:
            v = c.values.get(axis.name)
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                xs[c.index] = float(v)
        if not xs:
            continue  # a vector- or matrix-valued axis has no numeric x
        base_x, label = axis_base_value(study, axis)
        if len(set(xs.values())) + bool(base_cells) < 2:
            continue  # a grid axis of a single value: nothing to set it against
        series: dict[str, dict[str, list[tuple[float, float]]]] = {}
        base: dict[str, dict[str, list[float]]] = {}
        for metric in FIGURE_METRICS:
            for ctrl in spec.controllers:
                mine = [r for r in rows if r["controller"] == ctrl]
                pts = [(xs[r["cell"]], metric_value(r, metric)) for r in mine if r["cell"] in xs]
                series.setdefault(metric, {})[ctrl] = [(x, y) for x, y in pts if math.isfinite(y)]
                if base_cells:
                    ys = [metric_value(r, metric) for r in mine if r["cell"] in base_cells]
                    base.setdefault(metric, {})[ctrl] = [y for y in ys if math.isfinite(y)]
        out.append(AxisFigure(axis.name, series, base, base_x, label))
    return out


def write_axis_figures(study: Study, rows: Sequence[dict[str, Any]], folder: Path) -> dict[str, str]:
    """One PNG per axis: each metric against the axis value, per controller, mean +- 95 % CI and the points,
    with the base cell drawn alongside (:func:`axis_figures_data`, :func:`gac_cli.analysis.plots.axis_figure`)."""
    from gac_cli.analysis.plots import axis_figure

    files = {}
    for fig in axis_figures_data(study, rows):
        path = axis_figure(fig.axis, fig.series, {m: UNITS[m] for m in FIGURE_METRICS}, folder / f"axis_{fig.axis}.png",
                           f"{study.spec.name}: {fig.axis}", base=fig.base, base_x=fig.base_x,
                           base_label=fig.base_label)  # fmt: skip
        files[f"figure_{fig.axis}"] = str(path)
    return files


__all__ = [
    "STUDY_METRICS",
    "AxisFigure",
    "SweepResult",
    "axis_base_value",
    "axis_claims",
    "axis_figures_data",
    "cell_tests",
    "columns",
    "run_sweep",
    "write_tables",
]
