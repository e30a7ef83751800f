"""Reading task files: YAML with line numbers, then the pydantic schema.

Every problem is reported as ``file:line:column``, the field path and what
was expected (:class:`gac_cli.errors.Problem`).
"""

from __future__ import annotations

import difflib
import functools
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from gac_cli.errors import Location, Problem, TaskFileError
from gac_cli.taskfile.reading import (
    MAX_DEPTH,
    BoundedComposer,
    FileReadError,
    Yaml12Constructor,
    Yaml12Resolver,
    YamlParser,
    read_text,
)
from gac_cli.taskfile.schema import TaskFile

PathKey = tuple[Any, ...]


@dataclass
class SourceMap:
    """Where each value of a YAML document stands: field path -> (line, column), 1-based."""

    file: str
    marks: dict[PathKey, tuple[int, int]] = field(default_factory=dict)

    def locate(self, path: PathKey, message_field: str | None = None) -> Location:
        """Location of ``path``, or of its nearest ancestor present in the file."""
        p = tuple(path)
        while p and p not in self.marks:
            p = p[:-1]
        line, col = self.marks.get(p, (1, 1))
        return Location(self.file, line, col, message_field if message_field is not None else format_path(path))


def format_path(path: PathKey) -> str:
    """``phases[0].gains.k`` style field path."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _walk(
    node: yaml.Node,
    path: PathKey,
    marks: dict[PathKey, tuple[int, int]],
    dups: list[tuple[PathKey, yaml.Node, yaml.Node]] | None = None,
    complex_keys: list[tuple[PathKey, yaml.Node]] | None = None,
) -> None:
    """Record the position of every value; a block mapping or sequence stands at its key's line.

    Scalars are marked where the value starts (expression columns count from
    there); collections where their key is, which is the line a reader looks
    at for an error about the whole mapping ("required field is missing").
    Duplicate keys are collected in ``dups`` as (path, key, first key), keys
    that are collections (``? [a, b]``, ``? {a: 1}``: no field has such a
    name) in ``complex_keys`` as (path, key), and not walked into.
    """
    marks.setdefault(path, (node.start_mark.line + 1, node.start_mark.column + 1))
    if isinstance(node, yaml.MappingNode):
        seen: dict[Any, yaml.Node] = {}
        for key, value in node.value:
            if not isinstance(key, yaml.ScalarNode):
                if complex_keys is not None:
                    complex_keys.append((path, key))
                continue
            k = key.value
            if dups is not None:
                if k in seen:
                    dups.append((path + (k,), key, seen[k]))
                    continue
                seen[k] = key
            if isinstance(value, (yaml.MappingNode, yaml.SequenceNode)):
                marks[path + (k,)] = (key.start_mark.line + 1, key.start_mark.column + 1)
            _walk(value, path + (k,), marks, dups, complex_keys)
            # a key's own position is more useful for "unknown key" errors
            marks[path + (k, "__key__")] = (key.start_mark.line + 1, key.start_mark.column + 1)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _walk(item, path + (i,), marks, dups, complex_keys)


class _UniqueKeys:
    """Constructor mixin that rejects duplicate keys instead of keeping the last one."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, yaml.Node] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)  # type: ignore[attr-defined]
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None,
                    None,
                    f"duplicate key '{key}' (first at line {seen[key].start_mark.line + 1})",
                    key_node.start_mark,
                )
            seen[key] = key_node
        return super().construct_mapping(node, deep=deep)  # type: ignore[misc]


class TaskYamlLoader(BoundedComposer, YamlParser, _UniqueKeys, Yaml12Constructor, Yaml12Resolver):
    """The task files' YAML loader: bounded composition, YAML 1.2 scalars, no duplicate keys (:mod:`.reading`)."""

    def __init__(self, stream: str) -> None:
        YamlParser.__init__(self, stream)
        BoundedComposer.__init__(self)
        Yaml12Constructor.__init__(self)
        Yaml12Resolver.__init__(self)


def parse_yaml(text: str, file: str) -> tuple[Any, SourceMap]:
    """Parse YAML text into Python data and its source map; raises :class:`TaskFileError`."""
    smap = SourceMap(file)
    try:
        loader = TaskYamlLoader(text)
        try:
            node = loader.get_single_node()
        finally:
            loader.dispose()
        dups: list[tuple[PathKey, yaml.Node, yaml.Node]] = []
        complex_keys: list[tuple[PathKey, yaml.Node]] = []
        if node is not None:
            _walk(node, (), smap.marks, dups, complex_keys)
        if complex_keys:
            raise TaskFileError(
                [
                    Problem(
                        "invalid YAML: a key must be a name (a plain scalar such as 'name:'), not a "
                        + ("sequence" if isinstance(key, yaml.SequenceNode) else "mapping"),
                        Location(file, key.start_mark.line + 1, key.start_mark.column + 1, format_path(path)),
                    )
                    for path, key in complex_keys
                ]
            )
        if dups:
            raise TaskFileError(
                [
                    Problem(
                        f"invalid YAML: duplicate key '{key.value}' (first at line {first.start_mark.line + 1})",
                        Location(file, key.start_mark.line + 1, key.start_mark.column + 1, format_path(path)),
                    )
                    for path, key, first in dups
                ]
            )
        data = loader.construct_document(node) if node is not None else None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line, col = (mark.line + 1, mark.column + 1) if mark else (1, 1)
        context = str(exc.context) if exc.context else ""
        cm = exc.context_mark
        if (
            context
            and cm is not None
            and exc.problem_mark is not None
            and (cm.line, cm.column) != (exc.problem_mark.line, exc.problem_mark.column)
        ):
            context += f" (begun at line {cm.line + 1}, column {cm.column + 1})"
        msg = " ".join(m for m in (context, str(exc.problem) if exc.problem else "") if m) or str(exc)
        if "nesting depth" in msg:  # libyaml's own limit (PyYAML >= 6.0.4 wheels) can come before the composer's
            msg = f"collections nested deeper than the YAML parser allows (at most {MAX_DEPTH} levels are accepted): {msg}"
        raise TaskFileError([Problem(f"invalid YAML: {msg}", Location(file, line, col, ""))]) from None
    except yaml.YAMLError as exc:  # pragma: no cover - unmarked YAML errors are rare
        raise TaskFileError([Problem(f"invalid YAML: {exc}", Location(file, 1, 1, ""))]) from None
    return data, smap


@functools.lru_cache(maxsize=4)
def _known_keys(model: type[BaseModel] = TaskFile) -> frozenset[str]:
    """Every field name of a file format (for 'did you mean' hints)."""
    schema = model.model_json_schema()
    names = set(schema.get("properties", {}))
    for d in schema.get("$defs", {}).values():
        names |= set(d.get("properties", {}))
    return frozenset(names)


def _describe(err: Any, model: type[BaseModel] = TaskFile, what: str = "task") -> str:
    kind = err.get("type", "")
    msg = str(err.get("msg", ""))
    if kind == "extra_forbidden":
        key = str(err["loc"][-1]) if err.get("loc") else ""
        close = difflib.get_close_matches(key, sorted(_known_keys(model) - {key}), n=1, cutoff=0.75)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        schema_cmd = "gac schema" if what == "task" else f"gac schema {what}"
        return f"unknown key '{key}'{hint}: not part of the {what} format; check the spelling, see `{schema_cmd}`"
    if kind == "missing":
        field_ = tuple(str(x) for x in err.get("loc", ()))
        if what == "task" and field_[-2:] == ("robot", "q0_deg"):
            return (
                "required field is missing: the arm's start joints, deg; `gac q0 TASK` finds joints that put the "
                "tool on the task at sigma0 and prints the `q0_deg: [...]` line to paste under `robot:`"
            )
        return "required field is missing"
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    inp = err.get("input")
    if isinstance(inp, bool) and kind in _TYPE_ERRORS:
        return msg + f" (got the boolean {str(inp).lower()}; a boolean is never read as a number)"
    if isinstance(inp, str) and kind in _TYPE_ERRORS and inp.lower() in _YAML11_BOOLEANS:
        return msg + f" (got the word {inp!r}: YAML 1.2 reads yes/no/on/off as words, not as booleans or numbers)"
    if kind not in ("missing",) and not isinstance(inp, (dict, list)) and inp is not None:
        msg += f" (got {inp!r})"
    return msg


#: pydantic's error types for a value of the wrong type (strict mode: no coercion)
_TYPE_ERRORS = ("float_type", "int_type", "string_type", "list_type", "float_parsing", "int_parsing", "model_type")
_YAML11_BOOLEANS = ("yes", "no", "on", "off", "y", "n")
_TYPE_PHRASE = re.compile(r"^Input should be a valid (\w+)(.*)$", re.S)


def _merge_type_errors(problems: list[tuple[Problem, str]]) -> list[Problem]:
    """One problem per field for the branches of a union that all refused a value's type.

    ``rm: true`` against ``float | str`` gives "valid number" and "valid string"; the
    user gets "Input should be a valid number or string (got ...)".
    """
    out: list[Problem] = []
    merged: dict[str, tuple[Problem, list[str], str]] = {}
    for problem, kind in problems:
        m = _TYPE_PHRASE.match(problem.message) if kind in _TYPE_ERRORS else None
        if m is None:
            out.append(problem)
            continue
        field_ = problem.location.field
        if field_ not in merged:
            merged[field_] = (problem, [m.group(1)], m.group(2))
            out.append(problem)
        else:
            first, names, rest = merged[field_]
            if m.group(1) not in names:
                names.append(m.group(1))
            first.message = f"Input should be a valid {' or '.join(names)}{rest}"
    return out


def validation_problems(
    exc: ValidationError, smap: SourceMap, data: Any = None, model: type[BaseModel] = TaskFile, what: str = "task"
) -> list[Problem]:
    """Turn pydantic errors into located problems, one per distinct field.

    pydantic's ``loc`` holds union and discriminator tags (``'arc'`` twice for
    ``position: {arc: ...}``, ``'list[float]'``, ``'contact'``); the field path
    keeps only the parts that exist in the document ``data``, plus a final
    missing key. A validator may point inside its model with a ``loc`` tuple
    in the error context (see ``schema.located``).
    """
    problems: list[tuple[Problem, str]] = []
    seen: set[tuple[str, str]] = set()
    for err in exc.errors():
        loc = tuple(err["loc"])
        extra = (err.get("ctx") or {}).get("loc")
        if isinstance(extra, tuple):
            loc = loc + extra
        path = tuple(p for p in loc if isinstance(p, int) or not _is_union_tag(p, loc, smap))
        if data is not None:
            path = _data_path(path, data)
        if err.get("type") == "extra_forbidden":
            location = smap.locate(path + ("__key__",))
            location.field = format_path(path)
        else:
            location = smap.locate(path)
        message = _describe(err, model, what)
        key = (location.field, message)
        if key in seen:
            continue
        seen.add(key)
        problems.append((Problem(message, location), str(err.get("type", ""))))
    return _merge_type_errors(problems)


def _data_path(loc: PathKey, data: Any) -> PathKey:
    """The parts of ``loc`` that walk the document ``data`` (tags dropped), plus a final missing key."""
    node, out = data, []
    for i, part in enumerate(loc):
        last = i == len(loc) - 1
        if isinstance(part, int) and not isinstance(part, bool):
            if isinstance(node, list) and 0 <= part < len(node):
                node = node[part]
                out.append(part)
            elif last:
                out.append(part)
        elif isinstance(node, dict) and part in node:
            node = node[part]
            out.append(part)
        elif last and isinstance(node, dict) and not (out and part == out[-1]):
            out.append(part)  # a required key that is missing
        # anything else is a union or discriminator tag
    return tuple(out)


def _is_union_tag(part: Any, loc: tuple[Any, ...], smap: SourceMap) -> bool:
    s = str(part)
    return any(ch in s for ch in "[]") or s in ("str", "float", "int", "function-after", "constrained-str", "list")


def load_task_text(text: str, file: str = "<input>") -> tuple[TaskFile, SourceMap]:
    """Parse and validate a task from YAML text; raises :class:`TaskFileError` with located problems."""
    data, smap = parse_yaml(text, file)
    return validate_task_data(data, smap), smap


def validate_task_data(data: Any, smap: SourceMap) -> TaskFile:
    """The task of parsed YAML ``data`` (from :func:`parse_yaml`); raises :class:`TaskFileError` with located problems."""
    return validate_data(data, smap, TaskFile, "task", "name:, robot:, phases:, ...")


M = TypeVar("M", bound=BaseModel)


def validate_data(data: Any, smap: SourceMap, model: type[M], what: str, keys: str) -> M:
    """Parsed YAML ``data`` validated as ``model`` (a ``what`` file whose top level has ``keys``).

    Raises :class:`TaskFileError` with every problem located as ``file:line:column: field``.
    """
    if not isinstance(data, dict):
        raise TaskFileError([Problem(f"a {what} file must be a YAML mapping ({keys})", Location(smap.file, 1, 1, ""))])
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise TaskFileError(validation_problems(exc, smap, data, model, what)) from None


def load_document(text: str, file: str, model: type[M], what: str, keys: str) -> tuple[M, SourceMap]:
    """Parse YAML ``text`` and validate it as ``model``; raises :class:`TaskFileError` (located problems)."""
    data, smap = parse_yaml(text, file)
    return validate_data(data, smap, model, what, keys), smap


def load_task_file(path: str | Path) -> tuple[TaskFile, SourceMap]:
    """Read and validate a task file; raises :class:`TaskFileError`.

    Only a regular file of at most 1 MB is read (:func:`gac_cli.taskfile.reading.read_text`).
    """
    return load_task_text(read_file_text(path), str(path))


def read_file_text(path: str | Path) -> str:
    """The text of a regular file of at most 1 MB; :class:`TaskFileError` located at the file otherwise."""
    p = Path(path)
    try:
        return read_text(p)
    except FileReadError as exc:
        raise TaskFileError([Problem(str(exc), Location(str(p), 0, 0, ""))]) from None
