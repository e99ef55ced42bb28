"""The adaptive algorithm: a variable communication step chosen from a local error estimate.

Over a step from t to t + h every slave steps with its connected inputs held at the mean over
the step of a polynomial extrapolation (order ``StepControl.order``) through the actual input
values at the last communication points. After the step the t + h values are propagated through
direct feed-through in execution order (as the iterative algorithm's first iteration does).

The error estimate of the step is the largest scaled difference between the extrapolated value
of each connected input at t + h and the value its source actually produced there,
``|u_pred - u| / (atol + rtol * peak)`` with ``peak`` the largest |u| seen so far (so that a
signal passing through zero is judged against its own range). Above 1 the step is rejected:
every slave is rolled back with get/set state and the step retried shorter. The next step
follows a PI controller, h * 0.9 e^(-0.7/(q+1)) e_prev^(0.4/(q+1)) within [0.2 h, 2 h] for the
extrapolation order q in use (``StepControl.next_step``), not above h right after a rejection.

Sampled components (a sample period from the system) are met exactly at every sample instant;
their inputs are given the actual values (they sample them), and inputs fed by them are held
(piecewise constant), neither counted in the error. What they feed through other components
jumps with each new sample: such a step is judged on the values with the old samples.
Integer and Boolean connections are discrete signals: exchanged as they are at communication
points, never extrapolated or counted in the error; a step over which one changes ends at the
change (an output of a co-simulation FMU changes only at communication points) and is judged,
like a new sample, on the values with the discrete outputs still at their old values.

Limits: the estimate sees the coupling only (each FMU keeps its own integration error); an event
inside a step that leaves the interface smooth at the communication points is not seen. See
docs/master.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from cosim.master.algorithms import MAX_STEPS, Algorithm, Step, StepFailure, step_count
from cosim.master.coupling import Coupling
from cosim.master.errors import SystemValidationError

_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 2.0
#: Iterations of a step at the smallest step whose error estimate is above 1 (``AdaptiveCoupling.iterate``).
ITERATIONS = 20
# 2-point Gauss-Legendre nodes on [0, 1]: the mean of a cubic over the step, exactly
_GAUSS = (0.5 - math.sqrt(3) / 6, 0.5 + math.sqrt(3) / 6)


@dataclass(frozen=True)
class StepControl:
    """Settings of the adaptive algorithm: tolerances of the error estimate (rtol relative to each
    input's peak, atol [the input's unit]), step bounds [s], extrapolation order (0-3); the first
    step is the system's step size, within the bounds."""

    rtol: float = 1e-3
    atol: float = 1e-5
    min_step: float = 1e-8
    max_step: float = 0.1
    order: int = 1

    def problems(self) -> list[str]:
        """Every setting out of its range, as a sentence naming the setting."""
        found = [f"{name} = {value!r}: must be a finite number > 0" for name, value in
                 (("rtol", self.rtol), ("atol", self.atol), ("min_step", self.min_step), ("max_step", self.max_step))
                 if not (math.isfinite(value) and value > 0)]
        if not found and self.min_step > self.max_step:
            found.append(f"min_step = {self.min_step:g} s is above max_step = {self.max_step:g} s")
        if self.order not in (0, 1, 2, 3):
            found.append(f"order = {self.order!r}: the extrapolation order must be 0, 1, 2 or 3")
        return found

    def next_step(self, h: float, error: float, previous: float, order: int, grow: bool = True) -> float:
        """The step [s] after a step of h with scaled error ``error`` (accepted or not), the
        accepted step before it having had ``previous``: a PI controller (Gustafsson), which damps
        the grow-reject cycles of a step at its stability limit. It does not grow unless ``grow``
        (false right after a rejection)."""
        k = order + 1.0
        if error == 0.0:
            factor = _MAX_FACTOR
        else:
            factor = _SAFETY * error ** (-0.7 / k) * max(previous, 1e-4) ** (0.4 / k)
            factor = min(_MAX_FACTOR, max(_MIN_FACTOR, factor))
        if not grow:
            factor = min(factor, 1.0)
        return min(self.max_step, max(self.min_step, h * factor))


def _weights(times: list[float], at: float) -> list[float]:
    """Lagrange weights of the polynomial through ``times`` [s], evaluated at ``at`` [s]."""
    weights = []
    for j, tj in enumerate(times):
        w = 1.0
        for i, ti in enumerate(times):
            if i != j:
                w *= (at - ti) / (tj - ti)
        weights.append(w)
    return weights


class AdaptiveCoupling:
    """The adaptive step over a ``Coupling``: extrapolated inputs, the error estimate, and the
    history of actual input values it extrapolates from.

    ``sampled`` names the components with a sample period. Call ``attempt(t, h)`` for a step,
    then ``accept(t + h)`` or roll the slaves back and call ``reject()``.
    """

    def __init__(self, coupling: Coupling, control: StepControl, sampled: set[str]):
        self.coupling, self.control = coupling, control
        self.order_in_use = 0
        # per component: the positions of its Integer and Boolean outputs (exchanged as they are, never judged)
        types = {n: getattr(coupling.slaves[n], "types", {}) for n in coupling.order}
        self.discrete = {n: [k for k, o in enumerate(coupling.outputs[n]) if types[n].get(o, "Real") != "Real"]
                         for n in coupling.order}
        # per component: which connected inputs are extrapolated and counted in the error
        self.smooth = {n: np.array([n not in sampled and src not in sampled and i not in self.discrete[src]
                                    for src, i in coupling.sources[n]], dtype=bool) for n in coupling.order}
        self.sampled = set(sampled)
        self.feedthrough = [n for n in coupling.order if n in coupling.feedthrough]
        self._jump: dict[str, np.ndarray] | None = None
        self.history: list[tuple[float, dict[str, np.ndarray]]] = []
        self.peak = {n: np.zeros(len(coupling.inputs[n])) for n in coupling.order}
        self._saved_latest: dict[str, list[float]] = {}
        self.non_finite: tuple[str, str, float] | None = None   # of the last attempt, before feed-through

    def start(self, t: float) -> None:
        """Take the interface values after initialization as the first point of the history."""
        self.history = [(t, self._actual())]
        self._update_peaks(self.history[0][1])

    def _actual(self) -> dict[str, np.ndarray]:
        return {n: np.array(self.coupling.inputs_for(n), dtype=float) for n in self.coupling.order}

    def _update_peaks(self, values: dict[str, np.ndarray]) -> None:
        for n, v in values.items():
            np.maximum(self.peak[n], np.abs(v), out=self.peak[n])

    def _extrapolate(self, at: list[float]) -> dict[str, np.ndarray]:
        """Per component, the mean of the extrapolated inputs over the times ``at`` [s]."""
        times = [t for t, _ in self.history]
        weights = np.mean([_weights(times, s) for s in at], axis=0)
        return {n: sum(w * values[n] for w, (_, values) in zip(weights, self.history)) for n in self.coupling.order}

    def attempt(self, t: float, h: float) -> float:
        """Step every slave from t over h [s]; return the scaled error estimate of the step.

        When a sampled component's outputs changed over the step (a new sample), they jump, and
        so does everything they feed through: the estimate then judges the values with the
        sampled outputs still at their old values, and ``accept`` shifts the history by the
        jump, so that the next extrapolation keeps its slope."""
        coupling = self.coupling
        self._saved_latest = dict(coupling.latest)
        self.order_in_use = len(self.history) - 1
        held = self._extrapolate([t + g * h for g in _GAUSS]) if self.order_in_use else self.history[-1][1]
        current = self.history[-1][1]
        self._end = self._step(t, h, held)
        judged, self._jump, saved = self._end, None, self._saved_latest
        sampled_now = [n for n in self.sampled if coupling.latest[n] != saved[n]]
        switched = {n: changed for n in coupling.order if n not in self.sampled
                    for changed in [[k for k in self.discrete[n] if coupling.latest[n][k] != saved[n][k]]] if changed}
        if sampled_now or switched:              # the same t + h with the old samples and discrete values
            fresh = dict(coupling.latest)
            coupling.latest.update({n: saved[n] for n in sampled_now})
            coupling.latest.update({n: self._old_discrete(n, coupling.latest[n], switched) for n in switched})
            for n in self.feedthrough:
                if n not in self.sampled:
                    coupling.set_inputs(n, coupling.inputs_for(n))
                    coupling.latest[n] = self._old_discrete(n, coupling.read[n](), switched)
            judged = self._actual()
            self._jump = {n: self._end[n] - judged[n] for n in coupling.order}
            coupling.latest = fresh
            coupling.refresh(self.feedthrough)   # and the inputs back at the actual values
        predicted = self._extrapolate([t + h]) if self.order_in_use else current
        return self._scaled_difference(predicted, judged)

    def _step(self, t: float, h: float, held: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Step every slave from t over h [s] with its smooth inputs at ``held`` (the others at their
        actual values at t), read the outputs, and return the actual inputs at t + h after the
        feed-through pass; ``non_finite`` names an output that became NaN or infinite, before
        that pass spreads it."""
        coupling, current = self.coupling, self.history[-1][1]
        for n in coupling.order:
            coupling.set_inputs(n, np.where(self.smooth[n], held[n], current[n]).tolist())
            coupling.do_step[n](t, h)
        coupling.latest = {n: coupling.read[n]() for n in coupling.order}
        self.non_finite = coupling.first_non_finite()
        coupling.refresh(self.feedthrough)     # t + h values through direct feed-through
        return self._actual()

    def _old_discrete(self, n: str, values: list[float], switched: Mapping[str, list[int]]) -> list[float]:
        """``values`` of n's outputs with those of its discrete outputs that ``switched`` over the
        step set back to their values before it."""
        if n not in switched:
            return values
        return [self._saved_latest[n][k] if k in switched[n] else v for k, v in enumerate(values)]

    def _scaled_difference(self, expected: dict[str, np.ndarray], actual: dict[str, np.ndarray]) -> float:
        """The largest |expected - actual| over the smooth inputs, each scaled by
        atol + rtol * max(peak, |actual|); inf if a value is not finite (a NaN or inf reached an
        input: the step shrinks onto it)."""
        error = 0.0
        for n in self.coupling.order:
            if self.smooth[n].any():
                worst = float(np.max(self._scaled(n, expected, actual)))
                if not math.isfinite(worst):
                    return math.inf
                error = max(error, worst)
        return error

    def _scaled(self, n: str, expected: dict[str, np.ndarray], actual: dict[str, np.ndarray]) -> np.ndarray:
        """|expected - actual| of n's smooth inputs, each scaled by atol + rtol * max(peak, |actual|)."""
        scale = self.control.atol + self.control.rtol * np.maximum(self.peak[n], np.abs(actual[n]))
        return np.abs(expected[n] - actual[n])[self.smooth[n]] / scale[self.smooth[n]]

    def worst_input(self, expected: dict[str, np.ndarray], actual: dict[str, np.ndarray]) -> tuple[str, str]:
        """(component, input) with the largest scaled difference of ``_scaled_difference``."""
        scores = {}
        for n in self.coupling.order:
            smooth_inputs = [name for name, smooth in zip(self.coupling.inputs[n], self.smooth[n]) if smooth]
            scores.update(zip(((n, name) for name in smooth_inputs), self._scaled(n, expected, actual)))
        return max(scores, key=scores.get)

    def iterate(self, t: float, h: float, states: Mapping) -> tuple[float, tuple[str, str] | None]:
        """Redo the step from t over h [s] until the coupling is consistent: each time the slaves
        are set back to ``states``, every smooth input is held at the mean of its actual values
        at t and (the last iterate of) t + h, and the t + h values are read again. Returns the
        scaled change of the t + h values at the last of at most ``ITERATIONS`` iterations
        (<= 1: converged; the step then stands as the attempt it replaces) and, if it did not
        converge, the (component, input) that moved most."""
        coupling, current, end = self.coupling, self.history[-1][1], self._end
        change = math.inf
        for _ in range(ITERATIONS):
            for n in coupling.order:
                coupling.slaves[n].set_state(states[n])
            previous, end = end, self._step(t, h, {n: 0.5 * (current[n] + end[n]) for n in coupling.order})
            change = self._scaled_difference(previous, end)
            if change <= 1.0 or not math.isfinite(change):
                break
        self._end = end
        return change, None if change <= 1.0 else self.worst_input(previous, end)

    def accept(self, t_end: float) -> None:
        """Keep the step that ended at ``t_end`` [s]: its actual values join the history (after
        a sample instant, the earlier points shifted by the jump there)."""
        if self._jump is not None:
            self.history = [(t, {n: v + self._jump[n] for n, v in values.items()}) for t, values in self.history]
        self.history.append((t_end, self._end))
        del self.history[:-(self.control.order + 1)]
        self._update_peaks(self._end)

    def reject(self) -> None:
        """Forget the step (the caller has rolled the slaves back)."""
        self.coupling.latest = self._saved_latest


def sample_instants_after(t: float, periods: Mapping[str, float], stop: float) -> float:
    """The first sample instant k * period [s] of any component after ``t`` (within 1e-9 of a
    period counts as at it), or ``stop`` if none comes before it."""
    following = [(math.floor(t / p + 1e-9) + 1) * p for p in periods.values()]
    return min([stop, *following])


def landing(t: float, h: float, event: float, min_step: float) -> float:
    """Where a step of h from t [s] ends: at ``event`` if it would end within ``min_step`` of it
    or beyond it (no sliver of a step before an event), else at t + h."""
    return event if t + h >= event - min_step else t + h


class Adaptive(Algorithm):
    """Steps of the error estimate (``AdaptiveCoupling``), each rejected one rolled back and
    retried, meeting every instant k * period of ``sample_periods`` (component -> period [s]).
    With a slave that cannot vary its step: steps of ``step_size`` [s], none rejected. Slaves
    that cannot get/set their state get no rejections either: each step only sets the next one."""

    name = "adaptive"
    recorded = ("rejections",)

    def __init__(self, step_size: float, control: StepControl | None = None,
                 sample_periods: Mapping[str, float] | None = None):
        super().__init__(step_size)
        self.control = control or StepControl()
        self.periods = {n: p for n, p in (sample_periods or {}).items() if p > 0}

    def problems(self, coupling: Coupling, start_time: float, stop_time: float) -> list[str]:
        found = [f"adaptive step control: {p}" for p in self.control.problems()]
        self.fixed = [n for n, s in coupling.slaves.items() if not getattr(s, "can_vary_step", True)]
        self.n_fixed = 0
        if self.fixed:
            try:
                self.n_fixed = step_count(start_time, stop_time, self.step_size)
            except SystemValidationError as err:
                found += err.problems
        elif not found and (stop_time - start_time) / self.control.max_step > MAX_STEPS:
            found.append(f"{stop_time - start_time:.3g} s in steps of at most {self.control.max_step:g} s: "
                         f"more than {MAX_STEPS:.0e} steps; use a longer max step or a shorter run")
        return found

    def start(self, coupling: Coupling, start_time: float, stop_time: float) -> None:
        super().start(coupling, start_time, stop_time)
        control = self.control
        self.adaptive = AdaptiveCoupling(coupling, control, set(self.periods))
        self.adaptive.start(start_time)
        self.rollback = not self.n_fixed and all(s.can_get_set_state for s in coupling.slaves.values())
        self.h = self.step_size if self.n_fixed else min(max(self.step_size, control.min_step), control.max_step)
        self.previous, self.forced, self.iterated, self.accepted = 1.0, 0, 0, 0

    def finished(self, t: float) -> bool:
        return self.accepted >= self.n_fixed if self.n_fixed else t >= self.stop_time

    def step(self, t: float) -> Step:
        coupling, control, adaptive = self.coupling, self.control, self.adaptive
        slaves = coupling.slaves
        rejected = 0
        while True:
            if self.n_fixed:
                end = event = self.start_time + (self.accepted + 1) * self.step_size
            else:
                event = sample_instants_after(t, self.periods, self.stop_time)
                end = landing(t, self.h, event, control.min_step)
            if self.accepted + 1 + rejected > MAX_STEPS:
                raise StepFailure(f"more than {MAX_STEPS:.0e} steps")
            states = {n: slaves[n].get_state() for n in coupling.order} if self.rollback else {}
            try:
                error = adaptive.attempt(t, end - t)
                proposal = control.next_step(end - t, error, self.previous, adaptive.order_in_use, grow=not rejected)
                shorter = self.n_fixed == 0 and landing(t, proposal, event, control.min_step) < end
                retry = error > 1.0 and self.rollback and shorter
                if retry:
                    for n in coupling.order:
                        slaves[n].set_state(states[n])
                    adaptive.reject()
                elif error > 1.0 and self.rollback and math.isfinite(error):   # at the smallest step
                    error, worst = adaptive.iterate(t, end - t, states)
                    if worst is not None:
                        raise StepFailure(self._not_met(t, end - t, error, worst), *worst)
                    self.iterated += 1
            finally:
                coupling.free_states(states)
            if not retry:
                break
            rejected += 1
            self.h = proposal
        self.forced += error > 1.0
        self.previous = error
        adaptive.accept(end)
        if not self.n_fixed:
            self.h = max(proposal, self.h) if end - t < self.h else proposal   # landing on an event keeps the step
        self.accepted += 1
        return Step(end, rejections=rejected, non_finite=adaptive.non_finite)

    def _not_met(self, t: float, h: float, change: float, worst: tuple[str, str]) -> str:
        """Why the step from t over h [s] failed: what moved, and what to change."""
        component, variable = worst
        source = next(f"{src}.{self.coupling.outputs[src][i]}" for (src, i), name
                      in zip(self.coupling.sources[component], self.coupling.inputs[component]) if name == variable)
        return (f"the coupling error stays above the tolerance at the smallest step ({h:g} s from t = {t:.9g} s): "
                f"iterating the step {ITERATIONS} times with rollback left the connection {source} -> "
                f"{component}.{variable} moving by {change:.3g} x its tolerance; a feed-through loop the FMUs do "
                f"not declare, or a coupling too stiff for this step, does this: lower --min-step, loosen "
                f"--rtol/--atol, or use the iterative algorithm with a shorter --step")

    def warnings(self) -> list[str]:
        said = []
        if self.n_fixed:
            said.append(f"{', '.join(self.fixed)} cannot vary the communication step: the adaptive algorithm "
                        f"stepped at a fixed {self.step_size:g} s, no step rejected")
        elif not self.rollback:
            no_state = [n for n, s in self.coupling.slaves.items() if not s.can_get_set_state]
            said.append(f"{', '.join(no_state)} cannot get/set its state: the adaptive algorithm "
                        "rejected no step (each error estimate only set the next step)")
        if self.forced:
            said.append(f"{self.forced} step(s) accepted with an error estimate above 1"
                        + (f" at the smallest step {self.control.min_step:g} s" if self.rollback else ""))
        if self.iterated:
            said.append(f"{self.iterated} step(s) at the smallest step {self.control.min_step:g} s met the tolerance "
                        "only by iterating the coupling to a fixed point (rolled back and repeated)")
        return said
