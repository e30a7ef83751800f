"""Reading YAML task files safely: regular files only, a size cap, bounded composition, YAML 1.2 scalars.

What a hostile or careless file can no longer do:

* block on a FIFO or read a device forever: only regular files are opened
  (:func:`read_text`), and at most :data:`MAX_FILE_BYTES` of them;
* expand aliases without bound ("billion laughs") or nest without bound:
  the composer counts every node an alias repeats and the nesting depth
  *while it builds the document* and stops at :data:`MAX_NODES` /
  :data:`MAX_DEPTH`, at the line where the bound was passed; an alias to a
  node that contains it (a recursive structure) is an error;
* turn words into numbers: plain scalars are resolved by the YAML 1.2 core
  schema (``true``/``false`` are booleans, ``yes``/``no``/``on``/``off``
  are strings, ``010`` is ten, ``1e-3`` is a number, ``1:30`` a string),
  and integers have at most :data:`MAX_INT_DIGITS` digits;
* merge mappings with ``<<``: merge keys are not part of YAML 1.2 and are
  refused with a message (write the keys out, or share values as
  ``constants``).

libyaml (PyYAML's C extension) scans and parses when it is installed; the
document is composed by PyYAML's Python composer either way, because the C
composer recurses without a depth check.
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path
from typing import Any

import yaml
from yaml.composer import Composer, ComposerError
from yaml.constructor import ConstructorError, SafeConstructor
from yaml.resolver import BaseResolver

try:  # libyaml scans and parses in C where PyYAML was built with it (several times faster)
    from yaml._yaml import CParser as YamlParser
except ImportError:  # pragma: no cover - PyYAML without libyaml
    from yaml.parser import Parser
    from yaml.reader import Reader
    from yaml.scanner import Scanner

    class YamlParser(Reader, Scanner, Parser):  # type: ignore[no-redef]
        """The pure-Python reader, scanner and parser of PyYAML."""

        def __init__(self, stream: str) -> None:
            Reader.__init__(self, stream)
            Scanner.__init__(self)
            Parser.__init__(self)


MAX_FILE_BYTES = 1_000_000
"""Largest task file read (1 MB; the library's files are 2-4 kB)."""

MAX_NODES = 20_000
"""Largest number of YAML nodes of a document, aliases counted with all they repeat (a library file has 130-230;
a 100 x 100 matrix constant 10,100)."""

MAX_DEPTH = 64
"""Deepest nesting of YAML collections (the library's files nest 7 levels)."""

MAX_INT_DIGITS = 400
"""Longest integer literal, in digits (a float holds at most 309)."""

MERGE_KEY_MESSAGE = (
    "YAML merge keys (<<) are not supported (they are not part of YAML 1.2): "
    "write the keys out, or share values through `constants`"
)


class FileReadError(Exception):
    """A file that is not read: not found, not a regular file, too large, not UTF-8 text (message says which)."""


_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a named pipe (FIFO)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def _kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def read_text(path: str | Path, max_bytes: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of a regular file of at most ``max_bytes`` bytes; FileReadError otherwise.

    The file is stat'ed before it is opened (a FIFO or device is never
    opened), opened non-blocking and stat'ed again (a file swapped in
    between is caught), and read up to ``max_bytes + 1`` bytes.
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise FileReadError("file not found") from None
    except (OSError, ValueError) as exc:  # ValueError: an embedded NUL byte
        raise FileReadError(f"cannot read file: {exc}") from None
    _check_regular(p, st, max_bytes)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(p, flags)
    except OSError as exc:
        raise FileReadError(f"cannot read file: {exc}") from None
    try:
        _check_regular(p, os.fstat(fd), max_bytes)
        with os.fdopen(fd, "rb", closefd=False) as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise FileReadError(f"cannot read file: {exc}") from None
    finally:
        os.close(fd)
    if len(data) > max_bytes:
        raise FileReadError(_too_large(max_bytes))
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FileReadError(
            f"not UTF-8 text: byte {exc.start} ({data[exc.start : exc.start + 1]!r}) cannot be decoded"
        ) from None


def _check_regular(p: Path, st: os.stat_result, max_bytes: int) -> None:
    if not stat.S_ISREG(st.st_mode):
        link = ""
        try:
            if p.is_symlink():
                link = f" (a symbolic link to {os.readlink(p)})"
        except OSError:  # the link's target is only a hint in the message: the error stands without it
            pass
        raise FileReadError(f"not a regular file: it is {_kind(st.st_mode)}{link}; give a YAML task file")
    if st.st_size > max_bytes:
        raise FileReadError(_too_large(max_bytes, st.st_size))


def _too_large(max_bytes: int, size: int | None = None) -> str:
    got = f" ({size / 1e6:.1f} MB)" if size is not None else ""
    return f"file too large{got}: task files are read up to {max_bytes / 1e6:g} MB"


# ------------------------------------------------------------ YAML 1.2 core schema


class Yaml12Resolver(BaseResolver):
    """Implicit tags of plain scalars by the YAML 1.2 core schema (not PyYAML's YAML 1.1 rules)."""


Yaml12Resolver.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
)
Yaml12Resolver.add_implicit_resolver(
    "tag:yaml.org,2002:int", re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$"), list("-+0123456789")
)
Yaml12Resolver.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
        r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"
    ),
    list("-+0123456789."),
)
Yaml12Resolver.add_implicit_resolver(
    "tag:yaml.org,2002:null", re.compile(r"^(?:~|null|Null|NULL|)$"), ["~", "n", "N", ""]
)


class Yaml12Constructor(SafeConstructor):
    """SafeConstructor with YAML 1.2 integers and floats (no sexagesimal, no leading-zero octal, no ``_``)."""

    def construct_yaml_int(self, node: yaml.ScalarNode) -> int:
        text = str(self.construct_scalar(node))
        digits = text.lstrip("+-")
        if len(digits) > MAX_INT_DIGITS:
            raise ConstructorError(
                None,
                None,
                f"integer with {len(digits)} digits: too large for a task file (at most {MAX_INT_DIGITS})",
                node.start_mark,
            )
        try:
            if digits.startswith("0o"):
                value = int(digits[2:], 8)
            elif digits.startswith("0x"):
                value = int(digits[2:], 16)
            else:
                value = int(digits, 10)
        except ValueError:
            raise ConstructorError(None, None, f"not an integer: {text!r}", node.start_mark) from None
        return -value if text.startswith("-") else value

    def construct_yaml_float(self, node: yaml.ScalarNode) -> float:
        text = str(self.construct_scalar(node))
        low = text.lower().lstrip("+")
        if low in (".inf", "-.inf", ".nan"):
            return {".inf": float("inf"), "-.inf": float("-inf"), ".nan": float("nan")}[low]
        if len(text) > MAX_INT_DIGITS:
            raise ConstructorError(
                None, None, f"number with {len(text)} characters: too long for a task file", node.start_mark
            )
        try:
            return float(text)
        except ValueError:
            raise ConstructorError(None, None, f"not a number: {text!r}", node.start_mark) from None


Yaml12Constructor.add_constructor("tag:yaml.org,2002:int", Yaml12Constructor.construct_yaml_int)
Yaml12Constructor.add_constructor("tag:yaml.org,2002:float", Yaml12Constructor.construct_yaml_float)


class BoundedComposer(Composer):
    """PyYAML's composer with bounds checked while the document is built.

    ``self._nodes`` counts the nodes of the document as if every alias were
    written out (an alias adds the size of the node it repeats), so a
    "billion laughs" document stops at the alias that passes
    :data:`MAX_NODES`; ``self._depth`` is the current nesting.
    """

    def compose_document(self) -> Any:
        self._nodes = 0
        self._depth = 0
        self._sizes: dict[str, int] = {}
        self._open: set[str] = set()
        return super().compose_document()

    def _count(self, n: int, mark: Any) -> None:
        self._nodes += n
        if self._nodes > MAX_NODES:
            raise ComposerError(
                None,
                None,
                f"the document expands to more than {MAX_NODES} nodes (an alias counts as everything it repeats): "
                "an alias bomb, or far more data than a task holds",
                mark,
            )

    def compose_node(self, parent: Any, index: Any) -> Any:
        event = self.peek_event()
        if self.check_event(yaml.AliasEvent):
            anchor = event.anchor
            if anchor in self._open:
                raise ComposerError(
                    None,
                    None,
                    f"alias *{anchor} refers to a node that contains it (a recursive structure)",
                    event.start_mark,
                )
            if anchor in self._sizes:
                self._count(self._sizes[anchor], event.start_mark)
            return super().compose_node(parent, index)
        anchor = getattr(event, "anchor", None)
        self._depth += 1
        if self._depth > MAX_DEPTH:
            raise ComposerError(None, None, f"collections nested deeper than {MAX_DEPTH} levels", event.start_mark)
        start = self._nodes
        if anchor is not None:
            self._open.add(anchor)
        self._count(1, event.start_mark)
        try:
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
            if anchor is not None:
                self._open.discard(anchor)
        if anchor is not None:
            self._sizes[anchor] = self._nodes - start
        if isinstance(node, yaml.MappingNode):
            for key, _ in node.value:
                if key.tag == "tag:yaml.org,2002:merge" or (
                    isinstance(key, yaml.ScalarNode)
                    and key.value == "<<"
                    and not key.style  # plain: style None (Python parser) or "" (libyaml)
                ):
                    raise ComposerError(None, None, MERGE_KEY_MESSAGE, key.start_mark)
        return node
