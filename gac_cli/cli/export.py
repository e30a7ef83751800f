"""``gac export``: the controller of a task as a self-contained C99 library for a real robot's 1 kHz loop."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.markup import escape
from rich.table import Table

from gac_cli.cli.common import (
    BASE_HELP,
    DEFAULT_TASK,
    EXIT_USAGE,
    ROBOT_HELP,
    app,
    check_solver,
    console,
    fail,
    load_task_or_exit,
    parse_output_dir,
    parse_solver,
    print_json,
    task_on_robot_or_exit,
)

TARGET_HELP = (
    "Also write the main/plugin for an interface: fri-lwr (LWR4+, KRC FRI), libfranka (FR3), "
    "fri-iiwa (iiwa, Sunrise FRI; needs --with-kinematics), ros2-control (a ros2_control controller "
    "plugin for the task's arm; needs --with-kinematics) (docs/export.md)."
)


@app.command("export")
def export_cmd(
    task: str = typer.Argument(DEFAULT_TASK, help="Library task name or task file (default: the cutting experiment)."),
    out: Path = typer.Option(
        ...,
        "--out",
        help="Folder for NAME.h, NAME.c, example.c, CMakeLists.txt, Makefile and README.md (checked writable first).",
        parser=parse_output_dir,
        metavar="DIR",
    ),
    name: str | None = typer.Option(
        None, "--name", help="C prefix of the library's symbols and files (default: the task's name)."
    ),
    with_kinematics: bool = typer.Option(
        False,
        "--with-kinematics",
        help="Add NAME_step_q: the robot's FK, Jacobian, M(q) and g(q) from its model file, so q, qdot suffice.",
    ),
    solver: str | None = typer.Option(
        None,
        "--solver",
        help="Nearest-pose solver: auto | closed | fast (default: the task's).",
        parser=parse_solver,
        metavar="NAME",
    ),
    target: str | None = typer.Option(None, "--target", help=TARGET_HELP, metavar="INTERFACE"),
    robot: str | None = typer.Option(None, "--robot", help=ROBOT_HELP, metavar="NAME|FILE"),
    base: str | None = typer.Option(None, "--base", help=BASE_HELP, metavar="X,Y,Z[,YAW]"),
    as_json: bool = typer.Option(False, "--json", help="Print what was written as JSON."),
) -> None:
    """Write the task's controller (GAC with its safety layer, the paper's law, GC and DC) as a C99 library.

    All phases are included and their switches are evaluated inside; the code
    is the one `gac simulate --backend c` runs. Build it with CMake or make
    (README.md in DIR). With --target, DIR also gets a complete main for that
    interface (frames, signs, filter and delay settings, start-up, state checks,
    a clean stop, a log); --robot exports the task on another arm (its limits,
    with --with-kinematics its chain).
    """
    from gac_cli.app.export import export_task
    from gac_cli.errors import GacError

    if target is not None:
        from gac_cli.export.glue import TARGETS

        if target not in TARGETS:
            fail(f"unknown --target '{target}': valid targets are {', '.join(TARGETS)}", EXIT_USAGE)
    out.mkdir(parents=True, exist_ok=True)
    model = load_task_or_exit(task_on_robot_or_exit(task, robot, base, out))
    check_solver(model, solver)
    try:
        report = export_task(model, out, name=name, with_kinematics=with_kinematics, solver=solver, target=target)
    except GacError as exc:
        fail(str(exc), EXIT_USAGE)
    except ValueError as exc:  # an unusable solver for a phase
        fail(str(exc), EXIT_USAGE)
    data = report.as_dict()
    if as_json:
        print_json(data)
        return
    src = report.sources
    t = Table(title=escape(f"{src.task}: C99 library '{src.name}' in {report.folder}"))
    t.add_column("phase")
    t.add_column("m", justify="right")
    t.add_column("solver")
    t.add_column("switch")
    for ph in src.phases:
        t.add_row(escape(ph.name), str(ph.m), ph.solver, escape(ph.switch or "-"))
    console.print(t)
    console.print(
        escape(
            f"arm: {src.arm}; kinematics: {'yes' if src.with_kinematics else 'no'}; at most {src.max_evaluations} evaluations of the "
            f"task function per step ({src.max_iterations} Newton iterations)"
        ),
        highlight=False,
    )
    for note in src.notes:
        console.print(escape(f"note: {note}"), highlight=False)
    for p in report.files:
        console.print(escape(f"wrote {p}"), highlight=False)
