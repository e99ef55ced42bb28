"""The sizing report: a text table, the margins and torque-speed plots, report.md."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.physics.gimbal_motor import motor_torque
from cosim.physics.params import MotorParams
from cosim.sizing.assessment import DIVERGENCE_DEG, QUANTITIES, SATURATION_FRACTION, SATURATION_LIMIT_S
from cosim.sizing.cases import SizingRun


def _fmt(value: float | None, spec: str) -> str:
    return "n/a" if value is None else format(value, spec)


def table(results: list[dict]) -> str:
    """Text table: peak / limit and margin per quantity, attitude results and verdict."""
    cols = [f"{q} [{u}]" for q, (_, _, u) in QUANTITIES.items()]
    lines = [f"{'motor':20s} {'N_g':>5s} " + " ".join(f"{c:>24s}" for c in cols)
             + f" {'dFT max/mean [deg]':>19s} {'dv [m/s]':>9s}  verdict"]
    for r in results:
        cells = []
        for q in QUANTITIES:
            peak, limit, margin = r["peaks"][q], r["limits"][q], r["margins"][q]
            cells.append(f"{_fmt(peak, '.3g')}/{_fmt(limit, '.4g')} {_fmt(margin, '+.0%'):>6s}")
        att = r["attitude"] or {}
        dft = (f"{att['delta_ft_max_deg']:.2f}/{att['delta_ft_mean_deg']:.2f}" if att else "n/a")
        dv = _fmt(att.get("delta_v_m_s"), ".2f")
        extra = [f"failing: {', '.join(r['failing'])}"] if r["failing"] else []
        extra += [f"unchecked: {', '.join(r['unchecked'])}"] if r["unchecked"] else []
        lines.append(f"{r['motor']:20s} {r['gear_ratio']:5g} " + " ".join(f"{c:>24s}" for c in cells)
                     + f" {dft:>19s} {dv:>9s}  {r['verdict']}" + (f" ({'; '.join(extra)})" if extra else ""))
    reasons = [f"  {r['motor']} N_g={r['gear_ratio']:g}: {reason}" for r in results for reason in r["reasons"]]
    return "\n".join(lines + (["", "reasons:"] + reasons if reasons else []))


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_torque_speed(motor: MotorParams, runs: list[SizingRun], path: Path) -> Path:
    """Fig 4 of the paper for one motor: torque-speed lines at +-V_max, the datasheet box, and each
    run's operating trajectory (omega_em(t), tau_em(t)); left the whole envelope, right a zoom."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    w_lim, t_lim = motor.omega_max, motor.tau_stall
    w = np.linspace(-1.15 * w_lim, 1.15 * w_lim, 201)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    traced = [r for r in runs if r.trajectory is not None]
    zoom_w = max([1e-9] + [np.max(np.abs(r.trajectory["omega_em"])) for r in traced]) * 1.25
    zoom_t = max([1e-9] + [np.max(np.abs(r.trajectory["tau_em"])) for r in traced]) * 1.25
    for ax, title in zip(axes, ("whole envelope", "zoom on the operating trajectories")):
        ax.plot(w, [motor_torque(motor.V_max, x, motor) for x in w], "k-", lw=1.5,
                label=f"+V_max = {motor.V_max:g} V line")
        ax.plot(w, [motor_torque(-motor.V_max, x, motor) for x in w], "k--", lw=1.5,
                label="-V_max line")
        ax.add_patch(plt.Rectangle((-w_lim, -t_lim), 2 * w_lim, 2 * t_lim, fill=False, ec="tab:red",
                                   ls=":", lw=1.5, label="datasheet box: no-load speed, stall torque"))
        for i, r in enumerate(traced):
            res = r.result
            ax.plot(r.trajectory["omega_em"], r.trajectory["tau_em"], color=colours[i % len(colours)], lw=0.8,
                    label=f"N_g = {res['gear_ratio']:g} ({res['verdict']})")
        ax.axhline(0, color="grey", lw=0.5)
        ax.axvline(0, color="grey", lw=0.5)
        ax.set_xlabel(r"motor speed $\omega_{em}$ [rad/s]")
        ax.set_ylabel(r"motor torque $\tau_{em}$ [N m]")
        ax.set_title(title, fontsize=10)
        ax.grid(True, alpha=0.3)
    axes[0].set_xlim(-1.15 * w_lim, 1.15 * w_lim)
    axes[0].set_ylim(-1.6 * t_lim, 1.6 * t_lim)
    axes[1].set_xlim(-zoom_w, zoom_w)
    axes[1].set_ylim(-zoom_t, zoom_t)
    axes[1].legend(loc="best", fontsize=8)
    failed = [f"N_g = {r.result['gear_ratio']:g}" for r in runs if r.trajectory is None]
    note = f"  (no trajectory: {', '.join(failed)} failed)" if failed else ""
    fig.suptitle(f"{motor.name}: torque-speed at V_max and operating trajectories{note}", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_margins(results: list[dict], path: Path, clip: float = -1.0) -> Path:
    """Grouped bars of the margins per quantity, one panel per gear ratio, one bar per motor.

    Bars of failed runs are hatched; margins below ``clip`` are drawn at ``clip`` with their value
    written on the bar; a zero margin gets a tick, an unknown one "n/a".
    """
    plt = _pyplot()
    gears = sorted({r["gear_ratio"] for r in results})
    motors = list(dict.fromkeys(r["motor"] for r in results))
    fig, axes = plt.subplots(1, len(gears), figsize=(4.2 * len(gears) + 1.5, 4.6), sharey=True, squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    width = 0.8 / len(motors)
    x = np.arange(len(QUANTITIES))
    known = [m for r in results for m in r["margins"].values() if m is not None]
    bottom = max(clip, min(known + [0.0])) - 0.15
    for ax, g in zip(axes[0], gears):
        for i, name in enumerate(motors):
            r = next((r for r in results if r["motor"] == name and r["gear_ratio"] == g), None)
            if r is None:
                continue
            colour = colours[i % len(colours)]
            for j, q in enumerate(QUANTITIES):
                m = r["margins"][q]
                xi = x[j] - 0.4 + (i + 0.5) * width
                if m is None:
                    ax.text(xi, 0.01, "n/a", rotation=90, ha="center", va="bottom", fontsize=7, color=colour)
                    continue
                ax.bar(xi, max(m, clip), width, color=colour, hatch="///" if r["verdict"] == "fail" else None,
                       edgecolor="red" if m < 0 else "white", lw=1.0)
                if abs(m) < 0.01:
                    ax.plot(xi, 0.0, marker="_", ms=9, mew=2.5, color=colour)
                if m < clip:
                    ax.text(xi, clip, f"{m:.0%}", rotation=90, ha="center", va="bottom", fontsize=6)
        ax.axhline(0, color="k", lw=0.8)
        ax.set_xticks(x, list(QUANTITIES))
        ax.set_title(f"N_g = {g:g}", fontsize=10)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0, 0].set_ylabel("margin (limit - peak) / limit")
    axes[0, 0].yaxis.set_major_formatter(plt.FuncFormatter(lambda v, _: f"{v:.0%}"))
    axes[0, 0].set_ylim(bottom, 1.05)
    from matplotlib.patches import Patch
    fig.legend([Patch(color=colours[i % len(colours)]) for i in range(len(motors))], motors,
               loc="center right", fontsize=8)
    fig.suptitle("Motor margins (red edge: limit exceeded; hatched: run failed; n/a: no datasheet value)",
                 fontsize=11)
    fig.tight_layout(rect=(0, 0, 1 - 1.7 / (4.2 * len(gears) + 1.5), 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_report(runs: list[SizingRun], out_dir: str | Path, motors: dict[str, MotorParams],
                 settings: dict) -> list[Path]:
    """torque_speed_<motor>.png per motor, margins.png and report.md into ``out_dir``.

    ``motors`` maps the runs' motor names to their parameters; ``settings`` holds "engine",
    "disturbance", "burn_time" [s] and "method" (gain design) for the report's header.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    by_motor: dict[str, list[SizingRun]] = {}
    for r in runs:
        by_motor.setdefault(r.result["motor"], []).append(r)
    written = [plot_torque_speed(motors[name], rs, out / f"torque_speed_{name}.png") for name, rs in by_motor.items()]
    results = [r.result for r in runs]
    written.append(plot_margins(results, out / "margins.png"))
    head = "| motor | N_g | " + " | ".join(f"{q} peak / limit [{u}] (margin)" for q, (_, _, u) in QUANTITIES.items()) \
        + " | delta_FT max / mean [deg] | Delta-v [m/s] | verdict |"
    rows = [head, "|" + "---|" * (len(QUANTITIES) + 5)]
    for r in results:
        cells = [f"{_fmt(r['peaks'][q], '.3g')} / {_fmt(r['limits'][q], '.4g')} ({_fmt(r['margins'][q], '+.0%')})"
                 for q in QUANTITIES]
        att = r["attitude"]
        dft = f"{att['delta_ft_max_deg']:.2f} / {att['delta_ft_mean_deg']:.2f}" if att else "n/a"
        dv = f"{att['delta_v_m_s']:.2f}" if att else "n/a"
        v = r["verdict"] + (f": {', '.join(r['failing'])}" if r["failing"] else "") \
            + (f" (unchecked: {', '.join(r['unchecked'])})" if r["unchecked"] else "")
        rows.append(f"| {r['motor']} | {r['gear_ratio']:g} | " + " | ".join(cells) + f" | {dft} | {dv} | {v} |")
    reasons = [f"- {r['motor']}, N_g = {r['gear_ratio']:g}: {reason}" for r in results for reason in r["reasons"]]
    notes = [f"- {name}: {note}" for name, rs in by_motor.items() for note in rs[0].result["notes"]]
    text = [
        "# Motor sizing report", "",
        f"Engine: {settings['engine']}; disturbance reading: {settings['disturbance']}; "
        f"burn time: {settings['burn_time']} s; gains: {settings['method']} design per motor and gear "
        "(see docs/sizing.md).", "",
        f"Fail criteria: any peak above its datasheet limit; delta_FT above {DIVERGENCE_DEG:g} deg, "
        f"non-finite signals or a solver failure (divergence); |V| >= {SATURATION_FRACTION} V_max for more "
        f"than {SATURATION_LIMIT_S:g} s cumulative (saturation).", "",
        "## Verdicts", "", *rows, "",
        *(["## Reasons", "", *reasons, ""] if reasons else []),
        *(["## Catalog notes", "", *notes, ""] if notes else []),
        "## Margins", "", "![margins](margins.png)", "",
        "## Torque-speed plane (paper Fig 4)", "",
        *[f"![{name}](torque_speed_{name}.png)\n" for name in by_motor],
    ]
    (out / "report.md").write_text("\n".join(text))
    return written + [out / "report.md"]
