"""``gac sweep``: a study over model errors, parameters and populations, on this machine or a Dask cluster."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer
from rich import box
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

from gac_cli.cli.common import (
    BACKEND_HELP,
    BASE_HELP,
    EXIT_FAILED,
    EXIT_USAGE,
    app,
    console,
    err_console,
    fail,
    parse_backend,
    print_json,
    stderr_is_interactive,
    task_on_robot_or_exit,
)
from gac_cli.errors import GacError, TaskFileError


@app.command("sweep")
def sweep_cmd(
    study: Path = typer.Argument(..., help="Study file (YAML, see docs/studies.md and `gac schema study`)."),
    out: Path | None = typer.Option(
        None, "--out", help="Results folder (default gac_out/sweep/STUDY). Rerun with the same folder to resume."
    ),
    jobs: int | None = typer.Option(
        None,
        "--jobs",
        "-j",
        min=1,
        help="Local worker processes (default: all cores); with --scheduler local, workers.",
    ),
    scheduler: str | None = typer.Option(
        None, "--scheduler", help="'local' (a dask LocalCluster) or tcp://HOST:PORT of a running Dask scheduler."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
    backend: str = typer.Option(
        "auto",
        "--backend",
        help=BACKEND_HELP,
        parser=parse_backend,
    ),
    robot: str | None = typer.Option(
        None,
        "--robot",
        help="Run the study's task on another arm (a name of `gac robots` or an MJCF file; the task file that runs "
        "is written to OUT/TASK_on_ARM.yaml).",
        metavar="NAME|FILE",
    ),
    base: str | None = typer.Option(None, "--base", help=BASE_HELP, metavar="X,Y,Z[,YAW]"),
) -> None:
    """Run every cell x subject x controller of a study; write each run as it ends, then the table, tests and figures.

    Results go to OUT/runs/*.json (one file per run, written when it ends),
    OUT/results.csv and OUT/results.parquet (needs the cluster extra), OUT/summary.json
    (paired t-tests per cell, the paper's claims per axis) and OUT/figures/.
    A killed sweep restarted with the same --out runs only the missing runs.
    Exit code 1 when runs failed (their rows say why), 2 for a usage error.
    """
    from gac_cli.app.study import load_study
    from gac_cli.app.sweep import run_sweep

    if scheduler is not None and scheduler != "local" and not scheduler.startswith(("tcp://", "tls://", "ws://")):
        fail(f"--scheduler takes 'local' or an address like tcp://host:8786, got '{scheduler}'", EXIT_USAGE)
    try:
        st = load_study(study)
    except TaskFileError as exc:
        fail("invalid study file:\n" + "\n".join(f"  {p}" for p in exc.problems), EXIT_FAILED)
    except GacError as exc:
        fail(str(exc), EXIT_USAGE)
    folder = out if out is not None else Path("gac_out") / "sweep" / st.spec.name
    if robot is not None or base is not None:  # the same study on the task moved to another arm
        from gac_cli.app.study import study_from_text
        from gac_cli.taskfile.loader import read_file_text

        moved = task_on_robot_or_exit(st.task_file, robot, base, folder)
        st = study_from_text(st.text, st.file, read_file_text(moved), moved)
    total = len(st.runs())
    try:
        if as_json or not stderr_is_interactive():
            result = run_sweep(st, folder, jobs=jobs, scheduler=scheduler, backend=backend)
        else:
            columns = (
                TextColumn("{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("failed {task.fields[failed]}"),
                TimeElapsedColumn(),
                TextColumn("ETA"),
                TimeRemainingColumn(),
            )
            with Progress(*columns, console=err_console) as prog:
                tid = prog.add_task(escape(f"{st.spec.name}: runs"), total=total, failed=0)

                def progress(done: int, failed: int, total: int) -> None:
                    prog.update(tid, completed=done, failed=failed)

                result = run_sweep(st, folder, jobs=jobs, scheduler=scheduler, progress=progress, backend=backend)
    except TaskFileError as exc:
        fail("\n".join(str(p) for p in exc.problems), EXIT_USAGE)
    except GacError as exc:
        fail(str(exc), EXIT_USAGE)
    data = result.as_dict()
    if as_json:
        print_json(data)
    else:
        print_claims(data)
    raise typer.Exit(EXIT_FAILED if result.failed else 0)


def print_cell_tests(data: dict[str, Any]) -> None:
    """One row per cell and pair: the axis value it varies, then each metric's result and p (summary.json)."""
    tests = data.get("tests", [])
    if not tests:
        return
    from gac_cli.app.compare import LABELS

    metrics = list(dict.fromkeys(t["metric"] for t in tests))
    short = {
        **{m: m.replace("_error", "").replace("mean_", "mean ").replace("max_", "max ") for m in metrics},
        **LABELS,
    }
    t = Table(
        title="paired t-tests per cell (first controller against each other one; result and p)",
        box=box.SIMPLE_HEAD,
        caption="untested: round-off, one constant under every controller, or fewer than two pairs",
    )
    for col in ("cell", "varied", "pair"):
        t.add_column(col, no_wrap=True)
    for m in metrics:
        t.add_column(escape(short.get(m, m)), justify="center", no_wrap=True)
    cells: dict[tuple[int, str], dict[str, dict[str, Any]]] = {}
    for x in tests:
        cells.setdefault((x["cell"], x["pair"][1]), {})[x["metric"]] = x
    for (cell, other), by_metric in cells.items():
        first = next(iter(by_metric.values()))
        varied = str(first.get("varied", ""))
        value = first.get(varied) if varied in first else None
        label = varied if value is None else f"{varied} = {value}"
        row = []
        for m in metrics:
            x = by_metric.get(m)
            if x is None or "result" not in x:
                row.append("untested")
            else:
                row.append(f"{x['result']} {x['p_value']:.2g}")
        t.add_row(str(cell), escape(label), escape(f"{data['controllers'][0]} vs {other}"), *map(escape, row))
    console.print(t)


def print_claims(data: dict[str, Any]) -> None:
    """Per axis: whether errors and forces grow with the model error, and whether the first controller is better."""
    first, *others = data["controllers"]
    t = Table(title=escape(f"{data['study']}: {data['runs']} runs in {data['cells']} cells"), box=box.SIMPLE_HEAD)
    t.add_column("axis")
    t.add_column("errors and forces grow", justify="center")
    t.add_column(f"{first.upper()} < {'/'.join(o.upper() for o in others)} (cells)", justify="center")
    for c in data["claims"]:
        grows = "yes" if c["grows_holds"] else "no"
        better = ", ".join(f"{b['metric'].split('_')[1]} {b['holds_in']}/{b['cells']}" for b in c["first_better"])
        t.add_row(escape(c["axis"]), grows, escape(better))
    if data["claims"]:
        console.print(t)
    else:
        console.print("no model-error axis: the paper's claims (Section VII) do not apply; the tests per cell:")
    print_cell_tests(data)
    console.print(f"failed runs: {data['failed']}; ran now: {data['ran_now']}; wall time {data['wall_time_s']:.1f} s")
    for name, path in data["files"].items():
        console.print(f"{name}: {escape(path)}", highlight=False)
