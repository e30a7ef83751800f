"""`gac compare`: pairing, statistics, and independence from --jobs."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats
from typer.testing import CliRunner

from gac_cli.app.compare import run_comparison, write_csv
from gac_cli.cli import app
from gac_cli.taskfile.library import resolve_task


@pytest.fixture(scope="module")
def comparisons():
    path = resolve_task("cutting")
    one = run_comparison(path, "cutting", ["gac", "gc"], subjects=3, seed=5, jobs=1, duration=2.0)
    two = run_comparison(path, "cutting", ["gac", "gc"], subjects=3, seed=5, jobs=2, duration=2.0)
    return one, two


def test_results_do_not_depend_on_jobs(comparisons):
    one, two = comparisons
    assert [(r.subject, r.controller) for r in one.records] == [(r.subject, r.controller) for r in two.records]
    for a, b in zip(one.records, two.records):
        assert a.metrics == b.metrics  # bit-identical
        assert a.status == b.status


def test_tests_are_paired_t_tests_on_the_records(comparisons):
    comp, _ = comparisons
    metrics = ["mean_position_error_m", "mean_angle_error_rad", "energy_J", "duration_s"]
    # a metric that is one constant under both controllers (every run hit the 2 s limit: T_f) is not tested
    constant = [m for m in metrics if len({*comp.values(m, "gac"), *comp.values(m, "gc")}) == 1]
    assert [t.metric for t in comp.tests] == [m for m in metrics if m not in constant]
    assert comp.untested == constant
    for t in comp.tests:
        a = comp.values(t.metric, "gac")
        b = comp.values(t.metric, "gc")
        d = a - b
        t_hand = d.mean() / (d.std(ddof=1) / np.sqrt(len(d)))
        assert t.t_stat == pytest.approx(t_hand, rel=1e-10)
        assert t.dof == 2
        assert t.p_value == pytest.approx(2 * stats.t.sf(abs(t_hand), 2), rel=1e-8)
        assert t.effect_size == pytest.approx(t_hand / np.sqrt(3), rel=1e-10)
        assert t.means["gac"] == pytest.approx(a.mean())


def test_subjects_are_paired(comparisons):
    """Each subject has the same parameters under each controller: the operator's plan duration is equal."""
    comp, _ = comparisons
    from gac_cli.sim.human import sample_population

    pop3 = sample_population(3, 5)
    pop17 = sample_population(17, 5)
    assert pop3 == pop17[:3]


def test_csv_has_one_row_per_run(comparisons, tmp_path):
    comp, _ = comparisons
    p = write_csv(comp, tmp_path / "s.csv")
    rows = p.read_text().strip().splitlines()
    assert len(rows) == 1 + 6
    assert rows[0].startswith("subject,controller,completed,status,")


def test_cli_compare_json_shape(tmp_path):
    res = CliRunner().invoke(
        app,
        [
            "compare",
            "gac",
            "gc",
            "--subjects",
            "2",
            "--duration",
            "1.0",
            "--jobs",
            "1",
            "--out",
            str(tmp_path),
            "--json",
        ],
    )
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert set(data) >= {"task", "subjects", "controllers", "completed", "metrics"}
    assert data["controllers"] == ["gac", "gc"] and data["subjects"] == 2
    m = data["metrics"][0]
    assert set(m) >= {"metric", "unit", "means", "t_stat", "dof", "p_value", "effect_size", "result"}
    assert (
        (tmp_path / "subjects.csv").exists()
        and (tmp_path / "boxplots.png").exists()
        and (tmp_path / "paths.png").exists()
    )


def test_cli_compare_usage_errors():
    r = CliRunner().invoke(app, ["compare", "gac"])
    assert r.exit_code == 2
    r = CliRunner().invoke(app, ["compare", "gac", "xyz"])
    assert r.exit_code == 2 and "unknown controller" in r.output


def test_markdown_tables_carry_the_paper_and_escape_pipes():
    from gac_cli.app.compare import PAPER_TABLES, markdown_table, run_comparison

    comp = run_comparison("cutting", "cutting", ["gac", "dc"], subjects=2, duration=0.3, jobs=1)
    md = markdown_table(comp)
    rows = [line for line in md.splitlines() if line.startswith("| mean")]
    assert len(rows) == 2 and all(r.count(" | ") == 8 for r in rows)  # 9 columns: the pipes of ||e_p|| are escaped
    assert "t = -10.63" in md and f"{PAPER_TABLES['cutting']['energy_J'][1]:.2f}" in md
    other = run_comparison("cutting", "cutting", ["gac", "gc"], subjects=2, duration=0.3, jobs=1)
    assert "-10.63" not in markdown_table(other)  # the paper compared GAC with DC here, not with GC
