"""gac validate checks the next phase where the switch can really fire (issue 20, item 1).

A two-phase cut whose second phase is written from constants for the first phase's goal (s = 0.125), switching
as soon as s is above 0.10: the run switches 31 mm short of that pose and starts the second phase outside its tube.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import ROOT, run_gac, two_phase_cut

from gac_cli.app.validate import switch_sigmas, validate_file
from gac_cli.task import load_task


def _two_phase(tmp_path, threshold: float):
    return two_phase_cut(tmp_path, threshold)


def test_switch_sigmas_are_past_the_threshold_within_a_window(tmp_path):
    ph = load_task(_two_phase(tmp_path, 0.10)).phases[0]
    s = switch_sigmas(ph)[:, 0]
    assert s[0] == pytest.approx(0.10) and np.all(s >= 0.10 - 1e-12) and np.all(s <= 0.10 + ph.alpha[0] + 1e-12)


def test_validate_reports_the_next_phase_outside_where_the_switch_fires(tmp_path):
    path = _two_phase(tmp_path, 0.10)
    report = validate_file(path, None)
    assert not report.valid
    (err,) = [e for e in report.errors if "starts outside its tube" in e.message]
    line = path.read_text().split("\n").index("      initial: [0.125]") + 1
    assert err.location.line == line and "s = 0.1" in err.message and "anchor_p" in err.message
    r = run_gac("validate", str(path), "--json")
    assert r.code == 1 and "starts outside its tube" in json.loads(r.stdout)["tasks"][0]["errors"][0]["message"]
    assert validate_file(_two_phase(tmp_path, 0.1249), None).valid  # switching at the pose it was written for


def test_the_run_that_validate_rejects_leaves_the_tube_and_exits_non_zero(tmp_path):
    r = run_gac("simulate", str(_two_phase(tmp_path, 0.10)), "--out", str(tmp_path / "out"), "--json")
    assert r.code == 1 and "left the tube" in r.stderr
    assert json.loads(r.stdout)["metrics"]["max_psi"] > 1.0


def test_a_contact_switch_is_checked_where_the_tool_can_press_the_object(tmp_path):
    """Folding with its fold written from a constant point instead of anchor_p: wherever the PCB presses the case
    wall with the switch's 1 N along the plan, the fold starts far outside its tube. The library's own folding
    (written from the anchor) starts on its task wherever that is."""
    text = (ROOT / "task_library" / "folding.yaml").read_text()
    path = tmp_path / "fold_const.yaml"
    path.write_text(text.replace("start: anchor_p", "start: [0.05, 0.55, 0.05]"))
    report = validate_file(path, None)
    (err,) = [e for e in report.errors if "when the switch of phase 'contact' fires" in e.message]
    assert "presses 'case_wall' with 1 N" in err.message and err.location.field == "phases[1].sigma.initial"
    assert validate_file(ROOT / "task_library" / "folding.yaml", None).valid
