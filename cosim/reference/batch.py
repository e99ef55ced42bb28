"""Many reference runs at once: the scenarios' parameters stacked into arrays (one value per run,
the last axis), the right-hand side of all runs evaluated in one vectorized call.

The closed loop is the single run's (``monolithic.ClosedLoop``, array-generic), so a batch has
one source of physics. Scenarios are batched together where they share the state layout and the
burn time and differ only in numbers (e.g. the directions, disturbances and mass corners of the
motors and gears of one envelope task; a motor's name and source, its ``LABELS``, do not count);
the others go into batches of their own. A batch's call costs nearly the same for one run as for
hundreds (numpy's per-operation overhead), so fewer batches are fewer calls.

Steps and accuracy per run: one solve_ivp over the stacked state would take common steps, set by
every run's discontinuities (the gear switching between driving and back-driven), and its error
norm, an RMS over all n B components, would let one run's own norm reach sqrt(B). So the runs
are integrated in lockstep (``lockstep``: scipy's DOP853, each run with its own step size and
its own error norm at rtol, atol, as if alone); the sideways Delta-v dv_x, dv_y are states
there, outside the error norm, instead of the quadrature of a single run.

Stragglers continue alone: a run that the lockstep hands back (a stiff phase would hold the whole
batch for it, ``lockstep`` module docstring) goes on from its state with solve_ivp's LSODA at the
same rtol, atol (Adams, switching to BDF where stiff), dv_x, dv_y among its states (and in its
error norm there); its Jacobian by forward differences, the n perturbed states in one vectorized
call of the loop (LSODA's own differences would cost n calls). The number handed back (a quarter
of the batch, at most STRAGGLERS: a lockstep iteration costs the same for any number of runs, a
run alone its own) and the accuracy of such runs are measured in docs/physics.md "Batch reference".

A run that fails (its step too small, e.g. not finite) returns its exception in its place and the
others go on; an exception of the whole batch (e.g. parameters that cannot be stacked) splits it
in halves, integrated again, down to single runs.
"""

from __future__ import annotations

from dataclasses import fields, is_dataclass, replace
from numbers import Real

import numpy as np
from scipy.integrate import solve_ivp

from cosim.physics.params import Scenario
from cosim.reference import lockstep
from cosim.reference.monolithic import (
    ClosedLoop,
    ReferenceIntegrationError,
    default_samples,
    simulate_reference,
    stop_events,
)
from cosim.reference.trajectory import Trajectory

#: Tolerances of sizing runs, per run (module docstring). Provisional: the error study of
#: benchmarks/bench_reference_batch.py has not been run to its end (docs/physics.md "Batch reference").
SIZING_RTOL = 1e-7
SIZING_ATOL = 1e-7
#: The runs are handed back to continue alone once no more than this fraction is unfinished ...
STRAGGLER_FRACTION = 0.25
#: ... and no more than this many
STRAGGLERS = 24
#: solve_ivp's method for a run continued alone
ALONE_METHOD = "LSODA"


def simulate_batch(scenarios: list[Scenario], rtol: float = SIZING_RTOL, atol: float = SIZING_ATOL,
                   stop_delta_ft: float | None = None) -> list[Trajectory | Exception]:
    """The reference run of every scenario, sampled every 5 ms over its burn, in the order given:
    a Trajectory, or the exception that run raised alone (module docstring). ``stop_delta_ft``
    [rad]: a run ends at the first step end where delta_FT exceeds it (``simulate_reference``)."""
    results: list[Trajectory | Exception | None] = [None] * len(scenarios)
    batches: dict[tuple, list[int]] = {}
    for index, scenario in enumerate(scenarios):
        try:
            loop = ClosedLoop(scenario)
        except Exception as err:  # noqa: BLE001 - a run's failure is its result, never the batch's
            results[index] = err
            continue
        if loop.estimated:              # its observer matrices are not stacked: a run of its own
            results[index] = _single(scenario, rtol, atol, stop_delta_ft)
        else:
            batches.setdefault((scenario.T_b, _layout(scenario)), []).append(index)
    for indices in batches.values():
        for index, outcome in zip(indices, _solve([scenarios[i] for i in indices], rtol, atol, stop_delta_ft)):
            results[index] = outcome
    return results


def _single(scenario: Scenario, rtol: float, atol: float, stop_delta_ft: float | None) -> Trajectory | Exception:
    try:
        return simulate_reference(scenario, rtol=rtol, atol=atol, stop_delta_ft=stop_delta_ft)
    except Exception as err:  # noqa: BLE001 - a run's failure is its result
        return err


def _solve(scenarios: list[Scenario], rtol: float, atol: float,
           stop_delta_ft: float | None) -> list[Trajectory | Exception]:
    """The runs of one batch; on a failure the two halves again, down to single runs."""
    if len(scenarios) == 1:
        return [_single(scenarios[0], rtol, atol, stop_delta_ft)]
    try:
        return _integrate(scenarios, rtol, atol, stop_delta_ft)
    except Exception:  # noqa: BLE001 - which run failed is found by splitting
        half = len(scenarios) // 2
        return (_solve(scenarios[:half], rtol, atol, stop_delta_ft)
                + _solve(scenarios[half:], rtol, atol, stop_delta_ft))


def _integrate(scenarios: list[Scenario], rtol: float, atol: float,
               stop_delta_ft: float | None) -> list[Trajectory | Exception]:
    """The runs of ``scenarios`` (same layout and burn time) integrated in lockstep, each run with its
    own steps; raises only on what fails for the whole batch."""
    loops = [ClosedLoop(s, sideways=True) for s in scenarios]
    stacked: dict[bytes, ClosedLoop] = {}

    def loop_of(runs) -> ClosedLoop:
        key = runs.tobytes()
        if key not in stacked:
            stacked[key] = ClosedLoop(_stacked([scenarios[i] for i in runs]), sideways=True)
        return stacked[key]

    def rates(t, x, runs):
        return loop_of(runs).evaluate(t, x).rates

    def lost(x, runs):
        return loop_of(runs).delta_ft(x) > stop_delta_ft

    x0 = np.column_stack([loop.initial_state() for loop in loops])      # (n, runs)
    t_eval = default_samples(scenarios[0].T_b)
    solution = lockstep.integrate(rates, scenarios[0].T_b, x0, t_eval, rtol, atol, controlled=len(x0) - 2,
                                  stop=None if stop_delta_ft is None else lost,
                                  stragglers=min(STRAGGLERS, int(STRAGGLER_FRACTION * len(scenarios))))
    results = []
    for b, (loop, failure) in enumerate(zip(loops, solution.failures)):
        if np.isfinite(solution.handed_at[b]):
            failure = _continued_alone(loop, solution, b, t_eval, rtol, atol, stop_delta_ft)
        if failure:
            results.append(ReferenceIntegrationError(f"reference integration failed: {failure}"))
            continue
        t, states, stopped_at = t_eval, solution.states[:, b], solution.stopped_at[b]
        if np.isfinite(stopped_at):            # the samples before the stop, and the stop itself
            kept = t_eval < stopped_at
            t = np.append(t_eval[kept], stopped_at)
            states = np.column_stack([states[:, kept], solution.stop_states[:, b]])
        if invalid := loop.constants_failure(t, states):
            results.append(ReferenceIntegrationError(invalid))
            continue
        tr = loop.trajectory(t, states, states[-2], states[-1])
        tr.stopped_at = float(stopped_at) if np.isfinite(stopped_at) else None
        results.append(tr)
    return results


def _continued_alone(loop: ClosedLoop, solution: lockstep.LockstepSolution, b: int, t_eval: np.ndarray,
                     rtol: float, atol: float, stop_delta_ft: float | None) -> str | None:
    """Run ``b``, handed back by the lockstep, integrated alone from there to its end (ALONE_METHOD),
    its samples and stop written into ``solution``; the failure message, or None."""
    t0, later = solution.handed_at[b], t_eval > solution.handed_at[b]
    sol = solve_ivp(lambda t, x: loop.evaluate(t, x).rates, (t0, loop.scenario.T_b), solution.handed_states[:, b],
                    method=ALONE_METHOD, t_eval=t_eval[later], rtol=rtol, atol=atol, jac=_jacobian(loop),
                    events=stop_events(loop, stop_delta_ft))
    reached = np.asarray(sol.t)                 # a list, [], when the run ends before its next sample
    if not sol.success:
        return f"at t = {reached[-1] if reached.size else t0:.6g} s: {sol.message}"
    if reached.size:
        solution.states[:, b, np.flatnonzero(later)[:reached.size]] = sol.y
    if sol.status == 1:
        solution.stopped_at[b], solution.stop_states[:, b] = sol.t_events[0][0], sol.y_events[0][0]
    return None


def _jacobian(loop: ClosedLoop):
    """d(rates)/dx (n, n) of ``loop`` by forward differences (steps sqrt(eps) max(|x|, 1)), the state
    and its n perturbations in one vectorized call."""
    def jacobian(t, x):
        steps = np.sqrt(np.finfo(float).eps) * np.maximum(np.abs(x), 1.0)
        points = x[:, None] + np.column_stack([np.zeros_like(x), np.diag(steps)])
        rates = loop.evaluate(t, points).rates
        return (rates[:, 1:] - rates[:, :1]) / steps
    return jacobian


def _layout(value):
    """What must be equal for runs to share a batch: everything but the real numbers (their
    positions: which fields are numbers, tuples of how many, which are None, the strings) and the
    labels of a dataclass (``LABELS``, e.g. a motor's name); a None that the equations read as 0
    (``ZERO_IF_NONE``, e.g. a motor's unknown friction) counts as that number."""
    if is_dataclass(value):
        labels = getattr(value, "LABELS", ())
        return type(value), tuple(str if f.name in labels else _layout(_physical(value, f)) for f in fields(value))
    if isinstance(value, Real) and not isinstance(value, bool):
        return Real
    if isinstance(value, tuple) and all(isinstance(v, Real) for v in value):
        return tuple, len(value)
    return value


def _physical(value, f):
    """Field ``f`` of dataclass ``value`` as the equations read it (``MotorParams.physical``, where it has one)."""
    read = getattr(value, "physical", None)
    return getattr(value, f.name) if read is None else read(f.name)


def _stacked(values: list):
    """One parameter set for runs of the same ``_layout``: a value shared by all runs as it is, a
    number that differs as an array of shape (runs,), a tuple of numbers as (len(tuple), runs), a
    label that differs as its distinct values joined by " + "."""
    first = values[0]
    if is_dataclass(first):
        labels = getattr(first, "LABELS", ())
        return replace(first, **{
            f.name: " + ".join(dict.fromkeys(getattr(v, f.name) for v in values)) if f.name in labels
            else _stacked([_physical(v, f) for v in values]) for f in fields(first) if f.init})
    if all(v == first for v in values):
        return first
    return np.array(values, dtype=float).T
