"""DC motor with gearbox driving the gimbal (paper Eq 3-5).

Eq 3:  tau_em = k2 (V - k1 omega_em) - J_em omega_em_dot - c_f omega_em
Eq 4:  k1 = V_max / omega_max,  k2 = tau_stall / V_max
Eq 5:  M_ox = N_g tau_em,  omega_em = N_g beta_dot

The rotor-inertia term of Eq 3 needs beta_ddot, which a speed-in/torque-out motor model does not
have; it is carried by the spacecraft as the reflected inertia J_drive = J_em N_g^2 on the beta
axis (``reflected_inertia``), exactly as the paper's B_M does. The functions here therefore give
the drive torque without the inertia term. Sign: positive voltage drives beta positive.

The armature current is tau_m / k_t with k_t = tau_stall / I_stall; ``with_stall_current`` gives
a motor without a stall current the one of its motor line (k_t = k1, see there), so that the
current is defined for every motor.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

from cosim.physics.params import MotorParams


class DriveOutputs(NamedTuple):
    """Motor and gearbox quantities for one operating point (SI)."""

    V: float          # [V] applied terminal voltage, within +-V_max
    omega_em: float   # [rad/s] motor speed N_g beta_dot (Eq 5)
    tau_m: float      # [N.m] electromagnetic torque k2 (V - k1 omega_em)
    tau_em: float     # [N.m] motor torque into the gearbox, tau_m - c_f omega_em (Eq 3 less J_em term)
    current: float    # [A] armature current tau_m / k_t (nan without a stall current)
    M_ox: float       # [N.m] torque on the gimbal axis, N_g tau_em (Eq 5)


def applied_voltage(V_command: float, V_max: float) -> float:
    """Terminal voltage [V]: the command limited to +-V_max."""
    return min(V_max, max(-V_max, V_command))


def electromagnetic_torque(V: float, omega_em: float, motor: MotorParams) -> float:
    """Eq 3-4 without friction and inertia: k2 (V - k1 omega_em) [N.m] at V [V], omega_em [rad/s]."""
    return motor.k2 * (V - motor.k1 * omega_em)


def motor_torque(V: float, omega_em: float, motor: MotorParams) -> float:
    """Steady-state motor torque into the gearbox [N.m] (Eq 3 less the J_em term, Fig 4's line):
    k2 (V - k1 omega_em) - c_f omega_em at terminal voltage V [V] (not limited here) and motor
    speed omega_em [rad/s]."""
    return electromagnetic_torque(V, omega_em, motor) - (motor.c_f or 0.0) * omega_em


def drive(V_command: float, beta_dot: float, motor: MotorParams, N_g: float) -> DriveOutputs:
    """Motor and gearbox response to a voltage command [V] at gimbal rate beta_dot [rad/s]."""
    V = applied_voltage(V_command, motor.V_max)
    omega_em = N_g * beta_dot
    tau_m = electromagnetic_torque(V, omega_em, motor)
    tau_em = motor_torque(V, omega_em, motor)
    current = tau_m / motor.k_t if motor.k_t else float("nan")
    return DriveOutputs(V, omega_em, tau_m, tau_em, current, N_g * tau_em)


def with_stall_current(motor: MotorParams) -> MotorParams:
    """``motor`` with a stall current [A]: its own, or tau_stall / k1 without one.

    A DC motor's torque constant [N.m/A] and back-EMF constant [V.s/rad] are the same number in SI
    (the electrical power k_e omega i is the mechanical power k_t i omega), so the motor line's
    k1 = V_max / omega_max is its torque constant; it holds at a gearmotor's output as well (both
    scale with the gear ratio). The datasheet torque constant may differ by a few per cent.
    """
    return motor if motor.I_stall is not None else replace(motor, I_stall=motor.tau_stall / motor.k1)


def reflected_inertia(motor: MotorParams, N_g: float) -> float:
    """Rotor inertia seen on the gimbal axis, J_em N_g^2 [kg.m2] (0 when unknown)."""
    return (motor.J_rotor or 0.0) * N_g ** 2


def armature_resistance(motor: MotorParams) -> float | None:
    """Terminal resistance V_max / I_stall [Ohm] (stall: no back EMF), None without a stall current."""
    return None if motor.I_stall is None else motor.V_max / motor.I_stall


def copper_loss(current, motor: MotorParams, resistance: float | None = None):
    """Armature copper loss R I^2 [W] at current [A] (float or array).

    R is ``resistance`` [Ohm] when given (e.g. a datasheet terminal resistance), else
    ``armature_resistance(motor)``; None when neither is known.
    """
    resistance = armature_resistance(motor) if resistance is None else resistance
    return None if resistance is None else resistance * current ** 2
