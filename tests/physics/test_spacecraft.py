"""Conservation laws and a closed-form case of the nonlinear two-body dynamics."""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cosim.physics import spacecraft
from cosim.physics.integrators import integrate_controlled
from cosim.physics.params import InitialState, SpacecraftParams
from tests.physics.support import angular_momentum_N, kinetic_energy

#: asymmetric geometry with every offset switched on, thrust off, drive inertia on
FREE = SpacecraftParams(F_T=0.0, x_s=0.03, y_s=-0.05, rho_nT=(0.02, 0.01, 0.0), J_drive=0.0164)


def internal_torques(t):
    """Gimbal torque and wheel torques on the body [N.m], smooth in t."""
    return 3.0 * math.sin(2.1 * t), 0.2 * math.cos(1.3 * t), -0.15 * math.sin(0.7 * t + 0.4)


def free_motion(p, t_end=10.0):
    """Integrate with internal torques only; the last state is the work done by them [J]."""
    def rhs(t, x):
        M_ox, tau_rx, tau_ry = internal_torques(t)
        dx = spacecraft.spacecraft_rhs(t, x[:-1], M_ox, tau_rx, tau_ry, p)
        power = M_ox * x[8] + tau_rx * x[4] + tau_ry * x[5]
        return np.append(dx, power)

    init = InitialState(phi=0.1, theta=-0.2, psi=0.3, omega_BN_B=(0.4, -0.3, 6.0), beta=0.2,
                        beta_dot=-0.5, h_rw=(0.5, -1.0))
    x0 = np.append(spacecraft.initial_state(init), 0.0)
    sol = solve_ivp(rhs, (0, t_end), x0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    assert sol.success, sol.message
    return sol


def test_total_angular_momentum_conserved_with_internal_torques():
    sol = free_motion(FREE)
    H0 = angular_momentum_N(sol.y[:-1, 0], FREE)
    drift = max(np.linalg.norm(angular_momentum_N(x[:-1], FREE) - H0) for x in sol.y.T)
    assert drift / np.linalg.norm(H0) < 1e-9


def test_kinetic_energy_changes_by_the_work_of_internal_torques():
    sol = free_motion(FREE)
    T0 = kinetic_energy(sol.y[:-1, 0], FREE)
    errors = [kinetic_energy(x[:-1], FREE) - T0 - x[-1] for x in sol.y.T]
    assert max(abs(e) for e in errors) / T0 < 1e-9
    # the work is not trivially zero: the check could fail
    assert max(abs(x[-1]) for x in sol.y.T) > 1e-3 * T0


def test_thrust_torque_breaks_momentum_conservation():
    """Sanity check of the test above: with thrust on, momentum about the C.M. is not conserved."""
    p = replace(FREE, F_T=316.0)
    sol = free_motion(p, t_end=2.0)
    H0 = angular_momentum_N(sol.y[:-1, 0], p)
    assert np.linalg.norm(angular_momentum_N(sol.y[:-1, -1], p) - H0) / np.linalg.norm(H0) > 1e-3


def test_torque_free_axisymmetric_nutation_rate():
    """With the gimbal locked (huge drive inertia) the two bodies spin as one axisymmetric rigid
    body: the transverse rate rotates in the body frame at lambda = (I_1 - I_2) spin / I_2 (Eq 10)."""
    p = SpacecraftParams(F_T=0.0, J_drive=1e12)
    spin = 6.0
    I_1 = p.I_s1 + p.I_n1
    I_2 = p.I_s2 + p.I_n2 + p.M * (p.z_s + p.z_n) ** 2
    lam = (I_1 - I_2) * spin / I_2
    x0 = spacecraft.initial_state(InitialState(omega_BN_B=(0.01, 0.0, spin)))
    t = np.linspace(0, 5, 501)
    sol = solve_ivp(lambda t, x: spacecraft.spacecraft_rhs(t, x, 0.0, 0.0, 0.0, p), (0, 5), x0,
                    method="DOP853", t_eval=t, rtol=1e-12, atol=1e-14)
    transverse = sol.y[4] + 1j * sol.y[5]
    assert np.abs(transverse) == pytest.approx(0.01, rel=1e-9)
    phase = np.unwrap(np.angle(transverse))
    assert np.polyfit(t, phase, 1)[0] == pytest.approx(lam, rel=1e-8)


def test_eq9_disturbance_matches_thrust_torque_about_system_cm():
    p = SpacecraftParams(x_s=0.01, y_s=0.04)
    g = spacecraft.geometry(0.0, p)
    torque = np.cross(p.M / p.m_n * np.array(g.r), g.F)
    assert spacecraft.offset_disturbance(p) == pytest.approx((torque[0], torque[1]), rel=1e-12)


def test_thrust_deviation_is_papers_formula():
    rng = np.random.default_rng(3)
    from cosim.physics.frames import dcm_from_quaternion, quaternion_from_euler321
    for phi, theta, psi, beta in rng.uniform(-0.5, 0.5, size=(20, 4)):
        dcm = dcm_from_quaternion(quaternion_from_euler321(phi, theta, psi))
        expected = math.acos(math.cos(theta) * math.cos(phi + beta))
        assert spacecraft.thrust_deviation(dcm, beta, SpacecraftParams()) == pytest.approx(expected, rel=1e-10)


def test_published_body_inertia_warns_and_strict_mode_rejects():
    from cosim.physics.params import InertiaTriangleWarning, ParameterError
    with pytest.warns(InertiaTriangleWarning, match="triangle"):
        SpacecraftParams().validate()
    with pytest.raises(ParameterError, match="triangle"):
        SpacecraftParams().validate(strict=True)
    SpacecraftParams(I_s1=20.0).validate(strict=True)


@pytest.mark.parametrize("field, value", [("m_n", 0.0), ("I_s2", -1.0), ("z_n", float("nan"))])
def test_invalid_spacecraft_parameter_is_named(field, value):
    from cosim.physics.params import ParameterError
    with pytest.raises(ParameterError, match=field):
        replace(SpacecraftParams(I_s1=20.0), **{field: value}).validate()


def test_thrust_direction_defaults_to_nozzle_z_and_tilts_with_the_nozzle():
    import math
    from dataclasses import replace

    from cosim.physics.params import ParameterError, SpacecraftParams
    from cosim.physics.spacecraft import geometry
    p = SpacecraftParams()
    assert geometry(0.3, p).thrust_axis == (0.0, -math.sin(0.3), math.cos(0.3))
    eps = math.radians(2.5)
    tilted = replace(p, thrust_dir_xy=(0.0, -math.sin(eps)))
    # a tilt about nozzle x adds to the gimbal angle: the thrust of beta = 0.3 + eps, untilted
    assert geometry(0.3 + eps, p).thrust_axis == pytest.approx(geometry(0.3, tilted).thrust_axis)
    with pytest.raises(ParameterError, match="thrust_dir_xy"):
        replace(p, thrust_dir_xy=(0.8, 0.7)).validate()


def test_tilted_thrust_line_without_rotation_against_the_closed_form():
    """Thrust tilted in the nozzle frame, its torques on the body and the hinge cancelled by a couple
    and the drive, so nothing rotates: integrated over 2 s (the FMU's integrator, sideways states
    outside the error test), delta_FT stays the tilt asin(|xy|) and the Delta-v is a_max t along
    the tilted direction, in all three components."""
    tilt = (0.03, -0.02)                                  # nozzle x, y of the thrust's unit vector
    p = replace(SpacecraftParams(), thrust_dir_xy=tilt)
    g = spacecraft.geometry(0.0, p)
    tau_dx, tau_dy = spacecraft.offset_disturbance(p)
    p = replace(p, tau_couple_B=(-tau_dx, -tau_dy, 0.0))
    M_ox = -(p.M / p.m_n * (g.c[1] * g.F[2] - g.c[2] * g.F[1]))   # the thrust's hinge torque, rho_T = 0
    x0 = np.concatenate([spacecraft.initial_state(InitialState(omega_BN_B=(0.0, 0.0, 0.0))), np.zeros(2)])
    record = integrate_controlled(spacecraft.spacecraft_rhs, 0.0, x0, 2.0, 1e-3, 1e-10, 1e-10, 0.1,
                                  M_ox, 0.0, 0.0, p, controlled=spacecraft.N_STATES)
    direction = np.array([tilt[0], tilt[1], math.sqrt(1.0 - tilt[0] ** 2 - tilt[1] ** 2)])
    np.testing.assert_allclose(record.x[4:9], 0.0, atol=1e-12)             # no rotation, no gimbal motion
    np.testing.assert_allclose(record.x[[12, 13, 11]], p.a_max * 2.0 * direction, rtol=1e-9)
    assert spacecraft.outputs(record.x, p).delta_FT == pytest.approx(math.asin(math.hypot(*tilt)), rel=1e-9)
    assert spacecraft.spacecraft_rhs(0.0, x0[:12], M_ox, 0.0, 0.0, p).size == spacecraft.N_STATES


def test_tilt_changes_nothing_but_the_thrust_direction_when_untilted():
    """Without a tilt the thrust deviation is the paper's acos(cos theta cos(phi + beta))."""
    p = SpacecraftParams()
    x = spacecraft.initial_state(InitialState(phi=0.03, theta=-0.02, psi=0.4, omega_BN_B=(0.0, 0.0, 0.0),
                                              beta=0.01, beta_dot=0.0))
    assert spacecraft.outputs(x, p).delta_FT == pytest.approx(np.arccos(np.cos(-0.02) * np.cos(0.04)), rel=1e-9)
