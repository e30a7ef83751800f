"""``gac simulate``: one guided run at 1 kHz, its metrics and passivity check."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from gac_cli.cli.common import (
    BACKEND_HELP,
    BASE_HELP,
    DEFAULT_TASK,
    EXIT_FAILED,
    EXIT_OK,
    EXIT_USAGE,
    FAULT_HELP,
    MAX_SEED,
    MAX_SUBJECTS,
    ROBOT_HELP,
    app,
    check_name,
    check_solver,
    console,
    err_console,
    fail,
    faults_or_exit,
    load_task_or_exit,
    parse_backend,
    parse_controller,
    parse_duration,
    parse_output_dir,
    parse_solver,
    print_json,
    stderr_is_interactive,
    task_on_robot_or_exit,
)


@app.command("simulate")
def simulate_cmd(
    task: str = typer.Argument(DEFAULT_TASK, help="Library task name or task file (default: the cutting experiment)."),
    controller: str = typer.Option("gac", "--controller", "-c", help="gac | gc | dc.", parser=parse_controller),
    subject: int = typer.Option(
        0,
        "--subject",
        help="Subject index in the default population (0-based, below 1000).",
        min=0,
        max=MAX_SUBJECTS - 1,
    ),
    seed: int = typer.Option(
        0, "--seed", help="Population seed (>= 0): subject parameters and random streams.", min=0, max=MAX_SEED
    ),
    duration: float | None = typer.Option(
        None,
        "--duration",
        help="Time limit, s, at most 600 (default: the task's simulation.duration_s).",
        parser=parse_duration,
        metavar="SECONDS",
    ),
    out: Path = typer.Option(
        Path("gac_out"),
        "--out",
        help="Folder for the log (run.npz), summary.json and plots (checked writable first).",
        parser=parse_output_dir,
        metavar="DIR",
    ),
    plot: bool = typer.Option(False, "--plot", help="Write PNG figures (path, errors, psi, forces)."),
    solver: str | None = typer.Option(
        None,
        "--solver",
        help="Nearest-pose solver: auto | closed | fast | ipopt (default: the task's).",
        parser=parse_solver,
        metavar="NAME",
    ),
    operator: str = typer.Option(
        "corrective",
        "--operator",
        help="Simulated person's model: corrective (default) | compliant (docs/operator.md).",
    ),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
    video: Path | None = typer.Option(
        None, "--video", help="Render the run to FILE.mp4 or FILE.gif (30 fps; needs the 'video' extra)."
    ),
    video_size: str = typer.Option("640x480", "--video-size", help="Video frame size, WIDTHxHEIGHT pixels."),
    backend: str = typer.Option(
        "auto",
        "--backend",
        help=BACKEND_HELP,
        parser=parse_backend,
    ),
    states_csv: bool = typer.Option(
        False, "--states-csv", help="Also write OUT/states.csv: what the controller read and commanded each cycle."
    ),
    fault: list[str] = typer.Option([], "--fault", help=FAULT_HELP, metavar="NAME=VALUE"),
    allow_outside_start: bool = typer.Option(
        False,
        "--allow-outside-start",
        help="Run even when the start pose is outside the tube (gac validate rejects such a task); the run is flagged.",
    ),
    dc_variant: str = typer.Option(
        "reconstruction",
        "--dc-variant",
        help="DC's law, with --controller dc (docs/dc_baseline.md, Variants): reconstruction (default) | "
        "free-along-path | dissipative.",
        metavar="NAME",
    ),
    robot: str | None = typer.Option(None, "--robot", help=ROBOT_HELP, metavar="NAME|FILE"),
    base: str | None = typer.Option(None, "--base", help=BASE_HELP, metavar="X,Y,Z[,YAW]"),
    delay: int | None = typer.Option(
        None,
        "--delay",
        min=0,
        max=64,
        help="Actuation delay the controller is told, cycles (default: the arm's interface's, LWR4+ FRI: 1); the "
        "plant delays as much plus --fault delay=N (N < 0: less, e.g. --delay 3 --fault delay=-2 for the libfranka "
        "glue's loop).",
    ),
) -> None:
    """Simulate a simulated operator guiding the arm (the LWR4+, or --robot) along a task, at the arm's period.

    Writes OUT/run.npz (t, q, qdot, tau, x, v, sigma, psi, errors, wrenches, phase,
    storage) and OUT/summary.json (and OUT/states.csv with --states-csv), prints
    the metrics and the passivity check.
    Exit code 1 when the run diverged (the plant's state is no longer finite;
    psi* >= 1 and solver failures do not stop a run; the log up to that point
    is still written), or when the start pose is outside the tube: the run is
    refused, as gac validate rejects such a task (--allow-outside-start runs it,
    flagged, and still exits 1). A GAC run (gac, gac-paper) that leaves the
    tube or fails the passivity check ends with a warning and exit code 1:
    GAC promises both.
    """
    from gac_cli.app.single_run import run_single
    from gac_cli.controllers import CONTROLLERS
    from gac_cli.controllers.dissipative import DC_VARIANTS, DEFAULT_DC_VARIANT
    from gac_cli.errors import GacError
    from gac_cli.sim.human import OPERATORS, sample_population

    name = check_name("controller", controller, CONTROLLERS)
    person = check_name("operator model", operator, OPERATORS)
    variant = check_name("DC variant", dc_variant, DC_VARIANTS)
    if variant != DEFAULT_DC_VARIANT and name != "dc":
        fail(f"--dc-variant {variant} chooses DC's law: use it with --controller dc", EXIT_USAGE)
    vsize = _video_size_or_exit(video, video_size)  # before the run: a missing extra fails at once
    faults = faults_or_exit(fault)
    model = load_task_or_exit(task_on_robot_or_exit(task, robot, base, out))
    check_solver(model, solver)
    from gac_cli.sim.run import start_psi

    psi0 = start_psi(model)
    if not psi0 < 1.0 and not allow_outside_start:
        fail(
            f"{model.name}: the start is outside the tube, psi(FK(q0), sigma0) = {psi0:.4g} >= 1, so gac validate "
            "rejects this task (`gac q0` finds a q0 that starts on the task); --allow-outside-start runs it anyway, "
            "flagged: the tube and the passivity claims do not apply to such a run",
            EXIT_FAILED,
        )
    subj = sample_population(subject + 1, seed)[subject]
    limit = duration if duration is not None else model.spec.simulation.duration_s
    vid: dict[str, Any] = {"video": video, "video_size": vsize}
    try:
        if as_json or not stderr_is_interactive():
            report = run_single(
                model,
                name,
                subj,
                seed=seed,
                duration=duration,
                solver=solver,
                out=out,
                plot=plot,
                operator=person,
                backend=backend,
                states_csv=states_csv,
                faults=faults,
                dc_variant=variant,
                delay_cycles=delay,
                **vid,
            )
        else:
            with Progress(
                TextColumn("simulating {task.description}"),
                BarColumn(),
                TextColumn("{task.completed:.1f}/{task.total:.0f} s"),
                TimeElapsedColumn(),
                console=err_console,
                transient=True,
            ) as prog:
                tid = prog.add_task(escape(f"{model.name} / {name}"), total=limit)
                report = run_single(
                    model, name, subj, seed=seed, duration=duration, solver=solver, out=out, plot=plot,
                    progress=lambda t: prog.update(tid, completed=t), operator=person, backend=backend,
                    states_csv=states_csv, faults=faults, dc_variant=variant, delay_cycles=delay, **vid,
                )  # fmt: skip
    except ValueError as exc:  # an unknown or unusable solver
        fail(str(exc), EXIT_USAGE)
    except GacError as exc:  # --backend c without a working C compiler
        fail(str(exc), EXIT_FAILED)
    if as_json:
        print_json(report.summary)
    else:
        print_summary(report.summary)
    if report.summary.get("start_outside"):
        err_console.print(
            f"[bold yellow]warning:[/] the start was outside the tube (psi* = {psi0:.4g}): the run is not a test "
            "of the tube or of passivity",
            highlight=False,
        )
    broke = _broke_the_promise(name, report.summary)
    if broke:
        err_console.print(f"[bold yellow]warning:[/] {escape(broke)}", highlight=False)
    failed = report.diverged or report.summary.get("start_outside") or broke
    raise typer.Exit(EXIT_FAILED if failed else EXIT_OK)


def _broke_the_promise(controller: str, summary: dict[str, Any]) -> str:
    """What a GAC run (``gac``, ``gac-paper``) broke of what GAC promises, or "": the tube (psi* < 1 at every
    cycle) and passivity. The run then exits 1 (docs/cli.md). GC and DC promise neither."""
    if not controller.startswith("gac"):
        return ""
    max_psi = summary["metrics"].get("max_psi", float("nan"))
    broken = []
    if not max_psi < 1.0:
        broken.append(f"the tool left the tube (max psi* = {max_psi:.4g} >= 1)")
    if summary.get("passive") is False:
        broken.append(f"the passivity check failed (residual {summary['metrics'].get('passivity_residual_J'):.3g} J)")
    return "; ".join(broken) + (": the run does not keep GAC's promise" if broken else "")


def _video_size_or_exit(video: Path | None, size: str) -> tuple[int, int]:
    """The parsed ``--video-size``; usage error (exit 2) for a bad size, a bad file name or a missing extra."""
    from gac_cli.analysis.render import parse_size
    from gac_cli.errors import GacError

    try:
        wh = parse_size(size)
        if video is not None:
            from gac_cli.analysis.video import require_video

            require_video(video, wh)
    except GacError as exc:
        fail(str(exc), EXIT_USAGE)
    return wh


def person_rows(person: dict[str, Any] | None) -> list[tuple[str, str]]:
    """What the person believed at the end (docs/operator.md, "Done, and giving up"), as table rows."""
    if not person:
        return []
    done = person["believed_done_s"]
    said = "said so" if person["declared_done"] else "did not say so"
    rows = [("person believed done", "no" if done is None else f"at {done:.2f} s ({said})")]
    if person["abandon_reason"]:
        rows.append(("why the person gave up", person["abandon_reason"]))
    return rows


def safety_rows(s: dict[str, Any] | None) -> list[tuple[str, str]]:
    """The summary's safety figures (docs/safety.md) as table rows."""
    if not s:
        return []
    return [
        ("time outside the tube", f"{s['time_outside_s']:.3f} s ({s['excursions']} excursions)"),
        ("joint limit violations", f"speed {s['speed_limit_steps']} steps, position {s['position_limit_steps']} steps"),
        ("safety layer acted", f"{s['safety_active_steps']} cycles ({s['rejected_samples']} samples rejected)"),
    ]


def print_summary(summary: dict[str, Any]) -> None:
    """The run's metrics as a two-column table."""
    m = summary["metrics"]
    title = (
        f"{summary['task']} / {summary['controller'].upper()} / subject {summary['subject']} (seed {summary['seed']})"
    )
    t = Table(title=escape(title))
    t.add_column("metric")
    t.add_column("value", justify="right")
    passive = "no data" if summary["passive"] is None else "ok" if summary["passive"] else "NOT PASSIVE"
    undefined = (summary.get("safety") or {}).get("storage_undefined_cycles", 0)
    if undefined:
        passive += f"; storage undefined in {undefined} cycles"
    rows = [
        ("status", summary["status"]),
        ("operator model", summary.get("operator", "")),
        *([("viewing", summary["viewing"])] if summary.get("viewing") else []),
        *person_rows(summary.get("person")),
        *([("DC variant", summary["dc_variant"])] if "dc_variant" in summary else []),
        ("duration T_f", f"{m['duration_s']:.3f} s"),
        ("mean |e_p|", f"{m['mean_position_error_m'] * 1000:.3f} mm"),
        ("mean theta_e", f"{m['mean_angle_error_rad']:.4f} rad"),
        ("max |e_p|", f"{m['max_position_error_m'] * 1000:.3f} mm"),
        ("max theta_e", f"{m['max_angle_error_rad']:.4f} rad"),
        ("energy E", f"{m['energy_J']:.3f} J"),
        ("path d_p", f"{m['path_length_m']:.4f} m"),
        ("rotation d_o", f"{m['rotation_path_rad']:.4f} rad"),
        ("max psi*", f"{m['max_psi']:.4f}"),
        ("min margin 1 - max psi*", f"{m['min_margin']:.4f}"),
        (
            "passivity residual",
            f"{m['passivity_residual_J']:.2e} J ({passive}, tol {summary['passivity_tolerance_J']:g} J)",
        ),
        ("saturated steps", str(m["saturated_steps"])),
        *safety_rows(summary.get("safety")),
        ("phase switches", ", ".join(f"{x:.3f} s" for x in summary["switch_times_s"]) or "-"),
        ("wall time", f"{summary['wall_time_s']:.2f} s"),
        ("log", str(summary["log"])),
    ]
    for k, v in rows:
        t.add_row(k, escape(str(v)))
    console.print(t)
    for f in summary.get("figures", []):
        console.print(f"figure: {escape(f)}", highlight=False)
    v = summary.get("video")
    if v:
        console.print(
            escape(
                f"video: {v['path']} ({v['frames']} frames at {v['fps']:g} fps, {v['size'][0]}x{v['size'][1]}); "
                f"render time {v['render_s']:.1f} s = {v['render_per_simulated_s']:.2f} x the simulated "
                f"{v['simulated_s']:.2f} s ({v['backend']})"
            ),
            highlight=False,
            soft_wrap=True,
        )
