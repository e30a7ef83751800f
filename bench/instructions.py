"""Instructions per 1 kHz cycle of a guided run, counted by valgrind: a speed measure that load does not disturb.

On a shared machine wall-clock ratios move by 10-20 % from run to run;
``valgrind --tool=callgrind`` counts executed instructions instead, which
repeat to a fraction of a percent whatever else the machine does. The cost
of the loop alone is the difference between two runs of different length
(start-up, imports and compilation cancel):

    instructions per cycle = (I(long) - I(short)) / (cycles(long) - cycles(short))

Instructions are not time (cache misses and the cost of each instruction
differ), so use this to compare two versions of the same loop, and
``bench/simulate.py`` for real-time factors.

    python bench/instructions.py [--task cutting] [--controller gac] [--reference REV] [--short 0.5] [--long 2.0]
    python bench/instructions.py --controller gac-paper --operator compliant --delay 0 \
        --reference 2059787 --reference-controller gac     # the old code's configuration against the old code

``--operator`` and ``--delay`` go to ``simulate()`` of the current tree (and of the
reference with ``--reference-options``; revisions before those options ran the
equivalent of ``--operator compliant --delay 0``), as in ``bench/simulate.py``.

Needs valgrind (Debian package ``valgrind``). Each run takes a minute or two.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from _ref import add_run_options, run_options  # bench/ is the script's folder, first on sys.path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

#: what each valgrind run executes: warm-up (compiles the evaluators), then one run of the given length
PROGRAM = """
import json, sys
task_name, controller, duration, options = sys.argv[1], sys.argv[2], float(sys.argv[3]), json.loads(sys.argv[4])
backend = sys.argv[5]
sys.path.insert(0, {bench!r})
from simulate import _api
load_task, resolve_task, simulate, default_subject = _api()
task = load_task(resolve_task(task_name))
def make():
    if backend == "python":
        return controller
    from gac_cli.export.controller import make_backend_controller
    return make_backend_controller(task, controller, backend)
simulate(task, make(), default_subject(), duration=0.3, **options)
r = simulate(task, make(), default_subject(), duration=duration, **options)
print("CYCLES", len(r.log.t))
"""


def count(
    tree: Path, task: str, controller: str, duration: float, options: dict | None = None, backend: str = "python"
) -> tuple[int, int]:
    """(instructions, cycles) of one run of ``duration`` s against the package in ``tree``.

    ``options`` go to ``simulate()`` (``operator``, ``delay_cycles``); ``backend``: where the controller runs
    (``python``: by name, as every revision takes it; ``auto``/``c``: ``make_backend_controller``).
    """
    python = os.path.realpath(sys.executable)  # not a shim script: valgrind must see the interpreter
    with tempfile.TemporaryDirectory(prefix="gac-cg-") as tmp:
        prog = Path(tmp) / "run.py"
        prog.write_text(PROGRAM.format(bench=str(HERE)))
        cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={tmp}/cg.out", python, str(prog)]
        env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
        args = [task, controller, str(duration), json.dumps(options or {}), backend]
        proc = subprocess.run([*cmd, *args], env=env, capture_output=True, text=True)
    m_i = re.search(r"Collected\s*:\s*(\d+)", proc.stderr)
    m_c = re.search(r"CYCLES (\d+)", proc.stdout)
    if proc.returncode != 0 or not m_i or not m_c:
        raise RuntimeError(f"callgrind run failed ({proc.returncode}):\n{proc.stderr[-2000:]}\n{proc.stdout[-500:]}")
    return int(m_i.group(1)), int(m_c.group(1))


def per_cycle(tree: Path, args: argparse.Namespace, controller: str, options: dict, backend: str = "python") -> float:
    """Instructions per cycle of the loop (difference of a long and a short run)."""
    i0, n0 = count(tree, args.task, controller, args.short, options, backend)
    i1, n1 = count(tree, args.task, controller, args.long, options, backend)
    if n1 <= n0:
        raise RuntimeError(f"the long run ({n1} cycles) is not longer than the short one ({n0}): the run ended early")
    return (i1 - i0) / (n1 - n0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", default="cutting")
    ap.add_argument("--controller", default="gac")
    ap.add_argument("--reference", metavar="REV", help="also count this git revision")
    add_run_options(ap)
    ap.add_argument("--short", type=float, default=0.5, help="length of the short run, s")
    ap.add_argument("--long", type=float, default=2.0, help="length of the long run, s (the run must not end earlier)")
    ap.add_argument(
        "--backend",
        choices=("python", "auto", "c"),
        default="python",
        help="where the current tree's controller runs (auto: what gac simulate runs; the reference: python)",
    )
    args = ap.parse_args()
    if shutil.which("valgrind") is None:
        sys.exit("valgrind is not installed (apt-get install valgrind)")
    options = run_options(args)
    current = per_cycle(ROOT, args, args.controller, options, args.backend)
    what = ", ".join(f"{k}={v}" for k, v in [*options.items(), ("backend", args.backend)])
    print(f"current: {args.task}/{args.controller} {what}: {current / 1e3:.1f} k instructions per cycle")
    if args.reference:
        sys.path.insert(0, str(HERE))
        from _ref import export_revision

        with tempfile.TemporaryDirectory(prefix="gac-ref-") as tmp:
            tree = export_revision(args.reference, Path(tmp))
            ref_ctrl = args.reference_controller or args.controller
            ref = per_cycle(tree, args, ref_ctrl, options if args.reference_options else {})
        print(f"reference {args.reference}: {args.task}/{ref_ctrl}: {ref / 1e3:.1f} k instructions per cycle")
        print(f"instructions per cycle, current / reference: {current / ref:.3f}")


if __name__ == "__main__":
    main()
