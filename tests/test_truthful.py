"""Truthful reports: an undefined storage is never "passive", and simulate agrees with validate on the start.

* a cycle where the paper's potential is undefined (psi* >= 1) makes the run
  not passive, with the count of such cycles, whatever the other cycles say;
* a task whose start ``gac validate`` rejects (outside the tube) is refused
  by ``gac simulate`` (exit 1, the same reason), or run only when asked and
  then flagged, still exit 1.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from helpers import ROOT, run_gac

from gac_cli.analysis.metrics import compute_metrics, compute_safety, is_passive, passivity_residual
from gac_cli.app.stress import start_pose, worst_directions
from gac_cli.robot.model import RobotModel
from gac_cli.sim.run import simulate, start_psi


class Off:
    progress = 0.0

    def start_segment(self, *args, **kwargs):
        pass

    def wrench(self, t, tool, velocity):
        return np.zeros(6)


def test_undefined_storage_makes_a_run_not_passive(cutting):
    """The paper's law started outside the tube: its storage is undefined there; the verdict is False, not None."""
    robot = RobotModel.load("lwr4", cutting.tool)
    q_init = np.radians(cutting.spec.robot.q0_deg)
    q0 = start_pose(cutting, robot, q_init, worst_directions(cutting, robot, q_init), 1.5)
    res = simulate(cutting, "gac-paper", operator=Off(), duration=0.3, q0=q0)
    s = compute_safety(res)
    assert s.storage_undefined_cycles > 0 and math.isnan(res.log.storage[0])
    assert is_passive(compute_metrics(res), s.storage_undefined_cycles) is False
    assert res.start_psi == pytest.approx(1.5, rel=1e-3)
    # the residual over the defined cycles is still a number (from the first defined one), but does not decide
    assert math.isnan(passivity_residual(res.log)) or passivity_residual(res.log) >= 0.0


def test_a_passive_run_with_every_storage_defined_is_passive(cutting):
    res = simulate(cutting, "gac", operator=Off(), duration=0.2)
    s = compute_safety(res)
    assert s.storage_undefined_cycles == 0 and is_passive(compute_metrics(res), 0) is True


def _outside_task(tmp_path: Path) -> Path:
    text = (ROOT / "task_library" / "cutting.yaml").read_text(encoding="utf-8")
    text = text.replace("q0_deg: [90, -45, 0, 90, 0, -45, -35]", "q0_deg: [92, -45, 0, 90, 0, -45, -35]")
    path = tmp_path / "outside.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def test_simulate_refuses_the_start_validate_rejects(tmp_path):
    path = _outside_task(tmp_path)
    v = run_gac("validate", str(path), "--json")
    assert v.code == 1
    assert "outside the tube" in v.stdout and "q0_deg" in v.stdout, v.stdout
    s = run_gac("simulate", str(path), "--duration", "0.2", "--out", str(tmp_path / "run"))
    assert s.code == 1 and "outside the tube" in s.stderr and "gac validate" in s.stderr
    assert not (tmp_path / "run" / "summary.json").exists()  # refused before anything was written
    flagged = run_gac(
        "simulate", str(path), "--duration", "0.2", "--allow-outside-start", "--json", "--out", str(tmp_path / "f")
    )
    assert flagged.code == 1
    summary = json.loads(flagged.stdout)
    assert summary["start_outside"] is True and summary["start_psi"] >= 1.0


@pytest.mark.parametrize("name", ["cutting", "folding", "peg_in_hole"])
def test_start_psi_is_validates_number(name, tmp_path):
    from gac_cli.app.validate import validate_argument
    from gac_cli.task import load_task
    from gac_cli.taskfile.library import resolve_task

    assert start_psi(load_task(resolve_task(name))) == pytest.approx(
        validate_argument(name).phases[0].psi0, rel=1e-12, abs=1e-15
    )
    path = _outside_task(tmp_path)
    assert start_psi(load_task(path)) == pytest.approx(validate_argument(str(path)).phases[0].psi0, rel=1e-12)
