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

``drive`` puts the drive in the loop (``DriveParams``): the current limit, the gear efficiency
and the motor constants at the winding temperature; with ``DriveParams()`` it is Eq 3-5 bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

from cosim.physics.elementwise import absolute, clip, where
from cosim.physics.params import DriveParams, MotorParams, ParameterError
from cosim.physics.thermal import resistance_at

#: The paper's drive: no current limit, a lossless gear, constant motor constants.
_PAPER_DRIVE = DriveParams()


class DriveOutputs(NamedTuple):
    """Motor, drive and gearbox quantities for one operating point (SI); arrays for a batch of runs."""

    V: float          # [V] terminal voltage: the command within +-V_max, lower at the drive's current limit
    omega_em: float   # [rad/s] motor speed N_g beta_dot (Eq 5)
    tau_m: float      # [N.m] electromagnetic torque k2(T) (V - k1(T) omega_em) = k_t(T) I
    tau_em: float     # [N.m] motor torque into the gearbox, tau_m - c_f omega_em (Eq 3 less J_em term)
    current: float    # [A] armature current, current_demand within +-current_limit (nan without k_t)
    M_ox: float       # [N.m] torque on the gimbal axis, N_g tau_em through the gear efficiency (Eq 5)
    current_demand: float  # [A] the motor line's current k2(T) (V - k1(T) omega_em) / k_t(T), before the limit
    loss: float       # [W] copper loss R(T) I^2 (R_ref, else V_max / I_stall; nan without either)


def applied_voltage(V_command, V_max):
    """Terminal voltage [V]: the command limited to +-V_max; array-generic."""
    return clip(V_command, -V_max, V_max)


def electromagnetic_torque(V, omega_em, motor: MotorParams):
    """Eq 3-4 without friction and inertia: k2 (V - k1 omega_em) [N.m] at V [V], omega_em [rad/s]."""
    return motor.k2 * (V - motor.k1 * omega_em)


def motor_torque(V, omega_em, motor: MotorParams):
    """Steady-state motor torque into the gearbox [N.m] (Eq 3 less the J_em term, Fig 4's line):
    k2 (V - k1 omega_em) - c_f omega_em at terminal voltage V [V] (not limited here) and motor
    speed omega_em [rad/s]."""
    return electromagnetic_torque(V, omega_em, motor) - viscous_friction(motor) * omega_em


def viscous_friction(motor: MotorParams) -> float:
    """Viscous friction coefficient c_f [N.m.s/rad], 0 when unknown."""
    return motor.physical("c_f")


def torque_constant_factor(T, drive_params: DriveParams):
    """k_t(T) / k_t(T_ref) = 1 + alpha_kt (T - T_ref) at winding temperature T [K]; array-generic."""
    return 1.0 + drive_params.alpha_kt * (T - drive_params.T_ref)


#: Motor speed, as a fraction of the no-load speed omega_max, over which the gear efficiency passes
#: from back-driven to forward (zero power); see ``gear_factor``.
EFFICIENCY_SWITCH_SPEED = 1e-4


def gear_factor(tau_em, omega_em, motor: MotorParams, drive_params: DriveParams):
    """M_ox / (N_g tau_em) [-]: eta_f while the motor drives the load (speed in the direction of its
    torque above the switch band), 1 / eta_b while the load back-drives it, and linear in the speed
    across the band +-EFFICIENCY_SWITCH_SPEED omega_max, so that the gimbal torque is continuous
    where the power through the gear changes sign (a jump there chatters in any step control);
    exactly 1 for a lossless gear; array-generic."""
    forward, back = drive_params.efficiency_forward, 1.0 / drive_params.efficiency_back
    if type(forward) is float and type(back) is float and forward == back == 1.0:
        return 1.0                                              # lossless (the paper's), no switch to evaluate
    band = EFFICIENCY_SWITCH_SPEED * motor.omega_max
    speed = where(tau_em >= 0.0, omega_em, -omega_em)            # [rad/s] in the direction of the torque
    blend = 0.5 * (forward + back) + 0.5 * (forward - back) * speed / band
    return where(speed >= band, forward, where(speed <= -band, back, blend))


def motor_constants(motor: MotorParams, drive_params: DriveParams, T_winding=None):
    """(k1 [V.s/rad], k2 [N.m/V], k_t [N.m/A] or None, R [Ohm] or None) at winding temperature
    T_winding [K]: the motor line's at T_ref, scaled by k_t(T) / k_t and R(T) / R_ref when the drive
    has R_ref and T_winding is given (``drive``), T held at T_constants_max (``DriveParams.constants_temperature``);
    array-generic."""
    d = drive_params
    k1, k2, k_t = motor.k1, motor.k2, motor.k_t
    resistance = armature_resistance(motor) if d.R_ref is None else d.R_ref
    if d.R_ref is not None and T_winding is not None:
        T = d.constants_temperature(T_winding)
        kt_factor = torque_constant_factor(T, d)
        resistance = resistance_at(T, d.R_ref, d.alpha_R, d.T_ref)
        k1, k2 = k1 * kt_factor, k2 * kt_factor / (resistance / d.R_ref)
        k_t = None if k_t is None else k_t * kt_factor
    return k1, k2, k_t, resistance


def drive(V_command, beta_dot, motor: MotorParams, N_g, drive_params: DriveParams | None = None,
          T_winding=None) -> DriveOutputs:
    """Motor, drive and gearbox response to a voltage command [V] at gimbal rate beta_dot [rad/s],
    with the drive of ``drive_params`` (None: the paper's, everything off) at winding temperature
    T_winding [K] (None: T_ref); array-generic (docs/physics.md "Drive in the loop").

    Motor line at T (with R_ref and T_winding, else the paper's k1, k2): k1(T) = k1 k_t(T) / k_t,
    k2(T) = k2 (k_t(T) / k_t) / (R(T) / R_ref). The current the line asks, k2(T) (V - k1(T) omega_em)
    / k_t(T), saturates at +-current_limit: the drive applies the voltage of the limit current,
    I_lim k_t(T) / k2(T) + k1(T) omega_em, within +-V_max (beyond the no-load speed the supply cannot
    hold the limit), and the line at that voltage gives tau_m and I = tau_m / k_t(T). Gear:
    M_ox = eta_f N_g tau_em while the motor drives the load (tau_em omega_em > 0), N_g tau_em / eta_b
    while the load back-drives it, continuous across zero speed (``gear_factor``).
    """
    V = applied_voltage(V_command, motor.V_max)
    omega_em = N_g * beta_dot
    d = drive_params or _PAPER_DRIVE
    k1, k2, k_t, resistance = motor_constants(motor, d, T_winding)
    tau_m = k2 * (V - k1 * omega_em)
    current_demand = tau_m * math.nan if k_t is None else tau_m / k_t
    current = current_demand
    if d.current_limit is not None:
        if k_t is None:
            raise ParameterError(f"motor {motor.name!r}: the drive's current limit needs a stall current "
                                 "(torque constant); give I_stall or use with_stall_current")
        at_limit = clip(current_demand, -d.current_limit, d.current_limit) * k_t / k2 + k1 * omega_em
        V = where(absolute(current_demand) > d.current_limit, clip(at_limit, -motor.V_max, motor.V_max), V)
        tau_m = k2 * (V - k1 * omega_em)
        current = tau_m / k_t
    tau_em = tau_m - viscous_friction(motor) * omega_em
    M_ox = N_g * tau_em * gear_factor(tau_em, omega_em, motor, d)
    loss = current * math.nan if resistance is None else copper_loss(current, motor, resistance)
    return DriveOutputs(V, omega_em, tau_m, tau_em, current, M_ox, current_demand, loss)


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
    return motor.physical("J_rotor") * N_g ** 2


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
