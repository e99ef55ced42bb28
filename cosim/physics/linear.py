"""Linear model about the spin equilibrium: the paper's closed form (Eq 10) and a numerical one.

X = [phi, theta, omega_x, omega_y, beta, beta_dot], u = V [V]:  X_dot = A X + B u + D.
The equilibrium is phi = theta = 0, omega = [0, 0, spin], beta = beta_dot = 0, h = 0, with the
thrust on and no C.M. offset. The numerical linearization differentiates the nonlinear
``spacecraft.accelerations`` plus the motor (``gimbal_motor.motor_torque``, without the voltage limit)
by central differences.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np

from cosim.physics.frames import euler321_rates
from cosim.physics.gimbal_motor import motor_torque, reflected_inertia, viscous_friction
from cosim.physics.params import MotorParams, SpacecraftParams
from cosim.physics.spacecraft import accelerations


class LinearModel(NamedTuple):
    """A (6x6) [1/s], B (6x1) [per V], D_x, D_y (6,) state rates per N.m of body couple."""

    A: np.ndarray
    B: np.ndarray
    D_x: np.ndarray
    D_y: np.ndarray


def paper_linear_model(sc: SpacecraftParams, motor: MotorParams, N_g: float,
                       spin: float) -> LinearModel:
    """Eq 10 in the paper's closed form, with M the reduced mass and J_drive = J_em N_g^2."""
    M, z_s, z_n, m_n, F_T = sc.M, sc.z_s, sc.z_n, sc.m_n, sc.F_T
    I_1 = sc.I_n1 + sc.I_s1
    I_2 = sc.I_n2 + sc.I_s2 + M * (z_n + z_s) ** 2
    lam = (I_1 - I_2) * spin / I_2
    I_r = (sc.I_n2 + M * (z_n + z_s) * z_n) / I_2
    I_nz = (sc.I_n1 - sc.I_n2 - M * (z_n + z_s) * z_n) / I_2
    I_beta = (F_T * M * z_s / m_n + I_nz * I_2 * spin ** 2) / I_2
    I_nM = I_nz - I_r
    a_m2 = sc.I_s2 * lam + (sc.I_s2 - sc.I_s1) * spin + M * z_s * (lam + spin) * (z_n + z_s)
    a_m3 = I_beta * sc.I_s2 + M * z_s * (z_n * spin ** 2 + I_beta * (z_n + z_s)) - F_T * M * z_s / m_n
    B_M = I_r * sc.I_s2 - M * z_s * (z_n - I_r * (z_n + z_s)) + reflected_inertia(motor, N_g)
    d_m1 = 1 - (M * z_s ** 2 + M * z_n * z_s + sc.I_s2) / I_2
    damping = N_g ** 2 * (viscous_friction(motor) + motor.k1 * motor.k2)

    A = np.zeros((6, 6))
    A[0, 1], A[0, 2] = spin, 1.0
    A[1, 0], A[1, 3] = -spin, 1.0
    A[2, 3] = I_r * a_m2 / B_M - lam
    A[2, 4] = I_r * a_m3 / B_M - I_beta
    A[2, 5] = I_r * damping / B_M
    A[3, 2], A[3, 5] = lam, I_nM * spin
    A[4, 5] = 1.0
    A[5, 3], A[5, 4], A[5, 5] = -a_m2 / B_M, -a_m3 / B_M, -damping / B_M
    B = np.zeros((6, 1))
    B[2, 0] = -I_r * motor.k2 * N_g / B_M
    B[5, 0] = motor.k2 * N_g / B_M
    D_x = np.array([0.0, 0.0, 1 / I_2 + I_r * d_m1 / B_M, 0.0, 0.0, -d_m1 / B_M])
    D_y = np.array([0.0, 0.0, 0.0, 1 / I_2, 0.0, 0.0])
    return LinearModel(A, B, D_x, D_y)


def nonlinear_rates(X: np.ndarray, V: float, sc: SpacecraftParams, motor: MotorParams, N_g: float,
                    spin: float, h_rw: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """X_dot of the nonlinear model at X (psi = 0, omega_z = spin), unsaturated voltage V [V].

    ``sc.J_drive`` is replaced by the motor's reflected inertia.
    """
    phi, theta, w_x, w_y, beta, beta_dot = X
    omega = np.array([w_x, w_y, spin])
    omega_em = N_g * beta_dot
    M_ox = N_g * motor_torque(V, omega_em, motor)
    sc = replace(sc, J_drive=reflected_inertia(motor, N_g))
    omega_dot, beta_ddot = accelerations(omega, beta, beta_dot, np.array([*h_rw, 0.0]),
                                         np.zeros(3), M_ox, sc)
    euler_rates = euler321_rates(phi, theta, omega)
    return np.array([euler_rates[0], euler_rates[1], omega_dot[0], omega_dot[1], beta_dot, beta_ddot])


def numerical_linear_model(sc: SpacecraftParams, motor: MotorParams, N_g: float, spin: float,
                           step: float = 1e-6) -> LinearModel:
    """A, B and the couple columns D_x, D_y of the nonlinear model, by central differences.

    The C.M. offset, couple, thrust-point offset and thrust angle error of ``sc`` are removed (else
    X = 0 is no equilibrium).
    """
    base = replace(sc, x_s=0.0, y_s=0.0, rho_nT=(0.0, 0.0, 0.0), thrust_dir_xy=(0.0, 0.0),
                   tau_couple_B=(0.0, 0.0, 0.0))

    def rates(X, V=0.0, params=base):
        return nonlinear_rates(X, V, params, motor, N_g, spin)

    A = np.empty((6, 6))
    for j in range(6):
        dX = np.zeros(6)
        dX[j] = step
        A[:, j] = (rates(dX) - rates(-dX)) / (2 * step)
    B = ((rates(np.zeros(6), step) - rates(np.zeros(6), -step)) / (2 * step)).reshape(6, 1)
    D_x, D_y = (rates(np.zeros(6), 0.0, replace(base, tau_couple_B=tuple(step * e)))
                / step for e in np.eye(3)[:2])
    return LinearModel(A, B, D_x, D_y)


def max_relative_difference(a: np.ndarray, b: np.ndarray, floor: float = 1e-9) -> float:
    """Largest |a - b| / max(|a|, |b|) over entries; entries below ``floor`` x max|a| compare absolutely."""
    scale = np.maximum(np.abs(a), np.abs(b))
    tiny = floor * max(np.abs(a).max(), np.abs(b).max())
    return float(np.max(np.abs(a - b) / np.maximum(scale, tiny)))
