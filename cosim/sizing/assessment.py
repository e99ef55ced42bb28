"""One sizing run judged against the motor's datasheet and the drive: checks, margins, verdict.

Checks (``CHECKS``), each with margin = (limit - value) / limit unless said otherwise:

- ``stall_torque``: peak |tau_em| against Table 1's stall torque (the motor line the run used);
- ``voltage_line``: every operating point (omega_em, tau_em) against the torque-speed lines at
  +-V_max: margin = the smallest voltage headroom (V_max - |V|) / V_max over the burn; it fails
  when the operating point sits on the line (|V| >= ``SATURATION_FRACTION`` V_max) for more than
  ``SATURATION_LIMIT_S`` cumulative (the loop then asks more than the motor can give);
- ``current_limit``: peak |I| against the drive's current limit (an input, ``Conditions``);
- ``rms_current``: RMS current over the burn against the datasheet's continuous current;
- ``winding_temperature``: the winding temperature over the burn (two-node model,
  ``cosim.physics.thermal``: transient with the thermal time constants, else the steady state
  of the burn's mean loss) against the allowed winding temperature; margin = (T_max - T) /
  (T_max - T_ambient), the share of the allowed rise left.

A check whose data is missing is "unchecked" (margin None), never assumed. Verdict: "fail" when a
check fails or the run diverged or failed (``failing`` names them, ``reasons`` says why with
numbers); else "incomplete" when a check is unchecked (``unchecked`` lists them); else "pass".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim.catalog.load import ZERO_CELSIUS, Datasheet
from cosim.physics.errors import CosimError
from cosim.physics.gimbal_motor import armature_resistance, copper_loss
from cosim.physics.params import MotorParams, Scenario
from cosim.physics.thermal import steady_winding_temperature, winding_temperature
from cosim.reference.trajectory import Trajectory

DIVERGENCE_DEG = 30.0        # [deg] a run whose delta_FT exceeds this has lost the vehicle
SATURATION_FRACTION = 0.999  # [-] |V| at or above this fraction of V_max counts as on the voltage line
SATURATION_LIMIT_S = 1.0     # [s] cumulative time on the voltage line above which the run fails

#: The checks, with the unit of their value and limit.
CHECKS = {"stall_torque": "N.m", "voltage_line": "V", "current_limit": "A", "rms_current": "A",
          "winding_temperature": "K"}
#: Peaks reported per run: Table 3 key and unit.
PEAKS = {"V": ("V_max_V", "V"), "omega_em": ("omega_em_max_rad_s", "rad/s"),
         "tau_em": ("tau_em_max_Nm", "N.m"), "current": ("I_em_max_A", "A")}


class AssessmentError(CosimError, ValueError):
    """Inconsistent assessment input (e.g. a check name that does not exist)."""


@dataclass(frozen=True)
class Conditions:
    """Inputs of the checks that are not the motor's: the drive and the thermal environment."""

    current_limit: float | None = None       # [A] the drive's current limit; None: not checked
    T_ambient: float = 25.0 + ZERO_CELSIUS   # [K] ambient temperature of the motor housing
    T_winding_max: float | None = None       # [K] allowed winding temperature where the datasheet has none

    def validate(self) -> None:
        """Raise AssessmentError on a non-positive limit or temperature."""
        for name in ("current_limit", "T_ambient", "T_winding_max"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise AssessmentError(f"{name} = {value!r} must be > 0")
        if self.T_winding_max is not None and self.T_winding_max <= self.T_ambient:
            raise AssessmentError(f"allowed winding temperature {self.T_winding_max - ZERO_CELSIUS:g} C must be "
                                  f"above the ambient {self.T_ambient - ZERO_CELSIUS:g} C")


def _finite_or_none(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def check_result(value: float | None, limit: float | None, basis: str, missing: list[str],
                 margin: float | None = None, holds: bool | None = None) -> dict:
    """One check: value and limit [SI], margin [-] ((limit - value) / limit unless given), whether it
    holds (margin >= 0 unless given), what it is based on and, when unchecked, what is missing."""
    if value is None or limit is None or missing:
        return {"value": _finite_or_none(value), "limit": limit, "margin": None, "holds": None, "basis": basis,
                "missing": missing or ["the run's value"]}
    margin = (limit - value) / limit if margin is None else margin
    return {"value": float(value), "limit": float(limit), "margin": float(margin),
            "holds": bool(margin >= 0 if holds is None else holds), "basis": basis, "missing": []}


def verdict(checks: dict[str, dict], divergence: str | None = None, error: str | None = None) -> dict:
    """Margins, verdict ("pass" | "incomplete" | "fail"), failing and unchecked items, reasons."""
    if set(checks) != set(CHECKS):
        raise AssessmentError(f"checks must be exactly {sorted(CHECKS)}; got {sorted(checks)}")
    margins = {name: checks[name]["margin"] for name in CHECKS}
    failing = [name for name in CHECKS if checks[name]["holds"] is False]
    unchecked = [name for name in CHECKS if checks[name]["holds"] is None]
    reasons = []
    for name in failing:
        c = checks[name]
        reasons.append(f"{name}: {c['value']:.4g} against {c['limit']:.4g} {CHECKS[name]} "
                       f"(margin {c['margin']:+.1%}; {c['basis']})")
    for name in unchecked:
        reasons.append(f"{name} unchecked: no {', '.join(checks[name]['missing'])}")
    if divergence:
        failing.append("divergence")
        reasons.append(divergence)
    if error:
        failing.append("error")
        reasons.append(f"run failed: {error}")
    result = "fail" if failing else ("incomplete" if unchecked else "pass")
    return {"margins": margins, "verdict": result, "failing": failing, "unchecked": unchecked, "reasons": reasons}


def winding_resistance(motor: MotorParams, sheet: Datasheet) -> tuple[float | None, str]:
    """The resistance [Ohm] of the copper loss and where it comes from: the datasheet terminal
    resistance when known, else V_max / I_stall (``gimbal_motor.armature_resistance``)."""
    if sheet.get("R") is not None:
        return sheet.get("R"), f"datasheet terminal resistance {sheet.describe('R')}"
    R = armature_resistance(motor)
    return R, ("none" if R is None else f"V_max / I_stall = {R:.4g} Ohm (no datasheet terminal resistance)")


def thermal_history(tr: Trajectory, motor: MotorParams, sheet: Datasheet, conditions: Conditions) -> dict:
    """Winding temperature over the burn: {"method", "T_peak" [K], "T_winding" [K] array or None,
    "missing"}. Transient with R_th1, R_th2, tau_w1, tau_w2; the steady state of the burn's mean
    loss with R_th1, R_th2 only (conservative when the loss peaks early, as after ignition)."""
    R, _ = winding_resistance(motor, sheet)
    R_th1, R_th2, tau_w1, tau_w2 = (sheet.get(k) for k in ("R_th1", "R_th2", "tau_w1", "tau_w2"))
    missing = [label for label, v in (("resistance", R), ("thermal resistance R_th1", R_th1),
                                      ("thermal resistance R_th2", R_th2)) if v is None]
    current = tr["current"]
    if missing or not np.all(np.isfinite(current)):
        return {"method": None, "T_peak": None, "T_winding": None, "missing": missing or ["current"]}
    if tau_w1 is not None and tau_w2 is not None:
        T_w, _ = winding_temperature(tr.t, current, R, R_th1, R_th2, tau_w1, tau_w2, conditions.T_ambient)
        return {"method": "two-node transient", "T_peak": float(np.max(T_w)), "T_winding": T_w, "missing": []}
    I_rms = math.sqrt(float(np.trapezoid(current ** 2, tr.t) / (tr.t[-1] - tr.t[0])))
    T = steady_winding_temperature(I_rms, R, R_th1, R_th2, conditions.T_ambient)
    return {"method": "steady state of the burn's mean loss (no thermal time constants)", "T_peak": T,
            "T_winding": None, "missing": []}


def run_checks(tr: Trajectory, scenario: Scenario, sheet: Datasheet, conditions: Conditions,
               thermal: dict) -> dict[str, dict]:
    """Every check of ``CHECKS`` for one finished run."""
    motor = scenario.motor
    t, V, current = tr.t, tr["V"], tr["current"]
    has_current = bool(np.all(np.isfinite(current)))
    peak_current = float(np.max(np.abs(current))) if has_current else None
    on_line = np.abs(V[:-1]) >= SATURATION_FRACTION * motor.V_max
    on_line_s = float(np.sum(np.diff(t)[on_line]))
    V_peak = float(np.max(np.abs(V)))
    checks = {
        "stall_torque": check_result(float(np.max(np.abs(tr["tau_em"]))), motor.tau_stall,
                                     "Table 1 stall torque", []),
        "voltage_line": check_result(
            V_peak, motor.V_max, f"torque-speed lines at +-V_max; {on_line_s:.3g} s on the line "
            f"(fails above {SATURATION_LIMIT_S:g} s)", [], margin=(motor.V_max - V_peak) / motor.V_max,
            holds=on_line_s <= SATURATION_LIMIT_S),
        "current_limit": check_result(peak_current, conditions.current_limit, "drive current limit (input)",
                                      [m for m, ok in (("drive current limit", conditions.current_limit is not None),
                                                       ("current (no torque constant)", has_current)) if not ok]),
    }
    I_cont = sheet.get("I_cont")
    I_rms = math.sqrt(float(np.trapezoid(current ** 2, t) / (t[-1] - t[0]))) if has_current else None
    checks["rms_current"] = check_result(
        I_rms, I_cont, f"continuous current {sheet.describe('I_cont')}" if I_cont else "continuous current",
        [m for m, ok in (("continuous current in the datasheet", I_cont is not None),
                         ("current (no torque constant)", has_current)) if not ok])
    T_max = sheet.get("T_winding_max")
    basis = f"allowed winding temperature {sheet.describe('T_winding_max')}" if T_max else ""
    if T_max is None and conditions.T_winding_max is not None:
        T_max, basis = conditions.T_winding_max, "allowed winding temperature (input)"
    missing = list(thermal["missing"]) + ([] if T_max is not None else ["allowed winding temperature"])
    T = thermal["T_peak"]
    margin = None if T is None or T_max is None else (T_max - T) / (T_max - conditions.T_ambient)
    checks["winding_temperature"] = check_result(
        T, T_max, f"{thermal['method'] or 'two-node model'} at ambient {conditions.T_ambient - ZERO_CELSIUS:g} C"
        + (f"; {basis}" if basis else ""), missing, margin=margin)
    return checks


def assess(tr: Trajectory, scenario: Scenario, sheet: Datasheet | None = None,
           conditions: Conditions | None = None) -> dict:
    """Peaks, checks, margins, RMS, energy, attitude results and verdict of one run.

    The winding temperature history [K] (None without time constants) is under
    ``"_winding_temperature"`` (not JSON; the caller removes it).
    """
    motor, sheet, conditions = scenario.motor, sheet or Datasheet(), conditions or Conditions()
    t = tr.t
    table2, table3 = tr.table2(), tr.table3()
    peaks = {q: _finite_or_none(table3[key]) for q, (key, _) in PEAKS.items()}
    has_current = peaks["current"] is not None

    def time_mean(x: np.ndarray) -> float:
        return float(np.trapezoid(x, t) / (t[-1] - t[0]))

    R, R_basis = winding_resistance(motor, sheet)
    thermal = thermal_history(tr, motor, sheet, conditions)
    checks = run_checks(tr, scenario, sheet, conditions, thermal)
    rms = {"tau_em_Nm": math.sqrt(time_mean(tr["tau_em"] ** 2)),
           "current_A": math.sqrt(time_mean(tr["current"] ** 2)) if has_current else None}
    energy = {"copper_loss_W": time_mean(copper_loss(tr["current"], motor, R)) if has_current and R else None,
              "electrical_energy_J": float(np.trapezoid(tr["V"] * tr["current"], t)) if has_current else None,
              "resistance_Ohm": R, "resistance_basis": R_basis}
    saturated = np.abs(tr["V"][:-1]) >= SATURATION_FRACTION * motor.V_max
    finite = all(np.all(np.isfinite(tr[name])) for name in ("delta_FT", "V", "omega_em", "tau_em"))
    beyond = np.flatnonzero(np.degrees(tr["delta_FT"]) > DIVERGENCE_DEG)
    divergence = None
    if not finite:
        divergence = "diverged: non-finite signals"
    elif beyond.size:
        divergence = f"diverged: delta_FT exceeded {DIVERGENCE_DEG:g} deg at t = {t[beyond[0]]:.3g} s"
    attitude = {"delta_ft_max_deg": table2["delta_ft_max_deg"], "delta_ft_mean_deg": table2["delta_ft_mean_deg"],
                "beta_m_deg": table2["beta_m_deg"], "delta_v_m_s": table2["v_z_m_s"]}
    T_peak = thermal["T_peak"]
    return {"peaks": peaks, "checks": checks, "rms": rms, "energy": energy, "attitude": attitude,
            "winding": {"method": thermal["method"], "runaway": T_peak == math.inf,
                        "T_peak_C": _finite_or_none(None if T_peak is None else T_peak - ZERO_CELSIUS),
                        "T_ambient_C": conditions.T_ambient - ZERO_CELSIUS},
            "saturation_s": float(np.sum(np.diff(t)[saturated])), "table2": table2,
            "table3": {k: _finite_or_none(v) for k, v in table3.items()},
            **verdict(checks, divergence), "_winding_temperature": thermal["T_winding"]}


def motor_notes(motor: MotorParams, sheet: Datasheet, completed: list[str]) -> list[str]:
    """Caveats of a catalog entry for the sizing report; ``completed``: what was taken from the datasheet."""
    notes = (["gearmotor: the catalog gives torque and speed at its own gearbox output, "
              "so N_g is a second gear stage on top of it"] if motor.gearmotor else [])
    notes += [f"from the datasheet: {note}" for note in completed]
    if motor.I_stall is None:
        notes.append("no stall current and no torque constant: current, copper loss and energy not known")
    missing = [label for label, value in (("rotor inertia", motor.J_rotor), ("friction", motor.c_f)) if value is None]
    if missing:
        notes.append(f"{' and '.join(missing)} neither in Table 1 nor in the datasheet: taken as 0")
    if sheet.conflicts:
        notes.append(f"Table 1 vs datasheet: {sheet.conflicts}")
    return notes


def failed_result(message: str) -> dict:
    """The result fields of a run that could not be completed (all figures null, verdict fail)."""
    checks = {name: check_result(None, None, "", ["a completed run"]) for name in CHECKS}
    return {"peaks": dict.fromkeys(PEAKS), "checks": checks, "rms": None, "energy": None, "attitude": None,
            "winding": None, "saturation_s": None, "table2": None, "table3": None,
            **verdict(checks, error=message), "_winding_temperature": None}
