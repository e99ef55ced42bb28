"""DOP853 over a batch of independent runs in lockstep, each run with its own step size.

One iteration is one step attempt of every unfinished run: the 12 stages, the error estimate and
the 7th-order dense output of scipy's DOP853 (its coefficients, error norm and step-size
controller: SAFETY, MIN_FACTOR, MAX_FACTOR, exponent -1/8), evaluated for all runs in one
vectorized call of the right-hand side per stage. Each run's error norm is over its own
components, so a run is integrated as ``solve_ivp(method="DOP853")`` would integrate it alone
at rtol, atol; a run's discontinuities (a gear switching between driving and back-driven) shrink
its own steps only. Rows beyond ``controlled`` are integrated but left out of the error norm
(quadratures that feed nothing back). A run whose step falls below 10 ulp of t (scipy's
"Required step size is less than spacing between numbers"), e.g. one that is not finite, fails
alone; the others go on. A run that is done or failed leaves the batch: ``fun`` gets the indices
of the runs it evaluates. With ``stop``, a run whose state at the end of a step meets it ends there
(its end time and state are kept); a step longer than STOP_RESOLUTION that ends beyond it is tried
again at half its length, so a run ends within STOP_RESOLUTION after the crossing, as an event
would place it.

Stragglers leave (``stragglers``): an iteration costs nearly the same for a few runs as for all,
so the few runs that need many more steps than the rest (a stiff phase: the gear's efficiency
band while the motor holds a steady load, where DOP853's stability bounds the step) would set the
batch's time. Once no more than that many runs are unfinished, they are handed back at their
current time and state, to continue alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate._ivp import dop853_coefficients as dop

N_STAGES = dop.N_STAGES
A, B, C = dop.A[:N_STAGES, :N_STAGES], dop.B, dop.C[:N_STAGES]
A_EXTRA, C_EXTRA = dop.A[N_STAGES + 1:], dop.C[N_STAGES + 1:]
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
ERROR_EXPONENT = -1.0 / 8.0          # -1 / (error estimator order 7 + 1)
STOP_RESOLUTION = 1e-4               # [s] the longest step that may end a run on ``stop``


@dataclass
class LockstepSolution:
    """States (n, runs, len(t_eval)) at the samples (up to its handoff for a run handed back); per
    run the accepted steps, the failure message (None when the run reached the end), where ``stop``
    ended it and where it was handed back: time [s] (nan: it was not) and state (n, runs)."""

    states: np.ndarray
    steps: np.ndarray
    failures: list[str | None]
    evaluations: int                  # calls of ``fun`` (each over the unfinished runs)
    stopped_at: np.ndarray
    stop_states: np.ndarray
    handed_at: np.ndarray
    handed_states: np.ndarray


def integrate(fun, t_end: float, y0: np.ndarray, t_eval: np.ndarray, rtol: float, atol: float,
              controlled: int, stop=None, stragglers: int = 0) -> LockstepSolution:
    """Integrate dy/dt = fun(t, y, runs) from 0 to ``t_end`` [s] for the columns of y0 (n, runs);
    ``fun`` takes t (k,), y (n, k) and the k run indices. Samples at ``t_eval`` (from 0 to t_end).
    ``stop(y, runs)``, if given, is True for the runs (of the k states y (n, k)) to end now. Once at
    most ``stragglers`` runs are unfinished, they are handed back (module docstring)."""
    n, runs = y0.shape
    states = np.full((n, runs, len(t_eval)), np.nan)
    states[:, :, 0] = y0
    t, y = np.zeros(runs), y0.astype(float).copy()
    steps, failures = np.zeros(runs, dtype=int), [None] * runs
    rejected, unfinished = np.zeros(runs, dtype=bool), np.ones(runs, dtype=bool)
    calls = [0]
    stopped_at, stop_states = np.full(runs, np.nan), np.full((n, runs), np.nan)
    handed_at, handed_states = np.full(runs, np.nan), np.full((n, runs), np.nan)

    def rates(cols, tc, yc):
        calls[0] += 1
        return fun(tc, yc, cols)

    with np.errstate(all="ignore"):
        f = rates(np.arange(runs), t, y)
        h_abs = _initial_step(lambda tc, yc: rates(np.arange(runs), tc, yc), y, f, t_end, rtol, atol, controlled)
        cols = np.arange(runs)
        while cols.size:
            tc, yc, fc = t[cols], y[:, cols], f[:, cols]
            min_step = 10 * np.abs(np.nextafter(tc, np.inf) - tc)
            fresh = ~rejected[cols]
            hc = np.where(fresh, np.maximum(h_abs[cols], min_step), h_abs[cols])
            too_small = ~(hc >= min_step)                  # nan too: a run that is not finite
            t_new = np.minimum(tc + hc, t_end)
            hc = t_new - tc
            K = np.empty((dop.N_STAGES_EXTENDED, n, cols.size))
            K[0] = fc
            for s in range(1, N_STAGES):
                K[s] = rates(cols, tc + C[s] * hc, yc + hc * np.tensordot(A[s, :s], K[:s], axes=1))
            y_new = yc + hc * np.tensordot(B, K[:N_STAGES], axes=1)
            K[N_STAGES] = f_new = rates(cols, t_new, y_new)
            error_norm = _error_norm(K[:N_STAGES + 1], hc, yc, y_new, rtol, atol, controlled)
            accepted = (error_norm < 1) & ~too_small
            ending, overshoot = np.zeros(cols.size, dtype=bool), np.zeros(cols.size, dtype=bool)
            if stop is not None and accepted.any():
                ending[accepted] = stop(y_new[:, accepted], cols[accepted])
                overshoot = ending & (hc > STOP_RESOLUTION)      # the crossing is located by halving the step
                accepted &= ~overshoot
                ending &= ~overshoot
            if accepted.any():
                for s, (a, c) in enumerate(zip(A_EXTRA, C_EXTRA), start=N_STAGES + 1):
                    K[s] = rates(cols, tc + c * hc, yc + hc * np.tensordot(a[:s], K[:s], axes=1))
                _sample(states, t_eval, cols[accepted], tc[accepted], t_new[accepted], yc[:, accepted],
                        y_new[:, accepted], fc[:, accepted], f_new[:, accepted], K[:, :, accepted])
            grown = np.where(error_norm == 0, MAX_FACTOR, np.minimum(MAX_FACTOR, SAFETY * error_norm ** ERROR_EXPONENT))
            grown = np.where(rejected[cols], np.minimum(1.0, grown), grown)
            shrunk = np.fmax(MIN_FACTOR, SAFETY * error_norm ** ERROR_EXPONENT)     # nan: MIN_FACTOR
            h_abs[cols] = hc * np.where(accepted, grown, shrunk)
            h_abs[cols[overshoot]] = hc[overshoot] / 2.0
            done = cols[accepted]
            t[done], y[:, done], f[:, done] = t_new[accepted], y_new[:, accepted], f_new[:, accepted]
            steps[done] += 1
            rejected[cols] = ~accepted
            for run in cols[too_small]:
                failures[run] = (f"required step size is less than spacing between numbers at t = {t[run]:.6g} s "
                                 "(not finite, or a discontinuity the step control cannot pass)")
                unfinished[run] = False
            unfinished[done] = t[done] < t_end
            ended = cols[ending]
            stopped_at[ended], stop_states[:, ended] = t[ended], y[:, ended]
            unfinished[ended] = False
            cols = cols[unfinished[cols]]
            if 0 < cols.size <= stragglers:
                handed_at[cols], handed_states[:, cols] = t[cols], y[:, cols]
                cols = cols[:0]
    return LockstepSolution(states, steps, failures, calls[0], stopped_at, stop_states, handed_at, handed_states)


def _initial_step(fun, y0, f0, t_end, rtol, atol, controlled):
    """scipy's ``select_initial_step`` (Hairer, Norsett, Wanner II.4) for each run [s]."""
    scale = atol + np.abs(y0[:controlled]) * rtol
    d0, d1 = _rms(y0[:controlled] / scale), _rms(f0[:controlled] / scale)
    h0 = np.where((d0 < 1e-5) | (d1 < 1e-5), 1e-6, 0.01 * d0 / d1)
    h0 = np.minimum(h0, t_end)
    f1 = fun(h0, y0 + h0 * f0)
    d2 = _rms((f1 - f0)[:controlled] / scale) / h0
    h1 = np.where((d1 <= 1e-15) & (d2 <= 1e-15), np.maximum(1e-6, h0 * 1e-3),
                  (0.01 / np.maximum(d1, d2)) ** (1 / 8))
    return np.minimum(np.minimum(100 * h0, h1), t_end)


def _rms(values: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(values ** 2, axis=0))


def _error_norm(K, h, y, y_new, rtol, atol, controlled):
    """DOP853's error norm (scipy's ``_estimate_error_norm``) of each run over its first ``controlled`` rows."""
    scale = atol + np.maximum(np.abs(y[:controlled]), np.abs(y_new[:controlled])) * rtol
    err5 = np.tensordot(dop.E5, K[:, :controlled], axes=1) / scale
    err3 = np.tensordot(dop.E3, K[:, :controlled], axes=1) / scale
    err5_2, err3_2 = np.sum(err5 ** 2, axis=0), np.sum(err3 ** 2, axis=0)
    denominator = err5_2 + 0.01 * err3_2
    return np.where(denominator == 0, 0.0, np.abs(h) * err5_2 / np.sqrt(denominator * controlled))


def _sample(states, t_eval, runs, t, t_new, y, y_new, f, f_new, K):
    """Write DOP853's dense output (scipy's ``Dop853DenseOutput``) of the accepted steps
    (t, t_new] of ``runs`` at the samples of ``t_eval`` inside them."""
    h = t_new - t
    first = np.searchsorted(t_eval, t, side="right")
    last = np.searchsorted(t_eval, t_new, side="right")
    counts = last - first
    if not counts.any():
        return
    owner = np.repeat(np.arange(runs.size), counts)
    samples = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts) + np.repeat(first, counts)
    delta = y_new - y
    F = np.empty((dop.INTERPOLATOR_POWER,) + y.shape)
    F[0], F[1], F[2] = delta, h * f - delta, 2 * delta - h * (f_new + f)
    F[3:] = h * np.tensordot(dop.D, K, axes=1)
    x = (t_eval[samples] - t[owner]) / h[owner]
    value = np.zeros((y.shape[0], owner.size))
    for i, coefficient in enumerate(reversed(F)):
        value += coefficient[:, owner]
        value *= x if i % 2 == 0 else 1 - x
    states[:, runs[owner], samples] = value + y[:, owner]
