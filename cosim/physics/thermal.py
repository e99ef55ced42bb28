"""Two-node thermal model of a DC motor winding (datasheet model, SI units, temperatures in K).

    C_w dT_w/dt = P - (T_w - T_h) / R_th1                      winding node
    C_h dT_h/dt = (T_w - T_h) / R_th1 - (T_h - T_a) / R_th2    housing node

R_th1 [K/W] winding to housing, R_th2 [K/W] housing to ambient, T_a [K] the ambient. The
capacities follow the datasheets' thermal time constants: C_w = tau_w1 / R_th1 (winding),
C_h = tau_w2 / R_th2 (motor). P [W] is the copper loss R(T_w) I^2 with the resistance rising
with the winding temperature, R(T) = R_ref (1 + alpha (T - T_ref)) (copper: alpha = 0.00393 1/K).
Without time constants only the steady state is known: T_w = T_a + (R_th1 + R_th2) P.
"""

from __future__ import annotations

import math

import numpy as np

ALPHA_COPPER = 0.00393       # [1/K] temperature coefficient of copper resistance near 20-25 deg C
T_REFERENCE = 298.15         # [K] temperature of datasheet resistances (25 deg C)


def resistance_at(T: float, R_ref: float, alpha: float = ALPHA_COPPER, T_ref: float = T_REFERENCE) -> float:
    """Winding resistance [Ohm] at temperature T [K]: R_ref (1 + alpha (T - T_ref))."""
    return R_ref * (1.0 + alpha * (T - T_ref))


def _system(R_th1: float, R_th2: float, tau_w1: float, tau_w2: float) -> tuple[np.ndarray, np.ndarray]:
    """A [1/s] and B [K/J] of d/dt [T_w - T_a, T_h - T_a] = A x + B P."""
    C_w, C_h = tau_w1 / R_th1, tau_w2 / R_th2
    A = np.array([[-1.0 / (R_th1 * C_w), 1.0 / (R_th1 * C_w)],
                  [1.0 / (R_th1 * C_h), -(1.0 / R_th1 + 1.0 / R_th2) / C_h]])
    return A, np.array([1.0 / C_w, 0.0])


def winding_temperature(t: np.ndarray, current: np.ndarray, R_ref: float, R_th1: float, R_th2: float,
                        tau_w1: float, tau_w2: float, T_ambient: float, alpha: float = ALPHA_COPPER,
                        T_ref: float = T_REFERENCE) -> tuple[np.ndarray, np.ndarray]:
    """Winding and housing temperatures [K] at the samples ``t`` [s] for armature ``current`` [A].

    Both nodes start at T_ambient [K]. Between samples the loss is held at its value at the
    interval's start, R(T_w) I^2, and each interval is integrated exactly (2x2 matrix exponential
    by eigen-decomposition; the eigenvalues of this RC network are real and negative), so with
    alpha = 0 and a constant current the result is the closed-form step response at every sample.
    """
    A, B = _system(R_th1, R_th2, tau_w1, tau_w2)
    eigenvalues, V = np.linalg.eig(A)
    eigenvalues, V = eigenvalues.real, V.real
    V_inv = np.linalg.inv(V)
    A_inv_B = np.linalg.solve(A, B)
    x = np.zeros(2)
    out = np.empty((len(t), 2))
    out[0] = x
    for k in range(1, len(t)):
        h = t[k] - t[k - 1]
        phi = V @ np.diag(np.exp(eigenvalues * h)) @ V_inv
        power = resistance_at(T_ambient + x[0], R_ref, alpha, T_ref) * current[k - 1] ** 2
        x = phi @ x + (phi - np.eye(2)) @ A_inv_B * power
        out[k] = x
    return T_ambient + out[:, 0], T_ambient + out[:, 1]


def steady_winding_temperature(I_rms: float, R_ref: float, R_th1: float, R_th2: float, T_ambient: float,
                               alpha: float = ALPHA_COPPER, T_ref: float = T_REFERENCE) -> float:
    """Steady winding temperature [K] under the mean loss of RMS current I_rms [A] held forever.

    Solves T = T_a + (R_th1 + R_th2) R(T) I_rms^2; inf when no steady state exists (thermal
    runaway: the loss grows faster with T than the path to ambient can carry it away).
    """
    R_th = R_th1 + R_th2
    gain = R_th * R_ref * I_rms ** 2                  # [K] rise at R_ref
    denominator = 1.0 - alpha * gain
    if denominator <= 0.0:
        return math.inf
    return (T_ambient + gain * (1.0 - alpha * T_ref)) / denominator
