"""A run asked to stop on a lost vehicle (``stop_delta_ft``) ends where delta_FT crosses the limit,
alone and in a batch, and a run that never crosses it is the run to the end of the burn; a run
whose winding turns k_t around (no hold) is refused, naming where."""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cosim.catalog.load import completed_motor, load_catalog, load_datasheets
from cosim.reference import lockstep
from cosim.reference.batch import _continued_alone, simulate_batch
from cosim.reference.lockstep import STOP_RESOLUTION
from cosim.reference.monolithic import ClosedLoop, ReferenceIntegrationError, default_samples, simulate_reference
from cosim.sizing.assessment import DIVERGENCE_DEG, Conditions, assess
from cosim.sizing.cases import SizingCase, case_scenario
from cosim.sizing.drive import sizing_drive

STOP = math.radians(DIVERGENCE_DEG)
TOLERANCE = 1e-7


def sizing_run(disturbance: str, burn_time: float):
    """The 3890 CR at N_g 10 with the sizing drive (60 C start) in the worst direction, 90 deg; R and
    k_t follow the winding past its allowed temperature (no T_constants_max), so that a hot motor
    weakens until it cannot hold the hinge moment and the run diverges late in the burn."""
    name = "FAULHABER_3890_CR"
    sheet = load_datasheets()[name]
    motor, _ = completed_motor(load_catalog()[name], sheet)
    extrapolated = replace(sizing_drive(motor, sheet, Conditions()), T_constants_max=None)
    scenario = case_scenario(motor, 10.0, SizingCase(disturbance), 90.0, drive=extrapolated)
    return replace(scenario, T_b=burn_time), sheet


def test_a_diverging_run_ends_where_delta_ft_crosses_the_limit_alone_and_in_a_batch():
    # thrust point at 90 deg: the winding heats until the motor cannot hold the hinge moment (about 11 s)
    scenario, sheet = sizing_run("thrust-point", 20.0)
    alone = simulate_reference(scenario, rtol=TOLERANCE, atol=TOLERANCE, stop_delta_ft=STOP)
    assert alone.stopped_at is not None and 5.0 < alone.stopped_at < scenario.T_b
    assert alone.t[-1] == alone.stopped_at
    assert abs(math.degrees(alone["delta_FT"][-1]) - DIVERGENCE_DEG) < 1e-6     # the event's root
    assert np.all(np.degrees(alone["delta_FT"][:-1]) < DIVERGENCE_DEG)
    batched = simulate_batch([scenario], rtol=TOLERANCE, atol=TOLERANCE, stop_delta_ft=STOP)[0]
    assert batched.stopped_at == alone.stopped_at            # a batch of one is the single run
    couple, _ = sizing_run("couple", 20.0)
    two = simulate_batch([scenario, couple], rtol=TOLERANCE, atol=TOLERANCE, stop_delta_ft=STOP)
    # in lockstep the run ends at a step end beyond the limit, within STOP_RESOLUTION of the crossing
    assert 0.0 <= two[0].stopped_at - alone.stopped_at <= STOP_RESOLUTION + 1e-6
    assert two[0].table3() == pytest.approx(alone.table3(), rel=1e-4)
    assert math.degrees(two[0]["delta_FT"][-1]) > DIVERGENCE_DEG
    assert two[1].stopped_at is None and two[1].t[-1] == couple.T_b
    result = assess(alone, scenario, sheet, Conditions())
    assert result["verdict"] == "fail" and "divergence" in result["failing"]
    assert any("the run stopped there" in reason for reason in result["reasons"])


def test_a_run_that_never_crosses_the_limit_is_the_whole_burn_with_the_same_samples():
    scenario, _ = sizing_run("couple", 5.0)
    free = simulate_reference(scenario, rtol=TOLERANCE, atol=TOLERANCE)
    watched = simulate_reference(scenario, rtol=TOLERANCE, atol=TOLERANCE, stop_delta_ft=STOP)
    assert watched.stopped_at is None
    assert np.array_equal(free.t, watched.t)
    for name, values in free.signals.items():
        assert np.array_equal(values, watched[name], equal_nan=True), name


@pytest.mark.integration
def test_a_diverging_run_continued_alone_ends_at_the_crossing(monkeypatch):
    monkeypatch.setattr("cosim.reference.batch.STRAGGLER_FRACTION", 0.5)   # the diverging run goes on alone
    scenario, _ = sizing_run("thrust-point", 20.0)
    couple, _ = sizing_run("couple", 20.0)
    alone = simulate_reference(scenario, rtol=TOLERANCE, atol=TOLERANCE, stop_delta_ft=STOP)
    handed, _ = simulate_batch([scenario, couple], rtol=TOLERANCE, atol=TOLERANCE, stop_delta_ft=STOP)
    assert handed.stopped_at == pytest.approx(alone.stopped_at, abs=1e-4)   # the event's root, by LSODA
    assert handed.t[-1] == handed.stopped_at
    assert handed.table3() == pytest.approx(alone.table3(), rel=1e-4)


def test_a_run_handed_back_just_before_its_crossing_ends_there_without_a_sample_between():
    # solve_ivp gives t = [] (a list) when the event comes before the first sample of t_eval
    scenario, _ = sizing_run("thrust-point", 20.0)
    alone = simulate_reference(scenario, rtol=TOLERANCE, atol=TOLERANCE, stop_delta_ft=STOP)
    t_eval = default_samples(scenario.T_b)
    last_sample = t_eval[t_eval < alone.stopped_at][-1]
    handed_at = (last_sample + alone.stopped_at) / 2.0
    loop = ClosedLoop(scenario, sideways=True)
    there = solve_ivp(lambda t, x: loop.evaluate(t, x).rates, (0.0, handed_at), loop.initial_state(),
                      method="DOP853", rtol=1e-10, atol=1e-10).y[:, -1]
    n = there.size
    solution = lockstep.LockstepSolution(np.full((n, 1, t_eval.size), np.nan), np.zeros(1, dtype=int), [None], 0,
                                         np.full(1, np.nan), np.full((n, 1), np.nan), np.array([handed_at]),
                                         there[:, None])
    assert _continued_alone(loop, solution, 0, t_eval, TOLERANCE, TOLERANCE, STOP) is None
    assert solution.stopped_at[0] == pytest.approx(alone.stopped_at, abs=1e-4)
    assert np.isnan(solution.states[:, 0, t_eval > handed_at]).all()


def test_a_winding_past_the_zero_of_k_t_without_a_hold_is_refused_alone_and_in_a_batch():
    """k_t = 0 at 400 K (alpha_kt = -1 / (400 K - T_ref)) and no hold: the thrust point heats the
    winding through it, where the motor's torque would turn around. The reference refuses the run,
    naming where, alone and in a batch (as the gimbal motor FMU refuses the step); held below
    400 K, the same run goes on to the end of its burn."""
    scenario, _ = sizing_run("thrust-point", 10.0)
    no_hold = replace(scenario, drive=replace(scenario.drive, alpha_kt=-1.0 / (400.0 - scenario.drive.T_ref)))
    held = replace(no_hold, drive=replace(no_hold.drive, T_constants_max=390.0))
    refused = r"the winding reaches 4\d\d(\.\d+)? K at t = \d+(\.\d+)? s, where k_t\(T\) = k_t .* is not > 0"
    with pytest.raises(ReferenceIntegrationError, match=refused):
        simulate_reference(no_hold, rtol=TOLERANCE, atol=TOLERANCE)
    refused_run, held_run = simulate_batch([no_hold, held], rtol=TOLERANCE, atol=TOLERANCE)
    assert isinstance(refused_run, ReferenceIntegrationError) and re.search(refused, str(refused_run))
    assert held_run.t[-1] == held.T_b and np.nanmax(held_run["T_winding"]) > 400.0
