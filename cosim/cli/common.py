"""What the command groups share: option parsing helpers and JSON output."""

from __future__ import annotations

import math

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
