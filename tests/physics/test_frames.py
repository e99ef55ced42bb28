import math

import numpy as np
import pytest

from cosim.physics.frames import dcm_from_quaternion, euler321_from_dcm, euler321_rates, quaternion_from_euler321, rot_x


def test_quaternion_euler_round_trip():
    rng = np.random.default_rng(1)
    for phi, theta, psi in rng.uniform([-3, -1.4, -3], [3, 1.4, 3], size=(50, 3)):
        assert euler321_from_dcm(dcm_from_quaternion(quaternion_from_euler321(phi, theta, psi))) == \
            pytest.approx((phi, theta, psi), abs=1e-12)


def test_dcm_is_z_y_x_product():
    phi, theta, psi = 0.3, -0.2, 1.1
    rz = np.array([[math.cos(psi), -math.sin(psi), 0], [math.sin(psi), math.cos(psi), 0], [0, 0, 1]])
    ry = np.array([[math.cos(theta), 0, math.sin(theta)], [0, 1, 0], [-math.sin(theta), 0, math.cos(theta)]])
    expected = rz @ ry @ rot_x(phi)
    assert np.allclose(dcm_from_quaternion(quaternion_from_euler321(phi, theta, psi)), expected, atol=1e-14)


def test_euler_rates_match_finite_difference_of_attitude():
    """Eq 6 against the derivative of the Euler angles of a rotating attitude."""
    phi, theta, psi, dt = 0.2, 0.4, -0.5, 1e-6
    omega = np.array([0.3, -0.7, 6.0])
    dcm = dcm_from_quaternion(quaternion_from_euler321(phi, theta, psi))
    # rotate the body by omega dt (body frame): dcm(t+dt) = dcm (I + skew(omega) dt) to first order
    angle = np.linalg.norm(omega) * dt
    axis = omega / np.linalg.norm(omega)
    q_step = np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])
    later = dcm @ dcm_from_quaternion(q_step)
    earlier = dcm @ dcm_from_quaternion(q_step * [1, -1, -1, -1])
    rates = (np.array(euler321_from_dcm(later)) - np.array(euler321_from_dcm(earlier))) / (2 * dt)
    assert rates == pytest.approx(euler321_rates(phi, theta, omega), rel=1e-7)
