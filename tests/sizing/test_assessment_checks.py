"""The checks that can fail: the factored motor torque, the voltage line, the current limit, the duty
rule, the start temperature and the gear torque; synthetic runs with known answers and one real run."""

from dataclasses import replace

import numpy as np
import pytest

from cosim.catalog.load import ZERO_CELSIUS, DatasheetValue, load_datasheets, load_motor
from cosim.physics import spacecraft
from cosim.physics.controller import voltage_command
from cosim.physics.params import SpacecraftParams
from cosim.physics.thermal import winding_temperature
from cosim.reference.monolithic import simulate_reference
from cosim.reference.trajectory import SIGNALS, Trajectory
from cosim.sizing.assessment import (
    FEEDBACK_STATE,
    HOT_CASE,
    Conditions,
    assess,
    commanded_voltage,
    factored_torque,
    torque_contributions,
)
from cosim.sizing.cases import motor_scenario, paper_burn
from cosim.sizing.drive import sizing_drive
from cosim.sizing.policy import POLICIES

SHEET = load_datasheets()["FAULHABER_3890_CR"]
MOTOR = load_motor("FAULHABER_3890_CR")
K_T = MOTOR.k_t
N_G = 10.0
COOL = {"T_ambient": ZERO_CELSIUS + 25.0, "T_start": ZERO_CELSIUS + 25.0}


def scenario(burn: float):
    return motor_scenario(paper_burn(burn_time=burn), MOTOR, N_G)


def run(t, current=None, **signals):
    """A run at rest but for the given signals; the torque and current follow ``current`` [A]."""
    values = {name: np.zeros_like(t) for name in SIGNALS}
    if current is not None:
        values["current"] = values["current_demand"] = current
        values["tau_em"] = current * K_T
        values["M_ox"] = N_G * current * K_T
    values.update(signals)
    return Trajectory(t, values)


def sheet_with(**values):
    extra = {k: DatasheetValue(k, v, "", "test value", None, None) for k, v in values.items()}
    return replace(SHEET, values={**SHEET.values, **extra})


def test_contributions_sum_to_the_motor_torque():
    t = np.linspace(0.0, 1.0, 101)
    tr = run(t, beta_ddot=np.sin(t), omega_em=50.0 * np.cos(t), tau_em=0.3 + 0.1 * t, M_ox=N_G * 0.25 * np.ones_like(t))
    s = replace(scenario(1.0), motor=replace(MOTOR, c_f=1e-4))
    tau_m, parts = torque_contributions(tr, s)
    assert tau_m == pytest.approx(0.3 + 0.1 * t + 1e-4 * 50.0 * np.cos(t), rel=1e-12)
    assert sum(parts.values()) == pytest.approx(tau_m, rel=1e-12)
    sc = s.spacecraft
    J = MOTOR.J_rotor * N_G ** 2 + sc.I_n2 + sc.M * sc.z_n ** 2
    assert parts["inertia"] == pytest.approx(J * np.sin(t) / N_G, rel=1e-12)
    assert parts["friction"] == pytest.approx(tau_m - 0.25, rel=1e-12)     # viscous and the gear's loss


def test_joint_inertia_is_the_mass_matrix_term_of_the_spacecraft():
    """With a body too heavy to move, M_ox only turns the nozzle: beta_ddot = M_ox / m22."""
    heavy = SpacecraftParams(m_s=1e12, I_s1=1e12, I_s2=1e12, J_drive=0.03)
    _, beta_ddot = spacecraft.accelerations((0.0, 0.0, 0.0), 0.0, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1.0, heavy)
    assert 1.0 / beta_ddot == pytest.approx(heavy.I_n2 + heavy.M * heavy.z_n ** 2 + heavy.J_drive, rel=1e-9)


def test_factored_torque_adds_each_uncertainty_where_it_hurts():
    parts = {"inertia": np.array([1.0, -1.0]), "friction": np.array([0.5, 0.5]), "disturbance": np.array([2.0, 1.0])}
    tau_m = sum(parts.values())
    ecss = POLICIES["ecss"]
    # same signs: sum of k_c T_c (ECSS's sum); opposed inertia: its 25 % adds, it does not cancel
    assert factored_torque(tau_m, parts, ecss) == pytest.approx([1.25 + 3.0 + 4.4, 0.5 + 0.25 + 2.5 + 1.2])
    assert factored_torque(tau_m, parts, POLICIES["none"]) == pytest.approx(np.abs(tau_m))


def test_policy_factors_change_the_torque_verdict():
    """11 A of torque, 2.2 A of it lost in the gear, against a 30 A drive: passes with no policy and
    with ECSS's measured friction factor, fails with its theoretical one."""
    t = np.linspace(0.0, 1.0, 101)
    tr = run(t, np.full_like(t, 11.0), M_ox=np.full_like(t, N_G * 8.8 * K_T))
    margins = {}
    for name in ("none", "ecss-measured", "ecss"):
        a = assess(tr, scenario(1.0), SHEET, Conditions(current_limit=30.0, policy=POLICIES[name], **COOL))
        check = a["checks"]["motor_torque"]
        assert check["limit"] == pytest.approx(30.0 * K_T) and a["policy"]["name"] == name
        assert f"policy {name}:" in check["basis"]
        margins[name] = check["margin"]
        assert ("motor_torque" in a["failing"]) == (name == "ecss")
    assert margins["none"] == pytest.approx(1 - 11.0 / 30.0)
    assert margins["ecss-measured"] == pytest.approx(1 - (11.0 + 2 * 2.2 + 1.2 * 8.8) / 30.0)
    assert margins["ecss"] == pytest.approx(1 - (11.0 + 5 * 2.2 + 1.2 * 8.8) / 30.0) and margins["ecss"] < 0


def _beta_for_command(s, volts):
    """beta [rad] whose Eq 11 command is ``volts`` [V] (every other state at 0)."""
    return -volts / s.controller.K[4]


@pytest.mark.parametrize(("seconds", "holds"), [(0.5, True), (1.5, False)])
def test_voltage_line_allows_a_brief_excursion_and_fails_a_long_one(seconds, holds):
    t = np.linspace(0.0, 3.0, 3001)
    s = scenario(3.0)
    tr = run(t, np.ones_like(t), beta=np.where(t < seconds, _beta_for_command(s, 24.0), 0.0))
    check = assess(tr, s, SHEET, Conditions(**COOL))["checks"]["voltage_line"]
    assert check["holds"] is holds and "peak 24 V" in check["basis"]
    assert (check["margin"] < 0) is not holds
    if not holds:
        assert check["margin"] == pytest.approx((18.0 - 24.0) / 18.0)


def test_current_limit_defaults_to_the_peak_current_and_its_margin_goes_negative():
    """The motor line asks 100 A, the drive gives the 3890's 85.7 A peak current."""
    t = np.linspace(0.0, 1.0, 101)
    demand = np.where(t < 0.5, 100.0, 3.0)
    tr = run(t, np.clip(demand, -SHEET.get("I_peak"), SHEET.get("I_peak")), current_demand=demand)
    a = assess(tr, scenario(1.0), SHEET, Conditions(**COOL))
    check = a["checks"]["current_limit"]
    assert check["limit"] == SHEET.get("I_peak") and "default: the motor's peak current" in check["basis"]
    assert check["value"] == 100.0 and check["margin"] == pytest.approx(1 - 100.0 / SHEET.get("I_peak"))
    assert "current_limit" in a["failing"]


@pytest.mark.parametrize(("tau_w2", "continuous"), [(900.0, False), (5.0, True)])
def test_rms_current_fails_only_in_continuous_duty(tau_w2, continuous):
    """6 A over a 20 s burn against the 5 A continuous rating: an indicator for the 3890's 900 s
    thermal time constant, failing for a 5 s one (20 s >= 3 x 5 s)."""
    t = np.linspace(0.0, 20.0, 2001)
    a = assess(run(t, np.full_like(t, 6.0)), scenario(20.0), sheet_with(tau_w2=tau_w2),
               Conditions(current_limit=30.0, policy=POLICIES["none"], **COOL))
    check = a["checks"]["rms_current"]
    assert check["value"] == pytest.approx(6.0) and check["holds"] is False and check["governs"] is continuous
    assert check["margin"] == pytest.approx(-0.2) and a["duty"]["continuous"] is continuous
    assert a["verdict"] == ("fail" if continuous else "pass")
    assert ("rms_current" in a["failing"]) is continuous
    assert (a["margins"]["rms_current"] is None) is not continuous
    if not continuous:
        assert any("indicator" in r and "rms_current" in r for r in a["reasons"])


def test_start_temperature_decides_the_thermal_verdict():
    """24 A for 20 s: 115 C from 25 C passes the 3890's 155 C, 163 C from the 60 C hot case fails."""
    t = np.linspace(0.0, 20.0, 2001)
    tr = run(t, np.full_like(t, 24.0))
    cold = assess(tr, scenario(20.0), SHEET, Conditions(current_limit=30.0, policy=POLICIES["none"], **COOL))
    hot = assess(tr, scenario(20.0), SHEET, Conditions(current_limit=30.0, policy=POLICIES["none"]))
    assert hot["winding"]["T_start_C"] == pytest.approx(HOT_CASE - ZERO_CELSIUS) == pytest.approx(60.0)
    T_cold, T_hot = (r["checks"]["winding_temperature"]["value"] - ZERO_CELSIUS for r in (cold, hot))
    assert 110.0 < T_cold < 120.0 and 158.0 < T_hot < 168.0
    assert T_hot - T_cold > 35.0                      # the resistance grows with the hotter winding
    assert cold["verdict"] == "pass" and hot["failing"] == ["winding_temperature"]
    margin = hot["checks"]["winding_temperature"]["margin"]
    assert margin == pytest.approx((155.0 - T_hot) / (155.0 - 60.0))


def test_gear_torque_fails_on_the_peak_and_on_the_rated_torque():
    """The 3890's gearhead: 29 N.m peak, 18 N.m rated."""
    t = np.linspace(0.0, 2.0, 201)
    conditions = Conditions(current_limit=30.0, policy=POLICIES["none"], **COOL)
    peak = assess(run(t, np.ones_like(t), M_ox=np.where(t < 0.1, 35.0, 1.0)), scenario(2.0), SHEET, conditions)
    check = peak["checks"]["gear_torque"]
    assert (check["value"], check["limit"]) == (35.0, 29.0) and check["margin"] == pytest.approx(-6.0 / 29.0)
    steady = assess(run(t, np.ones_like(t), M_ox=np.full_like(t, 20.0)), scenario(2.0), SHEET, conditions)
    check = steady["checks"]["gear_torque"]
    assert (check["value"], check["limit"]) == (pytest.approx(20.0), 18.0) and "rated" in check["basis"]
    assert "gear_torque" in peak["failing"] and "gear_torque" in steady["failing"]


def test_sizing_drive_takes_the_datasheet_and_the_conditions():
    d = sizing_drive(MOTOR, SHEET, Conditions())
    assert d.current_limit == SHEET.get("I_peak") and d.R_ref == 0.21 and d.thermal
    assert (d.efficiency_forward, d.alpha_kt, d.tau_w2) == (0.94, -0.001, 900.0)
    assert d.T_start == d.T_ambient == HOT_CASE
    assert sizing_drive(MOTOR, SHEET, Conditions(current_limit=30.0)).current_limit == 30.0
    assert d.T_constants_max == SHEET.get("T_winding_max") == 155.0 + ZERO_CELSIUS   # R, k_t follow it up to there
    no_limit = replace(SHEET, values={k: v for k, v in SHEET.values.items() if k != "T_winding_max"})
    assert sizing_drive(MOTOR, no_limit, Conditions()).T_constants_max is None
    assert sizing_drive(MOTOR, no_limit, Conditions(T_winding_max=400.0)).T_constants_max == 400.0


def test_real_run_with_the_sizing_drive_carries_its_winding_temperature():
    """A 10 s reference run with the drive in the loop: the winding temperature is the run's own
    state and agrees with the post hoc two-node model of the run's current."""
    conditions = Conditions(current_limit=30.0)
    s = replace(scenario(10.0), drive=sizing_drive(MOTOR, SHEET, conditions))
    tr = simulate_reference(s)
    a = assess(tr, s, SHEET, conditions)
    assert a["winding"]["method"] == "two-node transient, simulated" and a["policy"]["name"] == "ecss"
    post, _ = winding_temperature(tr.t, tr["current"], 0.21, 1.9, 4.2, 50.0, 900.0, HOT_CASE, T_start=HOT_CASE)
    assert a["checks"]["winding_temperature"]["value"] == pytest.approx(np.max(post), abs=0.2)
    assert np.max(np.abs(tr["current"])) <= 30.0 + 1e-9
    assert set(a["checks"]) == set(a["margins"]) and all(c["holds"] is not None for c in a["checks"].values())


def test_an_indicator_without_its_rating_does_not_leave_the_verdict_incomplete():
    """No continuous current in the sheet: in short duty the RMS check is an unchecked indicator."""
    t = np.linspace(0.0, 2.0, 201)
    values = {k: v for k, v in SHEET.values.items() if k != "I_cont"}
    a = assess(run(t, np.full_like(t, 6.0)), scenario(2.0), replace(SHEET, values=values),
               Conditions(current_limit=30.0, policy=POLICIES["none"], **COOL))
    assert a["checks"]["rms_current"]["holds"] is None and a["verdict"] == "pass" and a["unchecked"] == []
    assert any(r.startswith("rms_current (indicator) unchecked") for r in a["reasons"])


def test_commanded_voltage_is_eq_11_on_every_sample():
    """The vectorized command equals controller.voltage_command, sample by sample, inside the limit."""
    t = np.linspace(0.0, 1.0, 11)
    s = scenario(1.0)
    rng = np.random.default_rng(1)
    tr = run(t, **{name: 0.01 * rng.standard_normal(t.size) for name in FEEDBACK_STATE})
    unlimited = replace(s.controller, V_max=np.inf)
    expected = [voltage_command(np.array([tr[n][k] for n in FEEDBACK_STATE]), unlimited) for k in range(t.size)]
    assert commanded_voltage(tr, s) == pytest.approx(expected, rel=1e-12, abs=1e-12)
