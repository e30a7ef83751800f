"""`gac simulate`, `gac nearest`, `gac tasks`: output shapes, files, exit codes."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from gac_cli.cli import app, join_multi_values

runner = CliRunner()

METRIC_KEYS = {
    "duration_s",
    "mean_position_error_m",
    "mean_angle_error_rad",
    "max_position_error_m",
    "max_angle_error_rad",
    "energy_J",
    "path_length_m",
    "rotation_path_rad",
    "max_psi",
    "min_margin",
    "passivity_residual_J",
    "saturated_steps",
    "model_max_psi",
    "model_mean_position_error_m",
    "model_mean_angle_error_rad",
    "mean_hand_force_N",
    "max_hand_force_N",
}


def test_simulate_json_log_and_plots(tmp_path):
    res = runner.invoke(
        app, ["simulate", "--controller", "gac", "--duration", "1.5", "--out", str(tmp_path), "--plot", "--json"]
    )
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert {"task", "controller", "subject", "seed", "completed", "metrics"} <= set(data)
    assert data["task"] == "cutting" and data["controller"] == "gac"
    assert set(data["metrics"]) == METRIC_KEYS
    assert data["completed"] is False  # 1.5 s is too short for the arc: reported, not hidden
    log = np.load(tmp_path / "run.npz")
    for key in ("t", "q", "qdot", "tau", "x", "sigma", "psi", "wrench_operator", "wrench_env", "phase"):
        assert key in log.files
    assert log["t"].shape == (1500,) and log["q"].shape == (1500, 7) and log["x"].shape == (1500, 7)
    for name in ("path3d.png", "errors.png", "psi.png", "forces.png"):
        assert (tmp_path / name).stat().st_size > 1000
    assert json.loads((tmp_path / "summary.json").read_text())["metrics"] == data["metrics"]


@pytest.mark.parametrize(
    "args, phrase",
    [
        (["simulate", "--controller", "pid"], "unknown controller"),
        (["simulate", "--subject", "-1"], "--subject"),
        (["simulate", "--duration", "0"], "--duration"),
        (["simulate", "nosuchtask"], "unknown task"),
    ],
)
def test_simulate_bad_arguments(args, phrase):
    res = runner.invoke(app, args)
    assert res.exit_code == 2
    assert phrase in res.output
    assert "Traceback" not in res.output


def test_solver_failure_no_longer_stops_the_run(tmp_path, monkeypatch):
    """A nearest-pose failure is a safe-stop cycle of the controller, flagged in the log; the run goes on."""
    from gac_cli.controllers.safety import Flag
    from gac_cli.nearest import tracker as tr

    real = tr.NearestPoseTracker.update
    calls = {"n": 0}

    def failing(self, pose):
        calls["n"] += 1
        sol = real(self, pose)
        return sol._replace(success=False, message="injected failure") if 200 < calls["n"] <= 210 else sol

    monkeypatch.setattr(tr.NearestPoseTracker, "update", failing)
    # the failure is injected into the Python controller's tracker: run that controller, not the C library
    res = runner.invoke(app, ["simulate", "--duration", "2", "--out", str(tmp_path), "--json", "--backend", "python"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert data["status"] == "completed" or data["status"] == "time limit"
    log = np.load(tmp_path / "run.npz")
    flags = log["flags"]
    assert np.count_nonzero(flags & Flag.SOLVER) == 10 and np.flatnonzero(flags & Flag.SOLVER)[0] == 200


def test_simulate_divergence_keeps_log(tmp_path, monkeypatch):
    """A plant that diverges stops the run with exit 1 and 'diverged'; every cycle is logged, the last one too."""
    from gac_cli.errors import NumericalError
    from gac_cli.sim import plant as pl

    real = pl.Plant.step

    def step(self, tau, w=None):
        if self.steps >= 200:
            raise NumericalError("injected divergence")
        return real(self, tau, w)

    monkeypatch.setattr(pl.Plant, "step", step)
    # injected into the Python plant's step: the Python loop (the loop in C: tests/test_fast_loop.py)
    res = runner.invoke(app, ["simulate", "--duration", "2", "--out", str(tmp_path), "--json", "--backend", "python"])
    assert res.exit_code == 1
    data = json.loads(res.stdout)
    assert data["status"].startswith("diverged") and "injected divergence" in data["status"]
    assert np.load(tmp_path / "run.npz")["t"].shape == (201,)


def test_nearest_json_and_multi_value_options():
    assert join_multi_values(["nearest", "--sigma-prev", "0", "-0.5", "1e-3", "--json"]) == [
        "nearest",
        "--sigma-prev",
        "0 -0.5 1e-3",
        "--json",
    ]
    # --pose is a typed 7-number option: negative numbers are values, not options
    res = runner.invoke(app, ["nearest", "cutting", "--pose", *"0 0.5586 0.1131 0 0.887 -0.4617 0".split(), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert set(data) == {"sigma", "psi", "position_error_m", "angle_error_rad", "solver", "iterations"}
    assert data["sigma"][0] == pytest.approx(0.0, abs=1e-3) and data["psi"] < 0.05


def test_nearest_bad_pose_is_usage_error():
    res = runner.invoke(app, ["nearest", "cutting", "--pose", "1", "2", "3", "--json"])
    assert res.exit_code == 2 and "requires 7 arguments" in res.output


def test_tasks_lists_library():
    res = runner.invoke(app, ["tasks", "--json"])
    assert res.exit_code == 0
    names = {t["name"] for t in json.loads(res.stdout)}
    assert {"cutting", "folding"} <= names


def test_simulate_dc_variant(tmp_path):
    """--dc-variant picks DC's law: the summary says which, and the run differs from the reconstruction's."""
    out = {}
    for name in ("reconstruction", "dissipative"):
        res = runner.invoke(
            app,
            [
                "simulate",
                "-c",
                "dc",
                "--dc-variant",
                name,
                "--duration",
                "1.0",
                "--out",
                str(tmp_path / name),
                "--json",
            ],
        )
        assert res.exit_code == 0, res.output
        out[name] = json.loads(res.stdout)
        assert out[name]["dc_variant"] == name and out[name]["controller"] == "dc"
    assert out["reconstruction"]["metrics"] != out["dissipative"]["metrics"]
    gac = runner.invoke(app, ["simulate", "--duration", "0.2", "--out", str(tmp_path / "g"), "--json"])
    assert gac.exit_code == 0 and "dc_variant" not in json.loads(gac.stdout)


def test_simulate_dc_variant_errors(tmp_path):
    bad = runner.invoke(app, ["simulate", "-c", "dc", "--dc-variant", "all", "--out", str(tmp_path)])
    assert bad.exit_code == 2 and "free-along-path" in bad.output and "dissipative" in bad.output
    assert bad.exception is None or isinstance(bad.exception, SystemExit)
    other = runner.invoke(app, ["simulate", "-c", "gac", "--dc-variant", "dissipative", "--out", str(tmp_path)])
    assert other.exit_code == 2 and "--controller dc" in other.output
