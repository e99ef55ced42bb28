"""The paper's closed-form Eq 10 is the linearization of the nonlinear model plus motor."""

from dataclasses import replace

import numpy as np
import pytest

from cosim.catalog.load import load_motor
from cosim.catalog.scenarios import paper_scenario
from cosim.physics.linear import max_relative_difference, nonlinear_rates, numerical_linear_model, paper_linear_model
from cosim.physics.params import SpacecraftParams

MOTOR = load_motor("FAULHABER_3890_CR")


def random_valid_parameters(rng):
    """A physically valid spacecraft (triangle inequality holds) and motor, gear and spin."""
    I_s2, I_n2 = rng.uniform(2, 50), rng.uniform(0.1, 5)
    sc = SpacecraftParams(m_s=rng.uniform(50, 1000), m_n=rng.uniform(2, 50), I_s2=I_s2,
                          I_s1=rng.uniform(0.2, 2.0) * I_s2, I_n2=I_n2, I_n1=rng.uniform(0.2, 2.0) * I_n2,
                          z_s=rng.uniform(0.2, 2), z_n=rng.uniform(0.05, 0.5), F_T=rng.uniform(50, 3000))
    sc.validate(strict=True)
    motor = replace(MOTOR, V_max=rng.uniform(6, 48), tau_stall=rng.uniform(0.2, 10),
                    omega_max=rng.uniform(100, 1000), J_rotor=rng.uniform(1e-6, 1e-3),
                    c_f=rng.uniform(0, 1e-3))
    return sc, motor, rng.uniform(2, 100), rng.uniform(0.5, 20) * rng.choice([-1, 1])


def test_paper_case_A_and_B_agree_entrywise():
    s = paper_scenario()
    paper = paper_linear_model(s.spacecraft, s.motor, s.N_g, 6.0)
    numeric = numerical_linear_model(s.spacecraft, s.motor, s.N_g, 6.0)
    assert max_relative_difference(paper.A, numeric.A) < 1e-6
    assert max_relative_difference(paper.B, numeric.B) < 1e-6


@pytest.mark.parametrize("seed", range(20))
def test_random_parameters_A_and_B_agree_entrywise(seed):
    sc, motor, N_g, spin = random_valid_parameters(np.random.default_rng(seed))
    paper = paper_linear_model(sc, motor, N_g, spin)
    numeric = numerical_linear_model(sc, motor, N_g, spin)
    assert max_relative_difference(paper.A, numeric.A) < 1e-6
    assert max_relative_difference(paper.B, numeric.B) < 1e-6


def test_a_wrong_entry_would_be_caught():
    s = paper_scenario()
    paper = paper_linear_model(s.spacecraft, s.motor, s.N_g, 6.0)
    numeric = numerical_linear_model(s.spacecraft, s.motor, s.N_g, 6.0)
    tampered = paper.A.copy()
    tampered[3, 5] *= 1 + 1e-5
    assert max_relative_difference(tampered, numeric.A) > 1e-6


@pytest.mark.parametrize("seed", range(5))
def test_D_agrees_for_a_pure_couple(seed):
    sc, motor, N_g, spin = random_valid_parameters(np.random.default_rng(100 + seed))
    paper = paper_linear_model(sc, motor, N_g, spin)
    numeric = numerical_linear_model(sc, motor, N_g, spin)
    assert np.allclose(numeric.D_x, paper.D_x, rtol=1e-6, atol=1e-12)
    assert np.allclose(numeric.D_y, paper.D_y, rtol=1e-6, atol=1e-12)


def test_D_misses_the_spin_induced_imbalance_of_a_real_cm_offset():
    """A body C.M. offset y_s makes the spin axis non-principal (product of inertia M y_s L):
    on top of Eq 9's thrust torque it adds a body torque M spin^2 L y_s and a gimbal-axis torque
    M spin^2 z_n y_s, with L = z_s + z_n. Eq 9 and D leave both out."""
    s = paper_scenario()
    sc, spin, y_s = replace(s.spacecraft, tau_couple_B=(0.0, 0.0, 0.0)), 6.0, 1e-6
    paper = paper_linear_model(sc, s.motor, s.N_g, spin)
    offset = replace(sc, y_s=y_s)
    response = nonlinear_rates(np.zeros(6), 0.0, offset, s.motor, s.N_g, spin)
    tau_dx = sc.F_T * sc.M * y_s / sc.m_n                       # Eq 9
    assert not np.allclose(response, paper.D_x * tau_dx, rtol=0.1)
    L = sc.z_s + sc.z_n
    gimbal_torque_column = paper.B[:, 0] / (s.motor.k2 * s.N_g)
    expected = (paper.D_x * (tau_dx + sc.M * spin ** 2 * L * y_s)
                + gimbal_torque_column * sc.M * spin ** 2 * sc.z_n * y_s)
    assert np.allclose(response, expected, rtol=1e-5, atol=1e-15)
    # at the paper's numbers the imbalance is 87 % of the thrust torque: 12.64 N.m becomes 23.6 N.m
    assert sc.M * spin ** 2 * L * sc.m_n / (sc.F_T * sc.M) == pytest.approx(0.866, abs=1e-3)


def test_D_misses_the_imbalance_of_an_x_offset_too():
    s = paper_scenario()
    sc, spin, x_s = replace(s.spacecraft, tau_couple_B=(0.0, 0.0, 0.0)), 6.0, 1e-6
    paper = paper_linear_model(sc, s.motor, s.N_g, spin)
    response = nonlinear_rates(np.zeros(6), 0.0, replace(sc, x_s=x_s), s.motor, s.N_g, spin)
    tau_dy = -sc.F_T * sc.M * x_s / sc.m_n
    L = sc.z_s + sc.z_n
    expected = paper.D_y * (tau_dy - sc.M * spin ** 2 * L * x_s)
    assert np.allclose(response, expected, rtol=1e-5, atol=1e-15)
