"""Shared test helpers: library tasks (loaded once), the CLI in a subprocess, poses in a phase's tube.

Imported by the test modules as ``from helpers import ...`` (pytest puts
``tests/`` on sys.path); the fixtures built on these are in ``conftest.py``.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np

from gac_cli import quaternion as qt
from gac_cli.pose import Pose
from gac_cli.task import PhaseModel, TaskModel, load_task
from gac_cli.task.plan import phase_anchors
from gac_cli.taskfile.library import library_dir, resolve_task

ROOT = Path(__file__).resolve().parents[1]
TASK_FILES = sorted(library_dir().glob("*.yaml"))

#: an arbitrary, generic start pose for chaining phase anchors in tests (not the tasks' own x0)
START_ANCHOR = np.concatenate(([0.0, 0.6, 0.1], qt.qnormalize([0.3, 0.8, -0.4, 0.2])))

_TASKS: dict[str, TaskModel] = {}


def library_task(name_or_path: str | Path) -> TaskModel:
    """A library task (by name) or task file, built once per test session."""
    path = resolve_task(str(name_or_path))
    key = str(Path(path).resolve())
    if key not in _TASKS:
        _TASKS[key] = load_task(path)
    return _TASKS[key]


def anchors(task: TaskModel, sigmas: list[np.ndarray] | None = None) -> list[np.ndarray]:
    """Every phase's anchor, chained from :data:`START_ANCHOR` (:func:`gac_cli.task.plan.phase_anchors`)."""
    return phase_anchors(task, START_ANCHOR, sigmas)


class CliRun(NamedTuple):
    """Outcome of one ``gac`` command in a fresh interpreter."""

    returncode: int
    stdout: str
    stderr: str

    @property
    def code(self) -> int:
        return self.returncode


def run_gac(*args: str, timeout: float = 300, env: dict[str, str] | None = None) -> CliRun:
    """Run ``python -m gac_cli ARGS`` from the repository root (wide, colourless output)."""
    full = dict(os.environ, COLUMNS="200", NO_COLOR="1", **(env or {}))
    p = subprocess.run(
        [sys.executable, "-m", "gac_cli", *args], capture_output=True, text=True, timeout=timeout, env=full, cwd=ROOT
    )
    return CliRun(p.returncode, p.stdout, p.stderr)


def random_unit(rng: np.random.Generator, n: int = 3) -> np.ndarray:
    """A uniformly random unit n-vector."""
    v = rng.normal(size=n)
    return v / np.linalg.norm(v)


def rodrigues(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix about ``axis`` by ``angle`` (Rodrigues' formula)."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx


def tube_pose(
    phase: PhaseModel,
    sigma: np.ndarray,
    anchor: np.ndarray,
    psi: float,
    rng: np.random.Generator,
    flip: bool | None = None,
) -> Pose:
    """A pose with psi(x, sigma) = ``psi`` (6) about xd(sigma).

    A random share of psi goes to position (|p - pd| = rm sqrt(share psi)),
    the rest to orientation (a rotation by theta about a random axis with
    ``(1 - cos(theta/2)) / mo`` = its share). ``flip`` (random when None)
    negates the quaternion: the same rotation, the other sign.
    """
    d = phase.desired(sigma, anchor)
    qd = d.Q / np.linalg.norm(d.Q)
    share = float(rng.uniform())
    a, b = psi * share, psi * (1.0 - share)
    p = d.p + phase.rm * math.sqrt(a) * random_unit(rng)
    c = max(-1.0, 1.0 - b * phase.mo)
    theta = 2.0 * math.acos(c)
    q = qt.qmul(qt.from_axis_angle(random_unit(rng), theta), qd)
    if flip is None:
        flip = bool(rng.uniform() < 0.5)
    return Pose(p, -q if flip else q)


def two_phase_cut(tmp_path: Path, threshold: float, end: float = 0.2, name: str = "two_phase") -> Path:
    """The library's cutting arc split in two phases: ``approach`` (s in [0, 0.125], switching as soon as s is
    above ``threshold``) and ``insert`` (s in [0.125, ``end``]) written from the task's constants for the first
    phase's goal, not from ``anchor_p``: it starts on its task only if the switch fires at s = 0.125."""
    text = (ROOT / "task_library" / "cutting.yaml").read_text()
    head, rest = text.split("phases:\n")
    body, sim = rest.split("simulation:\n")
    first = body.replace("  - name: cut", "  - name: approach").replace(
        "    operator: {goal: [0.125]}",
        f"    operator: {{goal: [0.125]}}\n    switch: {{when: sigma, name: s, above: {threshold}}}",
    )
    second = (
        body.replace("  - name: cut", "  - name: insert")
        .replace("lower: [0.0]", "lower: [0.125]")
        .replace("upper: [0.125]", f"upper: [{end}]")
        .replace("initial: [0.0]", "initial: [0.125]")
        .replace("operator: {goal: [0.125]}", f"operator: {{goal: [{end}]}}")
    )
    path = tmp_path / f"{name}.yaml"
    path.write_text(
        head.replace("name: cutting", f"name: {name}") + "phases:\n" + first + second + "simulation:\n" + sim
    )
    return path
