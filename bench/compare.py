"""Wall time of the README's main job, ``gac compare gac dc``, against a reference revision, in the same bench run.

Runs ``python -m gac_cli compare gac dc --out DIR --json`` (17 subjects, both cores) for this
checkout with its defaults, for this checkout with the Python loop (``GAC_LOOP_BACKEND=python``,
the same controllers and person), and for ``--reference REV`` (default ``a711d1e``, the tree
before the fast path by default: the Python controller, person and loop), each ``--repeats``
times, the fastest kept; prints the wall times, the ratio reference / current, and whether the
per-subject tables (``subjects.csv``) are byte-identical between the C loop and the Python loop.

    python bench/compare.py [--reference a711d1e] [--repeats 1] [--json] [-- EXTRA compare OPTIONS]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _ref import ROOT, export_revision


def run_compare(tree: Path, out: Path, extra: list[str], env: dict[str, str] | None = None) -> dict:
    """One ``gac compare gac dc`` of the package in ``tree``: wall time, the csv's hash, what ran."""
    full = dict(os.environ, PYTHONPATH=str(tree), **(env or {}))
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "gac_cli", "compare", "gac", "dc", "--out", str(out), "--json", *extra],
        cwd=tree, env=full, capture_output=True, text=True,
    )  # fmt: skip
    wall = time.perf_counter() - t0
    if proc.returncode not in (0, 1):
        raise RuntimeError(f"compare in {tree} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    csv = (out / "subjects.csv").read_bytes()
    data = json.loads(proc.stdout)
    return {"wall_s": wall, "subjects_csv_sha256": hashlib.sha256(csv).hexdigest(), "backends": data.get("backends")}


def best_of(repeats: int, tree: Path, tmp: Path, label: str, extra: list[str], env: dict[str, str] | None = None):
    runs = [run_compare(tree, tmp / f"{label}{i}", extra, env) for i in range(repeats)]
    return min(runs, key=lambda r: r["wall_s"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reference", default="a711d1e", help="the revision to compare with (default a711d1e)")
    ap.add_argument("--repeats", type=int, default=1, help="runs of each; the fastest is kept")
    ap.add_argument("--json", action="store_true", help="print the measurements as JSON only")
    ap.add_argument("extra", nargs="*", help="more options of gac compare (after --)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="gac-bench-compare-") as name:
        tmp = Path(name)
        ref_tree = export_revision(args.reference, tmp)
        out = {
            "current": best_of(args.repeats, ROOT, tmp, "cur", args.extra),
            "current_python_loop": best_of(args.repeats, ROOT, tmp, "pyl", args.extra, {"GAC_LOOP_BACKEND": "python"}),
            "reference": best_of(args.repeats, ref_tree, tmp, "ref", args.extra) | {"revision": args.reference},
        }
    out["speedup_reference_over_current"] = out["reference"]["wall_s"] / out["current"]["wall_s"]
    out["c_loop_csv_equals_python_loop_csv"] = (
        out["current"]["subjects_csv_sha256"] == out["current_python_loop"]["subjects_csv_sha256"]
    )
    if args.json:
        print(json.dumps(out, indent=2))
        return
    for key in ("current", "current_python_loop", "reference"):
        r = out[key]
        print(f"{key:<20} {r['wall_s']:7.1f} s  subjects.csv {r['subjects_csv_sha256'][:12]}  {r.get('backends')}")
    print(f"speed-up, reference {args.reference} / current: {out['speedup_reference_over_current']:.2f}x")
    print(f"subjects.csv of the C loop == the Python loop's: {out['c_loop_csv_equals_python_loop_csv']}")


if __name__ == "__main__":
    main()
