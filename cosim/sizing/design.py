"""Gain design for Eq 11 (V = -K X) on the paper's linear model (Eq 10).

Two methods, both on ``paper_linear_model(sc, motor, N_g, spin)``:

- ``"place"`` (default): pole placement (``scipy.signal.place_poles``) at the paper's closed-loop
  poles, eig(A - B K) for the FAULHABER 3890 CR, N_g = 10, spin 6 rad/s and the paper's K. For the
  paper's motor it gives the paper's K back; for another motor or gear it gives the K that makes
  the linear loop behave exactly like the paper's (same poles).
- ``"lqr"``: K = R^-1 B^T P from the continuous algebraic Riccati equation with Bryson weights
  Q = diag(1 / X_max^2), R = 1 / V_max^2 (``LQR_STATE_SCALE``).

Controllability is checked first (``controllability_rank``); an uncontrollable pair raises
``UncontrollableError``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.linalg import solve_continuous_are
from scipy.signal import place_poles

from cosim.catalog.scenarios import paper_scenario
from cosim.physics.errors import CosimError
from cosim.physics.linear import paper_linear_model
from cosim.physics.params import ControllerParams, MotorParams, SpacecraftParams

METHODS = ("place", "lqr")

#: Bryson scales X_max of the LQR state weight: phi, theta [rad], omega_x, omega_y [rad/s],
#: beta [rad], beta_dot [rad/s] (5 deg, 5 deg, 10 deg/s, 10 deg/s, 10 deg, 30 deg/s).
LQR_STATE_SCALE = tuple(math.radians(v) for v in (5.0, 5.0, 10.0, 10.0, 10.0, 30.0))


class UncontrollableError(CosimError, ValueError):
    """The linear model (A, B) is not controllable; the message gives the rank and the case."""


class GainDesign(NamedTuple):
    """A designed gain: K [V/rad, V.s/rad], closed-loop poles [1/s], method, controllability."""

    K: tuple[float, ...]
    poles: np.ndarray
    method: str
    rank: int
    singular_values: np.ndarray


def controllability_rank(A: np.ndarray, B: np.ndarray, rtol: float | None = None) -> tuple[int, np.ndarray]:
    """Rank of the controllability matrix by the orthogonal staircase (Arnoldi) algorithm.

    The rank of [B, A B, ..., A^(n-1) B] is built up one orthonormal block at a time: the new
    directions A Z are orthogonalized against the basis found so far and kept where their singular
    values exceed rtol x max(|A|, |B|) (2-norms; default rtol = n x machine epsilon x 100). Unlike
    the SVD of the raw matrix, whose columns grow like |A|^k, this stays well conditioned when
    the eigenvalues of A spread over decades (an overdamped gearmotor). Returns the rank and the
    relative singular values of every accepted direction (the smallest one tells how close to
    uncontrollable the pair is).
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    n = A.shape[0]
    B = np.asarray(B, dtype=float).reshape(n, -1)
    scale = max(np.linalg.norm(A, 2), np.linalg.norm(B, 2))
    if rtol is None:
        rtol = n * np.finfo(float).eps * 100
    basis, accepted, W = np.zeros((n, 0)), [], B
    while basis.shape[1] < n and scale > 0:
        for _ in range(2):                                  # re-orthogonalize once for accuracy
            W = W - basis @ (basis.T @ W)
        U, s, _ = np.linalg.svd(W, full_matrices=False)
        keep = s > rtol * scale
        if not keep.any():
            break
        accepted.extend(s[keep] / scale)
        basis = np.hstack([basis, U[:, keep]])
        W = A @ U[:, keep]
    return basis.shape[1], np.array(accepted)


def paper_poles() -> np.ndarray:
    """Closed-loop poles [1/s] of the paper's design: eig(A - B K), FAULHABER 3890 CR, N_g = 10."""
    s = paper_scenario()
    model = paper_linear_model(s.spacecraft, s.motor, s.N_g, s.controller.spin)
    K = np.asarray(ControllerParams().K)[None, :]
    return np.linalg.eigvals(model.A - model.B @ K)


def design_gains(sc: SpacecraftParams, motor: MotorParams, N_g: float, spin: float,
                 method: str = "place", poles: np.ndarray | None = None,
                 state_scale: tuple[float, ...] = LQR_STATE_SCALE) -> GainDesign:
    """Design K for one motor and gear ratio N_g [-] at spin [rad/s].

    ``method`` "place" puts eig(A - B K) at ``poles`` (default ``paper_poles()``); "lqr" uses
    Q = diag(1 / state_scale^2), R = 1 / V_max^2. Raises UncontrollableError naming the motor and
    gear when (A, B) is not controllable, ValueError on an unknown method.
    """
    if method not in METHODS:
        raise ValueError(f"unknown gain design method {method!r}; choose one of {', '.join(METHODS)}")
    model = paper_linear_model(sc, motor, N_g, spin)
    A, B = model.A, model.B
    rank, s = controllability_rank(A, B)
    if rank < A.shape[0]:
        raise UncontrollableError(
            f"linear model for motor {motor.name!r}, N_g = {N_g:g}, spin = {spin:g} rad/s is not "
            f"controllable: controllability rank {rank} of {A.shape[0]} (relative singular values "
            f"{np.array2string(s, precision=2)}; B = {B[:, 0].tolist()})")
    if method == "place":
        target = paper_poles() if poles is None else np.asarray(poles)
        K = place_poles(A, B, target).gain_matrix
    else:
        Q = np.diag(1.0 / np.asarray(state_scale, dtype=float) ** 2)
        R = np.array([[1.0 / motor.V_max ** 2]])
        P = solve_continuous_are(A, B, Q, R)
        K = np.linalg.solve(R, B.T @ P)
    return GainDesign(tuple(float(k) for k in K[0]), np.linalg.eigvals(A - B @ K), method, rank, s)
