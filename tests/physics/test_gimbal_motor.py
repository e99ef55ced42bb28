"""The DC motor of Eq 3-5 (cosim.physics.gimbal_motor): the current of a motor without a stall current."""

import pytest

from cosim.catalog.load import load_motor
from cosim.physics.gimbal_motor import drive, with_stall_current


def test_a_motor_without_stall_current_draws_the_current_of_its_motor_line():
    """k_t = k1: at stall (omega = 0) the current is I_stall = tau_stall / k1; at no load it is 0."""
    entry = load_motor("MAXON")
    motor = with_stall_current(entry)
    assert entry.I_stall is None and motor.k_t == pytest.approx(entry.k1, rel=1e-15)
    assert drive(entry.V_max, 0.0, motor, 1.0).current == pytest.approx(entry.tau_stall / entry.k1, rel=1e-15)
    assert drive(entry.V_max, entry.omega_max, motor, 1.0).current == pytest.approx(0.0, abs=1e-12)
    paper = load_motor("FAULHABER_3890_CR")
    assert with_stall_current(paper) is paper
