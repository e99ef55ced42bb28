"""Co-simulation against the monolithic reference: maximum errors and observed order in h."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from cosim.catalog.scenarios import paper_scenario
from cosim.master import read_system, simulate
from cosim.paper.cosimulation import trajectory
from cosim.reference.monolithic import simulate_reference

COMPARED = {"phi": "deg", "theta": "deg", "beta": "deg", "delta_FT": "deg", "V": "V"}
DEFAULT_STEPS = (10e-3, 5e-3, 2e-3, 1e-3, 0.5e-3)


def _grid(T: float, h: float) -> np.ndarray:
    return np.arange(round(T / h) + 1) * h


def convergence(system_path: str | Path, steps=DEFAULT_STEPS, algorithm: str = "gauss-seidel",
                stop_time: float | None = None) -> dict:
    """Run the system at each macro step and compare with the reference on the same grid.

    Returns {"steps_s", "max_error" (variable -> list per step, in COMPARED units),
    "order" (variable -> least-squares slope of log error against log step), "algorithm"}.
    """
    system = read_system(system_path)
    scenario = paper_scenario()
    T = stop_time or system.stop_time
    steps = sorted(steps, reverse=True)
    errors = {name: [] for name in COMPARED}
    for h in steps:
        co = trajectory(simulate(system, algorithm, stop_time=T, step_size=h), system.signals)
        ref = simulate_reference(replace(scenario, T_b=T), t_eval=_grid(T, h))
        for name, unit in COMPARED.items():
            diff = np.max(np.abs(co[name] - ref[name]))
            errors[name].append(math.degrees(diff) if unit == "deg" else float(diff))
    logs = np.log(steps)
    order = {name: float(np.polyfit(logs, np.log(errors[name]), 1)[0]) for name in COMPARED}
    return {"steps_s": steps, "max_error": errors, "order": order, "units": COMPARED,
            "algorithm": algorithm, "stop_time_s": T}


def plot_convergence(report: dict, path: str | Path) -> Path:
    """Log-log plot of maximum error against macro step, one line per variable."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    steps = np.array(report["steps_s"])
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for name, errs in report["max_error"].items():
        ax.loglog(steps * 1e3, errs, "o-", label=f"{name} [{report['units'][name]}], order {report['order'][name]:.2f}")
    ax.loglog(steps * 1e3, report["max_error"]["delta_FT"][0] * steps / steps[0], "k:", label="slope 1")
    ax.set_xlabel("macro step h [ms]")
    ax.set_ylabel("max |co-simulation - reference|")
    ax.set_title(f"Convergence to the monolithic reference ({report['algorithm']}, {report['stop_time_s']:g} s)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
