"""The package's layers, lowest first, and the check that imports only go down (docs/design.md, "Layers").

A module may import modules of its own unit (sub-package) and of any lower
layer, never of a higher layer or of another unit in its own layer (the
units of one layer are independent siblings). The foundations (errors,
pose, quaternion, typing) form one unit. Every ``import`` statement counts,
those inside functions included: a lazy import is still an edge.
``tests/test_layers.py`` runs :func:`violations` over the package.
"""

from __future__ import annotations

import ast
from pathlib import Path
from typing import NamedTuple

PACKAGE = "gac_cli"

#: lowest first; names in one tuple are independent units of the same layer
LAYERS: tuple[tuple[str, ...], ...] = (
    ("foundations",),  # errors, pose, quaternion, typing, layers
    ("taskfile",),
    ("task",),
    ("codegen",),
    ("nearest", "robot"),
    ("controllers",),
    ("sim",),
    ("analysis", "export"),  # export: the C library of a task (above sim: it records runs, emulates a contact sensor)
    ("app",),
    ("cli",),
)
FOUNDATIONS = ("errors", "pose", "quaternion", "typing", "layers")
#: modules outside the layers: the package root (public re-exports), ``python -m gac_cli``, the data package
OUTSIDE = ("", "__main__", "task_library")


class Edge(NamedTuple):
    """``source`` (a module, dotted) imports ``target`` at ``file:line``."""

    source: str
    target: str
    file: str
    line: int


def unit_of(module: str) -> str | None:
    """The unit of a dotted module name (``gac_cli.sim.run`` -> ``sim``), None outside the layers."""
    parts = module.split(".")
    if parts[0] != PACKAGE:
        return None
    top = parts[1] if len(parts) > 1 else ""
    if top in OUTSIDE:
        return None
    return "foundations" if top in FOUNDATIONS else top


def layer_of(unit: str) -> int:
    """Index of ``unit`` in :data:`LAYERS`; ValueError for a unit no layer names (a new sub-package must be placed)."""
    for i, units in enumerate(LAYERS):
        if unit in units:
            return i
    raise ValueError(f"sub-package or module '{unit}' is in no layer of gac_cli.layers.LAYERS; add it there")


def imports(root: Path) -> list[Edge]:
    """Every import of the package at ``root`` (the ``gac_cli`` folder) of another ``gac_cli`` module."""
    edges: list[Edge] = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root.parent).with_suffix("")
        parts = list(rel.parts)
        is_pkg = parts[-1] == "__init__"
        if is_pkg:
            parts = parts[:-1]
        module = ".".join(parts)
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        for node in ast.walk(tree):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = parts if is_pkg else parts[:-1]
                    base = base[: len(base) - (node.level - 1)]
                    mod = ".".join([*base, *([node.module] if node.module else [])])
                else:
                    mod = node.module or ""
                targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
            for t in targets:
                if t.split(".")[0] == PACKAGE:
                    edges.append(Edge(module, t, str(path), getattr(node, "lineno", 0)))
    return edges


def violations(edges: list[Edge]) -> list[str]:
    """The edges that go up a layer or across to a sibling unit, one readable line each."""
    out: dict[tuple[str, int], str] = {}  # one line per import statement
    for e in edges:
        a, b = unit_of(e.source), unit_of(e.target)
        if a is None or b is None or a == b or (e.file, e.line) in out:
            continue
        la, lb = layer_of(a), layer_of(b)
        if lb > la:
            out[e.file, e.line] = (
                f"{e.file}:{e.line}: {e.source} ({a}, layer {la}) imports {e.target} ({b}, layer {lb}): up"
            )
        elif lb == la:
            out[e.file, e.line] = f"{e.file}:{e.line}: {e.source} imports {e.target}: sibling units '{a}' and '{b}'"
    return sorted(out.values())
