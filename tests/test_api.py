"""The Python API does what the CLI does (docs/api.md): library names, subject indices, a result's metrics."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import pytest
from helpers import ROOT, run_gac

from gac_cli import load_task, simulate
from gac_cli.errors import GacError, TaskFileError


def _example() -> str:
    """The first Python block of docs/api.md."""
    text = (ROOT / "docs" / "api.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "docs/api.md has no python example"
    return blocks[0]


def test_the_api_example_runs_outside_the_repository_and_agrees_with_the_cli(tmp_path):
    code = _example() + "\nimport json\njson.dump(result.metrics._asdict(), open('metrics.json', 'w'))\n"
    env = dict(os.environ, MPLBACKEND="Agg")
    env.pop("PYTHONPATH", None)  # the installed package, as a user has it
    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stderr
    assert "cutting, gac, subject 3" in p.stdout and "passive" in p.stdout
    assert sorted(f.name for f in (tmp_path / "figures").iterdir()) == [
        "errors.png",
        "forces.png",
        "path3d.png",
        "psi.png",
    ]
    api = json.loads((tmp_path / "metrics.json").read_text())
    r = run_gac("simulate", "cutting", "--subject", "3", "--json", "--out", str(tmp_path / "cli"))
    assert r.code == 0, r.stderr
    cli = json.loads(r.stdout)["metrics"]
    assert set(api) <= set(cli)
    for key, value in api.items():
        assert cli[key] == pytest.approx(value, rel=1e-12, abs=1e-15, nan_ok=True), key


def test_load_task_takes_library_names_and_says_what_exists():
    assert load_task("folding").name == "folding"
    with pytest.raises(GacError, match="not in the library.*cutting"):
        load_task("cuting")
    with pytest.raises(TaskFileError, match="not found"):
        load_task("no/such/task.yaml")


def test_simulate_takes_a_subject_index_and_rejects_anything_else():
    from gac_cli.sim.human import sample_population

    task = load_task("cutting")
    a = simulate(task, "gac", 2, duration=0.2, seed=1)
    b = simulate(task, "gac", sample_population(3, 1)[2], duration=0.2, seed=1)
    assert a.subject == 2 and (a.log.q == b.log.q).all()
    for bad in ("3", 2.0, True):
        with pytest.raises(TypeError, match="SubjectParams.*int index"):
            simulate(task, "gac", bad, duration=0.1)
    with pytest.raises(ValueError, match=">= 0"):
        simulate(task, "gac", -1, duration=0.1)


def test_metrics_from_a_result_or_its_log():
    from gac_cli.analysis.metrics import compute_metrics

    r = simulate(load_task("cutting"), "gac", duration=0.3)
    assert compute_metrics(r.log) == r.metrics == compute_metrics(r)
    assert r.passive is True and "inside the tube" in r.summary()


def test_a_gac_run_that_breaks_the_tube_exits_non_zero(tmp_path):
    """The paper's law with two unmodelled cycles of delay, the default person on folding: the tool leaves the
    tube and the run is not passive (docs/safety.md, section 7). gac simulate says so and exits 1; the summary
    and the log are written all the same."""
    r = run_gac("simulate", "folding", "--controller", "gac-paper", "--fault", "delay=2", "--out", str(tmp_path))
    assert r.code == 1
    assert "left the tube" in r.stderr and "passivity check failed" in r.stderr
    assert (tmp_path / "run.npz").exists() and (tmp_path / "summary.json").exists()
    ok = run_gac("simulate", "cutting", "--duration", "0.5", "--out", str(tmp_path / "ok"))
    assert ok.code == 0 and "promise" not in ok.stderr


def test_compare_counts_the_gac_runs_that_broke_the_tube():
    from gac_cli.app.compare import _broke

    assert _broke({"max_psi": 1.0004, "passivity_residual_J": 0.0})
    assert _broke({"max_psi": 0.5, "passivity_residual_J": 0.02})
    assert _broke({"max_psi": float("nan"), "passivity_residual_J": 0.0})
    assert not _broke({"max_psi": 0.99, "passivity_residual_J": 0.005})
