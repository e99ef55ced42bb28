"""Co-simulation against the monolithic reference: error against each algorithm's setting (the
step h of a fixed-step algorithm, rtol of the adaptive one) and against its cost (FMU steps)."""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from cosim.catalog.scenarios import paper_scenario
from cosim.master import ALGORITHMS, read_system, simulate
from cosim.master.adaptive import StepControl
from cosim.paper.cosimulation import trajectory
from cosim.reference.monolithic import simulate_reference

COMPARED = {"phi": "deg", "theta": "deg", "beta": "deg", "delta_FT": "deg", "V": "V"}
DEFAULT_STEPS = (10e-3, 5e-3, 2e-3, 1e-3)            # [s] for the fixed-step algorithms
DEFAULT_RTOLS = (1e-2, 3e-3, 1e-3, 3e-4)            # for the adaptive algorithm
DEFAULT_STOP = 10.0     # [s] every Table 2/3 peak falls in the first 2 s of the burn
REFERENCE_GRID = 1e-3   # [s] the reference's grid for the Table 2/3 figures
#: Most memory the largest run of ``accuracy`` may record [bytes] (``memory_estimate``).
MEMORY_LIMIT = 2 * 1024 ** 3


def _tables(tr) -> dict[str, float]:
    return {**tr.table2(), **tr.table3()}


def _fmu_steps(result, components: int) -> int:
    """doStep calls of the run: one per component per step, per iteration or tried step."""
    if result.iterations is not None:
        return int(result.iterations.sum()) * components
    tried = len(result.t) - 1 + (int(result.rejections.sum()) if result.rejections is not None else 0)
    return tried * components


def memory_estimate(system, algorithms, steps, rtols, stop_time: float) -> int:
    """Bytes the largest run of ``accuracy`` records: points x outputs x 8, with the points of a
    fixed-step run stop / h + 1, of the adaptive one at least stop / StepControl().max_step + 1
    and of the reference stop / REFERENCE_GRID + 1; the outputs are the system's output connectors."""
    outputs = sum(c.kind == "output" for component in system.components.values() for c in component.connectors.values())
    settings = [stop_time / (StepControl().max_step if a == "adaptive" else h)
                for a in algorithms for h in (rtols[:1] if a == "adaptive" else steps)]
    points = max([stop_time / REFERENCE_GRID, *settings]) + 1
    return int(points * max(outputs, 1) * 8)


def accuracy(system_path: str | Path, algorithms=ALGORITHMS, steps=DEFAULT_STEPS, rtols=DEFAULT_RTOLS,
             stop_time: float = DEFAULT_STOP) -> dict:
    """Run the paper system with each algorithm at each of its settings and compare with the
    reference: the largest relative error of any Table 2/3 figure [%] (against the reference on
    a 1 ms grid) and the largest error of each COMPARED signal at the run's communication points.

    Returns {"stop_time_s", "units", "runs": [{"algorithm", "setting" (h [s] or rtol),
    "fmu_steps", "steps", "rejected", "wall_s", "table_error_pct", "worst_figure",
    "max_error" (signal -> error in COMPARED units)}], "order" (algorithm -> slope of log table
    error against log setting)}.
    """
    system = read_system(system_path)
    scenario = replace(paper_scenario(), T_b=stop_time)
    reference_tables = _tables(simulate_reference(scenario, t_eval=np.linspace(0, stop_time,
                                                                               round(stop_time / REFERENCE_GRID) + 1)))
    runs = []
    for algorithm in algorithms:
        for setting in (rtols if algorithm == "adaptive" else steps):
            started = time.perf_counter()
            if algorithm == "adaptive":
                result = simulate(system, algorithm, stop_time=stop_time, control=StepControl(rtol=setting))
            else:
                result = simulate(system, algorithm, stop_time=stop_time, step_size=setting)
            wall = time.perf_counter() - started
            co = trajectory(result, system.signals)
            ref = simulate_reference(scenario, t_eval=result.t)
            figures = _tables(co)
            relative = {k: abs(figures[k] - v) / abs(v) * 100 for k, v in reference_tables.items()}
            worst = max(relative, key=relative.get)
            errors = {}
            for name, unit in COMPARED.items():
                diff = float(np.max(np.abs(co[name] - ref[name])))
                errors[name] = math.degrees(diff) if unit == "deg" else diff
            runs.append({"algorithm": algorithm, "setting": setting,
                         "fmu_steps": _fmu_steps(result, len(system.components)), "steps": len(result.t) - 1,
                         "rejected": int(result.rejections.sum()) if result.rejections is not None else 0,
                         "wall_s": wall, "table_error_pct": relative[worst], "worst_figure": worst,
                         "max_error": errors})
    order = {}
    for algorithm in algorithms:
        mine = [r for r in runs if r["algorithm"] == algorithm]
        if len(mine) > 1:
            order[algorithm] = float(np.polyfit(np.log([r["setting"] for r in mine]),
                                                np.log([max(r["table_error_pct"], 1e-12) for r in mine]), 1)[0])
    return {"stop_time_s": stop_time, "units": COMPARED, "runs": runs, "order": order}


def format_accuracy(report: dict) -> str:
    """The report as a text table, one row per run."""
    names = list(report["units"])
    head = (f"{'algorithm':13s} {'setting':>11s} {'FMU steps':>10s} {'rejected':>8s} {'wall [s]':>8s} "
            f"{'Table 2/3 [%]':>13s}  " + " ".join(f"{n + ' [' + report['units'][n] + ']':>14s}" for n in names))
    lines = [f"Against the monolithic reference over {report['stop_time_s']:g} s: the largest relative error "
             "of any Table 2/3 figure, and the largest error of each signal", head]
    for r in report["runs"]:
        setting = f"rtol {r['setting']:.0e}" if r["algorithm"] == "adaptive" else f"h {r['setting'] * 1e3:g} ms"
        lines.append(f"{r['algorithm']:13s} {setting:>11s} {r['fmu_steps']:10d} {r['rejected']:8d} {r['wall_s']:8.2f} "
                     f"{r['table_error_pct']:13.3g}  " + " ".join(f"{r['max_error'][n]:14.3e}" for n in names))
    lines.append("observed order of the Table 2/3 error in the setting: "
                 + ", ".join(f"{a} {o:.2f}" for a, o in report["order"].items()))
    return "\n".join(lines)


def plot_accuracy(report: dict, path: str | Path) -> Path:
    """Two log-log panels, one line per algorithm: the Table 2/3 error against the setting (rtol,
    or h [s]) and against the cost (FMU steps)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (by_setting, by_cost) = plt.subplots(1, 2, figsize=(11, 4.5))
    for algorithm in dict.fromkeys(r["algorithm"] for r in report["runs"]):
        mine = [r for r in report["runs"] if r["algorithm"] == algorithm]
        error = [r["table_error_pct"] for r in mine]
        label = f"{algorithm} ({'rtol' if algorithm == 'adaptive' else 'h [s]'})"
        by_setting.loglog([r["setting"] for r in mine], error, "o-", label=label)
        by_cost.loglog([r["fmu_steps"] for r in mine], error, "o-", label=algorithm)
    for ax in (by_setting, by_cost):
        ax.axhline(0.5, color="k", linestyle=":", linewidth=1)
        ax.grid(True, which="both", alpha=0.3)
        ax.set_ylabel("largest Table 2/3 error [%]")
        ax.legend(fontsize=8)
    by_setting.set_xlabel("setting: rtol (adaptive) or step h [s]")
    by_setting.set_title("error against the tolerance or step")
    by_cost.set_xlabel("FMU doStep calls")
    by_cost.set_title(f"error against cost ({report['stop_time_s']:g} s; dotted: 0.5 %)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
