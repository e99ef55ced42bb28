"""The integrator of the spacecraft FMU's internal time stepping: the error-controlled
Dormand-Prince 5(4) pair whose step is carried from one call to the next."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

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


# An overflow is an infinite error (the step is rejected) and a non-finite derivative is reported:
# neither may print a numpy warning into the host's stderr.
@np.errstate(over="ignore", invalid="ignore")
def integrate_controlled(rhs: Callable[..., np.ndarray], t: float, x: np.ndarray, t_end: float,
                         first_step: float, rtol: float, atol: float, max_step: float,
                         *args: Any, controlled: int | None = None) -> StepRecord:
    """Integrate ``dx/dt = rhs(t, x, *args)`` from ``t`` to ``t_end`` [s] with the Dormand-Prince
    5(4) pair, each step accepted when its error estimate e satisfies
    ``rms(e_i / (atol + rtol max(|x_i|, |x_new_i|))) <= 1`` (5th-order solution kept), i over the
    first ``controlled`` states (None: all); the states after them are quadratures that feed nothing
    back, integrated by the same steps without a say in their length (as CVODES' quadratures
    without error control).

    ``first_step`` [s] is the step to try first (the previous call's ``next_step``); steps never
    exceed ``max_step`` [s]. A step shortened to end at ``t_end`` does not shorten the next
    call's first step. ValueError, naming the cause, if a derivative is not finite, or if the
    step must shrink below 1e-12 of the interval or the error estimate overflows (tolerances that
    cannot be met, or an unbounded derivative).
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
        scale = atol + rtol * np.maximum(np.abs(x[:controlled]), np.abs(x_new[:controlled]))
        error = float(np.sqrt(np.mean(np.square(step * (_E @ k)[:controlled] / scale))))
        if error <= 1.0:
            factor = _MAX_FACTOR if error == 0.0 else min(_MAX_FACTOR, _SAFETY * error ** -0.2)
            t, x = (t_end if last else t + step), x_new
            k[0] = k[6]
            proposal = min(max_step, max(step * factor, h if last else 0.0))
            h = proposal
        else:
            if not np.all(np.isfinite(k)):
                raise ValueError(f"step of {step:.3g} s from t = {t:.9g} s rejected: the derivative is not finite")
            if not np.isfinite(error) or step <= min_step:
                raise ValueError(f"step rejected at t = {t:.9g} s down to {step:.3g} s (error estimate {error:.3g}): "
                                 f"rtol = {rtol:.3g}, atol = {atol:.3g} cannot be met (below about 1e-15 they "
                                 f"never can), or the derivative is unbounded")
            rejected += 1
            h = step * max(_MIN_FACTOR, _SAFETY * error ** -0.2)
    return StepRecord(x, proposal, evaluations, rejected)
