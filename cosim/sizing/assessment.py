"""One sizing run judged against the motor's datasheet, the drive and a margin policy: checks, margins, verdict.

Checks (``CHECKS``), each with margin = (limit - value) / limit unless said otherwise (docs/sizing.md "Checks"):

- ``motor_torque``: the motor torque split into contributions (``torque_contributions``: inertia,
  friction, disturbance), each multiplied by the policy's factor (``cosim.sizing.policy``), against
  the torque the motor can give: the stall torque at V_max and the drive's current limit times k_t,
  both at the winding temperature when the run models it; at the instant of the smallest margin;
- ``voltage_line``: the controller's command -K X (Eq 11 before its limit) against +-V_max; value = the command level
  the loop exceeds for ``SATURATION_LIMIT_S`` cumulative (so a brief saturation after ignition is
  allowed), margin (V_max - value) / V_max: negative, and failing, when the loop asks more than
  V_max for longer than that;
- ``current_limit``: peak |current_demand| (the current the motor line asks, before the drive
  limits it) against the drive's current limit: the input, else the motor's peak current I_peak;
- ``rms_current``: RMS current over the burn against the continuous current; it governs the verdict
  only in continuous duty (``continuous_duty``), else it is an indicator, reported but not failing;
- ``winding_temperature``: the peak winding temperature (two-node model from ``Conditions.T_start``)
  against the allowed winding temperature; margin = (T_max - T) / (T_max - T_start);
- ``gear_torque``: peak |M_ox| against the gearhead's peak torque and RMS against its rated torque
  (a gearmotor's own gearbox carries tau_em); the smaller margin governs.

A check whose data is missing is "unchecked" (margin None), never assumed. Verdict: "fail" when a
governing check fails or the run diverged or failed (``failing`` names them, ``reasons`` says why with
numbers); else "incomplete" when a check is unchecked (``unchecked`` lists them); else "pass".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cosim.catalog.load import ZERO_CELSIUS, Datasheet
from cosim.physics.controller import feedback_voltage
from cosim.physics.errors import CosimError
from cosim.physics.gimbal_motor import (
    armature_resistance,
    copper_loss,
    motor_constants,
    reflected_inertia,
    viscous_friction,
)
from cosim.physics.params import MotorParams, Scenario
from cosim.physics.thermal import steady_winding_temperature, winding_temperature
from cosim.reference.trajectory import Trajectory
from cosim.sizing.policy import CONTRIBUTIONS, DEFAULT_POLICY, POLICIES, Policy

DIVERGENCE_DEG = 30.0        # [deg] a run whose delta_FT exceeds this has lost the vehicle
SATURATION_FRACTION = 0.999  # [-] |V| at or above this fraction of V_max counts as on the voltage line
SATURATION_LIMIT_S = 1.0     # [s] cumulative time beyond the voltage line the loop may ask for
#: [K] hot-case start and ambient temperature of the motor: a +50 C hot operational limit of the
#: mechanism plus the 10 K qualification margin of ECSS-E-ST-33-01C 4.7.4.2c (docs/sizing.md
#: "Thermal start and duty").
HOT_CASE = 60.0 + ZERO_CELSIUS
#: Continuous duty: a burn of at least this many motor thermal time constants tau_w2 (the motor node
#: then has 1 - e^-3 = 95 % of its steady rise), where a continuous-current rating applies.
CONTINUOUS_DUTY_TIME_CONSTANTS = 3.0

#: The checks, with the unit of their value and limit.
CHECKS = {"motor_torque": "N.m", "voltage_line": "V", "current_limit": "A", "rms_current": "A",
          "winding_temperature": "K", "gear_torque": "N.m"}
#: Peaks reported per run: Table 3 key and unit.
PEAKS = {"V": ("V_max_V", "V"), "omega_em": ("omega_em_max_rad_s", "rad/s"),
         "tau_em": ("tau_em_max_Nm", "N.m"), "current": ("I_em_max_A", "A")}
#: The state of the Eq 11 feedback, in the order of ControllerParams.K.
FEEDBACK_STATE = ("phi", "theta", "omega_x", "omega_y", "beta", "beta_dot")


class AssessmentError(CosimError, ValueError):
    """Inconsistent assessment input (e.g. a check name that does not exist)."""


@dataclass(frozen=True)
class Conditions:
    """Inputs of the checks that are not the motor's: the drive, the thermal environment, the policy."""

    current_limit: float | None = None       # [A] the drive's current limit; None: the motor's I_peak
    T_ambient: float = HOT_CASE              # [K] ambient temperature of the motor housing
    T_winding_max: float | None = None       # [K] allowed winding temperature where the datasheet has none
    T_start: float = HOT_CASE                # [K] winding and housing temperature at ignition
    policy: Policy = field(default_factory=lambda: POLICIES[DEFAULT_POLICY])

    def validate(self) -> None:
        """Raise AssessmentError on a non-positive limit or temperature, or a winding limit at or
        below the start or ambient temperature."""
        for name in ("current_limit", "T_ambient", "T_winding_max", "T_start"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise AssessmentError(f"{name} = {value!r} must be > 0")
        for name, label in (("T_ambient", "ambient"), ("T_start", "start temperature")):
            if self.T_winding_max is not None and self.T_winding_max <= getattr(self, name):
                raise AssessmentError(f"allowed winding temperature {self.T_winding_max - ZERO_CELSIUS:g} C must be "
                                      f"above the {label} {getattr(self, name) - ZERO_CELSIUS:g} C")


#: The datasheet values of the two-node thermal network (``cosim.physics.thermal``).
THERMAL_KEYS = ("R_th1", "R_th2", "tau_w1", "tau_w2")


def winding_resistance(motor: MotorParams, sheet: Datasheet) -> tuple[float | None, str]:
    """The winding resistance [Ohm] at 25 C and where it comes from: the datasheet terminal
    resistance when known, else V_max / I_stall (``gimbal_motor.armature_resistance``)."""
    if sheet.get("R") is not None:
        return sheet.get("R"), f"datasheet terminal resistance {sheet.describe('R')}"
    R = armature_resistance(motor)
    return R, ("none" if R is None else f"V_max / I_stall = {R:.4g} Ohm (no datasheet terminal resistance)")


def drive_current_limit(motor: MotorParams, sheet: Datasheet, conditions: Conditions) -> tuple[float | None, str]:
    """The drive's current limit [A] and what it is: the input, else the motor's peak current
    ``I_peak`` (a stated default); None for a motor without a torque constant (no current)."""
    if motor.k_t is None:
        return None, "no current (no torque constant)"
    if conditions.current_limit is not None:
        return conditions.current_limit, f"drive current limit {conditions.current_limit:g} A (input)"
    I_peak = sheet.get("I_peak")
    if I_peak is None:
        return None, "no drive current limit given and no peak current I_peak in the datasheet"
    return I_peak, f"default: the motor's peak current {sheet.describe('I_peak')}"


def _finite_or_none(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def check_result(value: float | None, limit: float | None, basis: str, missing: list[str],
                 margin: float | None = None, holds: bool | None = None, governs: bool = True) -> dict:
    """One check: value and limit [SI], margin [-] ((limit - value) / limit unless given), whether it
    holds (margin >= 0 unless given), whether it governs the verdict (False: an indicator), what it is
    based on and, when unchecked, what is missing."""
    if value is None or limit is None or missing:
        return {"value": _finite_or_none(value), "limit": limit, "margin": None, "holds": None, "basis": basis,
                "missing": missing or ["the run's value"], "governs": governs}
    margin = (limit - value) / limit if margin is None else margin
    return {"value": float(value), "limit": float(limit), "margin": float(margin),
            "holds": bool(margin >= 0 if holds is None else holds), "basis": basis, "missing": [],
            "governs": governs}


def verdict(checks: dict[str, dict], divergence: str | None = None, error: str | None = None) -> dict:
    """Margins of the governing checks (None: unchecked or an indicator), verdict ("pass" |
    "incomplete" | "fail"), failing and unchecked governing checks, reasons (indicators included)."""
    if set(checks) != set(CHECKS):
        raise AssessmentError(f"checks must be exactly {sorted(CHECKS)}; got {sorted(checks)}")
    governs = {name: checks[name].get("governs", True) for name in CHECKS}
    margins = {name: checks[name]["margin"] if governs[name] else None for name in CHECKS}
    failing = [name for name in CHECKS if checks[name]["holds"] is False and governs[name]]
    unchecked = [name for name in CHECKS if checks[name]["holds"] is None and governs[name]]
    reasons = []
    for name in CHECKS:
        c = checks[name]
        if c["holds"] is False:
            label = name if governs[name] else f"{name} (indicator, does not fail the verdict)"
            reasons.append(f"{label}: {c['value']:.4g} against {c['limit']:.4g} {CHECKS[name]} "
                           f"(margin {c['margin']:+.1%}; {c['basis']})")
    for name in CHECKS:
        if checks[name]["holds"] is None:
            label = name if governs[name] else f"{name} (indicator)"
            reasons.append(f"{label} unchecked: no {', '.join(checks[name]['missing'])}")
    if divergence:
        failing.append("divergence")
        reasons.append(divergence)
    if error:
        failing.append("error")
        reasons.append(f"run failed: {error}")
    result = "fail" if failing else ("incomplete" if unchecked else "pass")
    return {"margins": margins, "verdict": result, "failing": failing, "unchecked": unchecked, "reasons": reasons}


def _time_mean(t: np.ndarray, x: np.ndarray) -> float:
    return float(np.trapezoid(x, t) / (t[-1] - t[0]))


def _rms(t: np.ndarray, x: np.ndarray) -> float:
    return math.sqrt(_time_mean(t, x ** 2))


def torque_contributions(tr: Trajectory, scenario: Scenario) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The motor's electromagnetic torque tau_m [N.m] over the run and its contributions [N.m, at the
    motor], which sum to it: ``inertia`` (J_rotor N_g^2 + I_joint) beta_ddot / N_g, with I_joint =
    I_n2 + M z_n^2 the nozzle's inertia about the joint (m22 of ``spacecraft.accelerations`` less
    J_drive); ``friction`` tau_m - M_ox / N_g (viscous c_f omega_em and the gear's loss); and
    ``disturbance`` M_ox / N_g - inertia (the thrust's hinge moment and the coupling with the body)."""
    motor, N_g, sc = scenario.motor, scenario.N_g, scenario.spacecraft
    tau_m = tr["tau_em"] + viscous_friction(motor) * tr["omega_em"]
    inertia = (reflected_inertia(motor, N_g) + sc.I_n2 + sc.M * sc.z_n ** 2) * tr["beta_ddot"] / N_g
    load = tr["M_ox"] / N_g
    return tau_m, {"inertia": inertia, "friction": tau_m - load, "disturbance": load - inertia}


def factored_torque(tau_m: np.ndarray, contributions: dict[str, np.ndarray], policy: Policy) -> np.ndarray:
    """The required motor torque [N.m] under ``policy``: |tau_m| + sum_c (k_c - 1) |T_c|, each
    contribution T_c larger by its factor k_c in the direction that hurts (k_c T_c summed when all
    contributions act the same way, as ECSS-E-ST-33-01C 4.7.5.3.1 adds them); |tau_m| with all k_c = 1."""
    return np.abs(tau_m) + sum((policy.multiplier(c) - 1.0) * np.abs(contributions[c]) for c in CONTRIBUTIONS)


def available_torque(scenario: Scenario, current_limit: float | None, T_winding: np.ndarray | None,
                     samples: int) -> np.ndarray:
    """The torque [N.m] the motor can give at each sample: the stall torque at V_max, and the current
    limit [A] times k_t; at the winding temperature [K] when the run's drive models it (R_ref):
    stall k_t(T) / R(T) scaled, k_t(T) = k_t (1 + alpha_kt (T - T_ref))."""
    motor = scenario.motor
    _, k2, k_t, _ = motor_constants(motor, scenario.drive, T_winding)     # the drive's, at the winding temperature
    available = k2 * motor.V_max
    if current_limit is not None and k_t is not None:
        available = np.minimum(available, current_limit * k_t)
    return np.broadcast_to(np.maximum(available, 1e-9 * motor.tau_stall), (samples,))   # > 0 at any temperature


def commanded_voltage(tr: Trajectory, scenario: Scenario) -> np.ndarray:
    """The controller's command before any V_max limit [V]: ``controller.feedback_voltage`` (Eq 11) on
    the recorded state of every sample at once (the run's "V_command" is already limited to V_max)."""
    return np.asarray(feedback_voltage([tr[name] for name in FEEDBACK_STATE], scenario.controller), dtype=float)


def exceeded_level(t: np.ndarray, x: np.ndarray, duration: float) -> float:
    """The level that |x| exceeds for ``duration`` [s] cumulative over the samples (each held over
    its interval); 0 for a run shorter than ``duration``."""
    level, dt = np.abs(x[:-1]), np.diff(t)
    order = np.argsort(-level, kind="stable")
    beyond = np.flatnonzero(np.cumsum(dt[order]) > duration)
    return float(level[order[beyond[0]]]) if beyond.size else 0.0


def continuous_duty(burn: float, tau_w2: float | None) -> tuple[bool, str]:
    """Whether a burn [s] is continuous duty for a motor of thermal time constant tau_w2 [s]
    (``CONTINUOUS_DUTY_TIME_CONSTANTS``), and the rule as said; without tau_w2 it is taken as
    continuous (the rating then governs)."""
    if tau_w2 is None:
        return True, "no motor thermal time constant: taken as continuous duty"
    threshold = CONTINUOUS_DUTY_TIME_CONSTANTS * tau_w2
    continuous = bool(burn >= threshold)
    return continuous, (f"burn {burn:g} s {'>=' if continuous else '<'} {CONTINUOUS_DUTY_TIME_CONSTANTS:g} "
                        f"tau_w2 = {threshold:g} s: {'continuous duty' if continuous else 'short duty, indicator'}")


def thermal_history(tr: Trajectory, scenario: Scenario, sheet: Datasheet, conditions: Conditions) -> dict:
    """Winding temperature over the burn from ``conditions.T_start``: {"method", "T_peak" [K],
    "T_winding" [K] array or None, "missing"}. The run's own states when its drive carried the
    thermal network; else the two-node transient post hoc (``thermal.winding_temperature``) with the
    datasheet's network; with R_th1, R_th2 only the steady state of the burn's mean loss."""
    if scenario.drive.thermal and "T_winding" in tr.signals:
        T_w = tr["T_winding"]
        return {"method": "two-node transient, simulated", "T_peak": float(np.max(T_w)), "T_winding": T_w,
                "missing": []}
    R = winding_resistance(scenario.motor, sheet)[0] if scenario.drive.R_ref is None else scenario.drive.R_ref
    R_th1, R_th2, tau_w1, tau_w2 = (sheet.get(k) for k in THERMAL_KEYS)
    missing = [label for label, v in (("resistance", R), ("thermal resistance R_th1", R_th1),
                                      ("thermal resistance R_th2", R_th2)) if v is None]
    current = tr["current"]
    if missing or not np.all(np.isfinite(current)):
        return {"method": None, "T_peak": None, "T_winding": None, "missing": missing or ["current"]}
    alpha = scenario.drive.alpha_R
    if tau_w1 is not None and tau_w2 is not None:
        T_w, _ = winding_temperature(tr.t, current, R, R_th1, R_th2, tau_w1, tau_w2, conditions.T_ambient,
                                     alpha=alpha, T_start=conditions.T_start)
        return {"method": "two-node transient, after the run", "T_peak": float(np.max(T_w)), "T_winding": T_w,
                "missing": []}
    T = steady_winding_temperature(_rms(tr.t, current), R, R_th1, R_th2, conditions.T_ambient, alpha=alpha)
    return {"method": "steady state of the burn's mean loss (no thermal time constants)", "T_peak": T,
            "T_winding": None, "missing": []}


def _motor_torque_check(tr: Trajectory, scenario: Scenario, current_limit: float | None, policy: Policy,
                        thermal: dict) -> dict:
    tau_m, parts = torque_contributions(tr, scenario)
    required = factored_torque(tau_m, parts, policy)
    available = available_torque(scenario, current_limit, thermal["T_winding"], len(tr.t))
    margins = (available - required) / available
    k = int(np.argmin(margins))
    at = ", ".join(f"{c} {parts[c][k]:+.3g}" for c in CONTRIBUTIONS)
    limit = "stall torque at V_max" + ("" if current_limit is None else f", {current_limit:g} A x k_t")
    check = check_result(required[k], available[k], f"{policy.describe()}; at t = {tr.t[k]:.3g} s motor torque "
                         f"{tau_m[k]:+.3g} N.m = {at} N.m, against min({limit})", [], margin=margins[k])
    check["contributions"] = {c: float(np.max(np.abs(parts[c]))) for c in CONTRIBUTIONS}
    return check


def _voltage_check(tr: Trajectory, scenario: Scenario) -> dict:
    V_max, V_command = scenario.motor.V_max, commanded_voltage(tr, scenario)
    if not np.all(np.isfinite(V_command)):
        return check_result(None, V_max, "controller command", ["finite voltage command"])
    level = exceeded_level(tr.t, V_command, SATURATION_LIMIT_S)
    beyond_s = float(np.sum(np.diff(tr.t)[np.abs(V_command[:-1]) > V_max]))
    return check_result(level, V_max, f"controller command: peak {np.max(np.abs(V_command)):.4g} V, beyond "
                        f"+-V_max for {beyond_s:.3g} s; value: the level exceeded for {SATURATION_LIMIT_S:g} s "
                        "(fails when the loop asks more than V_max for longer)", [])


def _current_checks(tr: Trajectory, scenario: Scenario, sheet: Datasheet, conditions: Conditions) -> dict:
    t, current = tr.t, tr["current"]
    demand = tr["current_demand"] if "current_demand" in tr.signals else current
    has_current = bool(np.all(np.isfinite(current)))
    no_current = [] if has_current else ["current (no torque constant)"]
    limit, limit_basis = drive_current_limit(scenario.motor, sheet, conditions)
    checks = {"current_limit": check_result(
        float(np.max(np.abs(demand))) if has_current else None, limit,
        f"peak current the motor line asks (before the drive limits it) against {limit_basis}",
        no_current or ([] if limit is not None else ["drive current limit and no peak current I_peak"]))}
    I_cont = sheet.get("I_cont")
    continuous, rule = continuous_duty(t[-1] - t[0], sheet.get("tau_w2"))
    basis = f"continuous current {sheet.describe('I_cont')}" if I_cont else "continuous current"
    checks["rms_current"] = check_result(
        _rms(t, current) if has_current else None, I_cont, f"{basis}; {rule}",
        no_current + ([] if I_cont is not None else ["continuous current in the datasheet"]), governs=continuous)
    return checks


def allowed_winding_temperature(sheet: Datasheet, conditions: Conditions) -> tuple[float | None, str]:
    """The allowed winding temperature [K] and its basis: the datasheet's, else the input's
    (``Conditions.T_winding_max``); (None, "") without either."""
    if sheet.get("T_winding_max") is not None:
        return sheet.get("T_winding_max"), f"allowed winding temperature {sheet.describe('T_winding_max')}"
    if conditions.T_winding_max is not None:
        return conditions.T_winding_max, "allowed winding temperature (input)"
    return None, ""


def _winding_check(sheet: Datasheet, conditions: Conditions, thermal: dict) -> dict:
    T_max, basis = allowed_winding_temperature(sheet, conditions)
    missing = list(thermal["missing"]) + ([] if T_max is not None else ["allowed winding temperature"])
    T, T_start = thermal["T_peak"], conditions.T_start
    margin = None if T is None or T_max is None else (T_max - T) / (T_max - T_start if T_max > T_start else T_max)
    return check_result(T, T_max, f"{thermal['method'] or 'two-node model'} from {T_start - ZERO_CELSIUS:g} C at "
                        f"ambient {conditions.T_ambient - ZERO_CELSIUS:g} C" + (f"; {basis}" if basis else ""),
                        missing, margin=margin)


def _gear_check(tr: Trajectory, motor: MotorParams, sheet: Datasheet) -> dict:
    torque, carried = (tr["tau_em"], "tau_em (the gearmotor's own gearbox)") if motor.gearmotor \
        else (tr["M_ox"], "M_ox")
    parts = [(f"peak abs({carried})", float(np.max(np.abs(torque))), "gear_peak_torque", "peak torque"),
             (f"RMS {carried}", _rms(tr.t, torque), "gear_rated_torque", "rated (continuous) torque")]
    known = [(label, value, sheet.get(key), f"{what} {sheet.describe(key)}")
             for label, value, key, what in parts if sheet.get(key) is not None]
    if not known:
        return check_result(None, None, "gearhead", ["gearhead peak or rated torque"])
    label, value, limit, what = min(known, key=lambda p: (p[2] - p[1]) / p[2])
    others = [f"{lb} {v:.4g} N.m against {w}" for lb, v, lim, w in known if lb != label]
    return check_result(value, limit, f"{label} against {what}" + "".join(f"; {o}" for o in others), [])


def run_checks(tr: Trajectory, scenario: Scenario, sheet: Datasheet, conditions: Conditions,
               thermal: dict) -> dict[str, dict]:
    """Every check of ``CHECKS`` for one finished run."""
    limit = drive_current_limit(scenario.motor, sheet, conditions)[0]
    return {"motor_torque": _motor_torque_check(tr, scenario, limit, conditions.policy, thermal),
            "voltage_line": _voltage_check(tr, scenario),
            **_current_checks(tr, scenario, sheet, conditions),
            "winding_temperature": _winding_check(sheet, conditions, thermal),
            "gear_torque": _gear_check(tr, scenario.motor, sheet)}


def assess(tr: Trajectory, scenario: Scenario, sheet: Datasheet | None = None,
           conditions: Conditions | None = None) -> dict:
    """Peaks, checks, margins, RMS, energy, attitude results, policy, duty and verdict of one run.

    The winding temperature history [K] (None without time constants) is under
    ``"_winding_temperature"`` (not JSON; the caller removes it).
    """
    motor, sheet, conditions = scenario.motor, sheet or Datasheet(), conditions or Conditions()
    t = tr.t
    table2, table3 = tr.table2(), tr.table3()
    peaks = {q: _finite_or_none(table3[key]) for q, (key, _) in PEAKS.items()}
    has_current = peaks["current"] is not None
    R, R_basis = winding_resistance(motor, sheet)
    thermal = thermal_history(tr, scenario, sheet, conditions)
    checks = run_checks(tr, scenario, sheet, conditions, thermal)
    rms = {"tau_em_Nm": _rms(t, tr["tau_em"]), "current_A": _rms(t, tr["current"]) if has_current else None}
    energy = {"copper_loss_W": _time_mean(t, copper_loss(tr["current"], motor, R)) if has_current and R else None,
              "electrical_energy_J": float(np.trapezoid(tr["V"] * tr["current"], t)) if has_current else None,
              "resistance_Ohm": R, "resistance_basis": R_basis}
    saturated = np.abs(tr["V"][:-1]) >= SATURATION_FRACTION * motor.V_max
    finite = all(np.all(np.isfinite(tr[name])) for name in ("delta_FT", "V", "omega_em", "tau_em"))
    beyond = np.flatnonzero(np.degrees(tr["delta_FT"]) > DIVERGENCE_DEG)
    divergence = None
    if not finite:
        divergence = "diverged: non-finite signals"
    elif tr.stopped_at is not None:
        divergence = (f"diverged: delta_FT exceeded {DIVERGENCE_DEG:g} deg at t = {tr.stopped_at:.3g} s "
                      "(the run stopped there)")
    elif beyond.size:
        divergence = f"diverged: delta_FT exceeded {DIVERGENCE_DEG:g} deg at t = {t[beyond[0]]:.3g} s"
    attitude = {"delta_ft_max_deg": table2["delta_ft_max_deg"], "delta_ft_mean_deg": table2["delta_ft_mean_deg"],
                "beta_m_deg": table2["beta_m_deg"], "delta_v_m_s": table2["v_z_m_s"]}
    T_peak = thermal["T_peak"]
    continuous, rule = continuous_duty(t[-1] - t[0], sheet.get("tau_w2"))
    return {"peaks": peaks, "checks": checks, "rms": rms, "energy": energy, "attitude": attitude,
            "winding": {"method": thermal["method"], "runaway": T_peak == math.inf,
                        "T_peak_C": _finite_or_none(None if T_peak is None else T_peak - ZERO_CELSIUS),
                        "T_ambient_C": conditions.T_ambient - ZERO_CELSIUS,
                        "T_start_C": conditions.T_start - ZERO_CELSIUS},
            "policy": conditions.policy.as_dict(), "duty": {"continuous": continuous, "rule": rule},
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


def failed_result(message: str, policy: Policy | None = None) -> dict:
    """The result fields of a run that could not be completed (all figures null, verdict fail)."""
    checks = {name: check_result(None, None, "", ["a completed run"]) for name in CHECKS}
    return {"peaks": dict.fromkeys(PEAKS), "checks": checks, "rms": None, "energy": None, "attitude": None,
            "winding": None, "policy": None if policy is None else policy.as_dict(), "duty": None,
            "saturation_s": None, "table2": None, "table3": None,
            **verdict(checks, error=message), "_winding_temperature": None}
