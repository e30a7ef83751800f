"""``gac compare``: the paper's experiment over a population of simulated subjects."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer
from rich import box
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from gac_cli.cli.common import (
    BACKEND_HELP,
    BASE_HELP,
    DEFAULT_TASK,
    EXIT_USAGE,
    MAX_JOBS,
    MAX_SEED,
    MAX_SUBJECTS,
    ROBOT_HELP,
    app,
    check_name,
    console,
    err_console,
    fail,
    load_task_or_exit,
    parse_backend,
    parse_duration,
    parse_output_dir,
    print_json,
    stderr_is_interactive,
    task_on_robot_or_exit,
)


@app.command("compare")
def compare_cmd(
    controllers: list[str] = typer.Argument(
        ..., help="Two or more controllers (gac, gc, dc); the first is compared with each other one."
    ),
    task: str = typer.Option(
        DEFAULT_TASK, "--task", help="Library task or file (default: cutting, the VI.A experiment; 'folding' for VI.B)."
    ),
    subjects: int = typer.Option(
        17, "--subjects", help="Number of simulated subjects, 2 to 1000 (the paper had 17).", min=2, max=MAX_SUBJECTS
    ),
    seed: int = typer.Option(0, "--seed", help="Population seed (>= 0).", min=0, max=MAX_SEED),
    jobs: int | None = typer.Option(
        None,
        "--jobs",
        "-j",
        help="Worker processes, 1 to 256 (default: all cores). Results do not depend on it.",
        min=1,
        max=MAX_JOBS,
    ),
    duration: float | None = typer.Option(
        None,
        "--duration",
        help="Time limit per run, s, at most 600 (default: the task's).",
        parser=parse_duration,
        metavar="SECONDS",
    ),
    out: Path = typer.Option(
        Path("gac_out/compare"),
        "--out",
        help="Folder for subjects.csv, comparison.json and figures (checked writable first).",
        parser=parse_output_dir,
        metavar="DIR",
    ),
    all_metrics: bool = typer.Option(
        False, "--all-metrics", help="Test every metric of `gac simulate`, not only the paper's."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print JSON instead of tables."),
    markdown: bool = typer.Option(
        False, "--markdown", help="Print the tables as Markdown, with the paper's rows (for docs/experiments.md)."
    ),
    video: bool = typer.Option(
        False,
        "--video",
        help="Also render the two representative subjects' runs side by side (needs the 'video' extra).",
    ),
    video_size: str = typer.Option("1280x480", "--video-size", help="Video frame size (all panels), WIDTHxHEIGHT."),
    operator: str = typer.Option(
        "corrective",
        "--operator",
        help="Simulated person's model: corrective (default) | compliant | all (every model, then which results "
        "hold under every model).",
    ),
    backend: str = typer.Option(
        "auto",
        "--backend",
        help=BACKEND_HELP,
        parser=parse_backend,
    ),
    dc_variant: str = typer.Option(
        "reconstruction",
        "--dc-variant",
        help="DC's law (docs/dc_baseline.md, Variants): reconstruction (default) | free-along-path | dissipative | "
        "all (every variant, the other controllers run once, then which results hold under every variant).",
        metavar="NAME",
    ),
    robot: str | None = typer.Option(None, "--robot", help=ROBOT_HELP, metavar="NAME|FILE"),
    base: str | None = typer.Option(None, "--base", help=BASE_HELP, metavar="X,Y,Z[,YAW]"),
) -> None:
    """Rerun the paper's experiment over simulated subjects and print a table like Table II/III.

    Runs are paired (same subject, same random streams under each controller);
    each metric gets the paired t-test (scipy.stats.ttest_rel), d.f. = N-1, p,
    effect size = mean difference / s.d. of the differences, and the direction.
    """
    from gac_cli.app.compare import (
        by_dc_variant,
        by_operator,
        by_operator_and_dc_variant,
        check_dc_variants,
        robustness,
        run_comparisons,
        write_outputs,
    )
    from gac_cli.controllers import CONTROLLERS
    from gac_cli.controllers.dissipative import DEFAULT_DC_VARIANT
    from gac_cli.errors import UnknownNameError
    from gac_cli.sim.human import OPERATORS
    from gac_cli.taskfile.library import resolve_task

    names = [check_name("controller", c, CONTROLLERS) for c in controllers]
    if len(names) < 2 or len(set(names)) != len(names):
        fail("give at least two distinct controllers, e.g. `gac compare gac dc`", EXIT_USAGE)
    try:
        variants = check_dc_variants([dc_variant.lower()])
    except UnknownNameError as exc:
        fail(str(exc), EXIT_USAGE)
    if variants != [DEFAULT_DC_VARIANT] and "dc" not in names:
        fail(f"--dc-variant {dc_variant} chooses DC's law: add dc to the controllers, e.g. `gac compare gac dc`",
             EXIT_USAGE)  # fmt: skip
    band = len(variants) > 1 or variants != [DEFAULT_DC_VARIANT]  #: name the variant in every table
    vsize = _video_size_or_exit(out, video_size) if video else None  # before the runs: a missing extra fails at once
    persons = list(OPERATORS) if operator.lower() == "all" else [check_name("operator model", operator, OPERATORS)]
    task = task_on_robot_or_exit(task, robot, base, out)
    model = load_task_or_exit(task)
    path = resolve_task(task)
    total = len(persons) * subjects * (len(names) + (len(variants) - 1 if "dc" in names else 0))
    if as_json or not stderr_is_interactive():
        comps = run_comparisons(path, model.name, names, subjects, seed, jobs, duration, all_metrics,
                                operators=persons, backend=backend, dc_variants=variants)  # fmt: skip
    else:
        columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
        with Progress(*columns, console=err_console) as prog:
            tid = prog.add_task(escape(f"{model.name} ({', '.join(persons)}): runs"), total=total)
            comps = run_comparisons(
                path, model.name, names, subjects, seed, jobs, duration, all_metrics,
                progress=lambda r: prog.advance(tid), operators=persons, backend=backend, dc_variants=variants,
            )  # fmt: skip
    batch_s = comps[0].wall_time_s
    datas, wheres = [], []
    for comp in comps:
        where = out if len(persons) == 1 else out / comp.operator
        where = where if len(variants) == 1 else where / comp.dc_variant
        data = write_outputs(comp, model, where)
        if vsize is not None:
            from gac_cli.app.videos import add_to_outputs, compare_videos

            data = add_to_outputs(data, compare_videos(comp, model, where, vsize, duration), where)
        datas.append(data)
        wheres.append(where)
    if len(persons) > 1 and len(variants) > 1:
        label, what, across = by_operator_and_dc_variant, "condition", "operator models and DC variants"
    elif len(variants) > 1:
        label, what, across = by_dc_variant, "variant", "DC variants"
    else:
        label, what, across = by_operator, "model", "operator models"
    if markdown and not as_json:
        from gac_cli.app.compare import markdown_robustness, markdown_table

        for comp in comps:
            print(markdown_table(comp, show_variant=band), end="\n\n")
        if len(comps) > 1:
            print(markdown_robustness(robustness(comps, label), what))
        return
    if len(comps) == 1:
        if as_json:
            print_json(datas[0])
        else:
            print_comparison(comps[0], model.name, datas[0], out, show_variant=band)
            _print_videos(datas[0])
        return
    summary = robustness(comps, label)
    if as_json:
        print_json(_band_json(model.name, persons, variants, datas, summary, batch_s))
        return
    for comp, data, where in zip(comps, datas, wheres, strict=True):
        print_comparison(comp, model.name, data, where, show_variant=band)
        _print_videos(data)
    print_robustness(summary, model.name, across)


def _band_json(
    task_name: str,
    persons: list[str],
    variants: list[str],
    datas: list[dict[str, Any]],
    summary: list[dict[str, Any]],
    wall_time_s: float,
) -> dict[str, Any]:
    """``--json`` of several comparisons: by operator model (``--operator all``), by DC variant
    (``--dc-variant all``), or by model then variant (both); ``datas`` in that order."""
    out: dict[str, Any] = {"task": task_name}
    if len(persons) > 1:
        out["operators"] = persons
    else:
        out["operator"] = persons[0]
    if len(variants) > 1:
        out["dc_variants"] = variants
    if len(persons) > 1 and len(variants) > 1:
        n = len(variants)
        out["comparisons"] = {
            p: dict(zip(variants, datas[i * n : (i + 1) * n], strict=True)) for i, p in enumerate(persons)
        }
    elif len(variants) > 1:
        out["comparisons"] = dict(zip(variants, datas, strict=True))
    else:
        out["comparisons"] = dict(zip(persons, datas, strict=True))
    out["robustness"] = summary
    out["wall_time_s"] = wall_time_s
    return out


def _video_size_or_exit(out: Path, size: str) -> tuple[int, int]:
    """The parsed ``--video-size``; usage error (exit 2) for a bad size or a missing 'video' extra."""
    from gac_cli.analysis.render import parse_size
    from gac_cli.analysis.video import require_video
    from gac_cli.errors import GacError

    try:
        wh = parse_size(size)
        require_video(out / "video.mp4", wh)
    except GacError as exc:
        fail(str(exc), EXIT_USAGE)
    return wh


def _print_videos(data: dict[str, Any]) -> None:
    for v in data.get("videos", {}).get("videos", []):
        console.print(
            escape(f"video: {v['path']} ({v['frames']} frames, render {v['render_s']:.1f} s)"), highlight=False
        )
    for m in data.get("videos", {}).get("mismatches", []):
        err_console.print(escape(f"warning: a video's rerun differs from the comparison: {m}"), highlight=False)


def print_comparison(comp: Any, task_name: str, data: dict[str, Any], out: Path, show_variant: bool = False) -> None:
    """Table II/III: one row per metric and pair, then completion counts and where the files are.

    ``show_variant``: name DC's variant in the title (a band of them, or another than the default).
    """
    from gac_cli.app.compare import LABELS

    names = comp.controllers
    variant = f", DC variant {comp.dc_variant}" if show_variant else ""
    t = Table(
        title=escape(
            f"t-test results, {task_name} task ({comp.subjects} simulated subjects, seed {comp.seed}, "
            f"operator model {comp.operator}{variant})"
        ),
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        collapse_padding=True,
    )
    t.caption = "t, d.f., p: paired t-test; effect: mean difference / s.d. of differences; last columns: means"
    for col in ("metric", "result", "t", "d.f.", "p", "effect", *[c.upper() for c in names]):
        t.add_column(col, justify="left" if col in ("metric", "result") else "right", no_wrap=True)
    for tst in comp.tests:
        label = LABELS.get(tst.metric, tst.metric) + (f" ({tst.unit})" if tst.unit else "")
        t.add_row(
            escape(label),
            tst.result,
            f"{tst.t_stat:.2f}",
            str(tst.dof),
            f"{tst.p_value:.3g}",
            f"{tst.effect_size:.3f}",
            *[f"{tst.means.get(c, float('nan')):.4g}" for c in names],
        )
    console.print(t)
    if comp.untested:
        console.print(
            escape("not tested (round-off or one constant under every controller): " + ", ".join(comp.untested)),
            highlight=False,
        )
    done, gave_up = comp.completed(), comp.abandoned()
    console.print("completed: " + ", ".join(f"{c.upper()} {done[c]}/{comp.subjects}" for c in names), highlight=False)
    console.print(
        "abandoned: " + ", ".join(f"{c.upper()} {gave_up[c]}/{comp.subjects}" for c in names), highlight=False
    )
    others = comp.other_statuses()
    if any(others.values()):
        kinds = sorted({k for counts in others.values() for k in counts})
        for k in kinds:
            line = ", ".join(f"{c.upper()} {others[c].get(k, 0)}/{comp.subjects}" for c in names)
            console.print(escape(f"{k}: {line}"), highlight=False)
    believed = comp.believed_done()
    console.print(
        "the person believed they were done: "
        + ", ".join(f"{c.upper()} {believed[c]}/{comp.subjects}" for c in names)
        + " (their own judgement, apart from the run's completion test)",
        highlight=False,
    )
    print_unfinished(comp)
    broke = comp.broke_the_tube()
    if broke:
        line = ", ".join(f"{c.upper()} {n}/{comp.subjects}" for c, n in broke.items())
        style = "[bold yellow]warning:[/] " if any(broke.values()) else ""
        console.print(f"{style}left the tube or not passive: {line}", highlight=False)
    figures = ", ".join(data["figures"])
    console.print(escape(f"per-subject data: {out / 'subjects.csv'}; figures: {figures}"), highlight=False)
    where = ", ".join(f"{c.upper()} {b}" for c, b in comp.backends().items())
    console.print(f"wall time: {comp.wall_time_s:.1f} s (controllers ran in: {where})", highlight=False)


def print_unfinished(comp: Any) -> None:
    """One row per run that did not complete: how it ended, and why, in the person's words where they gave up."""
    rows = comp.unfinished()
    if not rows:
        return
    t = Table(title=escape(f"runs that did not complete ({comp.task})"), title_justify="left")
    for col in ("subject", "controller", "status", "T_f [s]", "believed done", "why"):
        t.add_column(col)
    for r in rows:
        done = f"at {r.believed_done_s:.1f} s" if r.believed_done else "no"
        why = r.abandon_reason or ("said done, not within the goal tolerance" if r.status == "declared done" else "")
        t.add_row(str(r.subject), r.controller.upper(), r.status, f"{r.metrics['duration_s']:.1f}", done, escape(why))
    console.print(t)


def print_robustness(summary: list[dict[str, Any]], task_name: str, across: str = "operator models") -> None:
    """For each test, whether its direction and significance hold under every condition (``across``: operator
    models, DC variants, or both), some, or none; where the paper has the test, its result and under how many
    conditions that result is found ("as paper")."""
    from gac_cli.app.compare import LABELS

    models = list(summary[0]["results"]) if summary else []
    paper = any(row.get("paper") is not None for row in summary)
    t = Table(
        title=escape(f"robustness across {across}, {task_name} task"),
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        collapse_padding=True,
    )
    t.caption = "holds: the result (a significant direction) under every column, some, or none" + (
        "; as paper: the paper's result (Tables II, III) under every column, some, or none" if paper else ""
    )
    for col in ("metric", "pair", *models, "result", "holds", *(("paper", "as paper") if paper else ())):
        t.add_column(escape(col.replace("/", "/\n")), no_wrap=True)  # MODEL/VARIANT on two lines
    for row in summary:
        pair = "/".join(c.upper() for c in row["pair"])
        t.add_row(
            escape(LABELS.get(row["metric"], row["metric"])),
            pair,
            *[row["results"][m] for m in models],
            row["result"],
            row["holds"],
            *((row.get("paper") or "", row.get("paper_holds") or "") if paper else ()),
        )
    console.print(t)
