"""Issue 18, item 4: the default run keeps its accuracy and cost with a foreign vendor motor.

With the C vendor motor (an L-R armature, L/R = 0.44 ms, declarations exact) and its
zero-inductance variant (torque fed through from the voltage, that dependency undeclared;
tests/master/vendor_variants.py), the default ``simulate`` (adaptive) over the 50 s burn must

- be within 0.5 % of the reference on every Table 2/3 figure,
- take at most twice the steps of the default run with our own motor,
- accept no step with an error estimate above 1.

Reference: the issue's is Gauss-Seidel at 0.1 ms, about 5 min a motor, too slow for CI (under
20 min in all). These tests use the monolithic reference with the vendor motor's own equations
instead (cosim/reference/armature.py, L_a = 0 included; LSODA at rtol = atol = 1e-10, about 10 s a
motor over the 50 s burn, sampled every 1 ms): the coupled solution itself, which Gauss-Seidel at
0.1 ms approximates to first order in its step (Gauss-Seidel at 1 ms is too coarse: 1e-2 off on
beta_ddot_m with our own motor). The whole burn is needed: Table 2 has end-of-burn figures.
benchmarks/bench_vendor_motors.py measures against Gauss-Seidel at 0.1 ms itself.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from cosim.catalog.scenarios import paper_scenario
from cosim.master import read_system, simulate
from cosim.paper.cosimulation import trajectory
from cosim.reference.armature import ArmatureMotor
from cosim.reference.monolithic import simulate_reference
from cosim.tools.systems import vendor_motor_system
from tests.master.vendor_variants import ZERO_INDUCTANCE_FMU, zero_inductance_system

BURN = 50.0                 # [s] the paper burn
FIGURE_TOLERANCE = 0.005    # relative, on every Table 2/3 figure
STEP_RATIO = 2.0            # at most this many times the steps with our own motor
MOTORS = ("vendor_motor.fmu", ZERO_INDUCTANCE_FMU)


@pytest.fixture(scope="module")
def paper(paper_build):
    return read_system(paper_build / "tvc_paper.ssp", extract_dir=paper_build / "foreign_motor")


@pytest.fixture(scope="module")
def own_steps(paper) -> int:
    return len(simulate(paper, stop_time=BURN).step_sizes)


@pytest.fixture(scope="module")
def runs(paper, paper_build):
    """Per vendor FMU: (its system, the default run over the burn); computed once, on first use."""
    made = {}

    def run(fmu: str):
        if fmu not in made:
            wire = zero_inductance_system if fmu == ZERO_INDUCTANCE_FMU else vendor_motor_system
            system = wire(paper, paper_build / fmu)
            made[fmu] = system, simulate(system, stop_time=BURN)
        return made[fmu]
    return run


@pytest.mark.parametrize("fmu", MOTORS)
def test_every_table_figure_within_half_a_percent_of_the_reference(runs, paper_build, fmu):
    system, result = runs(fmu)
    cosim = trajectory(result, system.signals)
    motor = ArmatureMotor.from_fmu(paper_build / fmu)
    reference = simulate_reference(replace(paper_scenario(), T_b=BURN), armature=motor,
                                   t_eval=np.arange(round(BURN / 1e-3) + 1) * 1e-3)
    errors = {}
    for table in ("table2", "table3"):
        ours, theirs = getattr(cosim, table)(), getattr(reference, table)()
        errors.update({key: abs(ours[key] - value) / abs(value) for key, value in theirs.items()})
    worst = max(errors, key=errors.get)
    assert errors[worst] <= FIGURE_TOLERANCE, f"{fmu}: {worst} off by {errors[worst]:.2e} ({errors})"


@pytest.mark.parametrize("fmu", MOTORS)
def test_at_most_twice_the_steps_of_our_own_motor(runs, own_steps, fmu):
    _, result = runs(fmu)
    steps, rejected = len(result.step_sizes), int(result.rejections.sum())
    assert steps <= STEP_RATIO * own_steps, f"{fmu}: {steps} steps ({rejected} rejected) against {own_steps} with ours"


@pytest.mark.parametrize("fmu", MOTORS)
def test_no_step_accepted_above_tolerance(runs, fmu):
    _, result = runs(fmu)
    assert not [w for w in result.warnings if "accepted with an error estimate above 1" in w], result.warnings


@pytest.mark.parametrize("fmu", MOTORS)
def test_the_probe_finds_the_undeclared_feedthrough_and_only_that(runs, fmu):
    """Issue 18, items 1 and 6: the zero-inductance motor's torque follows u_cmd directly, which
    its description leaves out; the inductive one declares exactly what it does."""
    _, result = runs(fmu)
    measured = [w for w in result.warnings if "(measured before the first step)" in w]
    if fmu == ZERO_INDUCTANCE_FMU:
        assert ("component 'gimbal_motor': output 'T_out' depends directly on input 'u_cmd' (measured before the "
                "first step), which its modelDescription does not declare; the master orders and propagates by "
                "the measured dependency") in measured
    else:
        assert measured == []


def test_the_iterative_algorithm_converges_to_the_coupled_solution_with_the_undeclared_feedthrough(paper, paper_build):
    """Issue 18, item 5: with the zero-inductance motor (torque fed through from the voltage,
    undeclared), the iterative algorithm at 1 ms is as close to its own run at 0.1 ms as second
    order promises; Gauss-Seidel at 1 ms is not (measured over 2 s: 3.6e-5 against 5.5e-3)."""
    system = zero_inductance_system(paper, paper_build / ZERO_INDUCTANCE_FMU)
    stop, names = 0.5, ("spacecraft.beta", "spacecraft.beta_dot", "spacecraft.phi")
    fine = simulate(system, "iterative", stop_time=stop, step_size=1e-4)

    def error(result) -> float:
        return max(np.max(np.abs(result[n] - fine[n][::10])) / np.max(np.abs(fine[n])) for n in names)
    iterative = error(simulate(system, "iterative", stop_time=stop, step_size=1e-3))
    gauss_seidel = error(simulate(system, "gauss-seidel", stop_time=stop, step_size=1e-3))
    assert iterative < 1e-4 and iterative < gauss_seidel / 20
