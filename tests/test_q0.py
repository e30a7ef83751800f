"""`gac q0`: a start configuration that validates, for the library tasks and for a new task file.

The check of a suggestion is independent of the search: the line it prints
is pasted into the task file and ``gac validate`` (its own IK along the
plans) must accept the file, with the start on the task and the joint
margin the search claimed.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from helpers import ROOT, run_gac
from typer.testing import CliRunner

from gac_cli import quaternion as qt
from gac_cli.app.q0 import suggest_q0
from gac_cli.app.validate import validate_file
from gac_cli.cli import app
from gac_cli.pose import Pose
from gac_cli.robot.model import RobotModel
from gac_cli.robot.start import PathSegment, find_start, follow_path

LIBRARY = sorted((ROOT / "task_library").glob("*.yaml"))
Q0_LINE = re.compile(r"^(\s*)q0_deg:.*$", re.M)


def paste(text: str, line: str) -> str:
    """The task text with its q0_deg line replaced by ``line`` (or added under ``robot:``)."""
    if Q0_LINE.search(text):
        return Q0_LINE.sub(lambda m: m.group(1) + line, text, count=1)
    return text.replace("robot:\n", "robot:\n  " + line + "\n", 1)


def check_suggestion(path: Path, tmp_path: Path) -> tuple[float, float]:
    """Paste the suggestion into a copy of ``path``; the copy must validate. Returns (claimed, validated) margin, deg."""
    s = suggest_q0(str(path), n_random=16)
    assert s.reachable, s.notes
    copy = tmp_path / path.name
    copy.write_text(paste(path.read_text(encoding="utf-8"), s.line), encoding="utf-8")
    report = validate_file(copy)
    assert report.valid, [str(e) for e in report.errors]
    assert report.phases[0].psi0 < 1e-4  # the start is on the task (Section IV: x0 = xd(sigma0))
    validated = min(p.min_joint_margin_deg for p in report.phases)
    return s.min_margin_deg, validated


@pytest.mark.parametrize("path", LIBRARY, ids=[p.stem for p in LIBRARY])
def test_suggestion_for_every_library_task_validates(tmp_path: Path, path: Path) -> None:
    claimed, validated = check_suggestion(path, tmp_path)
    assert validated == pytest.approx(claimed, abs=0.05)


def test_the_search_never_loses_margin_against_the_file(tmp_path: Path) -> None:
    """The file's q0 is a seed: the suggestion keeps at least its margin (folding: 8.4 deg, the search finds more)."""
    s = suggest_q0("folding", n_random=16)
    assert s.file_margin_deg is not None and s.file_margin_deg == pytest.approx(8.4, abs=0.1)
    assert s.min_margin_deg >= s.file_margin_deg
    assert s.min_margin_deg > 15.0


NEW_TASK = """\
# A task written for this test: draw a 15 cm line across a plate tilted by 25 deg, the pen along the plate's normal.
name: tilted_line
description: A straight line on a tilted plate; no q0 yet.
robot:
  tool: {{translation: [0.0, 0.0, 0.12]}}
constants:
  p0: {p0}
  Q0: {q0}
  d: [0.15, 0.0, 0.0]
phases:
  - name: draw
    sigma: {{names: [s], lower: [0.0], upper: [1.0], initial: [0.0]}}
    position: {{expression: "p0 + s*d"}}
    orientation: {{fixed: {{quaternion: Q0}}}}
    bounds: {{rm: 0.005, theta_m_deg: 3.0}}
    gains: {{k: 0.5, D: 1.1, alpha: 0.2}}
    operator: {{goal: [1.0]}}
"""


def new_task_text() -> str:
    q = qt.qmul(qt.from_axis_angle(np.array([1.0, 0.0, 0.0]), math.radians(25.0)), np.array([0.0, 1.0, 0.0, 0.0]))
    return NEW_TASK.format(p0=[0.0, 0.6, 0.3], q0=[round(float(v), 6) for v in q])


def test_a_new_task_file_gets_a_q0_that_validates(tmp_path: Path) -> None:
    """The must-show case: a file written from the docs, without q0, is invalid; with the printed line it validates."""
    path = tmp_path / "tilted_line.yaml"
    path.write_text(new_task_text(), encoding="utf-8")
    assert not validate_file(path).valid  # q0_deg is required
    p = run_gac("q0", str(path), "--json", "--starts", "16", timeout=120)
    assert p.code == 0, p.stderr
    data = json.loads(p.stdout)
    assert data["file_q0_deg"] is None and data["line"].startswith("q0_deg: [")
    assert data["start_error_m"] < 1e-5
    path.write_text(paste(path.read_text(encoding="utf-8"), data["line"]), encoding="utf-8")
    report = validate_file(path)
    assert report.valid, [str(e) for e in report.errors]
    assert report.phases[0].reachable and report.phases[0].psi0 < 1e-4
    assert report.phases[0].min_joint_margin_deg == pytest.approx(data["min_joint_margin_deg"], abs=0.05)


def test_the_printed_line_is_the_only_stdout() -> None:
    res = CliRunner().invoke(app, ["q0", "milling", "--starts", "4"])
    assert res.exit_code == 0, res.output
    (line,) = res.stdout.strip().splitlines()
    values = json.loads(line.split(":", 1)[1])
    assert len(values) == 7 and all(isinstance(v, (int, float)) for v in values)


def test_an_unreachable_task_exits_1(tmp_path: Path) -> None:
    path = tmp_path / "far.yaml"
    path.write_text(new_task_text().replace("p0: [0.0, 0.6, 0.3]", "p0: [1.5, 0.6, 0.3]"), encoding="utf-8")
    res = CliRunner().invoke(app, ["q0", str(path), "--starts", "4"])
    assert res.exit_code == 1 and "no configuration" in res.output


def test_follow_path_margin_is_the_smallest_joint_margin_met() -> None:
    """follow_path's margin against a direct computation: IK at each pose, the smallest distance to a limit."""
    robot = RobotModel.load("lwr4", Pose(np.array([0.0, 0.0, 0.1265]), np.array([1.0, 0.0, 0.0, 0.0])))
    q0 = np.radians([90, -45, 0, 90, 0, -45, -35])
    x0 = robot.fk(q0)
    targets = [Pose(x0.p + np.array([0.02 * k, 0.0, 0.0]), x0.Q) for k in range(5)]
    res = follow_path(robot, q0, [PathSegment(targets)])
    assert res.reachable
    qs, q = [q0], q0
    from gac_cli.robot.ik import solve_ik

    for t in targets:
        q = solve_ik(robot, t, q).q
        qs.append(q)
    direct = min(float(np.min(np.minimum(q - robot.q_lower, robot.q_upper - q))) for q in qs)
    assert res.min_margin_rad == pytest.approx(direct, abs=1e-12)
    assert np.linalg.norm(robot.fk(res.q_end).p - targets[-1].p) < 1e-5


def test_find_start_reaches_the_start_pose() -> None:
    robot = RobotModel.load("lwr4", Pose(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])))
    x0 = robot.fk(np.radians([10, 30, -20, 70, 15, -40, 5]))
    found = find_start(robot, x0, [PathSegment([x0])], n_random=8, seed=3)
    assert found.reachable and found.candidates >= 1
    fk = robot.fk(found.q)
    assert np.linalg.norm(fk.p - x0.p) < 1e-5 and qt.angle_between(fk.Q, x0.Q) < 1e-4
    assert found.min_margin_rad == pytest.approx(float(np.min(robot.joint_margin(found.q))), abs=1e-12)


def test_a_tie_in_margin_is_broken_by_coverage() -> None:
    """Among starts within tie_rad of the best margin, the one that covers most of the task wins; a coverage that
    is the same everywhere changes nothing, and a start outside the tie is never taken for its coverage."""
    robot = RobotModel.load("lwr4", Pose(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])))
    x0 = robot.fk(np.radians([10, 30, -20, 70, 15, -40, 5]))
    segs = [PathSegment([x0])]
    plain = find_start(robot, x0, segs, n_random=12, seed=3)
    same = find_start(robot, x0, segs, n_random=12, seed=3, coverage=lambda q: 0.5)
    assert np.array_equal(plain.q, same.q)
    # penalise the plain winner: another start within a generous tie is taken, and its margin is within the tie
    other = find_start(
        robot, x0, segs, n_random=12, seed=3, tie_rad=math.radians(90.0),
        coverage=lambda q: 0.0 if np.allclose(q, plain.q) else 1.0,
    )  # fmt: skip
    assert not np.allclose(other.q, plain.q)
    assert other.min_margin_rad >= plain.min_margin_rad - math.radians(90.0)
    # with no tie at all, coverage cannot move the choice
    none = find_start(
        robot, x0, segs, n_random=12, seed=3, tie_rad=0.0, coverage=lambda q: 0.0 if np.allclose(q, plain.q) else 1.0
    )
    assert np.array_equal(none.q, plain.q)
