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
    if not numbers:
        raise UsageError(f"{option}: empty list; give comma-separated numbers, e.g. {example}")
    if not all(math.isfinite(x) and x > 0 for x in numbers):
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
    """Refuse, before any work, an output ``path`` (a file, or a ``folder``) that cannot be written: a
    file's folder must exist; a folder is created with its parents."""
    if path is None:
        return
    target = Path(path)
    if target.exists() and target.is_dir() != folder:
        kinds = ("a file", "a folder") if folder else ("a folder", "a file")
        raise UsageError(f"{option} {path}: is {kinds[0]}, not {kinds[1]}")
    if not folder and not target.absolute().parent.exists():
        raise UsageError(f"{option} {path}: the folder {target.absolute().parent} does not exist; create it first")
    existing = target if target.exists() else next((p for p in target.absolute().parents if p.exists()), None)
    if existing is None or not os.access(existing, os.W_OK) or (existing != target and not existing.is_dir()):
        raise UsageError(f"{option} {path}: cannot write there ({existing} is not a writable folder)")


class RunProgress:
    """A tqdm bar on stderr of the simulated time [s] up to the stop time, with the communication
    steps taken and their rate, redrawn at most ten times a second. Call it with the simulated time
    after each step; ``close()`` ends it (and erases it if no step was taken)."""

    FORMAT = "{l_bar}{bar:30}| t = {n:.3f} of {total:g} s{postfix} [{elapsed}<{remaining}]"
    INTERVAL = 0.1      # [s] of wall time between redraws

    def __init__(self, start_time: float, stop_time: float, stream=None):
        from tqdm import tqdm

        self.start_time, self.steps = start_time, 0
        self.began = self.drawn = time.perf_counter()
        self.bar = tqdm(total=stop_time - start_time, file=stream or sys.stderr, bar_format=self.FORMAT,
                        mininterval=self.INTERVAL, nrows=20)   # one bar: never hidden below a tiny screen

    def __call__(self, t: float) -> None:
        self.steps += 1
        self.bar.n = t - self.start_time            # the simulated time, not a count of updates
        now = time.perf_counter()
        if now - self.drawn >= self.INTERVAL:
            self.drawn = now
            self._draw(now)

    def _draw(self, now: float) -> None:
        self.bar.set_postfix_str(f"{self.steps} steps, {self.steps / max(now - self.began, 1e-9):.0f} steps/s")

    def close(self) -> None:
        if self.steps:
            self._draw(time.perf_counter())
        else:
            self.bar.leave = False
        self.bar.close()
