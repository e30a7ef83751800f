"""What every command shares: the typer app, the consoles, error exits, task loading, JSON output.

Exit codes: 0 success, 1 a task is invalid or a run failed, 2 usage error.
Errors are printed as ``file:line:column: field: message``, never as a
traceback. Command modules import the application layer (:mod:`gac_cli.app`)
inside their functions, so ``gac --help`` starts quickly.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn, get_args

import typer
from rich.console import Console
from rich.markup import escape

from gac_cli.app.output import dump_json
from gac_cli.errors import GacError, TaskFileError, UnknownNameError
from gac_cli.taskfile.library import DEFAULT_TASK
from gac_cli.taskfile.rules import unit_quaternion_problem
from gac_cli.taskfile.schema import MAX_DURATION_S, NearestSpec

app = typer.Typer(
    name="gac",
    help=(
        "Guided physical human-robot interaction with the passive GAC controller.\n\n"
        "Describe a partially known task in YAML (see `gac schema` and docs/task_files.md), "
        "validate it, query its nearest desired pose, simulate a KUKA LWR4+ guided by a "
        "simulated operator, and compare controllers with the paper's statistics."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _piped_width(stream: Any) -> int | None:
    """The console width for output that goes to a file or a pipe: $COLUMNS, else 160 (rich's default of 80
    cut the wider tables, e.g. gac compare with three controllers); None on a terminal (its own width)."""
    try:
        if stream.isatty():
            return None
    except (AttributeError, ValueError):  # a closed or replaced stream: treat it as a pipe
        pass
    columns = os.environ.get("COLUMNS", "")
    return int(columns) if columns.isdigit() and int(columns) > 0 else 160


console = Console(width=_piped_width(sys.stdout))
err_console = Console(stderr=True, width=_piped_width(sys.stderr))

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


def fail(message: str, code: int = EXIT_FAILED) -> NoReturn:
    """Print ``error: message`` on stderr (user text is never read as markup) and exit with ``code``."""
    err_console.print(f"[bold red]error:[/] {escape(message)}", highlight=False, soft_wrap=True)
    raise typer.Exit(code)


def print_json(obj: Any) -> None:
    """The result as JSON on stdout (NaN as null)."""
    print(dump_json(obj))


def load_task_or_exit(task: str) -> Any:
    """The task model of a library name or task file; exit 1 (invalid file) or 2 (no such task) otherwise."""
    from gac_cli.task import load_task
    from gac_cli.taskfile.library import resolve_task

    try:
        return load_task(resolve_task(task))
    except TaskFileError as exc:
        fail("invalid task file:\n" + "\n".join(f"  {p}" for p in exc.problems), EXIT_FAILED)
    except UnknownNameError as exc:
        fail(str(exc), EXIT_USAGE)
    except GacError as exc:
        fail(str(exc), EXIT_USAGE)


ROBOT_HELP = (
    "Run the task on another arm: a name of `gac robots` (lwr4, iiwa14, fr3, ur5e) or a model file (MJCF or "
    "URDF). The task "
    "stays where it is in the world; the arm's q0 is searched to reach its start pose (the task file that runs "
    "is written to OUT/TASK_on_ARM.yaml)."
)
BASE_HELP = "With --robot: where the arm's base stands, x,y,z[,yaw] (m, m, m, deg about z; default the origin)."


def arm_placement_or_exit(
    model: Any, robot: str, base: str | None, *, search_base: bool = False, seed: int = 0
) -> tuple[Any, Any, str]:
    """``(placement, base, how)``: ``model`` put on arm ``robot`` at ``--base`` (with ``search_base`` and no
    ``--base``: the best base of the floor grid, ``gac q0``); exit 2 for a bad --base or arm, 1 when it cannot
    reach the task."""
    from gac_cli.app.arms import on_arm, parse_base, place_arm
    from gac_cli.taskfile.schema import BaseSpec

    try:
        where = parse_base(base)
    except GacError as exc:
        fail(str(exc), EXIT_USAGE)
    try:
        if where is None and search_base:
            found = place_arm(model, robot, seed=seed)
            return found.placement, found.base, f"best of {found.reached} of {found.tried} bases"
        placed = on_arm(model, robot, where, seed=seed)
        return placed, where or BaseSpec(), "the given base" if where is not None else "the origin"
    except TaskFileError as exc:
        fail("--robot: " + "; ".join(p.message for p in exc.problems), EXIT_USAGE)
    except GacError as exc:
        fail(str(exc), EXIT_FAILED)


def task_on_robot_or_exit(task: str, robot: str | None, base: str | None, out_dir: Path) -> str:
    """The task argument to run: ``task`` itself without ``--robot``, else the file of ``task`` on that arm at
    ``--base``, written to ``out_dir`` (exit 2 for a bad --base or arm name, 1 when the arm cannot reach it)."""
    if robot is None:
        if base is not None:
            fail("--base places the arm of --robot: give --robot NAME|FILE too", EXIT_USAGE)
        return task
    from gac_cli.app.arms import write_on_arm

    model = load_task_or_exit(task)
    placement, _, _ = arm_placement_or_exit(model, robot, base)
    name = Path(robot).stem if robot.lower().endswith((".xml", ".mjcf", ".urdf")) else robot
    path = write_on_arm(model, placement, Path(out_dir) / f"{model.name}_on_{name}.yaml")
    err_console.print(
        f"{escape(model.name)} on {escape(name)}: q0 = [{', '.join(f'{v:.2f}' for v in placement.q0_deg)}] deg "
        f"(smallest joint margin {placement.min_margin_deg:.1f} deg along the plans); task file {escape(str(path))}",
        highlight=False,
        soft_wrap=True,
    )
    return str(path)


def check_solver(model: Any, solver: str | None) -> None:
    """Usage error (exit 2) when ``--solver`` cannot serve every phase of ``model`` (``closed`` without a closed form)."""
    if solver is None:
        return
    from gac_cli.nearest.tracker import resolve_solver

    for phase in model.phases:
        try:
            resolve_solver(phase, solver)
        except ValueError as exc:
            fail(f"--solver {solver}: {exc}", EXIT_USAGE)


def faults_or_exit(specs: list[str]) -> Any:
    """The :class:`~gac_cli.sim.faults.Faults` of ``--fault NAME=VALUE`` options; a usage error (exit 2) naming the bad one."""
    from gac_cli.sim.faults import parse_faults

    try:
        return parse_faults(specs)
    except GacError as exc:
        fail(f"--fault: {exc}", EXIT_USAGE)


FAULT_HELP = (
    "A fault of the loop, NAME=VALUE, repeatable (docs/cli.md, 'Faults'): delay=N (cycles beyond what the "
    "controller is told), jitter=N, period=S, payload=KG[@x,y,z], torque-noise=NM, ripple=NM[@RAD], friction=X, "
    "coulomb=NM, torque-filter=HZ (libfranka's low-pass), gravity=X, inertia=X (the controller's model), bias=FX,FY,FZ[,MX,MY,MZ], quantization=RAD, "
    "noise=Q[,QDOT[,W]], stale=P, sensor-delay=N, spike=T[@J[:RAD]], seed=S."
)


def check_name(kind: str, name: str, valid: Any) -> str:
    """``name`` lower-cased if it is one of ``valid``, else a usage error listing them."""
    low = name.lower()
    if low not in valid:
        fail(str(UnknownNameError(kind, name, valid)), EXIT_USAGE)
    return low


def stderr_is_interactive() -> bool:
    """Progress bars go to stderr only when it is a terminal."""
    return err_console.is_terminal


# ------------------------------------------------------------------ option types
#
# Every option is checked when the command line is parsed (typer ``parser=`` /
# ``callback=``, or click's ``min``/``max``): a bad value is a usage error (exit 2)
# that names the option, before any task is loaded or any run starts.

MAX_SUBJECTS = 1000
"""Largest population of ``gac compare --subjects`` (the paper had 17); ``--subject`` of simulate is below it."""

MAX_SEED = 2**63 - 1
"""Largest population seed."""

MAX_JOBS = 256
"""Most worker processes of ``gac compare --jobs``."""

SOLVER_NAMES: tuple[str, ...] = get_args(NearestSpec.model_fields["solver"].annotation)
"""Names of the nearest-pose solvers (the task file's ``nearest.solver``)."""


def finite_number(text: str, option: str) -> float:
    """``text`` as a finite float; BadParameter (exit 2, naming the option) otherwise."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise typer.BadParameter(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise typer.BadParameter(f"{text!r} is not a finite number")
    return value


def parse_duration(text: str | float) -> float:
    """A run's time limit, s: finite, > 0 and at most :data:`~gac_cli.taskfile.schema.MAX_DURATION_S`."""
    value = finite_number(str(text), "--duration")
    if not 0 < value <= MAX_DURATION_S:
        raise typer.BadParameter(f"{value:g} s is not in (0, {MAX_DURATION_S:g}] s (the longest run gac simulates)")
    return value


def parse_solver(text: str) -> str:
    """A nearest-pose solver name (auto, closed, fast, ipopt), lower-cased."""
    low = str(text).lower()
    if low not in SOLVER_NAMES:
        raise typer.BadParameter(str(UnknownNameError("solver", text, SOLVER_NAMES)))
    return low


def parse_controller(text: str) -> str:
    """A controller name (gac, gac-paper, gc, dc), lower-cased."""
    from gac_cli.controllers import CONTROLLERS

    low = str(text).lower()
    if low not in CONTROLLERS:
        raise typer.BadParameter(str(UnknownNameError("controller", text, CONTROLLERS)))
    return low


#: ``--backend``'s help, the same on every command that runs a controller
BACKEND_HELP = (
    "auto | c | python: where the controller runs. auto (the default) is c, the task's exported C library "
    "(compiled once, cached; the same law to 1e-9, docs/export.md), wherever it can run the configuration, "
    "else python, said once with the reason; python is the reference."
)


def parse_backend(text: str) -> str:
    """Where a controller runs: ``auto``, ``c`` (the task's exported library) or ``python``, lower-cased."""
    low = str(text).lower()
    if low not in ("auto", "python", "c"):
        raise typer.BadParameter(str(UnknownNameError("backend", text, ("auto", "c", "python"))))
    return low


def parse_output_dir(text: str | Path) -> Path:
    """An output folder that can be written: created and probed with a temporary file, then left as it was.

    Refuses an empty path, a path through or to a file, a folder that cannot
    be created or written (``/proc/...``, read-only) and a name the system
    cannot hold (too long): all before the run starts, not after it.
    """
    raw = str(text)
    if not raw.strip():
        raise typer.BadParameter("empty path: give the folder to write to")
    path = Path(raw)
    created: list[Path] = []
    try:
        for p in [*reversed(path.parents), path]:
            if not p.exists():
                p.mkdir()
                created.append(p)
            elif not p.is_dir():
                raise typer.BadParameter(f"'{p}' is a file, not a folder")
        fd, probe = tempfile.mkstemp(prefix=".gac-write-test-", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise typer.BadParameter(f"cannot write to '{raw}': {exc.strerror or exc}") from None
    finally:
        for p in reversed(created):
            try:
                p.rmdir()
            except OSError:  # not empty any more (something else wrote there meanwhile): leave it
                pass
    return path


def parse_numbers(text: str, option: str, count: int | None = None) -> list[float]:
    """Finite numbers of a comma- or space-separated option value; ValueError naming the option otherwise.

    An empty field (``1,,2``, a trailing comma) is an error, not skipped.
    """
    fields = [f.strip() for f in text.split(",")] if "," in text else text.split()
    if not fields or any(not f for f in fields):
        raise ValueError(f"{option}: empty field in {text!r}; give numbers separated by spaces or commas")
    out = []
    for f in fields:
        parts = f.split()
        if len(parts) != 1:
            raise ValueError(f"{option}: mixed commas and spaces in {text!r}")
        try:
            v = float(parts[0])
        except ValueError:
            raise ValueError(f"{option} takes numbers, got {parts[0]!r}") from None
        if not math.isfinite(v):
            raise ValueError(f"{option}: {parts[0]!r} is not a finite number")
        out.append(v)
    if count is not None and len(out) != count:
        raise ValueError(f"{option} takes {count} numbers, got {len(out)} in {text!r}")
    return out


def pose_callback(option: str) -> Callable[[Any], Any]:
    """A typer callback checking a 7-number pose option: finite numbers and a unit quaternion (one rule, 1e-3)."""

    def check(value: tuple[float, ...] | None) -> tuple[float, ...] | None:
        if value is None:
            return None
        if not all(math.isfinite(v) for v in value):
            raise typer.BadParameter(f"every number must be finite, got {list(value)}")
        problem = unit_quaternion_problem(value[3:])
        if problem is not None:
            raise typer.BadParameter(f"the quaternion [qw, qx, qy, qz] = {list(value[3:])}: {problem}")
        return value

    check.__name__ = f"check_{option.strip('-')}"
    return check


__all__ = [
    "DEFAULT_TASK",
    "EXIT_FAILED",
    "EXIT_OK",
    "EXIT_USAGE",
    "MAX_JOBS",
    "MAX_SEED",
    "MAX_SUBJECTS",
    "SOLVER_NAMES",
    "app",
    "check_name",
    "check_solver",
    "console",
    "err_console",
    "fail",
    "finite_number",
    "load_task_or_exit",
    "parse_controller",
    "parse_duration",
    "parse_numbers",
    "parse_output_dir",
    "parse_solver",
    "pose_callback",
    "print_json",
    "stderr_is_interactive",
]
