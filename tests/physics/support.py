"""Angular momentum and kinetic energy of the two-body system, for the tests' conservation checks."""

from __future__ import annotations

import numpy as np

from cosim.physics.frames import dcm_from_quaternion
from cosim.physics.params import SpacecraftParams
from cosim.physics.spacecraft import Geometry, geometry


def _relative_velocity(x: np.ndarray, p: SpacecraftParams):
    """(geometry as numpy arrays, omega_s, omega_n, r_dot) at state x; r_dot inertial [m/s]."""
    omega_s, beta, beta_dot = x[4:7], x[7], x[8]
    g = Geometry(*(np.array(field) for field in geometry(beta, p)))
    omega_n = omega_s + np.array([beta_dot, 0.0, 0.0])
    return g, omega_s, omega_n, np.cross(omega_s, g.rho_so) + np.cross(omega_n, g.c)


def angular_momentum_N(x: np.ndarray, p: SpacecraftParams) -> np.ndarray:
    """Total angular momentum about the system C.M., inertial components [N.m.s].

    H = I_s w_s + I_n w_n + h + M r x r_dot (wheel momenta h included).
    """
    g, omega_s, omega_n, r_dot = _relative_velocity(x, p)
    H_B = g.I_s @ omega_s + g.I_n @ omega_n + np.array([x[9], x[10], 0.0]) + p.M * np.cross(g.r, r_dot)
    return dcm_from_quaternion(x[0:4]) @ H_B


def kinetic_energy(x: np.ndarray, p: SpacecraftParams) -> float:
    """Rotational kinetic energy of body, nozzle, relative motion and reflected drive inertia [J].

    The wheels' own spin energy is not modelled (only their momenta are states).
    """
    g, omega_s, omega_n, r_dot = _relative_velocity(x, p)
    return 0.5 * float(omega_s @ g.I_s @ omega_s + omega_n @ g.I_n @ omega_n + p.M * r_dot @ r_dot
                       + p.J_drive * x[8] ** 2)
