"""What the command groups share: option parsing helpers and JSON output."""

from __future__ import annotations

import math
import os
from pathlib import Path

#: Where ``build`` writes and ``run`` / ``validate`` look by default.
DEFAULT_BUILD_DIR = "build"


class UsageError(Exception):
    """A command-line option is malformed; the message names the option."""


def parse_sets(items: list[str]) -> dict:
    """``--set comp.var=value`` strings to {"comp.var": value}; numbers become floats."""
    values = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or "." not in key:
            raise UsageError(f"--set expects component.variable=value, got {item!r}")
        try:
            values[key] = float(text)
        except ValueError:
            values[key] = text
    return values


def json_safe(value):
    """NaN and infinity as null, numpy scalars as floats, recursively."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, float) or hasattr(value, "item"):
        value = float(value)
        return value if math.isfinite(value) else None
    return value


def check_writable(path: str | None, option: str, folder: bool = False) -> None:
    """Refuse, before any work, an output ``path`` (a file, or a ``folder``) that cannot be written."""
    if path is None:
        return
    target = Path(path)
    if target.exists() and target.is_dir() != folder:
        kinds = ("a file", "a folder") if folder else ("a folder", "a file")
        raise UsageError(f"{option} {path}: is {kinds[0]}, not {kinds[1]}")
    existing = target if target.exists() else next((p for p in target.absolute().parents if p.exists()), None)
    if existing is None or not os.access(existing, os.W_OK) or (existing != target and not existing.is_dir()):
        raise UsageError(f"{option} {path}: cannot write there ({existing} is not a writable folder)")
