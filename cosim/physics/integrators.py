"""Fixed-step integrators for the FMUs' internal time stepping."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np


def rk4_substeps(rhs: Callable[..., np.ndarray], t: float, x: np.ndarray, h: float,
                 n_sub: int, *args: Any) -> np.ndarray:
    """Integrate ``dx/dt = rhs(t, x, *args)`` over ``[t, t + h]`` with classical RK4.

    Parameters
    ----------
    rhs : callable
        Right-hand side ``rhs(t, x, *args) -> dx/dt`` (state units per s).
    t : float
        Start time [s].
    x : numpy.ndarray
        State at ``t``; not modified.
    h : float
        Interval length [s].
    n_sub : int
        Number of equal RK4 substeps, ``dt = h / n_sub``.
    *args
        Extra arguments passed to ``rhs`` (held inputs, parameters).

    Returns
    -------
    numpy.ndarray
        State at ``t + h``. Local error O(dt**5) per substep, global error
        O(dt**4) over the interval, for smooth ``rhs`` with inputs held constant.
    """
    dt = h / n_sub
    x = np.asarray(x, dtype=float)
    for i in range(n_sub):
        ti = t + i * dt
        k1 = rhs(ti, x, *args)
        k2 = rhs(ti + 0.5 * dt, x + 0.5 * dt * k1, *args)
        k3 = rhs(ti + 0.5 * dt, x + 0.5 * dt * k2, *args)
        k4 = rhs(ti + dt, x + dt * k3, *args)
        x = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x
