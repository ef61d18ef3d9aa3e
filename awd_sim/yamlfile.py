"""Strict reading of the project's input text files (params, scenarios, thresholds, conventions, bag metadata).

Every file is checked before it is read: it must be a regular file (a FIFO, a device such as ``/dev/zero`` or a
directory is refused at once, without opening it) no larger than ``max_bytes``; YAML is then parsed with a loader
that rejects a key given twice in one mapping (PyYAML keeps the last silently) and nesting deeper than
:data:`MAX_YAML_DEPTH`. The limits:

* :data:`MAX_YAML_BYTES` = 1 MiB: a vehicle file is about 5 kB; libyaml takes 2-3 s per MB on a loaded 2-core
  machine, so a larger file is refused instead of parsed for minutes;
* :data:`MAX_YAML_DEPTH` = 64 nested mappings or sequences (the deepest project file has 6).

This module imports nothing of awd_sim, so every reader (``awd_sim.conventions`` included) can use it; the
errors it raises are the caller's (``error=``), with a message naming the file and what was expected.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Any

import yaml

__all__ = ["MAX_YAML_BYTES", "MAX_YAML_DEPTH", "read_text_file", "load_yaml", "parse_yaml"]

MAX_YAML_BYTES = 1 << 20
MAX_YAML_DEPTH = 64

_Base: type = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _DuplicateKey(Exception):
    def __init__(self, key: object, line: int, first_line: int) -> None:
        super().__init__(key, line, first_line)
        self.key, self.line, self.first_line = key, line, first_line


class _StrictLoader(_Base):  # type: ignore[misc, valid-type]
    """Safe loader that refuses a key given twice in one mapping (merge keys ``<<`` excepted)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: dict[object, int] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=True)
            try:
                first = seen.get(key)
            except TypeError:  # an unhashable key: the base class reports it
                break
            line = key_node.start_mark.line + 1
            if first is not None:
                raise _DuplicateKey(key, line, first)
            seen[key] = line
        return super().construct_mapping(node, deep=deep)


def read_text_file(
    path: str | Path, expected: str, error: type[Exception] = ValueError, max_bytes: int | None = None
) -> str:
    """The UTF-8 text of ``path`` (a BOM is dropped); raises ``error`` naming the file and ``expected`` for a
    missing file, a directory, anything that is not a regular file (FIFO, device: refused before it is opened, so
    nothing blocks), a file larger than ``max_bytes``, an unreadable, binary or non-UTF-8 file."""
    file = str(path)
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise error(f"{file}: file not found; expected {expected}") from None
    except OSError as e:
        raise error(f"{file}: cannot read ({e.strerror or e}); expected {expected}") from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"{file}: is a directory; expected {expected}")
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{file}: not a regular file (a FIFO, socket or device); expected {expected}")
    if max_bytes is not None and st.st_size > max_bytes:
        raise error(f"{file}: {st.st_size} bytes, larger than the limit of {max_bytes} bytes; expected {expected}")
    try:
        with open(p, "rb") as f:
            data = f.read() if max_bytes is None else f.read(max_bytes + 1)
    except OSError as e:
        raise error(f"{file}: cannot read ({e.strerror or e}); expected {expected}") from None
    if max_bytes is not None and len(data) > max_bytes:  # grew while being read
        raise error(f"{file}: larger than the limit of {max_bytes} bytes; expected {expected}")
    if b"\x00" in data:
        raise error(f"{file}: binary file (contains NUL bytes); expected {expected} as UTF-8 text")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise error(
            f"{file}: not UTF-8 text (byte 0x{data[e.start]:02x} at offset {e.start}); expected {expected} as UTF-8"
        ) from None


def _depth(text: str, file: str, error: type[Exception], limit: int) -> None:
    """Refuse nesting deeper than ``limit`` from libyaml's event stream (iterative: no recursion, no C stack)."""
    depth = 0
    for ev in yaml.parse(text, Loader=_Base):
        if isinstance(ev, yaml.CollectionStartEvent):
            depth += 1
            if depth > limit:
                line = ev.start_mark.line + 1 if ev.start_mark else "?"
                raise error(f"{file}: line {line}: nested deeper than {limit} levels; expected a flat params layout")
        elif isinstance(ev, yaml.CollectionEndEvent):
            depth -= 1


def parse_yaml(text: str, file: str, error: type[Exception] = ValueError, max_depth: int = MAX_YAML_DEPTH) -> Any:
    """``text`` parsed as YAML (safe types only); a syntax error, a duplicate key, too deep a nesting raises
    ``error`` with a one-line message naming ``file``, the line and the key."""
    try:
        _depth(text, file, error, max_depth)
        return yaml.load(text, Loader=_StrictLoader)
    except _DuplicateKey as e:
        raise error(
            f"{file}: line {e.line}: duplicate key {e.key!r} (first given on line {e.first_line}); "
            "expected each key once per mapping"
        ) from None
    except yaml.YAMLError as e:
        one_line = " ".join(str(e).split())
        raise error(f"{file}: not valid YAML: {one_line}") from None
    except RecursionError:
        raise error(f"{file}: nested too deeply; expected a flat params layout") from None


def load_yaml(
    path: str | Path, expected: str, error: type[Exception] = ValueError, max_bytes: int = MAX_YAML_BYTES
) -> Any:
    """Read (:func:`read_text_file`, at most ``max_bytes``) and parse (:func:`parse_yaml`) a YAML file."""
    return parse_yaml(read_text_file(path, expected, error, max_bytes), str(path), error)
