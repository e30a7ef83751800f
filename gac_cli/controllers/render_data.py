"""Regenerate the render-bound tables shipped with gac: ``python -m gac_cli.controllers.render_data``.

:class:`~gac_cli.controllers.safety.RenderTable` computes a table on first
use (seconds for a delay margin of two) and keeps it in gac's cache folder;
the tables of the default :class:`~gac_cli.controllers.safety.LoopSpec`
for the delays and margins in use ship in ``render_tables.npz`` so that no
command waits for them. ``tests/test_robust.py`` recomputes some entries and
checks them against the file: rerun this after changing the bound (and bump
``TABLE_VERSION``).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from gac_cli.controllers.safety import (
    RENDER_DATA,
    SHIPPED_DELAYS,
    SHIPPED_MARGINS,
    LoopSpec,
    compute_table,
    table_key,
)


def generate(path: Path) -> dict[str, np.ndarray]:
    """Compute every shipped table and write them to ``path`` (npz, one array per :func:`table_key`)."""
    tables = {}
    for d in SHIPPED_DELAYS:
        for m in SHIPPED_MARGINS:
            t0 = time.perf_counter()
            spec = LoopSpec(d, m)
            tables[table_key(spec)] = compute_table(spec)
            print(f"delay {d}, margin {m}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    np.savez_compressed(path, **tables)  # type: ignore[arg-type]  # numpy stubs type **kwds as the flag
    return tables


if __name__ == "__main__":
    generate(Path(__file__).resolve().parent / RENDER_DATA)
