"""Real-time factor of a guided run at 1 kHz, full operator model, one core; optionally against a reference revision.

Prints the real-time factor (simulated seconds per wall second) and the
time per 1 ms cycle spent in the plant (MuJoCo), the controller (pinocchio
kinematics/dynamics and the control law), the nearest-pose solves (part of
the controller, summed over every phase), the operator, and the loop's own
bookkeeping (logging, hooks, switch and goal checks).

With ``--reference REV`` the same measurement runs on ``REV`` (a git
revision of this repository, exported to a temporary folder) in the same
bench run, and the ratio current / reference is printed: a speed claim needs
both numbers from one run on one machine.

    python bench/simulate.py [--task cutting] [--controller gac] [--repeats 5] [--reference HEAD~1] [--json]
    python bench/simulate.py                     # the default (auto: the C library, the loop in C) and python
    python bench/simulate.py --backend c         # only this backend

Without ``--backend`` the default backend (what ``gac simulate`` runs: ``auto``) and ``--backend python``
(the Python controller, hence the Python loop) are measured in the same run, side by side, with their ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from _ref import add_run_options, run_options  # bench/ is the script's folder, first on sys.path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def _api():
    """(load_task, resolve_task, simulate, default_subject) of the package on sys.path.

    The fallback is the layout before the layered packages (revisions before
    the architecture change), so that they can serve as the reference.
    """
    try:
        from gac_cli.sim.human import default_subject
    except ImportError:
        from gac_cli.operator import default_subject  # type: ignore[no-redef]
    try:
        from gac_cli.sim.run import simulate
        from gac_cli.task.model import load_task
        from gac_cli.taskfile.library import resolve_task
    except ImportError:
        from gac_cli.library import resolve_task  # type: ignore[no-redef]
        from gac_cli.simulation import simulate  # type: ignore[no-redef]
        from gac_cli.task_model import load_task  # type: ignore[no-redef]
    return load_task, resolve_task, simulate, default_subject


def measure(task_name: str, controller: str, repeats: int, backend: str = "python", **options: object) -> dict:
    """Best of ``repeats`` runs: cycles, wall time, real-time factor and microseconds per cycle by part.

    ``options`` go to ``simulate()`` (``operator=NAME``, ``delay_cycles=N``; a revision
    before those options existed ran the equivalent of ``operator="compliant", delay_cycles=0``).
    ``backend="c"`` runs the controller as the task's exported library (``gac simulate --backend c``),
    built in the timed run like the Python controller.
    """
    load_task, resolve_task, simulate, default_subject = _api()
    task = load_task(resolve_task(task_name))

    def make() -> object:
        if backend == "python" or _api_is_old():
            return controller  # simulate() builds it
        from gac_cli.export.controller import make_backend_controller

        return make_backend_controller(task, controller, backend)

    simulate(task, make(), default_subject(), duration=0.5, **options)  # warm-up: compiles the evaluators
    best = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = simulate(task, make(), default_subject(), **options)
        wall = time.perf_counter() - t0
        if best is None or wall < best[0]:
            best = (wall, r)
    wall, r = best
    n = len(r.log.t)
    parts = dict(r.timing)
    nearest = parts.pop("nearest", 0.0)
    accounted = sum(parts.values())
    us = {k: v / n * 1e6 for k, v in parts.items()}
    us["nearest (part of controller)"] = nearest / n * 1e6
    us["loop bookkeeping"] = (wall - accounted) / n * 1e6
    return {
        "task": task_name,
        "controller": controller,
        "backend": backend,
        "loop": getattr(r, "loop", "python"),
        "status": r.status,
        "cycles": n,
        "simulated_s": n * 1e-3,
        "wall_s": wall,
        "real_time_factor": n * 1e-3 / wall,
        "us_per_cycle": us,
        "total_us_per_cycle": wall / n * 1e6,
    }


def _api_is_old() -> bool:
    """A revision before the exported library's backend (the reference of an old comparison)."""
    try:
        import gac_cli.export.controller  # noqa: F401
    except ImportError:
        return True
    return False


def _print(label: str, m: dict) -> None:
    where = f" (--backend {m.get('backend', 'python')}, loop in {m.get('loop', 'python')})"
    print(
        f"{label}: {m['task']}/{m['controller']}{where}, {m['cycles']} cycles ({m['simulated_s']:.2f} s simulated), "
        f"status {m['status']}: wall {m['wall_s']:.3f} s -> {m['real_time_factor']:.1f}x real time"
    )
    for k, v in m["us_per_cycle"].items():
        print(f"    {k:<30}{v:>8.1f} us/cycle")
    print(f"    {'total':<30}{m['total_us_per_cycle']:>8.1f} us/cycle")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", default="cutting")
    ap.add_argument("--controller", default="gac")
    ap.add_argument("--repeats", type=int, default=5, help="runs; the fastest is reported (the machine is shared)")
    ap.add_argument("--reference", metavar="REV", help="also measure this git revision, in the same bench run")
    add_run_options(ap)
    ap.add_argument(
        "--backend",
        choices=("auto", "python", "c"),
        default=None,
        help="where the current tree's controller runs (default: auto and python, side by side; the reference: "
        "its own default)",
    )
    ap.add_argument(
        "--reference-backend",
        choices=("auto", "python", "c"),
        default="python",
        help="the reference's backend (default python: what every revision before auto ran by default)",
    )
    ap.add_argument("--json", action="store_true", help="print the measurement(s) as JSON only")
    args = ap.parse_args()
    try:
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core
    except (AttributeError, OSError):
        pass
    options = run_options(args)
    current = measure(args.task, args.controller, args.repeats, args.backend or "auto", **options)
    out = {"current": current}
    if args.backend is None:  # the default and the Python reference, side by side
        out["python"] = measure(args.task, args.controller, args.repeats, "python", **options)
        out["ratio_rtf_default_over_python"] = current["real_time_factor"] / out["python"]["real_time_factor"]
    if args.reference:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from _ref import run_at_revision

        ref_ctrl = args.reference_controller or args.controller
        flags = ["--task", args.task, "--controller", ref_ctrl, "--repeats", str(args.repeats), "--json"]
        flags += ["--backend", args.reference_backend]
        flags += [*(["--operator", args.operator] if args.reference_options and args.operator else [])]
        flags += [*(["--delay", str(args.delay)] if args.reference_options and args.delay is not None else [])]
        ref = json.loads(run_at_revision(args.reference, "bench/simulate.py", flags, script_from_current=True))
        out["reference"] = ref["current"] | {"revision": args.reference}
        out["ratio_rtf_current_over_reference"] = current["real_time_factor"] / out["reference"]["real_time_factor"]
    if args.json:
        print(json.dumps(out, indent=2))
        return
    _print("current", current)
    if "python" in out:
        _print("current, --backend python", out["python"])
        print(f"real-time factor, default / --backend python: {out['ratio_rtf_default_over_python']:.2f}")
    if args.reference:
        _print(f"reference {args.reference}", out["reference"])
        print(f"real-time factor, current / reference: {out['ratio_rtf_current_over_reference']:.3f}")


if __name__ == "__main__":
    main()
