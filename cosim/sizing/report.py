"""The sizing report: a text table, the recommendation, torque-speed, temperature and margin plots, report.md."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.catalog.load import ZERO_CELSIUS, Datasheet, completed_motor
from cosim.physics.gimbal_motor import motor_torque
from cosim.physics.params import MotorParams
from cosim.sizing.assessment import CHECKS, DIVERGENCE_DEG, SATURATION_FRACTION, SATURATION_LIMIT_S
from cosim.sizing.cases import SizingRun

SHORT = {"motor_torque": "tau factored", "voltage_line": "V line", "current_limit": "I peak", "rms_current": "I rms",
         "winding_temperature": "T winding", "gear_torque": "gear torque"}


def _fmt(value: float | None, spec: str) -> str:
    return "n/a" if value is None else format(value, spec)


def _cell(check: dict, name: str) -> str:
    value, limit = check["value"], check["limit"]
    if name == "winding_temperature":
        value = None if value is None else value - ZERO_CELSIUS
        limit = None if limit is None else limit - ZERO_CELSIUS
    return f"{_fmt(value, '.3g')}/{_fmt(limit, '.4g')} {_fmt(check['margin'], '+.0%')}"


def governing(results: list[dict]) -> list[dict]:
    """The governing result of each motor and gear (the worst of its cases), in order."""
    return [r for r in results if r["governing"]]


def recommendation(results: list[dict]) -> str:
    """Over the governing results: the lightest motor (Table 1 mass) that passes, at its passing gear
    with the largest smallest margin; else the lightest without a failing check (incomplete), saying
    what is unchecked; else the closest: the run with the largest smallest margin, and what fails."""
    def smallest(r):
        return min((m for m in r["margins"].values() if m is not None), default=-1.0)

    passing = [r for r in results if r["verdict"] == "pass"]
    if passing:
        best = min(passing, key=lambda r: (r["mass_kg"], -smallest(r)))
        return (f"{best['motor']} ({best['mass_kg']:g} kg) at N_g = {best['gear_ratio']:g}: passes every check, "
                f"smallest margin {smallest(best):+.0%}")
    open_ = [r for r in results if r["verdict"] == "incomplete"]
    if open_:
        best = min(open_, key=lambda r: (r["mass_kg"], -smallest(r)))
        return (f"no motor passes every check. Lightest without a failing check: {best['motor']} "
                f"({best['mass_kg']:g} kg) at N_g = {best['gear_ratio']:g}, incomplete (unchecked: "
                f"{', '.join(best['unchecked'])}), smallest checked margin {smallest(best):+.0%}")
    if not results:
        return "no motor and gear ratio was run"
    best = max(results, key=smallest)
    case = f" in {best['disturbance']}/{best['corner']} at {best['direction_deg']:g} deg" \
        if "disturbance" in best else ""
    return (f"no motor and gear ratio holds: every one fails a check. Closest: {best['motor']} "
            f"({best['mass_kg']:g} kg) at N_g = {best['gear_ratio']:g}, failing {', '.join(best['failing'])}{case}, "
            f"smallest margin {smallest(best):+.0%}")


def table(results: list[dict]) -> str:
    """Text table of the governing case of each motor and gear: the case, value / limit and margin
    per check, attitude results and verdict; then the recommendation and the reasons."""
    results = governing(results)
    head = f"{'motor':18s} {'N_g':>4s} {'governing case':>22s} {'dir':>4s} " \
        + " ".join(f"{SHORT[c]:>19s}" for c in CHECKS) + f" {'dFT max [deg]':>13s}  verdict"
    lines = [head]
    for r in results:
        cells = [_cell(r["checks"][c], c) for c in CHECKS]
        att = r["attitude"] or {}
        dft = _fmt(att.get("delta_ft_max_deg"), ".2f")
        extra = [f"failing: {', '.join(r['failing'])}"] if r["failing"] else []
        extra += [f"unchecked: {', '.join(r['unchecked'])}"] if r["unchecked"] else []
        lines.append(f"{r['motor']:18s} {r['gear_ratio']:4g} {r['disturbance'] + '/' + r['corner']:>22s} "
                     f"{r['direction_deg']:4g} "
                     + " ".join(f"{c:>19s}" for c in cells)
                     + f" {dft:>13s}  {r['verdict']}" + (f" ({'; '.join(extra)})" if extra else ""))
    reasons = [f"  {r['motor']} N_g={r['gear_ratio']:g}: {reason}" for r in results for reason in r["reasons"]]
    return "\n".join(lines + ["", f"recommendation: {recommendation(results)}"]
                     + (["", "reasons:"] + reasons if reasons else []))


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_torque_speed(motor: MotorParams, sheet: Datasheet, runs: list[SizingRun], current_limit: float | None,
                      path: Path) -> Path:
    """The torque-speed plane of one motor: the lines at +-V_max (Fig 4), the peak region (inside the
    lines, |tau| <= stall torque and <= k_t x the drive's current limit), the continuous region
    (|tau| <= k_t x continuous current, |omega| <= max continuous speed) and each run's operating
    trajectory (omega_em(t), tau_em(t)); left the whole envelope, right a zoom on the trajectories."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    w_lim, t_lim = motor.omega_max, motor.tau_stall
    w = np.linspace(-1.15 * w_lim, 1.15 * w_lim, 401)
    upper = np.array([motor_torque(motor.V_max, x, motor) for x in w])
    lower = np.array([motor_torque(-motor.V_max, x, motor) for x in w])
    k_t = motor.k_t
    peak_cap = t_lim if (current_limit is None or k_t is None) else min(t_lim, k_t * current_limit)
    I_cont, w_cont = sheet.get("I_cont"), sheet.get("omega_max_cont") or w_lim
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    traced = [r for r in runs if r.trajectory is not None]
    zoom_w = max([1e-9] + [np.max(np.abs(r.trajectory["omega_em"])) for r in traced]) * 1.25
    zoom_t = max([1e-9] + [np.max(np.abs(r.trajectory["tau_em"])) for r in traced]
                 + ([1.1 * k_t * I_cont] if I_cont and k_t else [])) * 1.25
    for ax, title in zip(axes, ("whole envelope", "zoom on the operating trajectories")):
        ax.plot(w, upper, "k-", lw=1.5, label=f"voltage line +V_max = {motor.V_max:g} V")
        ax.plot(w, lower, "k--", lw=1.5, label="voltage line -V_max")
        ax.fill_between(w, np.clip(lower, -peak_cap, peak_cap), np.clip(upper, -peak_cap, peak_cap),
                        where=upper >= lower, color="tab:orange", alpha=0.15,
                        label=f"peak region (|tau| <= {peak_cap:.3g} N m"
                              + (", current limit)" if peak_cap < t_lim else ", stall torque)"))
        if I_cont and k_t:
            tau_cont = k_t * I_cont
            ax.add_patch(plt.Rectangle((-w_cont, -tau_cont), 2 * w_cont, 2 * tau_cont, color="tab:green",
                                       alpha=0.3, label=f"continuous region (I <= {I_cont:g} A: "
                                                        f"|tau| <= {tau_cont:.3g} N m)"))
        for i, r in enumerate(traced):
            res = r.result
            ax.plot(r.trajectory["omega_em"], r.trajectory["tau_em"], color=colours[i % len(colours)], lw=0.8,
                    label=f"N_g = {res['gear_ratio']:g}, {res['disturbance']}/{res['corner']} at "
                          f"{res['direction_deg']:g} deg ({res['verdict']})")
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
    axes[1].legend(loc="best", fontsize=7)
    failed = [f"N_g = {r.result['gear_ratio']:g}" for r in runs if r.trajectory is None]
    note = f"  (no trajectory: {', '.join(failed)} failed)" if failed else ""
    no_cont = "" if I_cont else "; no continuous current in the datasheet"
    fig.suptitle(f"{motor.name}: torque-speed plane and operating trajectories{note}{no_cont}", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_winding_temperature(motor: MotorParams, runs: list[SizingRun], path: Path) -> Path:
    """Winding temperature [deg C] against time per gear (its governing case): the two-node transient
    where the thermal time constants are known, else the steady state of the burn's mean loss as a
    dashed level; the allowed winding temperature and the ambient as horizontal lines."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    drawn = False
    for i, r in enumerate(runs):
        res, colour = r.result, colours[i % len(colours)]
        check = res["checks"]["winding_temperature"]
        if r.trajectory is None or check["value"] is None:
            continue
        label = f"N_g = {res['gear_ratio']:g} ({res['disturbance']}/{res['corner']})"
        if r.winding_temperature is not None:
            ax.plot(r.trajectory.t, r.winding_temperature - ZERO_CELSIUS, color=colour, label=f"{label}: transient")
        else:
            ax.plot([r.trajectory.t[0], r.trajectory.t[-1]], [check["value"] - ZERO_CELSIUS] * 2, "--",
                    color=colour, label=f"{label}: steady state of the mean loss {check['value'] - ZERO_CELSIUS:.0f} C")
        drawn = True
    first = next((r.result for r in runs if r.result.get("winding")), None)
    if first:
        ax.axhline(first["winding"]["T_ambient_C"], color="grey", lw=1, label="ambient")
        limit = first["checks"]["winding_temperature"]["limit"]
        if limit is not None:
            ax.axhline(limit - ZERO_CELSIUS, color="tab:red", lw=1.5, label="allowed winding temperature")
    if not drawn:
        ax.text(0.5, 0.5, "no winding temperature: thermal resistances or current unknown",
                transform=ax.transAxes, ha="center")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("winding temperature [deg C]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.14), ncol=2)
    ax.set_title(f"{motor.name}: winding temperature over the burn", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_margins(results: list[dict], path: Path, clip: float = -1.0) -> Path:
    """Grouped bars of the margins per check, one panel per gear ratio, one bar per motor.

    Bars of failed runs are hatched; margins below ``clip`` are drawn at ``clip`` with their value
    written on the bar; a zero margin gets a tick, an indicator (a check that does not govern the
    verdict, e.g. RMS current in short duty) a dashed outline, an unchecked one "n/a".
    """
    plt = _pyplot()
    gears = sorted({r["gear_ratio"] for r in results})
    motors = list(dict.fromkeys(r["motor"] for r in results))
    fig, axes = plt.subplots(1, len(gears), figsize=(5.6 * len(gears) + 1.5, 4.6), sharey=True, squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    width = 0.8 / len(motors)
    x = np.arange(len(CHECKS))
    known = [m for r in results for m in r["margins"].values() if m is not None]
    bottom = max(clip, min(known + [0.0])) - 0.15
    for ax, g in zip(axes[0], gears):
        for i, name in enumerate(motors):
            r = next((r for r in results if r["motor"] == name and r["gear_ratio"] == g), None)
            if r is None:
                continue
            colour = colours[i % len(colours)]
            for j, c in enumerate(CHECKS):
                m, check = r["margins"][c], r["checks"][c]
                xi = x[j] - 0.4 + (i + 0.5) * width
                indicator = m is None and not check.get("governs", True)
                if indicator:
                    m = check["margin"]
                if m is None:
                    ax.text(xi, 0.01, "n/a", rotation=90, ha="center", va="bottom", fontsize=6, color=colour)
                    continue
                if indicator:
                    ax.bar(xi, max(m, clip), width, fill=False, edgecolor=colour, ls="--", lw=1.0)
                else:
                    ax.bar(xi, max(m, clip), width, color=colour, hatch="///" if r["verdict"] == "fail" else None,
                           edgecolor="red" if check["holds"] is False else "white", lw=1.0)
                    if abs(m) < 0.01:
                        ax.plot(xi, 0.0, marker="_", ms=9, mew=2.5, color=colour)
                if m < clip:
                    ax.text(xi, clip, f"{m:.0%}", rotation=90, ha="center", va="bottom", fontsize=6)
        ax.axhline(0, color="k", lw=0.8)
        ax.set_xticks(x, [SHORT[c] for c in CHECKS], fontsize=8, rotation=20)
        ax.set_title(f"N_g = {g:g}", fontsize=10)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0, 0].set_ylabel("margin")
    axes[0, 0].yaxis.set_major_formatter(plt.FuncFormatter(lambda v, _: f"{v:.0%}"))
    axes[0, 0].set_ylim(bottom, 1.05)
    from matplotlib.patches import Patch
    fig.legend([Patch(color=colours[i % len(colours)]) for i in range(len(motors))], motors,
               loc="center right", fontsize=8)
    fig.suptitle("Check margins (red edge: check fails; hatched: run fails; dashed: indicator; n/a: unchecked)",
                 fontsize=11)
    fig.tight_layout(rect=(0, 0, 1 - 1.7 / (5.6 * len(gears) + 1.5), 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def markdown_table(results: list[dict]) -> list[str]:
    """The governing cases of report.md: the case, value / limit (margin) per check and the verdict."""
    units = {**CHECKS, "winding_temperature": "C"}
    head = "| motor | N_g | governing case | direction [deg] | governing check | " \
        + " | ".join(f"{c} [{units[c]}]" for c in CHECKS) + " | delta_FT max [deg] | verdict |"
    rows = [head, "|" + "---|" * (len(CHECKS) + 7)]
    for r in results:
        cells = [_cell(r["checks"][c], c).replace(" ", " (", 1) + ")" for c in CHECKS]
        att = r["attitude"]
        v = f"**{r['verdict']}**" + (f": {', '.join(r['failing'])}" if r["failing"] else "") \
            + (f" (unchecked: {', '.join(r['unchecked'])})" if r["unchecked"] else "")
        rows.append(f"| {r['motor']} | {r['gear_ratio']:g} | {r['disturbance']}, {r['corner']} | "
                    f"{r['direction_deg']:g} | {r['governing_check']} | " + " | ".join(cells)
                    + f" | {_fmt(att and att['delta_ft_max_deg'], '.2f')} | {v} |")
    return rows


def verdict_matrix(results: list[dict]) -> list[str]:
    """Motors x gears of the governing results: verdict, governing check and its margin."""
    gears = sorted({r["gear_ratio"] for r in results})
    cells = {(r["motor"], r["gear_ratio"]): r for r in results}
    rows = ["| motor | " + " | ".join(f"N_g = {g:g}" for g in gears) + " |", "|" + "---|" * (len(gears) + 1)]
    for name in dict.fromkeys(r["motor"] for r in results):
        line = []
        for g in gears:
            r = cells.get((name, g))
            check = r and r["governing_check"]
            margin = r and r["margins"].get(check)
            line.append("not run" if r is None else f"**{r['verdict']}** ({check}"
                        + ("" if margin is None else f" {margin:+.0%}") + ")")
        rows.append(f"| {name} | " + " | ".join(line) + " |")
    return rows


def case_table(results: list[dict]) -> list[str]:
    """Every case of every motor and gear: worst direction, verdict, governing check, smallest
    margin and the directions the search evaluated."""
    rows = ["| motor | N_g | disturbance | corner | worst direction [deg] | verdict | governing check | "
            "smallest margin | directions evaluated [deg] |", "|" + "---|" * 9]
    for r in results:
        known = [m for m in r["margins"].values() if m is not None]
        evaluated = ", ".join(f"{s['direction_deg']:g}" for s in sorted(r["direction_search"],
                                                                          key=lambda s: s["direction_deg"]))
        rows.append(f"| {r['motor']} | {r['gear_ratio']:g} | {r['disturbance']} | {r['corner']} | "
                    f"{r['direction_deg']:g} | {r['verdict']}{' (governing)' if r['governing'] else ''} | "
                    f"{r['governing_check']} | {_fmt(min(known, default=None), '+.1%')} | {evaluated} |")
    return rows


#: Thermal and drive data of a motor shown in the report with its source (``Datasheet.describe``).
SOURCED = {"T_winding_max": "max. winding temperature", "tau_w1": "winding time constant",
           "tau_w2": "motor time constant", "R_th1": "R_th winding-housing", "R_th2": "R_th housing-ambient",
           "alpha_kt": "k_t temperature coefficient", "I_peak": "peak current",
           "gear_efficiency_forward": "gear efficiency forward", "gear_efficiency_back": "gear efficiency back",
           "gear_rated_torque": "gear rated torque", "gear_peak_torque": "gear peak torque"}


def data_sources(sheets: dict[str, Datasheet], names: list[str]) -> list[str]:
    """Per motor the thermal and drive data with source, defaults marked."""
    lines = []
    for name in names:
        sheet = sheets.get(name, Datasheet())
        lines.append(f"- **{name}**:")
        for key, label in SOURCED.items():
            described = sheet.describe(key)
            flag = " **(default)**" if described and sheet.is_default(key) else ""
            lines.append(f"  - {label} (`{key}`): {described or 'none'}{flag}")
    return lines


def write_report(runs: list[SizingRun], out_dir: str | Path, motors: dict[str, MotorParams],
                 sheets: dict[str, Datasheet], settings: dict) -> list[Path]:
    """report.md, margins.png, torque_speed_<motor>.png and winding_<motor>.png (the governing case
    of each gear) per motor.

    ``motors`` and ``sheets`` map the runs' motor names to their Table 1 parameters and datasheets;
    ``settings`` holds "engine", "disturbances", "corners", "direction" (None: searched), "burn_time"
    [s], "method", "current_limit" [A], "ambient" and "start" [C] and "policy" (its description) for the
    report's header.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    results = [r.result for r in runs]
    governing_runs = [r for r in runs if r.result["governing"]]
    by_motor: dict[str, list[SizingRun]] = {}
    for r in governing_runs:
        by_motor.setdefault(r.result["motor"], []).append(r)
    written = []
    for name, rs in by_motor.items():
        sheet = sheets.get(name, Datasheet())
        motor = completed_motor(motors[name], sheet)[0]       # the motor the runs used
        written.append(plot_torque_speed(motor, sheet, rs, settings.get("current_limit"),
                                         out / f"torque_speed_{name}.png"))
        written.append(plot_winding_temperature(motor, rs, out / f"winding_{name}.png"))
    worst = governing(results)
    written.append(plot_margins(worst, out / "margins.png"))
    reasons = [f"- {r['motor']}, N_g = {r['gear_ratio']:g}, {r['disturbance']}/{r['corner']}: {reason}"
               for r in worst for reason in r["reasons"]]
    notes = [f"- {name}: {note}" for name, rs in by_motor.items() for note in rs[0].result["notes"]]
    direction = settings.get("direction")
    text = [
        "# Motor sizing report", "",
        f"Engine: {settings['engine']}; disturbances: {', '.join(settings['disturbances'])}; mass properties: "
        f"{', '.join(settings['corners'])}; direction: "
        + (f"{direction:g} deg" if direction is not None else
           "the worst per case, the 0, 10, ..., 170 deg grid refined to 1 deg at its local peaks (modulo 180 deg)")
        + f"; burn time: {settings['burn_time']} s; gains: {settings['method']} design per motor and gear "
        f"(see docs/sizing.md); drive current limit: "
        + ("the motor's peak current I_peak" if settings.get("current_limit") is None
           else f"{settings['current_limit']:g} A") + "; "
        f"ambient: {settings['ambient']:g} C; start temperature: {settings['start']:g} C; {settings['policy']}.", "",
        f"Checks: {', '.join(CHECKS)} (docs/sizing.md). A run also fails when delta_FT exceeds "
        f"{DIVERGENCE_DEG:g} deg, a signal is non-finite or the solver fails; the voltage line fails when "
        f"|V| >= {SATURATION_FRACTION} V_max for more than {SATURATION_LIMIT_S:g} s. Each motor and gear is "
        "governed by its worst case (a failing run first, then the smallest margin).", "",
        f"**Recommendation:** {recommendation(worst)}", "",
        "## Verdicts (governing case per motor and gear)", "", *verdict_matrix(worst), "",
        "## Governing cases", "", *markdown_table(worst), "",
        "## Every case", "", *case_table(results), "",
        *(["## Reasons (governing cases)", "", *reasons, ""] if reasons else []),
        "## Thermal and drive data", "", *data_sources(sheets, list(by_motor)), "",
        *(["## Catalog notes", "", *notes, ""] if notes else []),
        "## Margins (governing cases)", "", "![margins](margins.png)", "",
        "## Torque-speed plane and winding temperature (governing cases)", "",
        *[f"![{name}](torque_speed_{name}.png)\n![{name} winding](winding_{name}.png)\n" for name in by_motor],
    ]
    (out / "report.md").write_text("\n".join(text))
    return written + [out / "report.md"]
