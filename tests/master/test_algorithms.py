"""The algorithms on mock slaves, through the same execution loop as FMUs: call sequences,
time stamps, lag, convergence, rollback, failures, and the adaptive algorithm's steps (no FMU, no
build)."""

import inspect
import math

import numpy as np
import pytest
from fmpy.model_description import ModelDescription, ScalarVariable, Unknown

from cosim.master import (
    AlgebraicLoopError,
    Connection,
    Coupling,
    FmuCallError,
    SimulationError,
    Slave,
    SystemValidationError,
    run,
)
from cosim.master.adaptive import StepControl
from cosim.master.algorithms import GaussSeidel, Step
from cosim.master.fmu_slave import FmuSlave
from cosim.master.graph import execution_order
from cosim.master.system import Component, System

FIXED_STEP = ("jacobi", "gauss-seidel", "iterative")


class Mock:
    """A Slave that appends every call to ``calls`` (shared by the mocks of a run) as a tuple
    (slave, function, arguments...). ``values`` holds every variable by name; ``model(mock, t, h)``
    advances it over a step (``clock`` is the time reached [s]); ``output(mock)`` gives the outputs
    (default: their entries in ``values``)."""

    def __init__(self, name, calls, outputs=("y",), model=None, output=None, values=None,
                 can_get_set_state=True, fail_at=None):
        self.name, self.calls = name, calls
        self.outputs = list(outputs)
        self.units = dict.fromkeys(self.outputs, "m")
        self.can_get_set_state = can_get_set_state
        self.values = {**dict.fromkeys(self.outputs, 0.0), **(values or {})}
        self.model, self.output, self.fail_at = model, output, fail_at
        self.clock = None
        self.live_states = {}                 # token -> snapshot, between get_state and free_state
        self.closed = False

    def log(self, *call):
        self.calls.append((self.name, *call))

    def instantiate(self, start_time, stop_time):
        self.log("instantiate", start_time, stop_time)
        self.clock = start_time

    def set_start_values(self, values):
        self.log("set_start_values", dict(values))
        self.values.update(values)

    def enter_initialization(self):
        self.log("enter_initialization")

    def exit_initialization(self):
        self.log("exit_initialization")

    def get_real(self, names):
        self.log("get_real", list(names))
        return [self.values[n] for n in names]

    def current_outputs(self):
        return list(self.output(self)) if self.output else [self.values[o] for o in self.outputs]

    def make_reader(self, names):
        assert list(names) == self.outputs
        self.log("make_reader", list(names))

        def read():
            values = self.current_outputs()
            self.log("get", values)
            return values
        return read

    def make_writer(self, names):
        self.log("make_writer", list(names))

        def write(data):
            self.log("set", dict(zip(names, data, strict=True)))
            self.values.update(zip(names, data, strict=True))
        return write

    def make_stepper(self):
        self.log("make_stepper")

        def do_step(t, h):
            self.log("do_step", t, h)
            if self.fail_at is not None and t >= self.fail_at:
                raise FmuCallError("fmi2DoStep", 3, self.name, [f"[error] {self.name} failed at {t}"])
            if self.model:
                self.model(self, t, h)
            self.clock = t + h
        return do_step

    def get_state(self):
        self.log("get_state")
        token = object()
        self.live_states[token] = (dict(self.values), self.clock)
        return token

    def set_state(self, state):
        self.log("set_state")
        values, clock = self.live_states[state]      # KeyError for a state never taken or freed
        self.values, self.clock = dict(values), clock

    def free_state(self, state):
        self.log("free_state")
        del self.live_states[state]

    def close(self):
        self.log("close")
        self.closed = True


def functions(calls):
    """(slave, function) of every call."""
    return [(c[0], c[1]) for c in calls]


def source(name, calls, f, **kwargs):
    """Output y = f(t) at the time it has reached."""
    return Mock(name, calls, output=lambda m: [f(m.clock)], **kwargs)


def sink(name, calls, **kwargs):
    """Output y = the input u it was stepped with."""
    return Mock(name, calls, model=lambda m, t, h: m.values.update(y=m.values["u"]), values={"u": 0.0}, **kwargs)


def first_order(name, calls, a, b, x0):
    """x' = a x + b u, y = x, integrated exactly over a step with u held (as an FMU would)."""
    def model(m, t, h):
        decay = math.exp(a * h)
        m.values["y"] = decay * m.values["y"] + (decay - 1.0) / a * b * m.values["u"]
    return Mock(name, calls, model=model, values={"y": x0, "u": 0.0})


OPENED = ("coupling", "opened")


def couple(slaves, connections, order=None, links=()):
    """A Coupling of ``slaves`` (in this order) that appends OPENED to their calls when it is open."""
    coupling = Coupling({s.name: s for s in slaves}, [Connection(*c) for c in connections],
                        order or [s.name for s in slaves], [Connection(*link) for link in links])
    calls, open_ = slaves[0].calls, coupling.open

    def open_and_mark(*args):
        open_(*args)
        calls.append(OPENED)
    coupling.open = open_and_mark
    return coupling


def init_calls(calls):
    return calls[:calls.index(OPENED)]


def step_calls(calls):
    """The calls between the initialization and the first close: the steps."""
    return calls[calls.index(OPENED) + 1:next(i for i, c in enumerate(calls) if c[1] == "close")]


def loop_pair(calls):
    """a.y -> b.u and b.y -> a.u, both without feed-through."""
    a = first_order("a", calls, -1.0, 1.0, 1.0)
    b = first_order("b", calls, -1.0, -1.0, 0.0)
    return couple([a, b], [("a", "y", "b", "u"), ("b", "y", "a", "u")])


# ------------------------------------------------------------------------------ call sequences

def test_mock_and_fmu_slave_have_every_member_of_the_protocol():
    calls = []
    assert isinstance(Mock("a", calls), Slave)
    methods = [name for name, member in vars(Slave).items() if callable(member) and not name.startswith("_")]
    assert len(methods) == 12
    assert all(callable(getattr(FmuSlave, name, None)) for name in methods)
    assert all(f"self.{attribute} = " in inspect.getsource(FmuSlave.__init__) for attribute in Slave.__annotations__)


def test_initialization_sequence_and_rounds_propagate_initial_outputs():
    """A feed-through chain listed against the flow needs one round per component to settle."""
    calls = []
    a = Mock("a", calls, values={"y": 5.0})
    plus = {n: Mock(n, calls, output=lambda m: [m.values["u"] + 1.0], values={"u": 0.0}) for n in ("b", "c")}
    coupling = couple([plus["c"], plus["b"], a], [("a", "y", "b", "u"), ("b", "y", "c", "u")])
    result = run(coupling, "jacobi", 0.0, 1.0, 1.0)
    assert (result["a.y"][0], result["b.y"][0], result["c.y"][0]) == (5.0, 6.0, 7.0)
    init = init_calls(calls)
    order = ["c", "b", "a"]
    assert functions(init) == (
        [(n, f) for n in order for f in ("instantiate", "set_start_values", "enter_initialization")]
        + [(n, "exit_initialization") for n in order]
        + [(n, f) for f in ("make_reader", "make_writer", "make_stepper") for n in order]
        + [(n, "get") for n in order]
        + 3 * [("c", "set"), ("c", "get"), ("b", "set"), ("b", "get"), ("a", "get")])
    assert calls[0] == ("c", "instantiate", 0.0, 1.0)
    assert [c[2] for c in init if c[:2] == ("c", "set")] == [{"u": 1.0}, {"u": 6.0}, {"u": 6.0}]


def test_jacobi_steps_all_then_reads_all_then_sets_all():
    calls = []
    run(loop_pair(calls), "jacobi", 0.0, 0.3, 0.1)
    per_step = [("a", "do_step"), ("b", "do_step"), ("a", "get"), ("b", "get"), ("a", "set"), ("b", "set")]
    assert functions(step_calls(calls)) == 3 * per_step
    assert functions(calls)[-2:] == [("a", "close"), ("b", "close")]


def test_gauss_seidel_sets_steps_and_reads_one_slave_after_the_other():
    calls = []
    run(loop_pair(calls), "gauss-seidel", 0.0, 0.3, 0.1)
    per_step = [("a", "set"), ("a", "do_step"), ("a", "get"), ("b", "set"), ("b", "do_step"), ("b", "get")]
    assert functions(step_calls(calls)) == 3 * per_step


def test_iterative_rolls_back_every_iteration_and_frees_the_states():
    calls = []
    result = run(loop_pair(calls), "iterative", 0.0, 0.3, 0.1)
    first = [("a", "set"), ("a", "do_step"), ("b", "set"), ("b", "do_step"), ("a", "get"), ("b", "get"),
             ("a", "set"), ("a", "get"), ("b", "set"), ("b", "get"), ("a", "set"), ("b", "set")]
    expected = []
    for count in result.iterations:
        expected += [("a", "get_state"), ("b", "get_state"), *first]
        expected += (count - 1) * [("a", "set_state"), ("b", "set_state"), *first]
        expected += [("a", "free_state"), ("b", "free_state")]
    assert result.iterations.min() >= 2
    assert functions(step_calls(calls)) == expected


def test_iterative_steps_with_the_midpoint_of_the_interface_values():
    """Each iteration's input is the mean of the input at t_k and the last guess for t_{k+1}; the first
    guess extrapolates the change over the previous step."""
    calls = []
    run(loop_pair(calls), "iterative", 0.0, 0.2, 0.1)
    steps, sets = [], None
    for c in step_calls(calls):
        if c[:2] == ("a", "get_state"):
            steps.append(sets := [])
        elif c[:2] == ("b", "set"):
            sets.append(c[2]["u"])
    start, change = 1.0, 0.0                        # b.u = a.y after initialization; no change yet
    for sets in steps:
        guesses = sets[2::3]                        # the t_{k+1} values set at the end of each iteration
        assert sets[0] == 0.5 * (start + (start + change))
        for midpoint, guess in zip(sets[3::3], guesses, strict=False):
            assert midpoint == 0.5 * (start + guess)
        start, change = guesses[-1], guesses[-1] - start
    assert len(steps) == 2 and change != 0.0


# ------------------------------------------------------------------------------ execution order

def feed_through(direct: bool):
    """Model description with input u and output y, y depending on u directly or not at all."""
    u, y = (ScalarVariable(name=n, valueReference=i, type="Real", causality=c)
            for i, (n, c) in enumerate([("u", "input"), ("y", "output")]))
    return ModelDescription(modelVariables=[u, y], outputs=[Unknown(variable=y, dependencies=None if direct else [])])


def test_execution_order_puts_feed_through_after_its_sources():
    system = System("s", "s.ssd", {n: Component(n, f"{n}.fmu") for n in "bca"},
                    [Connection("a", "y", "c", "u"), Connection("c", "y", "b", "u"), Connection("b", "y", "a", "u")])
    descriptions = {"a": feed_through(False), "b": feed_through(True), "c": feed_through(True)}
    assert execution_order(system, descriptions) == ["a", "c", "b"]
    descriptions["a"] = feed_through(True)        # no dependencies declared: y depends on every input
    with pytest.raises(AlgebraicLoopError, match=r"algebraic loop: (\w\.y -> ){3}\w\.y"):
        execution_order(system, descriptions)


# ------------------------------------------------------------------------------ time

@pytest.mark.parametrize("algorithm", FIXED_STEP)
def test_time_counts_in_whole_steps_from_t0(algorithm):
    calls = []
    t0, h, n = 0.1, 1e-3, 700
    coupling = couple([source("s", calls, lambda t: 2.0 * t), sink("k", calls)], [("s", "y", "k", "u")])
    result = run(coupling, algorithm, t0, 0.8, h)
    steps = [c[2] for c in calls if c[:2] == ("s", "do_step")]
    distinct = list(dict.fromkeys(steps))           # the iterative algorithm repeats a step per iteration
    assert distinct == [t0 + k * h for k in range(n)]
    assert all(c[3] == h for c in calls if c[1] == "do_step")
    assert result.t.tolist() == [t0 + k * h for k in range(n + 1)]
    assert result["s.y"][0] == 2.0 * t0                 # t0 recorded before the first step
    assert calls[0] == ("s", "instantiate", t0, 0.8)     # the stop time as given


def test_last_step_ends_at_the_stop_time():
    calls = []
    coupling = couple([source("s", calls, lambda t: t)], [])
    result = run(coupling, "jacobi", 0.5, 2.0, 0.125)
    *_, (_, _, t, h) = [c for c in calls if c[1] == "do_step"]
    assert t + h == 2.0 and result.t[-1] == 2.0 and result["s.y"][-1] == 2.0
    assert len(result.t) == 13


def test_stop_time_off_the_step_grid_is_refused_before_any_call():
    calls = []
    with pytest.raises(SystemValidationError, match="not start time \\+ a whole number of steps"):
        run(couple([source("s", calls, lambda t: t)], []), "jacobi", 0.0, 0.25, 0.1)
    assert functions(calls) == [("s", "close")]


# ------------------------------------------------------------------------------ coupling

def f(t):
    return 3.0 * t + 1.0


def test_jacobi_lags_one_step_per_link():
    calls = []
    result = run(couple([source("s", calls, f), sink("k", calls)], [("s", "y", "k", "u")]), "jacobi", 0.0, 1.0, 0.25)
    t = result.t
    assert result["k.y"][1:].tolist() == [f(tk) for tk in t[:-1]]           # at step k the sink saw f(t_k)


def test_gauss_seidel_takes_the_newest_values():
    calls = []
    downstream = couple([source("s", calls, f), sink("k", calls)], [("s", "y", "k", "u")], order=["s", "k"])
    upstream = couple([source("s", calls, f), sink("k", calls)], [("s", "y", "k", "u")], order=["k", "s"])
    after = run(downstream, "gauss-seidel", 0.0, 1.0, 0.25)
    before = run(upstream, "gauss-seidel", 0.0, 1.0, 0.25)
    assert after["k.y"][1:].tolist() == [f(tk + 0.25) for tk in after.t[:-1]]   # source stepped first: t_{k+1}
    assert before["k.y"][1:].tolist() == [f(tk) for tk in before.t[:-1]]       # source not yet stepped: t_k


def test_iterative_converges_to_the_trapezoidal_fixed_point_and_is_second_order():
    """x1' = -x1 + x2, x2' = -x2 - x1 from (1, 0): x1 = exp(-t) cos t, x2 = -exp(-t) sin t."""
    errors = {}
    gauss_seidel = run(loop_pair([]), "gauss-seidel", 0.0, 2.0, 0.1)
    for h in (0.1, 0.05):
        result = run(loop_pair([]), "iterative", 0.0, 2.0, h)
        x1, x2 = result["a.y"], result["b.y"]
        e, g = math.exp(-h), 1.0 - math.exp(-h)                     # exact step with the input held
        # x1' = e x1 + g (x2 + x2')/2 and x2' = e x2 - g (x1 + x1')/2, solved for (x1', x2')
        matrix = np.array([[1.0, -g / 2], [g / 2, 1.0]])
        for k in range(len(result.t) - 1):
            rhs = [e * x1[k] + g / 2 * x2[k], e * x2[k] - g / 2 * x1[k]]
            assert np.allclose(np.linalg.solve(matrix, rhs), [x1[k + 1], x2[k + 1]], rtol=0, atol=1e-9)
        assert result.iterations.max() <= 20 and len(result.iterations) == len(result.t) - 1
        exact = np.exp(-result.t) * np.cos(result.t)
        errors[h] = np.max(np.abs(x1 - exact))
    assert errors[0.1] < 1e-3
    assert 3.5 < errors[0.1] / errors[0.05] < 4.5
    assert np.max(np.abs(gauss_seidel["a.y"] - np.exp(-gauss_seidel.t) * np.cos(gauss_seidel.t))) > 10 * errors[0.1]


def test_iterative_rollback_restores_the_state_taken_before_the_step():
    calls, seen = [], {}                  # (y, clock) of 'a' at each of its do_steps, by step start time
    a = first_order("a", calls, -1.0, 1.0, 1.0)
    b = first_order("b", calls, -1.0, -1.0, 0.0)
    advance = a.model

    def recording(m, t, h):
        seen.setdefault(t, []).append((m.values["y"], m.clock))
        advance(m, t, h)
    a.model = recording
    result = run(couple([a, b], [("a", "y", "b", "u"), ("b", "y", "a", "u")]), "iterative", 0.0, 0.2, 0.1)
    for k, t in enumerate(result.t[:-1]):
        assert len(seen[t]) == result.iterations[k] >= 2
        assert set(seen[t]) == {(result["a.y"][k], t)}          # every iteration starts from y(t_k) at t_k
    assert a.live_states == {} and b.live_states == {}           # every state freed


def test_iterative_without_a_fixed_point_names_the_input_and_keeps_the_result():
    """'wild' feeds itself with gain 3 from t = 0.2 s on: the iteration diverges there."""
    calls = []
    wild = Mock("wild", calls, values={"u_calm": 0.0, "u": 0.0},
                model=lambda m, t, h: m.values.update(y=1.0 + (3.0 if t >= 0.2 else 0.1) * m.values["u"]))
    calm = source("calm", calls, lambda t: 1.0)
    coupling = couple([calm, wild], [("calm", "y", "wild", "u_calm"), ("wild", "y", "wild", "u")])
    with pytest.raises(SimulationError) as err:
        run(coupling, "iterative", 0.0, 1.0, 0.1, max_iterations=12)
    e = err.value
    assert (e.component, e.variable, e.time) == ("wild", "u", 0.2)
    assert "no fixed point within 12 iterations" in str(e)
    assert e.result.t.tolist() == [0.0, 0.1, 0.2] and len(e.result.iterations) == 2
    assert sum(1 for c in calls if c[:2] == ("wild", "do_step") and c[2] == 0.2) == 12
    assert wild.live_states == {} and wild.closed and calm.closed


def test_iterative_needs_state_rollback():
    calls = []
    coupling = couple([Mock("a", calls), Mock("b", calls, can_get_set_state=False)], [])
    with pytest.raises(SystemValidationError, match="component 'b' cannot get/set its FMU state"):
        run(coupling, "iterative", 0.0, 1.0, 0.5)
    assert functions(calls) == [("a", "close"), ("b", "close")]


# ------------------------------------------------------------------------------ failures

@pytest.mark.parametrize("algorithm", FIXED_STEP)
def test_slave_failing_mid_run_keeps_the_results_and_closes_every_slave(algorithm):
    calls = []
    a = source("a", calls, lambda t: t)
    b = sink("b", calls, fail_at=0.3)
    c = sink("c", calls)
    with pytest.raises(SimulationError) as err:
        run(couple([a, b, c], [("a", "y", "b", "u"), ("b", "y", "c", "u")]), algorithm, 0.0, 1.0, 0.1)
    e = err.value
    assert (e.component, e.variable, e.time) == ("b", None, 3 * 0.1)
    assert "fmi2DoStep returned error in 'b'" in str(e) and e.fmu_log == ["[error] b failed at 0.30000000000000004"]
    assert e.result.t.tolist() == [k * 0.1 for k in range(4)]
    assert e.result["a.y"].tolist() == [k * 0.1 for k in range(4)]
    assert [a.closed, b.closed, c.closed] == [True, True, True]
    assert functions(calls)[-3:] == [("a", "close"), ("b", "close"), ("c", "close")]


def test_failure_during_initialization_closes_every_slave():
    calls = []
    bad = Mock("bad", calls)

    def enter():
        raise FmuCallError("fmi2EnterInitializationMode", 3, "bad", ["[error] no"])
    bad.enter_initialization = enter
    good = Mock("good", calls)
    with pytest.raises(SimulationError, match="during initialization") as err:
        run(couple([good, bad], []), "jacobi", 0.0, 1.0, 0.5)
    assert (err.value.component, err.value.time, err.value.result) == ("bad", 0.0, None)
    assert good.closed and bad.closed


def test_a_slave_failing_to_close_does_not_keep_the_others_open():
    calls = []
    a, b = Mock("a", calls), Mock("b", calls)

    def close():
        raise RuntimeError("cannot close")
    a.close = close
    result = run(couple([a, b], []), "jacobi", 0.0, 1.0, 0.5)
    assert b.closed and len(result.t) == 3


def gain_after_source(calls, declared, order=("g", "s")):
    """g outputs 2 u; its u comes from the source s = sin(3 t). ``declared``: what g says its
    output depends on directly; ``order``: the execution order it was given."""
    gain = Mock("g", calls, output=lambda m: [2.0 * m.values["u"]], values={"u": 0.0})
    gain.declared_feedthrough, gain.has_feedthrough = {"y": set(declared)}, bool(declared)   # as an FmuSlave has
    return couple([gain, source("s", calls, lambda t: math.sin(3.0 * t))], [("s", "y", "g", "u")], list(order))


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "adaptive"])
def test_an_undeclared_feedthrough_is_measured_named_and_used(algorithm):
    """g declares no feed-through, so it stays before its source in the order: Gauss-Seidel would
    give it s's output one step late, and the adaptive feed-through pass would skip it. The probe
    finds the dependency before the first step, warns once, and the run is that of a g that
    declares it (ordered after s); without the probe it is not."""
    declared = run(gain_after_source([], {"u"}, order=("s", "g")), algorithm, 0.0, 1.0, 0.1, probe=False)
    calls = []
    probed = run(gain_after_source(calls, set()), algorithm, 0.0, 1.0, 0.1)
    trusted = run(gain_after_source([], set()), algorithm, 0.0, 1.0, 0.1, probe=False)
    assert probed.warnings[:1] == ["component 'g': output 'y' depends directly on input 'u' (measured before the "
                                   "first step), which its modelDescription does not declare; the master orders "
                                   "and propagates by the measured dependency"]
    assert probed.t.tolist() == declared.t.tolist() and probed["g.y"].tolist() == declared["g.y"].tolist()
    assert trusted["g.y"].tolist() != declared["g.y"].tolist()
    state_calls = [c[:2] for c in init_or_probe_calls(calls) if c[1] in ("get_state", "set_state", "free_state")]
    assert state_calls[:3] == [("g", "get_state"), ("g", "set_state"), ("g", "free_state")]   # g's state restored


def init_or_probe_calls(calls):
    """The calls between the initialization and the first step."""
    after = calls[calls.index(OPENED) + 1:]
    return after[:next(i for i, c in enumerate(after) if c[1] == "do_step")]


def test_a_declared_feedthrough_is_not_reported():
    calls = []
    result = run(gain_after_source(calls, {"u"}), "gauss-seidel", 0.0, 0.3, 0.1)
    assert not result.warnings and any(c[1] == "get_state" for c in init_or_probe_calls(calls))


@pytest.mark.parametrize("algorithm", ["iterative", "adaptive"])
def test_a_non_finite_output_is_blamed_on_the_slave_that_made_it_not_on_one_it_reached(algorithm):
    """g (first in the order, as with an undeclared feed-through) passes u straight through; s
    turns NaN at 0.45 s. After the feed-through pass g's output is NaN too, and it comes first:
    the loop must name s, whose output was NaN right after the step."""
    calls = []
    gain = Mock("g", calls, output=lambda m: [2.0 * m.values["u"]], values={"u": 0.0})
    nan_source = source("s", calls, lambda t: math.nan if t > 0.45 else t)
    with pytest.raises(SimulationError) as err:
        run(couple([gain, nan_source], [("s", "y", "g", "u")]), algorithm, 0.0, 1.0, 0.1)
    assert (err.value.component, err.value.variable) == ("s", "y") and "output is nan" in str(err.value)
    assert 0.45 < err.value.time <= 0.5 + 1e-12 and np.all(np.isfinite(err.value.result["g.y"]))


class HalvingSteps(GaussSeidel):
    """A made-up algorithm: Gauss-Seidel coupling, four steps, each half as long as the one before."""

    name = "halving"

    def problems(self, coupling, start_time, stop_time):
        return []

    def finished(self, t):
        return self.k >= 4

    def step(self, t):
        h = self.step_size / 2 ** self.k
        self.couple(t, h)
        self.k += 1
        return Step(t + h)


def test_an_algorithm_is_one_class_run_by_the_same_loop_with_its_observers():
    calls, seen = [], []

    class Watch:
        def started(self, t, coupling):
            seen.append(("started", t))

        def stepped(self, step, coupling):
            seen.append(("stepped", step.end, coupling.latest["k"][0]))
    coupling = smooth_pair(calls)
    result = run(coupling, HalvingSteps(0.4), 0.0, 1.0, observers=[Watch()])
    assert result.algorithm == "halving" and result.t == pytest.approx([0.0, 0.4, 0.6, 0.7, 0.75])
    assert seen[0] == ("started", 0.0) and [s[1] for s in seen[1:]] == result.t[1:].tolist()
    assert [s[2] for s in seen[1:]] == result["k.y"][1:].tolist()
    assert [c[3] for c in step_calls(calls) if c[:2] == ("s", "do_step")] == pytest.approx([0.4, 0.2, 0.1, 0.05])
    assert all(slave.closed for slave in coupling.slaves.values())


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_output_is_named_with_component_variable_and_time(bad):
    calls = []
    ok = Mock("ok", calls, outputs=("z",))
    a = Mock("a", calls, outputs=("fine", "y"), output=lambda m: [1.0, bad if m.clock > 0.45 else 2.0])
    with pytest.raises(SimulationError) as err:
        run(couple([ok, a], []), "gauss-seidel", 0.0, 1.0, 0.1)
    e = err.value
    assert (e.component, e.variable, e.time) == ("a", "y", 5 * 0.1)
    assert f"output is {bad}" in str(e)
    assert e.result.t.tolist() == [k * 0.1 for k in range(5)] and e.result["a.y"].tolist() == [2.0] * 5
    assert e.result.units == {"ok.z": "m", "a.fine": "m", "a.y": "m"}


# ------------------------------------------------------------------------------ parameter links

def test_parameter_link_source_leaves_initialization_before_the_copy_and_the_target_after():
    calls = []
    motor = Mock("motor", calls, values={"J_rotor": 2.0, "J_reflected": 0.0})
    motor.exit_initialization = lambda: (calls.append(("motor", "exit_initialization")),
                                         motor.values.update(J_reflected=100 * motor.values["J_rotor"]))
    craft = Mock("craft", calls, values={"J_drive": 0.1})
    other = Mock("other", calls)
    coupling = couple([craft, other, motor], [], links=[("motor", "J_reflected", "craft", "J_drive")])
    run(coupling, "jacobi", 0.0, 1.0, 1.0, start_values={"motor": {"J_rotor": 3.0}})
    init = [c for c in calls if c[1] in ("exit_initialization", "get_real", "set_start_values")]
    assert init == [("craft", "set_start_values", {}), ("other", "set_start_values", {}),
                    ("motor", "set_start_values", {"J_rotor": 3.0}),
                    ("motor", "exit_initialization"), ("other", "exit_initialization"),
                    ("motor", "get_real", ["J_reflected"]), ("craft", "set_start_values", {"J_drive": 300.0}),
                    ("craft", "exit_initialization")]


def test_chained_parameter_links_are_refused():
    calls = []
    slaves = [Mock(n, calls) for n in "abc"]
    coupling = couple(slaves, [], links=[("a", "p", "b", "q"), ("b", "r", "c", "s")])
    with pytest.raises(SystemValidationError, match=r"parameter links chain through \['b'\]"):
        run(coupling, "jacobi", 0.0, 1.0, 1.0)
    assert all(s.closed for s in slaves)


# ------------------------------------------------------------------------------ adaptive

def smooth_pair(calls, **kwargs):
    """A source sin(3 t) into a sink: the sink's input is the extrapolated source output."""
    return couple([source("s", calls, lambda t: math.sin(3.0 * t), **kwargs), sink("k", calls)],
                  [("s", "y", "k", "u")])


def test_adaptive_error_estimate_sets_the_steps_and_the_stop_time_is_met():
    """The order-1 estimate |u_pred - u| ~ h^2 |u''| / 2: steps are short where sin(3t) bends most
    and long where it is straight; a tighter rtol takes more steps; the last ends at the stop."""
    counts = {}
    for rtol in (1e-2, 1e-4):
        calls = []
        result = run(smooth_pair(calls), "adaptive", 0.0, 2.0, 1e-3, control=StepControl(rtol=rtol, max_step=0.5))
        counts[rtol] = len(result.t) - 1
        assert result.t[0] == 0.0 and result.t[-1] == 2.0 and np.all(result.step_sizes > 0)
        assert result.rejections.shape == result.step_sizes.shape
        # the held input is the mean of the linear extrapolation over the step: second-order close
        # to the true mean of sin(3t) over it
        t, h = result.t[1:-1], result.step_sizes[1:]
        true_mean = (np.cos(3 * t) - np.cos(3 * (t + h))) / (3 * h)
        assert np.max(np.abs(result["k.y"][2:] - true_mean)) < 30 * rtol
        mid = (result.t[:-1] + result.t[1:]) / 2
        bend = np.abs(np.sin(3 * mid))                  # |u''| / 9
        later = mid > 0.3                               # after the start from a one-point history
        assert result.step_sizes[later & (bend < 0.2)].mean() > 2 * result.step_sizes[later & (bend > 0.9)].mean()
    assert counts[1e-4] > 5 * counts[1e-2]


def test_adaptive_rejects_a_kink_and_rolls_every_slave_back():
    """A ramp that starts at t = 0.5 makes the extrapolation fail: the step is rejected, every
    slave is set back to the state taken before it, and the retry is shorter."""
    calls = []
    coupling = couple([source("s", calls, lambda t: 50.0 * max(t - 0.5, 0.0)), sink("k", calls)],
                      [("s", "y", "k", "u")])
    result = run(coupling, "adaptive", 0.0, 1.0, 1e-2, control=StepControl(max_step=0.2))
    assert result.rejections.sum() >= 1
    steps = step_calls(calls)
    first_rejected = next(i for i, c in enumerate(steps) if c[1] == "set_state")
    assert {c[0] for c in steps[first_rejected:first_rejected + 2]} == {"s", "k"}
    retried = [c for c in steps[first_rejected:] if c[1] == "do_step"][:2]
    earlier = [c for c in steps[:first_rejected] if c[1] == "do_step"][-2:]
    assert [c[2] for c in retried] == [c[2] for c in earlier] and retried[0][3] < earlier[0][3]
    live = [len(m.live_states) for m in coupling.slaves.values()]
    assert live == [0, 0]                                # every state taken was freed


def test_adaptive_meets_every_sample_instant():
    calls = []
    result = run(smooth_pair(calls), "adaptive", 0.0, 1.0, 1e-3, sample_periods={"k": 0.07},
                 control=StepControl(rtol=1e-2, max_step=0.5))
    instants = [k * 0.07 for k in range(1, 15)]
    assert all(np.min(np.abs(result.t - instant)) < 1e-12 for instant in instants)
    # a sampled component is given the actual values, not the extrapolation
    sets = [c[2]["u"] for c in step_calls(calls) if c[:2] == ("k", "set")]
    assert all(min(abs(u - math.sin(3 * t)) for t in result.t) < 1e-12 for u in sets)


def test_adaptive_steps_at_a_fixed_step_when_a_slave_cannot_vary_it():
    calls = []
    coupling = smooth_pair(calls)
    coupling.slaves["s"].can_vary_step = False
    result = run(coupling, "adaptive", 0.0, 1.0, 0.125)
    assert result.t.tolist() == [k * 0.125 for k in range(9)] and result.rejections.sum() == 0
    assert any("'s'" not in w and "s cannot vary the communication step" in w for w in result.warnings)


def test_adaptive_without_state_rejects_nothing_and_says_so():
    calls = []
    result = run(smooth_pair(calls, can_get_set_state=False), "adaptive", 0.0, 2.0, 0.5,
                 control=StepControl(rtol=1e-4, max_step=0.5))
    assert result.rejections.sum() == 0 and not any(c[1] == "get_state" for c in calls)
    assert any("cannot get/set its state" in w for w in result.warnings)
    assert any("accepted with an error estimate above 1" in w for w in result.warnings)   # the 0.5 s first step


def test_adaptive_failure_keeps_the_results_and_closes_every_slave():
    calls = []
    a, b = source("a", calls, lambda t: t), sink("b", calls, fail_at=0.3)
    with pytest.raises(SimulationError) as err:
        run(couple([a, b], [("a", "y", "b", "u")]), "adaptive", 0.0, 1.0, 0.01)
    e = err.value
    assert e.component == "b" and e.time >= 0.3
    assert e.result.t[-1] < e.time + 1e-12 and len(e.result.t) == len(e.result["a.y"]) > 2
    assert a.closed and b.closed and not a.live_states and not b.live_states


def test_adaptive_a_jump_at_the_smallest_step_is_iterated_not_accepted_above_tolerance():
    """A source that jumps at 0.5 s: no step is short enough for the extrapolation to follow it.
    At the smallest step the step is iterated with rollback; the coupling is consistent at once
    (the jump is real), so it stands, and the run says so instead of accepting an error above 1."""
    calls = []
    coupling = couple([source("s", calls, lambda t: 0.0 if t < 0.5 else 1.0), sink("k", calls)],
                      [("s", "y", "k", "u")])
    result = run(coupling, "adaptive", 0.0, 1.0, 0.01, control=StepControl(max_step=0.1, min_step=1e-6))
    assert result.t[-1] == 1.0 and result["k.y"][-1] == 1.0
    assert not [w for w in result.warnings if "above 1" in w]
    # the jump's step, and the next, whose order-1 extrapolation still carries the jump's slope
    assert [w for w in result.warnings if "iterating the coupling" in w] == [
        "2 step(s) at the smallest step 1e-06 s met the tolerance only by iterating the coupling to a fixed point "
        "(rolled back and repeated)"]
    assert np.min(result.step_sizes) == pytest.approx(1e-6)


def test_adaptive_a_step_that_cannot_meet_the_tolerance_fails_naming_the_connection():
    """Two slaves that pass 3 x their held input on at once, in a loop: the end values of a step
    depend on the step's inputs by a gain of 9 / 4 whatever its length, so neither a shorter
    step nor the fixed-point iteration meets the tolerance: the run fails there, naming time and
    connection, with what was recorded before."""
    calls = []

    def amplify(m, t, h):
        m.values["y"] = 3.0 * m.values["u"] + (1.0 if t >= 0.3 else 0.0)
    a = Mock("a", calls, model=amplify, values={"u": 0.0})
    b = Mock("b", calls, model=amplify, values={"u": 0.0})
    with pytest.raises(SimulationError) as err:
        run(couple([a, b], [("a", "y", "b", "u"), ("b", "y", "a", "u")]), "adaptive", 0.0, 1.0, 0.01,
            control=StepControl(max_step=0.1, min_step=1e-6))
    e = err.value
    assert "the coupling error stays above the tolerance at the smallest step (1e-06 s" in str(e)
    assert (e.component, e.variable) in {("a", "u"), ("b", "u")} and f"-> {e.component}.u moving by" in str(e)
    assert 0.3 <= e.time < 0.5 and e.result.t[-1] == pytest.approx(e.time)   # the first step the 1 enters
    assert a.closed and b.closed and not a.live_states and not b.live_states


@pytest.mark.parametrize("control, problem", [
    (StepControl(rtol=0.0), "rtol = 0.0"), (StepControl(atol=math.nan), "atol = nan"),
    (StepControl(min_step=1.0, max_step=0.5), "min_step = 1 s is above max_step"),
    (StepControl(order=4), "order = 4")])
def test_adaptive_refuses_bad_settings_before_any_call(control, problem):
    calls = []
    with pytest.raises(SystemValidationError, match=problem):
        run(smooth_pair(calls), "adaptive", 0.0, 1.0, 0.1, control=control)
    assert functions(calls) == [("s", "close"), ("k", "close")]


def test_adaptive_steps_across_a_sampled_jump_fed_through_another_slave():
    """A sample-and-hold k (period 0.1 s) feeds a feed-through gain g into a sink: g's output
    jumps at every instant. The step ending at an instant is judged on the values just before
    it, and the history is shifted by the jump: no collapse of the step onto the instant."""
    calls = []
    period = 0.1

    def hold(m, t, h):
        if abs(t / period - round(t / period)) < 1e-9:
            m.values["y"] = m.values["u"]
    k = Mock("k", calls, model=hold, values={"u": 0.0})
    gain = Mock("g", calls, output=lambda m: [2.0 * m.values["u"]], values={"u": 0.0})
    coupling = couple([source("s", calls, lambda t: math.sin(3.0 * t)), k, gain, sink("z", calls)],
                      [("s", "y", "k", "u"), ("k", "y", "g", "u"), ("g", "y", "z", "u")])
    result = run(coupling, "adaptive", 0.0, 1.0, 1e-3, sample_periods={"k": period},
                 control=StepControl(rtol=1e-3, max_step=0.05))
    assert all(np.min(np.abs(result.t - j * period)) < 1e-12 for j in range(1, 11))
    assert len(result.t) < 400 and result.rejections.sum() < 50 and not result.warnings
    held = result["g.y"]                                  # 2 sin(3 t_k) from each instant on
    for j in range(10):
        inside = (result.t > j * period + 1e-12) & (result.t < (j + 1) * period - 1e-12)
        assert np.allclose(held[inside], 2.0 * math.sin(3.0 * j * period))
