"""The fixed-step time loop in C (``cosim.master.native``) against the Python step functions: the
same values bit for bit, the same failures with the same partial results, and the Python loop
wherever the C loop cannot run."""

import os

import numpy as np
import pytest

from cosim.master import SimulationError, native, read_system, run, simulate
from cosim.master import execution as execution_module
from cosim.master.native import CHUNK, NativeBuildError, compile_library, native_loop, unavailable_reason
from cosim.master.system import Component, Connection, Connector, System
from tests.master.test_algorithms import functions, loop_pair


@pytest.fixture(scope="module")
def paper(paper_build):
    return read_system(paper_build / "tvc_paper.ssp", extract_dir=paper_build / "ssp")


def loop_of_two(paper_build, **parameters_of_a) -> System:
    """Two faulty FMUs (first-order lags) in a loop; ``parameters_of_a`` make the first fail."""
    components = {}
    for name in ("a", "b"):
        c = Component(name, paper_build / "faulty.fmu",
                      parameters={"bias": 1.0, **(parameters_of_a if name == "a" else {})})
        c.connectors = {"u": Connector("u", "input", unit="N.m"), "y_lag": Connector("y_lag", "output", unit="N.m")}
        components[name] = c
    return System("loop_of_two", paper_build / "loop_of_two.ssd", components,
                  [Connection("a", "y_lag", "b", "u"), Connection("b", "y_lag", "a", "u")],
                  stop_time=1.0, step_size=0.01)


@pytest.fixture
def native_runs(monkeypatch):
    """The number of time loops run in C so far (a list, so that the test sees it grow)."""
    runs = []
    original = execution_module._run_native

    def counted(*args):
        runs.append(1)
        return original(*args)
    monkeypatch.setattr(execution_module, "_run_native", counted)
    return runs


def test_the_c_loop_is_built_here():
    assert unavailable_reason() is None


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_c_and_python_loops_record_the_same_bits_on_the_paper_system(paper, algorithm, native_runs):
    stop = 1.2                           # more steps than one CHUNK: the loop resumes between calls
    assert stop / 1e-3 > CHUNK
    in_c = simulate(paper, algorithm, stop_time=stop, step_size=1e-3)
    assert native_runs == [1]
    in_python = simulate(paper, algorithm, stop_time=stop, step_size=1e-3, native=False)
    assert native_runs == [1]
    assert np.array_equal(in_c.t, in_python.t)
    assert in_c.values.keys() == in_python.values.keys() and in_c.units == in_python.units
    for name, values in in_python.values.items():
        assert np.array_equal(in_c[name], values), name


def test_progress_is_reported_once_per_chunk(paper_build):
    times = []
    simulate(loop_of_two(paper_build), "jacobi", stop_time=2.5, step_size=1e-3, progress=times.append)
    assert times == pytest.approx([1.0, 2.0, 2.5])


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("failure", ["t_nan", "t_fatal", "t_discard"])
def test_a_failure_ends_both_loops_alike(paper_build, algorithm, failure, native_runs):
    """A NaN output, an exception in the FMU (fatal) and a discarded step: the same error (or clean
    stop) at the same time, with the same results up to it."""
    system = loop_of_two(paper_build, **{failure: 0.305})
    outcomes = []
    for in_c in (True, False):
        try:
            result = simulate(system, algorithm, native=in_c)
            outcomes.append((None, result))
        except SimulationError as err:
            outcomes.append(((str(err), err.component, err.variable, err.time), err.result))
    assert native_runs == [1]
    (error_c, result_c), (error_python, result_python) = outcomes
    assert error_c == error_python
    assert (error_c is None) == (failure == "t_discard")
    assert result_c.ended_by == result_python.ended_by
    assert np.array_equal(result_c.t, result_python.t) and 0.29 < result_c.t[-1] < 0.31
    assert all(np.array_equal(result_c[name], result_python[name]) for name in result_python.values)


def test_slaves_that_are_not_fmus_run_in_python(native_runs):
    """Only FMUs whose exchanged values are all Real run in C (the others:
    test_master.test_integer_and_boolean_connections_are_exchanged_and_recorded)."""
    calls = []
    coupling = loop_pair(calls)
    coupling.open(0.0, 0.3, {})
    assert native_loop(coupling) is None
    run(loop_pair(calls), "jacobi", 0.0, 0.3, 0.1)
    assert native_runs == [] and functions(calls).count(("a", "do_step")) == 3


def test_compile_errors_are_reported(tmp_path, monkeypatch):
    broken = tmp_path / "broken.c"
    broken.write_text("int broken(void) { return }\n")
    with pytest.raises(NativeBuildError, match=r"(?s)compiling .*broken\.c failed .*error: expected expression"):
        compile_library(broken, ("-shared", "-fPIC"), cache_dir=tmp_path)
    with pytest.raises(NativeBuildError, match=r"cannot read .*missing\.c"):
        compile_library(tmp_path / "missing.c", ("-shared",), cache_dir=tmp_path)
    monkeypatch.setenv("PATH", os.fspath(tmp_path))
    with pytest.raises(NativeBuildError, match="gcc not found on PATH"):
        compile_library(broken, ("-shared",), cache_dir=tmp_path)


def test_without_a_compiler_the_python_loop_runs_and_says_why(paper_build, monkeypatch, native_runs):
    in_c = simulate(loop_of_two(paper_build), "gauss-seidel")
    assert not any("time loop" in w for w in in_c.warnings)
    monkeypatch.setattr(native, "_library", lambda: NativeBuildError("gcc not found on PATH: it compiles fixed_step.c"))
    in_python = simulate(loop_of_two(paper_build), "gauss-seidel")
    assert native_runs == [1]
    assert any("gauss-seidel time loop ran in Python, not in C: gcc not found" in w for w in in_python.warnings)
    assert np.array_equal(in_c["a.y_lag"], in_python["a.y_lag"])
