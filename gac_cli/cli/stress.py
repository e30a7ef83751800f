"""``gac stress``: scripted pushes, faulty sensors and delays against the controllers (docs/safety.md)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import typer
from rich import box
from rich.markup import escape
from rich.table import Table

from gac_cli.cli.common import (
    BACKEND_HELP,
    BASE_HELP,
    DEFAULT_TASK,
    EXIT_FAILED,
    EXIT_OK,
    EXIT_USAGE,
    FAULT_HELP,
    ROBOT_HELP,
    app,
    check_name,
    console,
    err_console,
    fail,
    faults_or_exit,
    load_task_or_exit,
    parse_backend,
    print_json,
    stderr_is_interactive,
    task_on_robot_or_exit,
)

#: runs of ``gac stress --search`` by default, and of the short search after the fixed cases
SEARCH_BUDGET, DEFAULT_SEARCH_BUDGET = 100, 16


@app.command("stress")
def stress_cmd(
    task: str = typer.Argument(DEFAULT_TASK, help="Library task name or task file (its first phase is stressed)."),
    controllers: list[str] = typer.Option(
        ["gac-paper", "gac"],
        "--controller",
        "-c",
        help="Controller(s) to stress, repeatable (default: gac-paper and gac).",
    ),
    cases: list[str] = typer.Option([], "--case", help="Run only this case, repeatable (default: every case)."),
    quick: bool = typer.Option(False, "--quick", help="Only the short subset the CI runs."),
    delay: int | None = typer.Option(
        None, "--delay", help="Actuation delay the controller is told, cycles (default: the FRI loop's, 1)."
    ),
    fault: list[str] = typer.Option([], "--fault", help=FAULT_HELP + " Added to every case.", metavar="NAME=VALUE"),
    push: str | None = typer.Option(
        None,
        "--push",
        help="Run only this push: 'KIND key=value ...', KIND step|ramp|kick|square|follow|none, keys force (N), "
        "torque (Nm), dir and axis (x,y,z), gradient (0/1), freq (Hz), onset, release, kick (s). "
        "What --search prints to reproduce a case.",
        metavar="SPEC",
    ),
    search: bool = typer.Option(
        False, "--search", help="Search for the worst push and faults (random search, then CMA-ES) instead of the list."
    ),
    budget: int | None = typer.Option(
        None,
        "--budget",
        min=1,
        max=100000,
        help=f"Runs of the search (default {SEARCH_BUDGET} with --search; {DEFAULT_SEARCH_BUDGET} after the list).",
    ),
    seed: int = typer.Option(0, "--seed", min=0, help="Seed of the search (the same seed, the same cases)."),
    no_search: bool = typer.Option(False, "--no-search", help="Only the fixed cases, no search after them."),
    person: bool = typer.Option(
        False, "--person", help="Each fault of the robust set with the default person guiding the whole task."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print the results as JSON."),
    markdown: bool = typer.Option(False, "--markdown", help="Print the tables of docs/safety.md (markdown)."),
    robot: str | None = typer.Option(
        None, "--robot", help=ROBOT_HELP.replace("OUT/", "gac_out/stress/"), metavar="NAME|FILE"
    ),
    base: str | None = typer.Option(None, "--base", help=BASE_HELP, metavar="X,Y,Z[,YAW]"),
    backend: str = typer.Option("auto", "--backend", help=BACKEND_HELP, parser=parse_backend),
) -> None:
    """Push, kick and shake the tool with scripted hands, corrupt the samples, delay the loop; tabulate what happens.

    For each case: the largest true psi*, the time outside the tube, the
    passivity residual (from the plant's true state), saturated steps, joint
    speed/position limit violations and the outcome against the case's
    requirement (hold: psi* < 1 and passive; recover: back inside in time;
    report: a steady load beyond the barrier's energy, every cycle outside
    flagged and the run passive; docs/safety.md, section 5).
    After the fixed cases a short seeded search looks for worse pushes and
    faults (--search: only the search, with --budget runs); every case it
    reports comes with the command line that reruns it (--push, --fault).
    Exit code 1 when a safe controller (not gac-paper) fails a case.
    """
    from gac_cli.app.search import search as run_search
    from gac_cli.app.stress import markdown_table, parse_push, run_person, run_stress, select_cases
    from gac_cli.controllers import CONTROLLERS
    from gac_cli.errors import GacError, UnknownNameError

    names = [check_name("controller", c, CONTROLLERS) for c in controllers]
    if delay is not None and delay < 0:
        fail("--delay must be >= 0 cycles", EXIT_USAGE)
    faults = faults_or_exit(fault)
    if sum(bool(x) for x in (push, search, person)) > 1:
        fail("--push, --search and --person run different things: give one of them", EXIT_USAGE)
    model = load_task_or_exit(task_on_robot_or_exit(task, robot, base, Path("gac_out/stress")))
    try:
        selected = [parse_push(push)] if push else select_cases(cases or None, quick)
    except (UnknownNameError, GacError) as exc:
        fail(str(exc), EXIT_USAGE)
    interactive = not (as_json or markdown) and stderr_is_interactive()

    def step(case: str, controller: str) -> None:
        if interactive:
            err_console.print(f"  {escape(case)} / {escape(controller)}", highlight=False)

    def searching(done: int, total: int, worst: float) -> None:
        if interactive:
            err_console.print(f"  search {done}/{total}: worst score {worst:.3g}", highlight=False)

    data: dict[str, Any] = {"task": model.name}
    failed = False
    if person:
        rows = run_person(model, names, progress=step, backend=backend)
        data["person"] = [r.as_dict() for r in rows]
        failed = any(r.outcome != "pass" for r in rows if r.controller != "gac-paper")
    else:
        if not search:
            report = run_stress(
                model, names, selected, progress=step, delay_cycles=delay, faults=faults, backend=backend
            )
            data.update(report.as_dict())
            failed = any(
                r["outcome"] != "pass" for c in data["cases"] for r in c["results"] if r["controller"] != "gac-paper"
            )
        runs = budget if budget is not None else (SEARCH_BUDGET if search else DEFAULT_SEARCH_BUDGET)
        if (search or not (no_search or push or cases or quick)) and "gac" in names:
            found = run_search(model, runs, seed, progress=searching, backend=backend)
            data["search"] = found.as_dict()
            paper = "gac-paper" in names
            if paper:  # the paper's law on the safe GAC's worst cases
                from gac_cli.app.search import rerun

                for key, requirement in (
                    ("worst_hold", "hold"),
                    ("worst_recover", "recover"),
                    ("worst_report", "report"),
                ):
                    for row, e in zip(data["search"][key], found.worst(requirement, len(data["search"][key]))):
                        r = rerun(model, e, "gac-paper", backend)
                        row["gac_paper"] = {"outcome": r.outcome, **r.safety.as_dict()}
            failed = failed or data["search"]["failed"] > 0
    if as_json:
        print_json(data)
    elif markdown:
        if "cases" in data:
            print(markdown_table(data))
        if "search" in data:
            print(search_markdown(data["search"]))
        if "person" in data:
            print(person_markdown(data["person"]))
    else:
        if "cases" in data:
            print_stress(data)
        if "search" in data:
            print_search(data["search"])
        if "person" in data:
            print_person(data["person"])
    raise typer.Exit(EXIT_FAILED if failed else EXIT_OK)


def _fmt(x: Any, fmt: str = ".3g") -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def search_markdown(s: dict[str, Any]) -> str:
    """The search's worst cases as markdown (docs/safety.md)."""
    lines = [
        f"Search: {s['evaluated']} runs (seed {s['seed']}): {s['hold_cases']} hold, {s['recover_cases']} recover, "
        f"{s.get('report_cases', 0)} report, {s['failed']} failed.",
        "",
        "| needs | group | score | gac: max psi* | resid (J) | recovery (s) | outcome | gac-paper: max psi* | outcome |"
        " command |",
        "|---|---|---:|---:|---:|---:|---|---:|---|---|",
    ]
    for row in s["worst_hold"] + s["worst_recover"] + s.get("worst_report", []):
        paper = row.get("gac_paper", {})
        lines.append(
            f"| {row['requirement']} | {row['group']} | {row['score']:.3g} | {_fmt(row['max_psi'])} | "
            f"{_fmt(row['passivity_residual_J'], '.2g')} | {row['recovery_s']:.3f} | {row['outcome']} | "
            f"{_fmt(paper.get('max_psi'))} | {paper.get('outcome', '-')} | `{row['command']}` |"
        )
    return "\n".join(lines)


def print_search(s: dict[str, Any]) -> None:
    """The search's worst cases, with the command that reruns each."""
    console.print(
        f"search: {s['evaluated']} runs (seed {s['seed']}), {s['hold_cases']} hold, {s['recover_cases']} recover and "
        f"{s.get('report_cases', 0)} report cases, {s['failed']} failed; {s['wall_time_s']:.1f} s",
        highlight=False,
    )
    for row in s["worst_hold"] + s["worst_recover"] + s.get("worst_report", []):
        console.print(
            escape(
                f"  {row['requirement']:7s} score {row['score']:.3g} ({row['outcome']}): {row['group']}, max psi* "
                f"{_fmt(row['max_psi'])}, residual {_fmt(row['passivity_residual_J'], '.2g')} J, recovery "
                f"{row['recovery_s']:.3f} s"
            ),
            highlight=False,
            soft_wrap=True,
        )
        console.print(escape(f"    {row['command']}"), highlight=False, soft_wrap=True)


def person_markdown(rows: list[dict[str, Any]]) -> str:
    """The faults-with-the-person table (docs/safety.md)."""
    lines = [
        "| faults | controller | status | T (s) | max psi* | resid (J) | sat | outcome |",
        "|---|---|---|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        what = " ".join(r["faults"]) or "none"
        lines.append(
            f"| {what} | {r['controller']} | {r['status']} | {r['duration_s']:.2f} | {_fmt(r['max_psi'])} | "
            f"{_fmt(r['passivity_residual_J'], '.2g')} | {r['saturated_steps']} | {r['outcome']} |"
        )
    return "\n".join(lines)


def print_person(rows: list[dict[str, Any]]) -> None:
    """The faults-with-the-person table."""
    t = Table(title="the default person under each fault", box=box.SIMPLE_HEAD)
    for col in ("faults", "controller", "status", "T (s)", "max psi*", "resid (J)", "sat", "outcome"):
        t.add_column(col, justify="right" if col in ("T (s)", "max psi*", "resid (J)", "sat") else "left")
    for r in rows:
        t.add_row(
            escape(" ".join(r["faults"]) or "none"),
            escape(r["controller"]),
            escape(r["status"]),
            f"{r['duration_s']:.2f}",
            _fmt(r["max_psi"]),
            _fmt(r["passivity_residual_J"], ".2g"),
            str(r["saturated_steps"]),
            r["outcome"],
        )
    console.print(t)


def print_stress(data: dict[str, Any]) -> None:
    """One row per case and controller: requirement, max psi*, time outside, residual, saturation, limits, outcome."""
    t = Table(
        title=escape(f"stress: {data['task']} (worst direction {_vec(data['worst_direction'])}, "
                     f"{data['effective_mass_kg']:.3f} kg)"),
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        collapse_padding=True,
    )  # fmt: skip
    t.caption = (
        f"hold: psi* < 1 and residual <= {data['passivity_tolerance_J']:g} J; recover: back inside within "
        f"{data['recovery_time_s']:g} s of the push's end; torque/render: static torque and barrier capacity used"
    )
    cols = (
        "case",
        "needs",
        "torque",
        "render",
        "controller",
        "max psi*",
        "out (s)",
        "resid (J)",
        "sat",
        "limits",
        "outcome",
    )
    for col in cols:
        t.add_column(
            col, justify="left" if col in ("case", "needs", "controller", "outcome") else "right", no_wrap=True
        )
    for c in data["cases"]:
        for i, r in enumerate(c["results"]):
            first = i == 0
            resid = r["passivity_residual_J"]
            t.add_row(
                escape(c["case"]) if first else "",
                c["requirement"] if first else "",
                f"{c['static_torque_ratio']:.2f}" if first else "",
                f"{c['render_ratio']:.2f}" if first else "",
                escape(r["controller"]),
                _num(r["max_psi"]),
                f"{r['time_outside_s']:.3f}",
                "no data" if resid is None or math.isnan(resid) else f"{resid:.3g}",
                str(r["saturated_steps"]),
                f"{r['speed_limit_steps']}/{r['position_limit_steps']}",
                r["outcome"],
            )
    console.print(t)
    passed = ", ".join(f"{escape(k)} {v}/{len(data['cases'])}" for k, v in data["passed"].items())
    console.print(f"passed: {passed}; wall time {data['wall_time_s']:.1f} s", highlight=False)


def _num(x: float | None) -> str:
    if x is None or math.isnan(x):
        return "-"
    return f"{x:.3f}" if x < 100 else f"{x:.3g}"


def _vec(v: list[float]) -> str:
    return "[" + ", ".join(f"{x:.3f}" for x in v) + "]"
