"""``gac drive``: a real person guides the simulated arm live, in MuJoCo's viewer; ``--replay`` renders a recording."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.markup import escape
from rich.table import Table

from gac_cli.cli.common import (
    BACKEND_HELP,
    BASE_HELP,
    DEFAULT_TASK,
    EXIT_FAILED,
    EXIT_OK,
    EXIT_USAGE,
    ROBOT_HELP,
    app,
    console,
    err_console,
    fail,
    load_task_or_exit,
    parse_backend,
    parse_controller,
    print_json,
    task_on_robot_or_exit,
)

NO_DISPLAY_HINT = (
    "gac drive opens MuJoCo's viewer and needs a display. On a machine without one, run it inside a virtual "
    "display: xvfb-run -s '-screen 0 1280x800x24' gac drive ... (Debian/Ubuntu: apt-get install xvfb); or let a "
    "simulated person guide the arm instead: gac simulate"
)


@app.command("drive")
def drive_cmd(
    task: str = typer.Argument(DEFAULT_TASK, help="Library task name or task file (default: the cutting experiment)."),
    controller: str = typer.Option(
        "gac",
        "--controller",
        "-c",
        help="gac | gac-paper | gc | dc: the controller to start with.",
        parser=parse_controller,
    ),
    controllers: str = typer.Option(
        "gac,gc,dc", "--controllers", help="What Enter switches through, comma-separated.", metavar="LIST"
    ),
    robot: str | None = typer.Option(None, "--robot", help=ROBOT_HELP, metavar="NAME|FILE"),
    base: str | None = typer.Option(None, "--base", help=BASE_HELP, metavar="X,Y,Z[,YAW]"),
    device: str = typer.Option(
        "mouse", "--device", help="mouse (MuJoCo's Ctrl+drag) | spacemouse (needs the 'drive' extra)."
    ),
    record: Path | None = typer.Option(
        None, "--record", help="Folder for the recorded runs (default gac_out/drive/<time>).", metavar="DIR"
    ),
    no_record: bool = typer.Option(False, "--no-record", help="Record nothing."),
    hand_stiffness: float | None = typer.Option(
        None, "--hand-stiffness", help="The hand's spring, N/m (default subject 0's, ~600).", min=1.0, max=1e5
    ),
    hand_damping: float | None = typer.Option(
        None, "--hand-damping", help="The hand's damping, Ns/m (default subject 0's, ~25).", min=0.0, max=1e4
    ),
    duration: float = typer.Option(
        600.0, "--duration", help="Time limit of one run, s (a session may hold many).", min=1.0, max=3600.0
    ),
    states_csv: bool = typer.Option(True, "--states-csv/--no-states-csv", help="Write states.csv for each run."),
    replay_dir: Path | None = typer.Option(
        None,
        "--replay",
        help="Render a recorded run (or a session's runs side by side) instead; needs --video.",
        metavar="DIR",
    ),
    video: Path | None = typer.Option(None, "--video", help="With --replay: the video to write (.mp4 or .gif)."),
    video_size: str = typer.Option("640x480", "--video-size", help="Video frame size, WIDTHxHEIGHT pixels."),
    as_json: bool = typer.Option(False, "--json", help="Print the session's report as JSON."),
    backend: str = typer.Option("auto", "--backend", help=BACKEND_HELP, parser=parse_backend),
) -> None:
    """Guide the simulated arm yourself: MuJoCo's viewer on the scene of `gac show`, your hand a spring to the tool.

    Ctrl+right drag moves the tool, Ctrl+left drag turns it (or a SpaceMouse);
    Enter switches the controller live, Backspace resets to q0, Space pauses,
    End (or closing the window) ends the session. Every stretch with one
    controller is recorded as an ordinary run (run.npz, metrics.json,
    states.csv) under DIR/NN_CONTROLLER/. Exit 2 without a display.
    """
    from gac_cli.analysis.render import parse_size
    from gac_cli.app.drive import DriveConfig, NoDisplay, default_record_dir, drive, replay
    from gac_cli.app.drive_device import DEVICES
    from gac_cli.controllers import CONTROLLERS
    from gac_cli.errors import GacError

    if replay_dir is not None:
        if video is None:
            fail("--replay renders a recorded run: give --video FILE.mp4 (or .gif)", EXIT_USAGE)
        try:
            size = parse_size(video_size)
            out, rendered = replay(replay_dir, video, size)
        except GacError as exc:
            fail(str(exc), EXIT_USAGE if "extra" in str(exc) or "--video" in str(exc) else EXIT_FAILED)
        if as_json:
            print_json(rendered.as_dict())
        else:
            console.print(f"video: {escape(str(out))} ({rendered.frames} frames)", highlight=False)
        raise typer.Exit(EXIT_OK)
    if video is not None:
        fail("--video renders a recording: use it with --replay DIR", EXIT_USAGE)
    if device.lower() not in DEVICES:
        fail(f"unknown device '{device}': valid are {', '.join(DEVICES)}", EXIT_USAGE)
    names = [c.strip().lower() for c in controllers.split(",") if c.strip()]
    for n in names:
        if n not in CONTROLLERS:
            fail(f"--controllers: unknown controller '{n}': valid are {', '.join(CONTROLLERS)}", EXIT_USAGE)
    from gac_cli.app.drive import display_problem

    problem = display_problem()
    if problem is not None:
        fail(f"{problem}. {NO_DISPLAY_HINT}", EXIT_USAGE)
    folder = None if no_record else (record if record is not None else default_record_dir())
    source = task_on_robot_or_exit(task, robot, base, folder or Path("gac_out") / "drive")
    model = load_task_or_exit(source)
    config = DriveConfig(
        controller=controller,
        controllers=tuple(names),
        device=device.lower(),
        record=folder,
        hand_stiffness=hand_stiffness,
        hand_damping=hand_damping,
        duration_s=duration,
        states_csv=states_csv,
        task_source=str(source),
        backend=backend,
    )
    try:
        report = drive(model, config)
    except NoDisplay as exc:
        fail(f"{exc}. {NO_DISPLAY_HINT}", EXIT_USAGE)
    except GacError as exc:
        fail(str(exc), EXIT_USAGE if "extra" in str(exc) else EXIT_FAILED)
    if as_json:
        print_json(report.as_dict())
        raise typer.Exit(EXIT_OK)
    t = Table(title=escape(f"gac drive: {report.task} ({report.device})"))
    for col in ("run", "controller", "status", "T", "d_p", "max psi*", "passive"):
        t.add_column(col)
    for r in report.runs:
        passive = "no data" if r.passive is None else "ok" if r.passive else "NOT PASSIVE"
        t.add_row(escape(str(r.path)), r.controller, escape(r.status), f"{r.duration_s:.2f} s",
                  f"{r.path_length_m:.3f} m", f"{r.max_psi:.4f}", passive)  # fmt: skip
    console.print(t)
    console.print(
        f"real time {report.realtime_ratio:.3f}x over {report.simulated_s:.1f} s (the physics could run at "
        f"{report.capacity:.2f}x; slowed down by {report.slow_s:.2f} s in all)",
        highlight=False,
    )
    if report.record is not None:
        err_console.print(f"recorded in {escape(str(report.record))}", highlight=False)
    raise typer.Exit(EXIT_OK if report.runs or report.record is None else EXIT_FAILED)
