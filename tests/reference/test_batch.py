"""The batch reference (many runs in lockstep, one vectorized right-hand side) against single runs."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cosim.catalog.scenarios import misalignment, paper_scenario
from cosim.physics import gimbal_motor
from cosim.physics.params import DriveParams
from cosim.physics.spacecraft import offset_disturbance
from cosim.reference import lockstep
from cosim.reference.batch import simulate_batch
from cosim.reference.monolithic import ReferenceIntegrationError, simulate_reference
from cosim.reference.trajectory import SIGNALS, Trajectory

TOLERANCE = 1e-8
#: A drive with every non-smooth part in the loop: current limit, gear efficiencies, thermal network
HOT_DRIVE = DriveParams(current_limit=12.0, efficiency_forward=0.9, efficiency_back=0.85, R_ref=0.21,
                        alpha_kt=-0.001, R_th1=1.9, R_th2=4.2, tau_w1=50.0, tau_w2=900.0,
                        T_start=333.15, T_ambient=333.15)


def short_run(direction_deg: float, disturbance: str = "thrust-point", drive: DriveParams = HOT_DRIVE):
    """The paper burn, 1 s long, with a misalignment in ``direction_deg`` and the drive ``drive``."""
    base = paper_scenario()
    sc = misalignment(base.spacecraft, disturbance, direction_deg)
    return replace(base, T_b=1.0, spacecraft=sc, drive=drive,
                   controller=replace(base.controller, tau_d=offset_disturbance(sc)))


def relative_error(batch: Trajectory, single: Trajectory) -> float:
    """The largest relative difference of the Table 3 figures."""
    return max(abs(batch.table3()[k] / v - 1.0) for k, v in single.table3().items())


def test_batch_runs_match_single_runs_within_the_tolerance():
    scenarios = [short_run(d) for d in (0.0, 70.0, 140.0)] + [short_run(30.0, "couple", DriveParams())]
    batch = simulate_batch(scenarios, rtol=TOLERANCE, atol=TOLERANCE)
    for scenario, run in zip(scenarios, batch):
        single = simulate_reference(scenario, rtol=TOLERANCE, atol=TOLERANCE)
        assert isinstance(run, Trajectory)
        assert set(run.signals) == set(SIGNALS)
        assert np.array_equal(run.t, single.t)
        assert relative_error(run, single) < 100 * TOLERANCE
        for name in ("beta", "beta_dot", "current", "T_winding", "dv_z"):
            assert run[name] == pytest.approx(single[name], rel=1e-6, abs=1e-9), name
        # the sideways Delta-v: a state of the batch, a quadrature of the single run
        assert run["dv_x"] == pytest.approx(single["dv_x"], abs=1e-7)
    assert batch[0]["T_winding"][-1] > HOT_DRIVE.T_start       # the thermal states are integrated


def test_a_failing_run_returns_its_exception_and_the_others_are_unchanged():
    good = [short_run(0.0), short_run(90.0)]
    diverging = replace(good[0], spacecraft=replace(good[0].spacecraft, F_T=math.nan))
    no_motor = replace(good[1], motor=None)
    batch = simulate_batch([good[0], diverging, no_motor, good[1]], rtol=TOLERANCE, atol=TOLERANCE)
    assert isinstance(batch[1], ReferenceIntegrationError) and "step size" in str(batch[1])
    assert isinstance(batch[2], ValueError) and "no motor" in str(batch[2])
    alone = simulate_batch(good, rtol=TOLERANCE, atol=TOLERANCE)
    for with_failures, without in zip((batch[0], batch[3]), alone):
        for name in SIGNALS:
            assert np.array_equal(with_failures[name], without[name]), name


def test_a_batch_that_cannot_be_stacked_is_split_into_runs_that_succeed(monkeypatch):
    # two rotor inertias stack into an array; a reflected inertia that takes only one number
    # (as it once did, `J_rotor or 0.0`) raises for the batch, which is split into single runs
    reflected_inertia = gimbal_motor.reflected_inertia

    def one_number_only(motor, N_g):
        if np.ndim(motor.J_rotor):
            raise ValueError("the truth value of an array is ambiguous")
        return reflected_inertia(motor, N_g)
    monkeypatch.setattr(gimbal_motor, "reflected_inertia", one_number_only)
    first = short_run(0.0)
    second = replace(short_run(60.0), motor=replace(first.motor, J_rotor=2 * first.motor.J_rotor))
    batch = simulate_batch([first, second], rtol=TOLERANCE, atol=TOLERANCE)
    for scenario, run in zip((first, second), batch):
        single = simulate_reference(scenario, rtol=TOLERANCE, atol=TOLERANCE)
        assert all(np.array_equal(run[name], single[name]) for name in SIGNALS)


def test_motors_of_other_names_and_unknown_friction_share_one_batch(monkeypatch):
    # a second motor: other name, source and model, its friction unknown (None, read as 0), other numbers
    first = short_run(0.0)
    motor = replace(first.motor, name="OTHER", source="elsewhere", model="X 1", c_f=None,
                    tau_stall=1.2 * first.motor.tau_stall)
    second = replace(short_run(60.0), motor=motor)
    batches = []
    integrate = lockstep.integrate
    monkeypatch.setattr(lockstep, "integrate", lambda fun, t_end, y0, *a, **k: batches.append(y0.shape[1])
                        or integrate(fun, t_end, y0, *a, **k))
    runs = simulate_batch([first, second], rtol=TOLERANCE, atol=TOLERANCE)
    assert batches == [2]
    for scenario, run in zip((first, second), runs):
        single = simulate_reference(scenario, rtol=TOLERANCE, atol=TOLERANCE)
        assert relative_error(run, single) < 100 * TOLERANCE


def test_a_batch_of_one_is_the_single_run():
    scenario = short_run(45.0)
    (run,) = simulate_batch([scenario], rtol=TOLERANCE, atol=TOLERANCE)
    single = simulate_reference(scenario, rtol=TOLERANCE, atol=TOLERANCE)
    assert all(np.array_equal(run[name], single[name]) for name in SIGNALS)


def test_the_estimated_disturbance_runs_alone_in_a_batch():
    estimated = paper_scenario(rw_disturbance="estimated")
    estimated = replace(estimated, T_b=1.0)
    run, other = simulate_batch([estimated, short_run(0.0)], rtol=TOLERANCE, atol=TOLERANCE)
    single = simulate_reference(estimated, rtol=TOLERANCE, atol=TOLERANCE)
    assert all(np.array_equal(run[name], single[name]) for name in SIGNALS)
    assert isinstance(other, Trajectory)


def test_lockstep_steps_each_run_as_solve_ivp_steps_it_alone():
    # damped oscillators of very different frequencies: each run keeps its own step sequence
    omega = np.array([0.5, 3.0, 40.0])

    def rates(t, y, runs):
        w = omega[runs]
        return np.array([y[1], -w * w * y[0] - 0.1 * y[1], y[0] ** 2])

    t_eval = np.linspace(0.0, 5.0, 501)
    y0 = np.array([[1.0] * 3, [0.0] * 3, [0.0] * 3])
    solution = lockstep.integrate(rates, 5.0, y0, t_eval, 1e-9, 1e-9, controlled=2)
    for run, w in enumerate(omega):
        def oscillator(t, y, w=w):
            return np.array([y[1], -w * w * y[0] - 0.1 * y[1]])

        alone = solve_ivp(oscillator, (0.0, 5.0), y0[:2, run], method="DOP853", t_eval=t_eval, rtol=1e-9, atol=1e-9)
        steps = solve_ivp(oscillator, (0.0, 5.0), y0[:2, run], method="DOP853", rtol=1e-9, atol=1e-9).t.size - 1
        assert solution.steps[run] == steps
        assert solution.states[:2, run] == pytest.approx(alone.y, abs=1e-12)
    assert solution.failures == [None] * 3


def test_lockstep_hands_back_the_runs_left_once_they_are_the_stragglers():
    # the 40 rad/s oscillator needs the most steps: alone unfinished, it is handed back there
    omega = np.array([0.5, 3.0, 40.0])

    def rates(t, y, runs):
        return np.array([y[1], -omega[runs] ** 2 * y[0] - 0.1 * y[1]])

    t_eval = np.linspace(0.0, 5.0, 501)
    y0 = np.array([[1.0] * 3, [0.0] * 3])
    solution = lockstep.integrate(rates, 5.0, y0, t_eval, 1e-9, 1e-9, controlled=2, stragglers=1)
    assert np.isnan(solution.handed_at[:2]).all()
    handed_at = solution.handed_at[2]
    assert 0.0 < handed_at < 5.0
    alone = solve_ivp(lambda t, y: rates(t, y, 2), (0.0, 5.0), y0[:, 2], method="DOP853",
                      t_eval=t_eval, rtol=1e-9, atol=1e-9, dense_output=True)
    before = t_eval <= handed_at
    assert solution.states[:, 2, before] == pytest.approx(alone.y[:, before], abs=1e-12)
    assert np.isnan(solution.states[:, 2, ~before]).all()           # the rest is the caller's to integrate
    assert solution.handed_states[:, 2] == pytest.approx(alone.sol(handed_at), abs=1e-12)


def test_stragglers_continue_alone_and_match_single_runs(monkeypatch):
    # LSODA's global error at a given rtol is larger than DOP853's: the runs it continues are held to
    # 1e-4 in Table 3 (the sizing target is 1e-3; measured 2e-5) and 1e-5 in the signals (1.4e-6 rad/s
    # in beta_dot), the others to the batch's own bounds
    monkeypatch.setattr("cosim.reference.batch.STRAGGLER_FRACTION", 0.5)
    handed = []
    integrate = lockstep.integrate

    def recorded(*args, **kwargs):
        solution = integrate(*args, **kwargs)
        handed.extend(np.flatnonzero(np.isfinite(solution.handed_at)))
        return solution

    monkeypatch.setattr(lockstep, "integrate", recorded)
    scenarios = [short_run(d) for d in (0.0, 70.0, 140.0)] + [short_run(30.0, "couple", DriveParams())]
    batch = simulate_batch(scenarios, rtol=TOLERANCE, atol=TOLERANCE)
    assert 1 <= len(handed) <= 2                       # at most half the runs go on alone
    for index, (scenario, run) in enumerate(zip(scenarios, batch)):
        single = simulate_reference(scenario, rtol=TOLERANCE, atol=TOLERANCE)
        limit, floor = (1e-4, 1e-5) if index in handed else (100 * TOLERANCE, 1e-9)
        assert np.array_equal(run.t, single.t)
        assert relative_error(run, single) < limit
        for name in ("beta", "beta_dot", "current", "T_winding", "dv_z"):
            assert run[name] == pytest.approx(single[name], rel=limit, abs=floor), name
        assert run["dv_x"] == pytest.approx(single["dv_x"], abs=max(floor, 1e-7))
