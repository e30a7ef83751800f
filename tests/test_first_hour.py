"""What a new user meets first (issue 20, item 4): hints that say what to do next."""

from __future__ import annotations

from helpers import ROOT

from gac_cli.app.validate import BOX_REACH_WARN, validate_file


def test_a_missing_q0_points_to_gac_q0(tmp_path):
    text = "\n".join(
        line for line in (ROOT / "task_library" / "cutting.yaml").read_text().split("\n") if "q0_deg" not in line
    )
    path = tmp_path / "no_q0.yaml"
    path.write_text(text)
    (err,) = validate_file(path, None).errors
    assert err.location.field == "robot.q0_deg" and "gac q0" in err.message and err.location.line > 0


def test_a_sigma_box_far_beyond_the_arm_is_a_warning_with_its_share(tmp_path):
    text = (ROOT / "task_library" / "peg_in_hole.yaml").read_text()
    text = text.replace("lower: [-0.10, -0.10, -0.15, 0.0]", "lower: [-5.0, -5.0, -5.0, 0.0]")
    text = text.replace("upper: [0.10, 0.10, 0.03, 1.0]", "upper: [5.0, 5.0, 5.0, 1.0]")
    path = tmp_path / "big_box.yaml"
    path.write_text(text)
    report = validate_file(path, None)
    assert report.valid  # the plan itself is reachable
    (row,) = report.phases
    assert row.box_reachable_fraction < BOX_REACH_WARN
    (w,) = [w for w in report.warnings if "of the sigma box is reachable" in w.message]
    assert w.location.field == "phases[0].sigma.upper"
    plain = validate_file(ROOT / "task_library" / "peg_in_hole.yaml", None)
    assert plain.phases[0].box_reachable_fraction == 1.0 and not plain.warnings


def test_the_exported_readme_names_a_command_that_runs(tmp_path):
    """Its gac simulate line takes the task file's path for a task outside the library, the library name for one
    of the library's; the evaluation bound is stated only where there is an iterative search."""
    from gac_cli.export.generate import generate
    from gac_cli.task import load_task

    own = tmp_path / "my_cut.yaml"
    own.write_text((ROOT / "task_library" / "cutting.yaml").read_text().replace("name: cutting", "name: my_cut", 1))
    readme = generate(load_task(own)).files["README.md"]
    assert f"gac simulate {own} --out run --states-csv" in readme and "MAX_EVALUATIONS` (" in readme
    peg = generate(load_task("peg_in_hole")).files["README.md"]
    assert "gac simulate peg_in_hole --out run" in peg and "no iterative search" in peg
    assert "MAX_EVALUATIONS` (" not in peg


def test_a_field_under_the_wrong_group_is_suggested_by_its_name():
    import pytest

    from gac_cli.app.study import split_target
    from gac_cli.errors import UnknownNameError
    from gac_cli.task import load_task

    with pytest.raises(UnknownNameError, match=r"did you mean 'bounds.rm'\?"):
        split_target("gains.rm", load_task("cutting"))
    with pytest.raises(UnknownNameError, match=r"did you mean 'gains.k'\?"):
        split_target("gain.k", load_task("cutting"))


def test_piped_tables_are_not_cut_at_80_columns():
    """Output to a pipe or a file is 160 columns wide unless $COLUMNS says otherwise (rich's default, 80, cut
    the validate and compare tables' headers: "margin d…")."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "COLUMNS"}
    p = subprocess.run(
        [sys.executable, "-m", "gac_cli", "validate", "cutting"], capture_output=True, text=True, env=env, timeout=300
    )
    assert p.returncode == 0, p.stderr
    assert "margin deg" in p.stdout and "ambig" in p.stdout and "…" not in p.stdout


def test_round_off_and_constant_metrics_are_not_t_tested():
    import numpy as np

    from gac_cli.app.sweep import degenerate

    assert degenerate(np.array([1.2e-16, 1.1e-16, 1.3e-16]), np.array([1.2e-16, 1.0e-16, 1.2e-16]))  # free theta_e
    assert degenerate(np.full(4, 0.5), np.full(4, 0.5))  # T_f at the time limit under both
    assert not degenerate(np.full(4, 0.5), np.full(4, 0.7))  # a constant difference is a (degenerate) result
    assert not degenerate(np.array([1e-3, 2e-3]), np.array([1e-3, 1e-3]))


def test_compare_reports_what_it_did_not_test(tmp_path):
    import json

    from helpers import run_gac

    r = run_gac("compare", "gac", "dc", "--subjects", "2", "--duration", "0.3", "--json", "--out", str(tmp_path))
    assert r.code == 0, r.stderr
    data = json.loads(r.stdout)
    assert "duration_s" in data["untested_metrics"]  # T_f is the 0.3 s limit under both controllers
    assert all(m["metric"] != "duration_s" for m in data["metrics"])
    assert all(m["pair"] == ["gac", "dc"] for m in data["metrics"])
    assert data["other_statuses"] == {"gac": {"time limit": 2}, "dc": {"time limit": 2}}


def test_a_parameter_sweep_prints_the_tests_of_every_cell(tmp_path):
    """Only model-error axes have the paper's claims; a parameter axis used to print an empty table."""
    from helpers import run_gac

    study = tmp_path / "k_sweep.yaml"
    study.write_text(
        "name: k_sweep\ntask: cutting\ncontrollers: [gac, dc]\nsubjects: 2\nseeds: [0]\noperators: [default]\n"
        "duration_s: 0.5\ncombine: one-at-a-time\n"
        "axes:\n  - {name: k, kind: parameter, target: gains.k, values: [0.25, 1.0]}\n"
    )
    r = run_gac("sweep", str(study), "--out", str(tmp_path / "out"), "--jobs", "1")
    assert r.code == 0, r.stderr
    assert "do not apply" in r.stdout and "paired t-tests per cell" in r.stdout
    for label in ("base", "k = 0.25", "k = 1.0"):
        assert label in r.stdout, label
