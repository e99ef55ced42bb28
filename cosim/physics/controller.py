"""Controller: voltage state feedback (Eq 11) and reaction-wheel feed-forward (Eq 12).

X = [phi, theta, omega_x, omega_y, beta, beta_dot]  ([rad, rad, rad/s, rad/s, rad, rad/s])
Eq 11:  u = V = -K X, limited to +-V_max
Eq 12:  tau_rx = tau_Rm tanh(gamma e_rx),  e_rx = h_rx - tau_dy / omega_bar
        tau_ry = tau_Rm tanh(gamma e_ry),  e_ry = h_ry + tau_dx / omega_bar
The wheel torques act on the body (see ``spacecraft``), so dh/dt = -tau and h converges to
(tau_dy, -tau_dx) / omega_bar, where the wheels' gyroscopic torque omega x h cancels the disturbance.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.physics.params import ControllerParams


def voltage_command(X: np.ndarray, p: ControllerParams) -> float:
    """Eq 11: V = -K X [V], limited to +-V_max."""
    V = -float(np.dot(p.K, X))
    return min(p.V_max, max(-p.V_max, V))


def wheel_torques(h_rx: float, h_ry: float, tau_dx: float, tau_dy: float,
                  p: ControllerParams) -> tuple[float, float]:
    """Eq 12: wheel torques on the body [N.m] from momenta [N.m.s] and disturbance [N.m]."""
    e_rx = h_rx - tau_dy / p.spin
    e_ry = h_ry + tau_dx / p.spin
    return p.tau_Rm * math.tanh(p.gamma * e_rx), p.tau_Rm * math.tanh(p.gamma * e_ry)
