"""Writing results: plain YAML/JSON values, and files written whole or not at all.

:func:`yaml_safe` turns dataclasses, arrays, paths, enums... into plain
values; :func:`write_yaml` and :func:`write_json` write them.
:func:`atomic_write_text` (and :func:`atomic_replace`, for files another
library writes) writes a file so that a reader, or a program started after a
crash or a kill, sees the old content or the new one, never a part; a
Ctrl-C or SIGTERM that arrives while they write waits until the file is
complete (:func:`~train.common.signals.deferred_interrupts`).
:func:`load_yaml` reads YAML as ``yaml.safe_load`` does, but refuses aliases
(``*name``: a few hundred bytes of them can stand for gigabytes) and nesting
deeper than :data:`YAML_MAX_DEPTH`.
"""

from __future__ import annotations

import json
import math
import os
import uuid
from collections.abc import Callable, Mapping
from dataclasses import fields, is_dataclass
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from train.common.signals import deferred_interrupts

__all__ = [
    "YAML_MAX_DEPTH",
    "atomic_replace",
    "atomic_write_text",
    "load_yaml",
    "write_json",
    "write_yaml",
    "yaml_safe",
]

YAML_MAX_DEPTH = 64
"""Deepest nesting of lists and mappings :func:`load_yaml` accepts."""


class _NoAliasLoader(yaml.SafeLoader):
    # yaml.SafeLoader without aliases, and with a bounded depth: every node of
    # the tree is written out in the text, so the tree is as big as the text.
    def __init__(self, stream: Any) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(
                None, None, f"YAML aliases (*{event.anchor}) are not accepted", event.start_mark
            )
        self._depth += 1
        try:
            if self._depth > YAML_MAX_DEPTH:
                raise yaml.composer.ComposerError(
                    None, None, f"YAML nested deeper than {YAML_MAX_DEPTH} levels",
                    self.peek_event().start_mark,
                )  # fmt: skip
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def load_yaml(text: str | bytes | Any) -> Any:
    """Parse YAML with the safe loader, refusing aliases and deep nesting.

    Parameters
    ----------
    text : str, bytes or file
        The YAML document.

    Returns
    -------
    object
        Plain values (``yaml.safe_load``'s), None for an empty document.

    Raises
    ------
    yaml.YAMLError
        For invalid YAML, an alias (``*name``; anchors are harmless but
        useless without one) or nesting deeper than :data:`YAML_MAX_DEPTH`:
        the message's first line says which.
    """
    return yaml.load(text, Loader=_NoAliasLoader)  # a SafeLoader subclass


def yaml_safe(value: Any) -> Any:
    """Convert a value to plain YAML/JSON types (dicts, lists, str, numbers, bool, None).

    Dataclasses become dicts of their fields (with a ``type`` entry), tuples
    and arrays lists, paths and enums strings, non-finite floats strings,
    classes and functions their qualified names, anything else its repr.

    Parameters
    ----------
    value : object
        The value.

    Returns
    -------
    object
        The converted value.
    """
    if value is None or isinstance(value, bool | str | int):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else str(value)
    if isinstance(value, np.generic):
        return yaml_safe(value.item())
    if isinstance(value, np.ndarray):
        return yaml_safe(value.tolist())
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, Enum):
        return str(value.value)
    if isinstance(value, Mapping):
        return {str(k): yaml_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple | set | frozenset):
        return [yaml_safe(v) for v in value]
    if is_dataclass(value) and not isinstance(value, type):
        out = {"type": type(value).__name__}
        out.update({f.name: yaml_safe(getattr(value, f.name)) for f in fields(value)})
        return out
    if isinstance(value, type) or callable(value):
        module = getattr(value, "__module__", "")
        name = getattr(value, "__qualname__", repr(value))
        return f"{module}.{name}" if module else name
    return repr(value)


def write_yaml(path: str | Path, data: Any) -> None:
    """Write ``data`` (made :func:`yaml_safe`) as YAML, keys in insertion order."""
    Path(path).write_text(yaml.safe_dump(yaml_safe(data), sort_keys=False))


def write_json(path: str | Path, data: Any) -> None:
    """Write ``data`` (made :func:`yaml_safe`) as indented JSON."""
    Path(path).write_text(json.dumps(yaml_safe(data), indent=2) + "\n")


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write a file so that readers see the old content or the new one, never a part.

    The text goes to a temporary file in the same folder, is flushed to disk
    and renamed over ``path`` (``os.replace``, atomic on POSIX filesystems).

    Parameters
    ----------
    path : str or Path
        Destination (its folder is created).
    text : str
        Content.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:12]}.tmp")
    with deferred_interrupts():
        try:
            with tmp.open("w") as handle:
                handle.write(text)
                handle.flush()
                os.fsync(handle.fileno())
            os.replace(tmp, path)
        finally:
            if tmp.exists():
                tmp.unlink()
    return path


def atomic_replace(path: str | Path, write: Callable[[Path], Any]) -> Path:
    """Have ``write(tmp)`` write a file, then rename it over ``path`` (all or nothing).

    For files a library writes itself (an SB3 model, pickled statistics): a
    kill during ``write`` leaves ``path`` as it was, and a Ctrl-C or SIGTERM
    is held back until the file is written
    (:func:`~train.common.signals.deferred_interrupts`): an interrupted
    writer could leave an exception of its own instead of the interrupt.

    Parameters
    ----------
    path : str or Path
        Destination (its folder must exist).
    write : callable
        ``write(tmp)`` writes the whole file to ``tmp`` (same folder, same suffix).

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{uuid.uuid4().hex[:12]}.tmp{path.suffix}")
    with deferred_interrupts():
        try:
            write(tmp)
            os.replace(tmp, path)
        finally:
            if tmp.exists():
                tmp.unlink()
    return path
