"""What the command groups share: option parsing helpers and JSON output."""

from __future__ import annotations

import math
import os
import sys
import time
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


def parse_numbers(text: str, option: str, example: str) -> list[float]:
    """A comma-separated option (``--steps 0.01,0.005``, ``--gear 5,10,20``) as numbers, each finite
    and > 0; UsageError naming ``option`` and showing ``example`` otherwise."""
    try:
        numbers = [float(item) for item in text.split(",") if item.strip()]
    except ValueError:
        raise UsageError(f"{option} expects comma-separated numbers, e.g. {example}; got {text!r}") from None
    if not numbers or not all(math.isfinite(x) and x > 0 for x in numbers):
        raise UsageError(f"{option}: every value must be a finite number > 0; got {text!r}")
    return numbers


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


class ProgressBar:
    """A one-line progress bar on stderr: simulated time of the stop time [s] and communication
    steps per second of wall time, redrawn at most ten times a second. Call it with the simulated
    time after each step; ``close()`` ends the line."""

    WIDTH = 30

    def __init__(self, start_time: float, stop_time: float, stream=None):
        self.start_time, self.stop_time = start_time, stop_time
        self.stream = stream or sys.stderr
        self.steps, self.began, self.drawn, self.t = 0, time.perf_counter(), 0.0, start_time

    def __call__(self, t: float) -> None:
        self.steps, self.t = self.steps + 1, t
        now = time.perf_counter()
        if now - self.drawn >= 0.1:
            self.drawn = now
            self._draw(t, now)

    def _draw(self, t: float, now: float) -> None:
        span = self.stop_time - self.start_time
        done = min(max((t - self.start_time) / span, 0.0), 1.0) if span > 0 else 1.0
        filled = round(done * self.WIDTH)
        rate = self.steps / max(now - self.began, 1e-9)
        self.stream.write(f"\r[{'#' * filled}{'.' * (self.WIDTH - filled)}] t = {t:.3f} of {self.stop_time:g} s, "
                          f"{self.steps} steps, {rate:.0f} steps/s ")
        self.stream.flush()

    def close(self) -> None:
        self._draw(self.t, time.perf_counter())
        self.stream.write("\n")
        self.stream.flush()
