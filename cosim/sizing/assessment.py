"""One sizing run judged against the motor's datasheet: peaks, margins, RMS, energy and the verdict.

Margin = (limit - peak) / limit for the peaks of |V|, |omega_em|, |tau_em| and |current| against
V_max, the no-load speed, the stall torque and the stall current. Verdict: "pass" when every
checked margin is >= 0, the run did not diverge (max delta_FT <= ``DIVERGENCE_DEG``, finite
signals, no solver failure) and the voltage was not saturated (|V| >= ``SATURATION_FRACTION``
V_max) for more than ``SATURATION_LIMIT_S`` cumulative; else "fail" with the failing items named
in ``failing`` and explained in ``reasons``. A motor without a stall current has its current
figures null and "current" listed in ``unchecked``.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.physics.gimbal_motor import copper_loss
from cosim.physics.params import MotorParams, Scenario
from cosim.reference.trajectory import Trajectory

DIVERGENCE_DEG = 30.0        # [deg] a run whose delta_FT exceeds this has lost the vehicle
SATURATION_FRACTION = 0.999  # [-] |V| at or above this fraction of V_max counts as saturated
SATURATION_LIMIT_S = 1.0     # [s] cumulative saturation time above which the run fails

#: Checked quantities: (Table 3 key of the peak, datasheet limit attribute of MotorParams, unit).
QUANTITIES = {
    "V": ("V_max_V", "V_max", "V"),
    "omega_em": ("omega_em_max_rad_s", "omega_max", "rad/s"),
    "tau_em": ("tau_em_max_Nm", "tau_stall", "N.m"),
    "current": ("I_em_max_A", "I_stall", "A"),
}
LIMIT_LABELS = {"V": "rated voltage", "omega_em": "no-load speed", "tau_em": "stall torque",
                "current": "stall current"}


def _finite_or_none(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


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
    energy = {"copper_loss_W": time_mean(copper_loss(tr["current"], motor)) if has_current else None,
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
    nothing = dict.fromkeys(QUANTITIES)
    return {"peaks": nothing, "limits": limits_of(motor), "rms": None, "energy": None, "attitude": None,
            "saturation_s": None, "table2": None, "table3": None,
            **verdict(nothing, limits_of(motor), error=message), "unchecked": []}
