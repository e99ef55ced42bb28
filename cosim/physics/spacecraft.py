"""Spacecraft body + gimbaled nozzle + two reaction wheels: full nonlinear rotational dynamics.

Two rigid bodies, the body s and the nozzle n, joined by a 1-DoF revolute joint at the pivot o
about the common x axis (paper Eq 1-2, geometry Eq 8, frames in ``frames``). The equations are
Newton-Euler about the system barycentre, with the reduced mass M = m_s m_n / (m_s + m_n):

    system:  d/dt [I_s w_s + I_n w_n + h + M r x r_dot] = ((M/m_n) r + rho_T) x F + tau_couple
    joint:   e_x . [I_n a_n + w_n x I_n w_n + M c x r_ddot] + J_drive beta_ddot
                 = M_ox + e_x . ((M/m_n) c x F + rho_T x F)

where w_n = w_s + beta_dot e_x, c = -rho_no is the pivot-to-nozzle-C.M. vector, r = rho_so + c the
body-C.M.-to-nozzle-C.M. vector, F the thrust and rho_T its point of action relative to the nozzle
C.M. (all in body components). The joint equation is the nozzle's Euler equation about its C.M.
with the pivot force F_o = M r_ddot - (M/m_n) F eliminated (from m_n a_n = F_o + F, m_s a_s = -F_o).

Sign conventions (Eq 1):
- M_ox [N.m]: torque of the drive on the nozzle about +x; the body feels -M_ox.
- tau_rw [N.m]: torque of the wheels on the body (Eq 1 "+tau_Rw"); the wheel momentum h (body
  components, wheels fixed in the body) obeys dh/dt = -tau_rw.
- J_drive = J_em N_g^2 [kg.m2] adds to the beta axis only (as in the paper's B_M); the rotor's own
  angular momentum J_em N_g beta_dot (~1e-4 of the nozzle's) is neglected, as in the paper.

State vector of ``spacecraft_rhs`` (11 + 1):
    x = [q0, q1, q2, q3, w_x, w_y, w_z, beta, beta_dot, h_rx, h_ry, dv_z]
        q        quaternion of dcm_NB [-]
        w        omega_BN_B, body angular velocity [rad/s]
        beta     gimbal angle [rad];  beta_dot [rad/s]
        h_r      wheel momenta about body x, y [N.m.s]
        dv_z     velocity gained along Z_I, Eq 7 [m/s]
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from cosim.physics.frames import (cross, dcm_from_quaternion, euler321_from_dcm,
                                  quaternion_from_euler321, quaternion_rate, rot_x, skew)
from cosim.physics.params import InitialState, SpacecraftParams

E_X = np.array([1.0, 0.0, 0.0])
STATE_NAMES = ("q0", "q1", "q2", "q3", "omega_x", "omega_y", "omega_z", "beta", "beta_dot",
               "h_rx", "h_ry", "dv_z")
N_STATES = len(STATE_NAMES)


class Geometry(NamedTuple):
    """Body-frame vectors and tensors at one gimbal angle (SI)."""

    I_s: np.ndarray      # [kg.m2] body inertia about its C.M.
    I_n: np.ndarray      # [kg.m2] nozzle inertia about its C.M., body components
    rho_so: np.ndarray   # [m] body C.M. -> pivot
    c: np.ndarray        # [m] pivot -> nozzle C.M.
    r: np.ndarray        # [m] body C.M. -> nozzle C.M.
    F: np.ndarray        # [N] thrust
    rho_T: np.ndarray    # [m] nozzle C.M. -> thrust point
    thrust_axis: np.ndarray  # [-] unit vector of the thrust, body components


def geometry(beta: float, p: SpacecraftParams) -> Geometry:
    """Eq 8 geometry at gimbal angle ``beta`` [rad], in body components."""
    dcm_BG = rot_x(beta)
    thrust_axis = dcm_BG[:, 2]
    I_n = dcm_BG @ np.diag([p.I_n2, p.I_n2, p.I_n1]) @ dcm_BG.T
    rho_so = np.array([p.x_s, p.y_s, -p.z_s])
    c = -p.z_n * thrust_axis
    return Geometry(np.diag([p.I_s2, p.I_s2, p.I_s1]), I_n, rho_so, c, rho_so + c,
                    p.F_T * thrust_axis, dcm_BG @ np.asarray(p.rho_nT, dtype=float), thrust_axis)


def accelerations(omega_BN_B: np.ndarray, beta: float, beta_dot: float, h_rw_B: np.ndarray,
                  tau_rw_B: np.ndarray, M_ox: float, p: SpacecraftParams) -> tuple[np.ndarray, float]:
    """Body angular acceleration [rad/s^2] and gimbal acceleration beta_ddot [rad/s^2].

    Solves the 4x4 mass-matrix system of the module docstring. ``h_rw_B`` and ``tau_rw_B`` are
    3-vectors [N.m.s], [N.m] (z components zero for the paper's two wheels).
    """
    g = geometry(beta, p)
    M = p.M
    omega_rel = beta_dot * E_X
    omega_n = omega_BN_B + omega_rel
    transport = cross(omega_BN_B, omega_rel)           # d/dt of the relative rate seen inertially
    r_ddot_bias = (cross(omega_BN_B, cross(omega_BN_B, g.rho_so)) + cross(transport, g.c)
                   + cross(omega_n, cross(omega_n, g.c)))
    S_r, S_c = skew(g.r), skew(g.c)

    mass = np.empty((4, 4))
    mass[:3, :3] = g.I_s + g.I_n - M * S_r @ S_r
    mass[:3, 3] = g.I_n @ E_X - M * S_r @ S_c @ E_X
    mass[3, :3] = mass[:3, 3]
    e_x_cross_c = cross(E_X, g.c)
    mass[3, 3] = g.I_n[0, 0] + M * (e_x_cross_c @ e_x_cross_c) + p.J_drive

    I_n_omega_n = g.I_n @ omega_n
    nozzle_bias = g.I_n @ transport + cross(omega_n, I_n_omega_n)
    thrust_torque = cross((M / p.m_n) * g.r + g.rho_T, g.F)
    rhs = np.empty(4)
    rhs[:3] = (thrust_torque + np.asarray(p.tau_couple_B) + tau_rw_B
               - cross(omega_BN_B, g.I_s @ omega_BN_B) - nozzle_bias
               - cross(omega_BN_B, h_rw_B) - M * cross(g.r, r_ddot_bias))
    rhs[3] = (M_ox + cross((M / p.m_n) * g.c + g.rho_T, g.F)[0]
              - nozzle_bias[0] - M * cross(g.c, r_ddot_bias)[0])
    solution = np.linalg.solve(mass, rhs)
    return solution[:3], float(solution[3])


def thrust_deviation(dcm_NB: np.ndarray, beta: float) -> float:
    """delta_FT [rad]: angle between the thrust axis and Z_I (Eq 7: acos(cos theta cos(phi + beta)))."""
    cos_delta = dcm_NB[2, :] @ rot_x(beta)[:, 2]
    return math.acos(max(-1.0, min(1.0, cos_delta)))


def spacecraft_rhs(t: float, x: np.ndarray, M_ox: float, tau_rx: float, tau_ry: float,
                   p: SpacecraftParams) -> np.ndarray:
    """Time derivative of the spacecraft state (module docstring), inputs held constant.

    M_ox [N.m] gimbal torque on the nozzle; tau_rx, tau_ry [N.m] wheel torques on the body.
    """
    q, omega = x[0:4], x[4:7]
    beta, beta_dot = x[7], x[8]
    h_rw = np.array([x[9], x[10], 0.0])
    tau_rw = np.array([tau_rx, tau_ry, 0.0])
    omega_dot, beta_ddot = accelerations(omega, beta, beta_dot, h_rw, tau_rw, M_ox, p)
    dcm_NB = dcm_from_quaternion(q)
    cos_delta = dcm_NB[2, :] @ rot_x(beta)[:, 2]
    dx = np.empty(N_STATES)
    dx[0:4] = quaternion_rate(q, omega)
    dx[4:7] = omega_dot
    dx[7] = beta_dot
    dx[8] = beta_ddot
    dx[9] = -tau_rx
    dx[10] = -tau_ry
    dx[11] = p.a_max * cos_delta
    return dx


def initial_state(init: InitialState) -> np.ndarray:
    """State vector of ``spacecraft_rhs`` from an InitialState (dv_z = 0)."""
    x = np.zeros(N_STATES)
    x[0:4] = quaternion_from_euler321(init.phi, init.theta, init.psi)
    x[4:7] = init.omega_BN_B
    x[7], x[8] = init.beta, init.beta_dot
    x[9], x[10] = init.h_rw
    return x


class SpacecraftOutputs(NamedTuple):
    """Measured quantities of one spacecraft state."""

    phi: float        # [rad] 3-2-1 Euler angles (Eq 6)
    theta: float      # [rad]
    psi: float        # [rad]
    omega_BN_B: np.ndarray  # [rad/s]
    beta: float       # [rad]
    beta_dot: float   # [rad/s]
    h_rx: float       # [N.m.s]
    h_ry: float       # [N.m.s]
    delta_FT: float   # [rad] thrust deviation from Z_I (Eq 7)
    dv_z: float       # [m/s]


def outputs(x: np.ndarray) -> SpacecraftOutputs:
    """Euler angles, rates, gimbal, wheels, thrust deviation and delta-v of state ``x``."""
    dcm_NB = dcm_from_quaternion(x[0:4])
    phi, theta, psi = euler321_from_dcm(dcm_NB)
    return SpacecraftOutputs(phi, theta, psi, x[4:7].copy(), float(x[7]), float(x[8]),
                             float(x[9]), float(x[10]), thrust_deviation(dcm_NB, x[7]), float(x[11]))


def offset_disturbance(p: SpacecraftParams) -> tuple[float, float]:
    """Eq 9 plus the thrust-point offset: (tau_dx, tau_dy) [N.m] at beta = 0, plus the couple.

    Eq 9: tau_dx = F_T M y_s / m_n, tau_dy = -F_T M x_s / m_n. A thrust point rho_nT adds
    rho_nT x F. This is the constant torque the paper's D(t) and Eq 12 assume; a real C.M. offset
    also makes the spin axis non-principal, a spin-induced torque Eq 9 leaves out (docs/physics.md).
    """
    tx, ty, _ = p.rho_nT
    return (p.F_T * p.M * p.y_s / p.m_n + ty * p.F_T + p.tau_couple_B[0],
            -p.F_T * p.M * p.x_s / p.m_n - tx * p.F_T + p.tau_couple_B[1])
