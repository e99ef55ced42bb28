"""Integrators for the FMUs' internal time stepping: fixed-step RK4, and the error-controlled
Dormand-Prince 5(4) pair whose step is carried from one call to the next."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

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


# Dormand-Prince 5(4) (Hairer, Norsett & Wanner, Solving ODEs I, Table 5.2): nodes C, stage
# weights A (row i: the weights of stages 0 .. i-1), 5th-order weights B (the last stage is the
# derivative at the new point: FSAL), and E = B - the 4th-order weights, the local error estimate.
_C = (0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0)
_A = (np.array([]),
      np.array([1 / 5]),
      np.array([3 / 40, 9 / 40]),
      np.array([44 / 45, -56 / 15, 32 / 9]),
      np.array([19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729]),
      np.array([9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]))
_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_E = np.array([71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40])
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 5.0
#: Fewest steps per call: a rejection loop that shrinks the step below this fraction of the
#: interval gives up (a non-finite or unbounded derivative).
_MIN_STEP_FRACTION = 1e-12


class StepRecord(NamedTuple):
    """What one ``integrate_controlled`` call did."""

    x: np.ndarray        # state at the end of the interval
    next_step: float     # [s] step to try first in the next interval
    evaluations: int     # right-hand-side evaluations
    rejected: int        # steps rejected by the error test


def integrate_controlled(rhs: Callable[..., np.ndarray], t: float, x: np.ndarray, t_end: float,
                         first_step: float, rtol: float, atol: float, max_step: float,
                         *args: Any) -> StepRecord:
    """Integrate ``dx/dt = rhs(t, x, *args)`` from ``t`` to ``t_end`` [s] with the Dormand-Prince
    5(4) pair, each step accepted when its error estimate e satisfies
    ``rms(e_i / (atol + rtol max(|x_i|, |x_new_i|))) <= 1`` (5th-order solution kept).

    ``first_step`` [s] is the step to try first (the previous call's ``next_step``); steps never
    exceed ``max_step`` [s]. A step shortened to end at ``t_end`` does not shorten the next
    call's first step. ValueError if the step must shrink below 1e-12 of the interval (a
    non-finite derivative, for example).
    """
    x = np.asarray(x, dtype=float)
    h = min(first_step, max_step)
    k = np.empty((7, x.size))              # the stages' derivatives, one row each
    k[0] = rhs(t, x, *args)
    evaluations, rejected, proposal = 1, 0, h
    min_step = _MIN_STEP_FRACTION * (t_end - t)
    while t < t_end:
        remaining = t_end - t
        last = h >= remaining * (1.0 - 1e-12)
        step = remaining if last else h
        for i in range(1, 6):
            k[i] = rhs(t + _C[i] * step, x + step * (_A[i] @ k[:i]), *args)
        x_new = x + step * (_B @ k[:6])
        k[6] = rhs(t + step, x_new, *args)
        evaluations += 6
        scale = atol + rtol * np.maximum(np.abs(x), np.abs(x_new))
        error = float(np.sqrt(np.mean(np.square(step * (_E @ k) / scale))))
        if error <= 1.0:
            factor = _MAX_FACTOR if error == 0.0 else min(_MAX_FACTOR, _SAFETY * error ** -0.2)
            t, x = (t_end if last else t + step), x_new
            k[0] = k[6]
            proposal = min(max_step, max(step * factor, h if last else 0.0))
            h = proposal
        else:
            if not np.isfinite(error) or step <= min_step:
                raise ValueError(f"step rejected at t = {t:.9g} s down to {step:.3g} s "
                                 f"(error estimate {error:.3g}): the derivative is not finite or unbounded")
            rejected += 1
            h = step * max(_MIN_FACTOR, _SAFETY * error ** -0.2)
    return StepRecord(x, proposal, evaluations, rejected)
