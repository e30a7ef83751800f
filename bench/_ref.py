"""Run a bench script against another git revision of this repository, in the same bench run.

A speed claim ("no slower than before") needs both numbers from one run on
one machine: this exports ``REV`` (``git archive``) into a temporary folder and
runs the same script there, with ``PYTHONPATH`` pointing at that copy, so the
reference and the current code are timed back to back.

    from _ref import run_at_revision
    out = run_at_revision("HEAD~1", "bench/simulate.py", ["--json"])
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def export_revision(rev: str, dest: Path) -> Path:
    """Extract ``rev``'s tree into ``dest`` and return it (raises CalledProcessError for an unknown revision)."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", rev], check=True, capture_output=True)
    tar_path = dest / "ref.tar"
    tar_path.write_bytes(archive.stdout)
    with tarfile.open(tar_path) as tar:
        tar.extractall(dest / "tree", filter="data")
    return dest / "tree"


def run_at_revision(rev: str, script: str, args: list[str], script_from_current: bool = False) -> str:
    """Stdout of ``python SCRIPT ARGS`` run against ``rev``'s package.

    ``script_from_current``: run this checkout's copy of the script (when the
    script is new and ``rev`` does not have it) with ``rev``'s package.
    """
    with tempfile.TemporaryDirectory(prefix="gac-ref-") as tmp:
        tree = export_revision(rev, Path(tmp))
        env = dict(os.environ, PYTHONPATH=str(tree))
        path = (ROOT if script_from_current else tree) / script
        proc = subprocess.run([sys.executable, str(path), *args], env=env, cwd=tree, capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"{script} at {rev} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
        return proc.stdout


def add_run_options(ap: argparse.ArgumentParser) -> None:
    """The options of a run that bench scripts share: the reference's controller name, operator and delay."""
    ap.add_argument("--reference-controller", help="the controller's name in the reference (e.g. gac for gac-paper)")
    ap.add_argument(
        "--reference-options",
        action="store_true",
        help="pass --operator/--delay to the reference too (when it has them; older revisions have neither)",
    )
    ap.add_argument("--operator", help="operator model (default: the package's default)")
    ap.add_argument("--delay", type=int, help="actuation delay in cycles (default: the package's, FRI: 1)")


def run_options(args: argparse.Namespace) -> dict[str, object]:
    """The ``simulate()`` keywords of :func:`add_run_options`'s options (``operator``, ``delay_cycles``)."""
    options: dict[str, object] = {}
    if args.operator:
        options["operator"] = args.operator
    if args.delay is not None:
        options["delay_cycles"] = args.delay
    return options
