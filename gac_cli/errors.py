"""Exceptions with a location, so the CLI can report ``file:line:column``.

Every error gac raises for bad input derives from :class:`GacError`; the CLI
turns it into a message and a non-zero exit, never a traceback.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import TypeVar

T = TypeVar("T")


class GacError(Exception):
    """Base class of every error gac reports to a user."""


@dataclass
class Location:
    """Where in a task file something is: 1-based line and column."""

    file: str = "<input>"
    line: int = 0
    column: int = 0
    field: str = ""

    def __str__(self) -> str:
        where = f"{self.file}:{self.line}:{self.column}" if self.line else self.file
        return f"{where}: {self.field}" if self.field else where


@dataclass
class Problem:
    """One located problem in a task file (a row of ``gac validate``'s errors)."""

    message: str
    location: Location = field(default_factory=Location)

    def as_dict(self) -> dict[str, object]:
        """JSON shape of ``gac validate --json``'s ``errors`` entries."""
        return {
            "file": self.location.file,
            "line": self.location.line,
            "column": self.location.column,
            "field": self.location.field,
            "message": self.message,
        }

    def __str__(self) -> str:
        return f"{self.location}: {self.message}"


class TaskFileError(GacError):
    """A task file is malformed; holds one or more located problems."""

    def __init__(self, problems: list[Problem]):
        self.problems = problems
        super().__init__("\n".join(str(p) for p in problems))


class ExpressionError(GacError):
    """An expression in a task file cannot be parsed or names something unknown.

    ``column`` is the 0-based offset inside the expression string.
    """

    def __init__(self, message: str, column: int = 0):
        self.column = column
        super().__init__(message)


class NumericalError(GacError):
    """Numerical trouble that must be reported, not hidden (psi >= 1, NaN, solver failure)."""


class UnknownNameError(GacError, ValueError):
    """A name (controller, solver, task, phase, frame, operator, ...) that is not one of the valid ones.

    The message lists every valid name and, when one is close, suggests it::

        unknown controller 'gca'; valid: gac, gc, dc (did you mean 'gac'?)
    """

    def __init__(self, kind: str, name: object, valid: Iterable[str], context: str = "", suggestion: str | None = None):
        self.kind = kind
        self.name = str(name)
        self.valid = list(valid)
        # ``suggestion``: the caller knows better than spelling (a dotted field whose last part is another's)
        close = [suggestion] if suggestion else difflib.get_close_matches(self.name, self.valid, n=1, cutoff=0.6)
        where = f" {context}" if context else ""
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        listing = ", ".join(self.valid) if self.valid else "none"
        super().__init__(f"unknown {kind} '{self.name}'{where}; valid: {listing}{hint}")


def lookup(registry: Mapping[str, T], kind: str, name: str) -> T:
    """``registry[name]``, or :class:`UnknownNameError` naming ``kind`` and listing the valid names."""
    try:
        return registry[name]
    except KeyError:
        raise UnknownNameError(kind, name, registry) from None
