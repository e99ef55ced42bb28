"""The recorded outputs of a run, one row per communication point t_k [s] (t0 + k h for the
fixed-step algorithms)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class Result:
    """Recorded outputs: ``t`` [s] and one array per "component.variable" (in the slaves' units)."""

    t: np.ndarray
    values: dict[str, np.ndarray]
    units: dict[str, str] = field(default_factory=dict)
    algorithm: str = ""
    step_size: float = 0.0                 # [s] the fixed step; adaptive: the first step tried
    iterations: np.ndarray | None = None   # per step, for the iterative algorithm
    rejections: np.ndarray | None = None   # per accepted step, the rejected tries before it (adaptive)
    warnings: list[str] = field(default_factory=list)   # what the checks found legal but worth saying
    ended_by: str | None = None           # a slave that ended the run before the stop time (fmi2Terminated)

    @property
    def step_sizes(self) -> np.ndarray:
        """The length of every communication step [s]."""
        return np.diff(self.t)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.values[name]

    def to_csv(self, path: str | Path) -> Path:
        """Write ``t`` and every recorded variable, units in the header."""
        names = list(self.values)
        header = ",".join(["t [s]"] + [f"{n} [{self.units.get(n, '')}]" for n in names])
        np.savetxt(path, np.column_stack([self.t] + [self.values[n] for n in names]),
                   delimiter=",", header=header, comments="")
        return Path(path)

    def summary(self) -> dict[str, dict[str, float | str]]:
        """Per recorded variable: its minimum, maximum and final value and its unit."""
        return {name: {"min": float(np.min(v)), "max": float(np.max(v)), "final": float(v[-1]),
                       "unit": self.units.get(name, "")} for name, v in self.values.items()}
