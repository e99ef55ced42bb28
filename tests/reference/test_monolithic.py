"""The monolithic reference against the paper's own linear model."""

import numpy as np
import pytest

from cosim.catalog.scenarios import paper_scenario
from cosim.physics.linear import paper_linear_model
from cosim.reference.monolithic import simulate_reference
from tests.reference.support import simulate_linear


@pytest.fixture(scope="module")
def couple_runs():
    s = paper_scenario("couple-x")
    return s, simulate_reference(s), simulate_linear(s)


def test_nonlinear_and_linear_loops_agree_on_table2_and_table3(couple_runs):
    """Within 1 %, except the mean thrust deviation, explained by the next test."""
    _, nonlinear, linear = couple_runs
    for table in ("table2", "table3"):
        a, b = getattr(nonlinear, table)(), getattr(linear, table)()
        for key in a:
            if key == "delta_ft_mean_deg":
                continue
            assert b[key] == pytest.approx(a[key], rel=0.01), key


def test_mean_deviation_gap_is_the_spin_loss_residual(couple_runs):
    """The nonlinear spin rate settles below its nominal 6 rad/s, so Eq 12's h_ry = -tau_dx/6
    leaves a residual torque tau_dx + omega_z h_ry; the linear model predicts the resulting
    steady deviation exactly. That residual is why the mean delta_FT differs by ~2.5 %."""
    s, nonlinear, linear = couple_runs
    spin_final = nonlinear["omega_z"][-1]
    assert spin_final < 6.0 * (1 - 1e-3)
    residual = s.spacecraft.tau_couple_B[0] + spin_final * nonlinear["h_ry"][-1]
    model = paper_linear_model(s.spacecraft, s.motor, s.N_g, spin_final)
    closed = model.A - model.B @ np.array(s.controller.K)[None, :]
    X = -np.linalg.solve(closed, model.D_x * residual)
    assert np.hypot(X[1], X[0] + X[4]) == pytest.approx(nonlinear["delta_FT"][-1], rel=1e-5)
    assert linear["delta_FT"][-1] < 1e-6
    mean_gap = nonlinear.table2()["delta_ft_mean_deg"] - linear.table2()["delta_ft_mean_deg"]
    tail = np.degrees(nonlinear["delta_FT"][-1]) * 35.0 / 50.0   # the residual over the settled 35 s
    assert mean_gap == pytest.approx(tail, rel=0.25)


@pytest.mark.integration
def test_reference_meets_its_stated_tolerance():
    """Halving the tolerance changes Table 2 and 3 by far less than the 1 % the co-simulation needs."""
    s = paper_scenario("couple-x")
    fine, coarse = simulate_reference(s), simulate_reference(s, rtol=1e-8, atol=1e-8)
    for table in ("table2", "table3"):
        a, b = getattr(fine, table)(), getattr(coarse, table)()
        for key in a:
            assert b[key] == pytest.approx(a[key], rel=1e-6), key


def test_rw_law_rejects_the_disturbance_and_delta_v_is_close_to_desired(couple_runs):
    _, nonlinear, _ = couple_runs
    assert nonlinear["h_ry"][-1] == pytest.approx(-12.64 / 6.0, rel=1e-9)
    assert np.max(np.abs(nonlinear["tau_rx"])) <= 0.2 and np.max(np.abs(nonlinear["tau_ry"])) <= 0.2
    assert 99.5 < nonlinear["dv_z"][-1] < 100.0


@pytest.mark.integration
def test_estimated_disturbance_converges_to_the_couple():
    s = paper_scenario("couple-x", rw_disturbance="estimated")
    tr = simulate_reference(s)
    # the estimate includes the small spin-loss residual: tau_dx (6 / spin_final) within 1 %
    assert tr["tau_dx_rw"][-1] == pytest.approx(12.64, rel=0.01)
    assert abs(tr["tau_dy_rw"][-1]) < 1e-6
    assert tr["delta_FT"][-1] < 1e-6           # the spin-loss residual is rejected too


@pytest.mark.integration
def test_estimated_disturbance_includes_the_cm_imbalance():
    """For a real body C.M. offset the observer finds Eq 9's torque plus M spin^2 L y_s."""
    s = paper_scenario("offset-y", rw_disturbance="estimated")
    sc = s.spacecraft
    expected = sc.F_T * sc.M * sc.y_s / sc.m_n + sc.M * 36.0 * (sc.z_s + sc.z_n) * sc.y_s
    tr = simulate_reference(s)
    assert tr["tau_dx_rw"][-1] == pytest.approx(expected, rel=0.01)
    assert tr.table2()["delta_ft_mean_deg"] < paper_scenario_mean("offset-y")


def paper_scenario_mean(reading):
    return simulate_reference(paper_scenario(reading)).table2()["delta_ft_mean_deg"]
