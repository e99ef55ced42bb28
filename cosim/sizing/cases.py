"""Motor sizing: run the paper burn with each motor and gear ratio and check it against its datasheet.

For one motor and gear ratio N_g: design K for that motor (``cosim.sizing.design``), run the paper's
Section 4 burn (``paper_scenario``) with the motor, gear and K replaced and the voltage limit set
to the motor's V_max, then compare the peaks of |V|, |omega_em|, |tau_em| and |current| with
V_max, the no-load speed, the stall torque and the stall current (margin = (limit - peak) / limit).

Verdict: "pass" when every checked margin is >= 0, the run did not diverge (max delta_FT
<= ``DIVERGENCE_DEG``, finite signals, no solver failure) and the voltage was not saturated
(|V| >= ``SATURATION_FRACTION`` V_max) for more than ``SATURATION_LIMIT_S`` cumulative; else "fail"
with the failing items named in ``failing`` and explained in ``reasons``. A motor without a stall
current has its current figures null and "current" listed in ``unchecked``.
"""

from __future__ import annotations

import math
import tempfile
import time
import traceback
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from cosim.sizing.design import design_gains
from cosim.physics.gimbal_motor import torque_speed_line
from cosim.physics.params import ControllerParams, MotorParams, Scenario
from cosim.catalog.scenarios import paper_scenario
from cosim.reference.trajectory import Trajectory

ENGINES = ("reference", "cosim")
GAINS = ("design", "paper")
DIVERGENCE_DEG = 30.0        # [deg] a run whose delta_FT exceeds this has lost the vehicle
SATURATION_FRACTION = 0.999  # [-] |V| at or above this fraction of V_max counts as saturated
SATURATION_LIMIT_S = 1.0     # [s] cumulative saturation time above which the run fails
COSIM_STEP = 1e-3            # [s] macro step of the cosim engine
FMU_CACHE = Path(tempfile.gettempdir()) / "tvc-cosim-fmus"

#: Checked quantities: (Table 3 key of the peak, datasheet limit attribute of MotorParams, unit).
QUANTITIES = {
    "V": ("V_max_V", "V_max", "V"),
    "omega_em": ("omega_em_max_rad_s", "omega_max", "rad/s"),
    "tau_em": ("tau_em_max_Nm", "tau_stall", "N.m"),
    "current": ("I_em_max_A", "I_stall", "A"),
}
LIMIT_LABELS = {"V": "rated voltage", "omega_em": "no-load speed", "tau_em": "stall torque",
                "current": "stall current"}

#: What the catalog does not say about an entry but a sizing reader must know.
@dataclass
class SizingRun:
    """One sizing case: the JSON-ready ``result`` and the run's trajectory (None if it failed)."""

    result: dict
    trajectory: Trajectory | None


def _finite_or_none(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def motor_scenario(base: Scenario, motor: MotorParams, N_g: float, gains: str | tuple = "design",
                   method: str = "place") -> Scenario:
    """``base`` with the motor, gear ratio N_g [-], gains and the motor's V_max [V] as voltage limit.

    ``gains``: "design" (``design_gains`` for this motor and gear at the controller's spin, with
    ``method``), "paper" (ControllerParams().K) or six numbers [V/rad, V.s/rad].
    """
    if gains == "design":
        K = design_gains(base.spacecraft, motor, N_g, base.controller.spin, method).K
    elif gains == "paper":
        K = ControllerParams().K
    elif isinstance(gains, str):
        raise ValueError(f"unknown gains {gains!r}; choose one of {', '.join(GAINS)} or give six numbers")
    else:
        K = tuple(float(k) for k in gains)
    return replace(base, motor=motor, N_g=float(N_g),
                   controller=replace(base.controller, K=K, V_max=motor.V_max))


def paper_burn(reading: str = "couple-x", burn_time: float | None = None) -> Scenario:
    """The paper scenario for ``reading``; ``burn_time`` [s] shortens the run only (thrust stays 316 N)."""
    base = paper_scenario(reading)
    if burn_time is None:
        return base
    if not burn_time > 0:
        raise ValueError(f"burn time {burn_time!r} s must be > 0")
    return replace(base, T_b=float(burn_time))


def fmu_dir(cache: Path = FMU_CACHE) -> Path:
    """Folder with the three FMUs, built into ``cache`` unless there and current."""
    from cosim.cli import ensure_built
    return ensure_built(str(cache)).parent


def check(scenario: Scenario) -> list[str]:
    """Validate the scenario's parameters (ParameterError naming the bad ones); returns warnings."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scenario.spacecraft.validate()
    scenario.motor.validate()
    scenario.controller.validate()
    return [str(w.message) for w in caught]


def run(scenario: Scenario, engine: str = "reference", fmus: Path | None = None) -> Trajectory:
    """Simulate ``scenario`` over its burn: the monolithic reference, or the co-simulation
    (Gauss-Seidel, 1 ms macro step) of the FMUs in ``fmus`` (default: built into FMU_CACHE)."""
    if engine == "reference":
        from cosim.reference.monolithic import simulate_reference
        return simulate_reference(scenario)
    if engine == "cosim":
        from cosim.master import simulate
        from cosim.tools.systems import paper_system, trajectory
        system = paper_system(fmus or fmu_dir(), scenario)
        return trajectory(simulate(system, "gauss-seidel", step_size=COSIM_STEP), system.signals)
    raise ValueError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}")


def limits_of(motor: MotorParams) -> dict[str, float | None]:
    """Datasheet limits per checked quantity (None when the catalog lacks it)."""
    return {q: getattr(motor, attr) for q, (_, attr, _) in QUANTITIES.items()}


def verdict(peaks: dict[str, float | None], limits: dict[str, float | None],
            saturation_s: float = 0.0, divergence: str | None = None,
            error: str | None = None) -> dict:
    """Margins (limit - peak) / limit [-] and the pass/fail verdict.

    ``peaks`` and ``limits`` are keyed like QUANTITIES (None = unknown); ``saturation_s`` [s] is the
    cumulative time at the voltage limit, ``divergence`` a description if the run diverged,
    ``error`` the message of a failed run.
    """
    unknown = set(peaks) ^ set(QUANTITIES) | set(limits) ^ set(QUANTITIES)
    if unknown:
        raise ValueError(f"peaks and limits must hold exactly {sorted(QUANTITIES)}; got {sorted(unknown)} wrong")
    margins, failing, unchecked, reasons = {}, [], [], []
    for q, (_, _, unit) in QUANTITIES.items():
        peak, limit = peaks[q], limits[q]
        if peak is None or limit is None:
            margins[q] = None
            unchecked.append(q)
            continue
        if not limit > 0:
            raise ValueError(f"limit for {q} = {limit!r} {unit} must be > 0")
        margins[q] = (limit - peak) / limit
        if margins[q] < 0:
            failing.append(q)
            reasons.append(f"|{q}| peak {peak:.4g} {unit} exceeds the {LIMIT_LABELS[q]} {limit:.4g} {unit} "
                           f"(margin {margins[q]:+.1%})")
    if saturation_s > SATURATION_LIMIT_S:
        failing.append("saturation")
        reasons.append(f"voltage saturated (|V| >= {SATURATION_FRACTION} V_max) for {saturation_s:.3g} s "
                       f"cumulative, more than {SATURATION_LIMIT_S:g} s")
    if divergence:
        failing.append("divergence")
        reasons.append(divergence)
    if error:
        failing.append("error")
        reasons.append(f"run failed: {error}")
    return {"margins": margins, "verdict": "fail" if failing else "pass", "failing": failing,
            "unchecked": unchecked, "reasons": reasons}


def assess(tr: Trajectory, scenario: Scenario) -> dict:
    """Peaks, limits, margins, RMS, energy, attitude results and verdict of one run."""
    motor = scenario.motor
    t = tr.t
    table2, table3 = tr.table2(), tr.table3()
    peaks = {q: _finite_or_none(table3[key]) for q, (key, _, _) in QUANTITIES.items()}
    has_current = motor.I_stall is not None

    def time_mean(x: np.ndarray) -> float:
        return float(np.trapezoid(x, t) / (t[-1] - t[0]))

    rms = {"tau_em_Nm": math.sqrt(time_mean(tr["tau_em"] ** 2)),
           "current_A": math.sqrt(time_mean(tr["current"] ** 2)) if has_current else None}
    energy = {"copper_loss_W": time_mean(tr["current"] ** 2) * motor.V_max / motor.I_stall if has_current else None,
              "electrical_energy_J": float(np.trapezoid(tr["V"] * tr["current"], t)) if has_current else None}
    saturated = np.abs(tr["V"][:-1]) >= SATURATION_FRACTION * motor.V_max
    saturation_s = float(np.sum(np.diff(t)[saturated]))
    finite = all(np.all(np.isfinite(tr[name])) for name in ("delta_FT", "V", "omega_em", "tau_em"))
    beyond = np.flatnonzero(np.degrees(tr["delta_FT"]) > DIVERGENCE_DEG)
    divergence = None
    if not finite:
        divergence = "diverged: non-finite signals"
    elif beyond.size:
        divergence = f"diverged: delta_FT exceeded {DIVERGENCE_DEG:g} deg at t = {t[beyond[0]]:.3g} s"
    attitude = {"delta_ft_max_deg": table2["delta_ft_max_deg"], "delta_ft_mean_deg": table2["delta_ft_mean_deg"],
                "beta_m_deg": table2["beta_m_deg"], "delta_v_m_s": table2["v_z_m_s"]}
    return {"peaks": peaks, "limits": limits_of(motor), "rms": rms, "energy": energy, "attitude": attitude,
            "saturation_s": saturation_s, "table2": table2,
            "table3": {k: _finite_or_none(v) for k, v in table3.items()},
            **verdict(peaks, limits_of(motor), saturation_s, divergence)}


def motor_notes(motor: MotorParams) -> list[str]:
    """Caveats of a catalog entry for the sizing report."""
    notes = (["gearmotor: the catalog gives torque and speed at its own gearbox output, "
              "so N_g is a second gear stage on top of it"] if motor.gearmotor else [])
    if motor.I_stall is None:
        notes.append("no stall current in the catalog: current, copper loss and energy not checked")
    missing = [label for label, value in (("rotor inertia", motor.J_rotor), ("friction", motor.c_f)) if value is None]
    if missing:
        notes.append(f"{' and '.join(missing)} not in the catalog: taken as 0")
    return notes


def failed_result(motor: MotorParams, message: str) -> dict:
    """The result fields of a run that could not be completed (all figures null, verdict fail)."""
    nothing = {q: None for q in QUANTITIES}
    return {"peaks": nothing, "limits": limits_of(motor), "rms": None, "energy": None, "attitude": None,
            "saturation_s": None, "table2": None, "table3": None,
            **verdict(nothing, limits_of(motor), error=message), "unchecked": []}


def size_one(motor: MotorParams, N_g: float, engine: str = "reference", reading: str = "couple-x",
             burn_time: float | None = None, method: str = "place", fmus: Path | None = None) -> SizingRun:
    """Design, run and assess one motor at gear ratio N_g; a failure of any step becomes a fail."""
    start = time.perf_counter()
    head = {"motor": motor.name, "gear_ratio": float(N_g), "engine": engine, "disturbance": reading}
    tr, K, poles = None, None, None
    try:
        base = paper_burn(reading, burn_time)
        design = design_gains(base.spacecraft, motor, N_g, base.controller.spin, method)
        K, poles = list(design.K), [[float(p.real), float(p.imag)] for p in design.poles]
        scenario = motor_scenario(base, motor, N_g, design.K)
        head["warnings"] = check(scenario)
        tr = run(scenario, engine, fmus)
        body = assess(tr, scenario)
        head["burn_time_s"] = scenario.T_b
    except Exception as err:  # noqa: BLE001 - every failure of a case is reported, never raised
        body = failed_result(motor, f"{type(err).__name__}: {err}")
        body["traceback"] = traceback.format_exc(limit=3)
    units = {q: unit for q, (_, _, unit) in QUANTITIES.items()}
    return SizingRun({**head, "K": K, "design": {"method": method, "poles": poles}, **body, "units": units,
                      "notes": motor_notes(motor), "elapsed_s": time.perf_counter() - start}, tr)


def size(motors: list[MotorParams], gears: list[float], engine: str = "reference", reading: str = "couple-x",
         burn_time: float | None = None, method: str = "place", progress=None) -> list[SizingRun]:
    """``size_one`` for every motor and gear (FMUs built once for the cosim engine).

    ``progress``, if given, is called with each finished SizingRun.
    """
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}")
    fmus = fmu_dir() if engine == "cosim" else None
    runs = []
    for motor in motors:
        for N_g in gears:
            runs.append(size_one(motor, N_g, engine, reading, burn_time, method, fmus))
            if progress:
                progress(runs[-1])
    return runs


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


# ---------------------------------------------------------------------------------------- report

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
        ax.plot(w, [torque_speed_line(motor.V_max, x, motor) for x in w], "k-", lw=1.5,
                label=f"+V_max = {motor.V_max:g} V line")
        ax.plot(w, [torque_speed_line(-motor.V_max, x, motor) for x in w], "k--", lw=1.5,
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
