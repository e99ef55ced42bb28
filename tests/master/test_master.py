"""The co-simulation master on the real paper FMUs: algorithms, time, libcosim, bad input."""

import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from cosim.master import (
    AlgebraicLoopError,
    Connection,
    Coupling,
    SimulationError,
    SystemValidationError,
    read_system,
    run,
    simulate,
    write_ssd,
)
from cosim.master.fmu_slave import FmuSlave
from cosim.master.system import Component, Connector, System
from cosim.tools.isolated import run_isolated

LIBCOSIM_RUN = """
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import log_output_level, CosimLogLevel
from libcosimpy.CosimObserver import CosimObserver
log_output_level(CosimLogLevel.ERROR)
ex = CosimExecution.from_ssp_file(PAYLOAD["ssd_dir"])
observer = CosimObserver.create_last_value()
ex.add_observer(observer)
index = ex.slave_index_from_instance_name("spacecraft")
refs = {v.name.decode(): v.reference for v in ex.slave_variables(index)}
names = PAYLOAD["names"]
rows = []
for _ in range(PAYLOAD["steps"]):
    ex.step(1)
    rows.append(list(observer.last_real_values(index, [refs[n] for n in names])))
emit(rows)
"""
NAMES = ["phi", "theta", "beta", "beta_dot", "delta_FT"]


@pytest.fixture(scope="module")
def paper(paper_build):
    return read_system(paper_build / "tvc_paper.ssp", extract_dir=paper_build / "ssp")


def spacecraft_rows(result):
    return np.column_stack([result[f"spacecraft.{n}"][1:] for n in NAMES])


def run_libcosim(paper, ssp_dir: Path, step: float, stop: float = 1.0) -> np.ndarray:
    """libcosim (libcosimpy, numWorkerThreads 0) on the shipped system at ``step``, in a clean process."""
    paper.step_size = step
    ssd = write_ssd(paper, ssp_dir / f"SystemStructure_{step * 1e6:.0f}us.ssd")
    steps = round(stop / step)
    return np.array(run_isolated(LIBCOSIM_RUN, {"ssd_dir": str(ssd), "names": NAMES, "steps": steps}))


@pytest.fixture(scope="module")
def libcosim_rows(paper, paper_build):
    return {h: run_libcosim(paper, paper_build / "ssp", h) for h in (2e-3, 1e-3)}


def test_jacobi_reproduces_libcosim(paper, libcosim_rows):
    ours = spacecraft_rows(simulate(paper, "jacobi", stop_time=1.0, step_size=1e-3))
    theirs = libcosim_rows[1e-3]
    assert np.max(np.abs(ours - theirs) / np.max(np.abs(theirs), axis=0)) < 1e-9


def test_gauss_seidel_agrees_with_libcosim_within_order_h(paper, libcosim_rows):
    """Both schemes converge to the same solution; their gap shrinks in proportion to h."""
    gaps = {}
    for h, theirs in libcosim_rows.items():
        ours = spacecraft_rows(simulate(paper, "gauss-seidel", stop_time=1.0, step_size=h))
        gaps[h] = np.max(np.abs(ours - theirs) / np.max(np.abs(theirs), axis=0))
    assert gaps[1e-3] < 0.05
    assert 1.6 < gaps[2e-3] / gaps[1e-3] < 2.5


def test_time_counts_in_whole_steps_and_hits_stop_time(paper):
    result = simulate(paper, "gauss-seidel", stop_time=0.3, step_size=0.1)
    assert result.t.tolist() == [0.0, 0.1, 0.2, 3 * 0.1]
    long = simulate(paper, "jacobi", stop_time=0.7, step_size=1e-3)
    assert np.array_equal(long.t, np.arange(701) * 1e-3)     # t_k = k h, not a running sum
    assert result["spacecraft.phi"][0] == 0.0                # t0 recorded before the first step


def test_initial_values_propagated_before_the_first_step(paper):
    result = simulate(paper, "jacobi", stop_time=0.002, step_size=1e-3)
    # the controller sees the couple-free start state: no command, and the wheels start at -0.2 N.m
    assert result["controller.V_cmd"][0] == 0.0
    assert result["controller.tau_ry"][0] == pytest.approx(0.2 * np.tanh(10 * 12.64 / 6))
    assert result["spacecraft.omega_z"][0] == 6.0


def test_iterative_step_converges_and_is_more_accurate(paper):
    from dataclasses import replace

    from cosim.catalog.scenarios import paper_scenario
    from cosim.reference.monolithic import simulate_reference
    h, T = 4e-3, 2.0
    reference = simulate_reference(replace(paper_scenario(), T_b=T), t_eval=np.arange(501) * h)
    errors = {}
    for algorithm in ("gauss-seidel", "iterative"):
        result = simulate(paper, algorithm, stop_time=T, step_size=h)
        errors[algorithm] = np.max(np.abs(result["spacecraft.delta_FT"] - reference["delta_FT"]))
        if algorithm == "iterative":
            assert result.iterations.max() <= 20 and result.iterations.min() >= 2
    assert errors["iterative"] < 0.2 * errors["gauss-seidel"]


def test_parameter_link_sets_drive_inertia_from_the_motor(paper):
    """The motor's J_reflected = J_rotor N_g^2 reaches the spacecraft's J_drive at initialization."""
    import copy
    J_rotor = 1e-3                                         # 61x the catalog rotor: J_drive = 0.1
    linked = simulate(paper, "gauss-seidel", stop_time=0.2, overrides={"gimbal_motor.J_rotor": J_rotor})
    unlinked = copy.deepcopy(paper)
    unlinked.parameter_links = []
    explicit = simulate(unlinked, "gauss-seidel", stop_time=0.2, overrides={"gimbal_motor.J_rotor": J_rotor,
                                                            "spacecraft.J_drive": J_rotor * 10.0 ** 2})
    stale = simulate(unlinked, "gauss-seidel", stop_time=0.2, overrides={"gimbal_motor.J_rotor": J_rotor})
    assert np.array_equal(linked["spacecraft.beta"], explicit["spacecraft.beta"])
    assert not np.allclose(linked["spacecraft.beta"], stale["spacecraft.beta"], rtol=1e-3)


# ------------------------------------------------------------------------------------- bad input

def faulty_system(paper_build, **parameters):
    faulty = Component("faulty", paper_build / "faulty.fmu", parameters=dict(parameters))
    faulty.connectors = {"u": Connector("u", "input", unit="N.m"), "y_lag": Connector("y_lag", "output", unit="N.m")}
    return System("faulty", paper_build / "faulty.ssd", {"faulty": faulty}, [], stop_time=1.0, step_size=0.01)


def test_every_problem_is_listed_at_once(paper_build, tmp_path):
    shutil.copy(paper_build / "faulty.fmu", tmp_path)
    a = Component("a", tmp_path / "faulty.fmu", parameters={"gain": 2.0, "no_such_parameter": 1.0})
    a.connectors = {"y_lag": Connector("y_lag", "output", unit="N.m"), "u": Connector("u", "output")}
    missing = Component("ghost", tmp_path / "ghost.fmu")
    spacecraft = Component("spacecraft", tmp_path / "spacecraft.fmu")
    shutil.copy(paper_build / "spacecraft.fmu", tmp_path)
    system = System("bad", tmp_path / "bad.ssd", {"a": a, "ghost": missing, "spacecraft": spacecraft},
                    [Connection("spacecraft", "beta", "a", "u"),           # rad -> N.m
                     Connection("a", "y_lag", "spacecraft", "nope"),       # unknown connector
                     Connection("a", "u", "spacecraft", "M_ox")],          # input used as a source
                    stop_time=1.0, step_size=0.1)
    write_ssd(system, tmp_path / "bad.ssd")
    with pytest.raises(SystemValidationError) as err:
        simulate(read_system(tmp_path / "bad.ssd"))
    text = "\n".join(err.value.problems)
    assert "FMU not found" in text and "ghost.fmu" in text
    assert "unit mismatch 'rad' -> 'N.m'" in text
    assert "'spacecraft' has no variable 'nope'" in text
    assert "connector 'u' has kind 'output' but the FMU declares causality 'input'" in text
    assert "parameter 'no_such_parameter' is not a variable" in text
    assert "neither connected nor set" not in text              # a warning (FMI: it keeps its start value)
    assert len(err.value.problems) >= 5


def test_malformed_xml_and_missing_system(tmp_path):
    (tmp_path / "broken.ssd").write_text("<ssd:SystemStructureDescription")
    with pytest.raises(SystemValidationError, match="malformed XML"):
        read_system(tmp_path / "broken.ssd")
    with pytest.raises(SystemValidationError, match="not found"):
        read_system(tmp_path / "nothing.ssp")
    (tmp_path / "junk.ssp").write_bytes(b"not a zip")
    with pytest.raises(SystemValidationError, match="not an SSP"):
        read_system(tmp_path / "junk.ssp")


def test_only_parameters_and_unconnected_inputs_can_be_overridden(paper):
    with pytest.raises(SystemValidationError) as err:
        simulate(paper, stop_time=0.01, overrides={
            "spacecraft.phi": 0.1,                 # an output
            "spacecraft.M_ox": 1.0,                # an input the motor feeds
            "spacecraft.J_drive": 1e-3,            # the target of the rotor-inertia link
            "gimbal_motor.J_reflected": 1e-3,      # a calculated parameter
            "gimbal_motor.N_g": 12.0})             # fine
    assert err.value.problems == [
        "override 'spacecraft.phi': 'phi' is a continuous output; only parameters and unconnected inputs can be set",
        "override 'spacecraft.M_ox': 'M_ox' is connected from gimbal_motor.M_ox",
        "override 'spacecraft.J_drive': 'J_drive' takes its value from the parameter link "
        "gimbal_motor.J_reflected -> spacecraft.J_drive",
        "override 'gimbal_motor.J_reflected': 'J_reflected' is a fixed calculatedParameter; only parameters and "
        "unconnected inputs can be set"]


def test_misnamed_override_is_named(paper):
    with pytest.raises(SystemValidationError, match="component 'spacecraft' has no variable 'm_sc'"):
        simulate(paper, stop_time=0.01, overrides={"spacecraft.m_sc": 1.0})


def test_nan_output_names_component_variable_and_time(paper_build, monkeypatch, tmp_path):
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    with pytest.raises(SimulationError) as err:
        simulate(faulty_system(paper_build, t_nan=0.5), "gauss-seidel", overrides={"faulty.u": 1.0})
    e = err.value
    assert (e.component, e.variable) == ("faulty", "y_lag") and e.time == pytest.approx(0.51)
    assert len(e.result.t) == 51 and np.all(np.isfinite(e.result["faulty.y_lag"]))
    assert not list(tmp_path.glob("tvc_faulty_*"))            # the FMU was freed and removed


def test_fmu_failing_mid_run_keeps_the_results(paper_build, monkeypatch, tmp_path):
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    with pytest.raises(SimulationError) as err:
        simulate(faulty_system(paper_build, t_fatal=0.305), "gauss-seidel", overrides={"faulty.u": 1.0})
    e = err.value                       # the step from 0.30 to 0.31 s fails
    assert e.component == "faulty" and e.time == pytest.approx(0.30)
    assert "fatal" in str(e) and "fmi2DoStep" in str(e)
    assert len(e.result.t) == 31
    assert e.result["faulty.y_lag"][-1] == pytest.approx(1 - 0.99 ** 30)
    assert any("deliberate exception" in line for line in e.fmu_log) and "deliberate exception" in str(e)
    assert not list(tmp_path.glob("tvc_faulty_*"))


@pytest.mark.parametrize("algorithm", ["adaptive", "iterative"])
def test_a_fatal_step_under_rollback_is_named_not_the_freed_state(paper_build, algorithm):
    """The algorithms with rollback free the state they took before the step; after an fmi2Fatal
    that free fails too, and must not hide the step's failure."""
    with pytest.raises(SimulationError) as err:
        simulate(faulty_system(paper_build, t_fatal=0.305), algorithm, overrides={"faulty.u": 1.0})
    e = err.value
    assert e.component == "faulty" and "fmi2DoStep returned fatal" in str(e) and e.time < 0.305
    assert e.result.t[-1] <= 0.305 and len(e.result.t) > 2


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "iterative", "adaptive"])
def test_a_discarded_step_is_a_failure_with_the_fmus_reason(paper_build, algorithm, monkeypatch, tmp_path):
    """PythonFMU answers fmi2Terminated = true after every discarded step: from such an FMU a
    discard is a failure, not the FMU ending the run; its logged reason is shown."""
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    with pytest.raises(SimulationError) as err:
        simulate(faulty_system(paper_build, t_discard=0.305), algorithm, overrides={"faulty.u": 1.0})
    e = err.value
    assert e.component == "faulty" and "fmi2DoStep returned discard" in str(e)
    assert any("deliberate discard" in line for line in e.fmu_log) and "deliberate discard" in str(e)
    assert e.time == e.result.t[-1] and 0.2 < e.time <= 0.305      # the results end where the failed step began
    if algorithm != "adaptive":
        assert len(e.result.t) == 31 and e.result["faulty.y_lag"][-1] == pytest.approx(1 - 0.99 ** 30)
    assert not list(tmp_path.glob("tvc_faulty_*"))


def test_an_fmu_that_means_its_fmi2terminated_ends_the_run_cleanly(paper_build):
    """The same discard from an FMU whose generator does not answer fmi2Terminated after every
    discard (here the faulty FMU's description says it was made by another tool) is the FMU
    ending the simulation: the results up to the step stand."""
    description = read_model_description(str(paper_build / "faulty.fmu"))
    description.generationTool = "an FMI 2.0 exporter that reports fmi2Terminated as meant"
    slave = FmuSlave("faulty", paper_build / "faulty.fmu", description)
    result = run(Coupling({"faulty": slave}, [], ["faulty"]), "gauss-seidel", 0.0, 1.0, 0.01,
                 start_values={"faulty": {"t_discard": 0.305, "u": 1.0}})
    assert result.ended_by == "faulty" and len(result.t) == 31 and result.t[-1] == pytest.approx(0.30)
    assert result["faulty.y_lag"][-1] == pytest.approx(1 - 0.99 ** 30)


def test_a_failed_initialization_shows_the_log_of_the_fmu_that_failed(paper, monkeypatch):
    """fmpy's printf proxy keeps one logger per process: each instance's messages must still reach
    that instance's log (they once went to the last FMU instantiated)."""
    with pytest.raises(SimulationError) as err:
        simulate(paper, stop_time=0.1, overrides={"spacecraft.m_s": -150.0})
    e = err.value
    assert e.component == "spacecraft" and "fmi2ExitInitializationMode returned fatal" in str(e)
    assert any("m_s = -150.0 must be > 0" in line for line in e.fmu_log) and "m_s = -150.0 must be > 0" in str(e)
    monkeypatch.setattr("cosim.master.fmu_slave.LOG_LIMIT", 1)
    with pytest.raises(SimulationError) as err:
        simulate(paper, stop_time=0.1, overrides={"spacecraft.m_s": -150.0})
    assert len(err.value.fmu_log) == 1 and "Fatal py exception" in err.value.fmu_log[0]   # the newest kept


def test_the_probe_finds_a_feedthrough_an_fmu_does_not_declare(paper_build):
    """The faulty FMU's y_direct = gain u + bias, with its dependency on u deleted from the
    description: the probe measures it (real FMI calls), warns, and orders g after its source s,
    so that Gauss-Seidel gives what the true description gives."""
    path = paper_build / "faulty.fmu"

    def pair(declared: bool, order):
        description = read_model_description(str(path))
        if not declared:
            next(o for o in description.outputs if o.variable.name == "y_direct").dependencies = []
        slaves = {"g": FmuSlave("g", path, description), "s": FmuSlave("s", path)}
        return Coupling(slaves, [Connection("s", "y_lag", "g", "u")], order)
    start = {"s": {"u": 1.0}, "g": {"gain": 2.0}}
    truth = run(pair(True, ["s", "g"]), "gauss-seidel", 0.0, 0.1, 0.01, start_values=start, probe=False)
    probed = run(pair(False, ["g", "s"]), "gauss-seidel", 0.0, 0.1, 0.01, start_values=start)
    trusted = run(pair(False, ["g", "s"]), "gauss-seidel", 0.0, 0.1, 0.01, start_values=start, probe=False)
    assert [w for w in probed.warnings if "measured" in w] == [
        "component 'g': output 'y_direct' depends directly on input 'u' (measured before the first step), which its "
        "modelDescription does not declare; the master orders and propagates by the measured dependency"]
    assert probed["g.y_direct"].tolist() == truth["g.y_direct"].tolist() != trusted["g.y_direct"].tolist()
    assert not [w for w in truth.warnings if "measured" in w]


def test_the_probe_finds_nothing_undeclared_in_our_fmus(paper):
    """Our FMUs declare their feed-through exactly: the probe finds nothing to add."""
    result = simulate(paper, stop_time=0.05)
    assert not [w for w in result.warnings if "measured" in w]


def test_an_fmu_that_cannot_be_loaded_leaves_no_extraction_behind(paper_build, monkeypatch, tmp_path):
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    broken = tmp_path / "broken.fmu"
    with zipfile.ZipFile(paper_build / "faulty.fmu") as source, zipfile.ZipFile(broken, "w") as target:
        for item in source.infolist():
            if not item.filename.startswith("binaries/"):
                target.writestr(item, source.read(item))
    with pytest.raises(Exception, match=r"binar|shared|library|platform"):
        FmuSlave("broken", broken)
    assert not list((tmp_path / "tmp").iterdir())


def test_algebraic_loop_is_detected(paper_build, tmp_path):
    components = {}
    for name in ("a", "b"):
        c = Component(name, paper_build / "faulty.fmu")
        c.connectors = {"u": Connector("u", "input"), "y_direct": Connector("y_direct", "output")}
        components[name] = c
    system = System("loop", tmp_path / "loop.ssd", components,
                    [Connection("a", "y_direct", "b", "u"), Connection("b", "y_direct", "a", "u")],
                    stop_time=0.1, step_size=0.01)
    loop = r"a\.y_direct -> b\.y_direct -> a\.y_direct|b\.y_direct -> a\.y_direct -> b\.y_direct"
    with pytest.raises(AlgebraicLoopError, match=loop):
        simulate(system)


def test_ssp_written_by_build_is_what_libcosim_reads(paper_build):
    with zipfile.ZipFile(paper_build / "tvc_paper.ssp") as archive:
        assert sorted(archive.namelist()) == ["SystemStructure.ssd", "controller.fmu", "gimbal_motor.fmu",
                                              "spacecraft.fmu"]
        ssd = archive.read("SystemStructure.ssd").decode()
    assert "<ssd:SystemStructureDescription" in ssd and "<ssv:Parameter name=\"m_s\">" in ssd
    assert 'numWorkerThreads="0"' in ssd and "<osp:FixedStepAlgorithm" in ssd
    assert "spacecraft.m_s" not in ssd                          # names relative to their component


def test_parameter_binding_from_an_ssv_file(paper_build, tmp_path):
    """ParameterBindings with source="*.ssv" (names relative to the component) are applied."""
    shutil.copy(paper_build / "faulty.fmu", tmp_path)
    write_ssd(faulty_system(tmp_path), tmp_path / "faulty.ssd")
    (tmp_path / "faulty.ssv").write_text(
        '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
        'version="1.0" name="biased"><ssv:Parameters>'
        '<ssv:Parameter name="bias"><ssv:Real value="2.0"/></ssv:Parameter>'
        '</ssv:Parameters></ssv:ParameterSet>')
    text = (tmp_path / "faulty.ssd").read_text().replace(
        "</ssd:Connectors>", '</ssd:Connectors><ssd:ParameterBindings><ssd:ParameterBinding source="faulty.ssv"/>'
                             '</ssd:ParameterBindings>', 1)
    (tmp_path / "faulty.ssd").write_text(text)
    system = read_system(tmp_path / "faulty.ssd")
    assert system.components["faulty"].parameters == {"bias": 2.0}
    result = simulate(system, "gauss-seidel", overrides={"faulty.u": 0.0})
    assert result["faulty.y_lag"][-1] == pytest.approx(2.0 * (1 - 0.99 ** 100))


@pytest.mark.parametrize("algorithm", ["iterative", "adaptive"])
def test_nan_reaching_a_connection_is_named_under_the_rollback_algorithms(paper_build, algorithm):
    """A NaN that feeds another FMU is reported as a NaN output of the FMU that made it, not as a
    failed fixed point (iterative) or an endless rejection (adaptive: its error estimate is
    infinite, the step shrinks to the smallest and the NaN is named there)."""
    components = {}
    for name in ("a", "b"):
        c = Component(name, paper_build / "faulty.fmu", parameters={"t_nan": 0.5} if name == "a" else {})
        c.connectors = {"u": Connector("u", "input"), "y_lag": Connector("y_lag", "output")}
        components[name] = c
    system = System("nan_loop", paper_build / "nan_loop.ssd", components,
                    [Connection("a", "y_lag", "b", "u"), Connection("b", "y_lag", "a", "u")],
                    stop_time=1.0, step_size=0.01)
    with pytest.raises(SimulationError) as err:
        simulate(system, algorithm)
    assert (err.value.component, err.value.variable) == ("a", "y_lag")
    if algorithm == "iterative":
        assert err.value.time == pytest.approx(0.51) and len(err.value.result.t) == 51
    else:
        assert 0.5 < err.value.time <= 0.5 + 1e-6 and err.value.result.t[-1] <= 0.5


def test_integer_and_boolean_connections_are_exchanged_and_recorded(paper_build, tmp_path):
    """a.count (Integer) -> b.n_in, a.even (Boolean) -> b.flag_in; b echoes them (String
    parameters bound, String outputs not recorded)."""
    components = {}
    shutil.copy(paper_build / "discrete.fmu", tmp_path)
    for name in ("a", "b"):
        c = Component(name, tmp_path / "discrete.fmu", parameters={"start_count": 3, "label": f"is {name}"})
        c.connectors = {n: Connector(n, kind, kind_type) for n, kind, kind_type in (
            ("count", "output", "Integer"), ("even", "output", "Boolean"), ("n_in", "input", "Integer"),
            ("flag_in", "input", "Boolean"))}
        components[name] = c
    components["b"].parameters["gain"] = 2.0
    system = System("discrete", tmp_path / "discrete.ssd", components,
                    [Connection("a", "count", "b", "n_in"), Connection("a", "even", "b", "flag_in")],
                    stop_time=0.05, step_size=0.01)
    write_ssd(system, tmp_path / "discrete.ssd")
    result = simulate(read_system(tmp_path / "discrete.ssd"), "gauss-seidel", overrides={"b.x_in": 0.5})
    assert result["a.count"].tolist() == [3, 4, 5, 6, 7, 8]
    assert result["a.even"].tolist() == [0, 1, 0, 1, 0, 1]
    assert result["b.echo"].tolist() == [2 * (n + e + 0.5) for n, e in zip(result["a.count"], result["a.even"])]
    assert "a.tag" not in result.values
    assert any("input a.n_in is neither connected nor set" in w for w in result.warnings)
    csv = result.to_csv(tmp_path / "discrete.csv").read_text().splitlines()
    assert "a.count []" in csv[0] and "a.even []" in csv[0] and len(csv) == 7


def test_discrete_connections_under_adaptive_are_exchanged_not_judged(paper_build, tmp_path):
    """a's step counter (Integer) and its parity (Boolean) feed b, whose Real echo of them feeds c:
    a changes them at every step, so each step makes b.echo jump. The discrete signals are not
    extrapolated or judged, and the jump they cause is judged with their old values: the run
    finishes in fewer steps than Gauss-Seidel at the system's step (it once shrank to 1e-8 s)."""
    shutil.copy(paper_build / "discrete.fmu", tmp_path)
    components = {}
    for name in ("a", "b", "c"):
        c = Component(name, tmp_path / "discrete.fmu", parameters={"start_count": 3})
        c.connectors = {n: Connector(n, kind, kind_type) for n, kind, kind_type in (
            ("count", "output", "Integer"), ("even", "output", "Boolean"), ("echo", "output", "Real"),
            ("n_in", "input", "Integer"), ("flag_in", "input", "Boolean"), ("x_in", "input", "Real"))}
        components[name] = c
    system = System("discrete_chain", tmp_path / "discrete_chain.ssd", components,
                    [Connection("a", "count", "b", "n_in"), Connection("a", "even", "b", "flag_in"),
                     Connection("b", "echo", "c", "x_in")], stop_time=1.0, step_size=0.01)
    write_ssd(system, tmp_path / "discrete_chain.ssd")
    system = read_system(tmp_path / "discrete_chain.ssd")
    adaptive = simulate(system)
    gauss_seidel = simulate(system, "gauss-seidel")
    assert adaptive.t[-1] == 1.0 and len(adaptive.t) < len(gauss_seidel.t) == 101
    assert not [w for w in adaptive.warnings if "above 1" in w or "iterating" in w]
    count, even = adaptive["a.count"], adaptive["a.even"]
    assert count.tolist() == list(range(3, 3 + len(adaptive.t)))                 # one count per step
    assert adaptive["b.echo"].tolist() == (count + even).tolist()                 # exchanged at every point
    assert adaptive["c.echo"].tolist() == adaptive["b.echo"].tolist()


def test_adaptive_run_meets_the_sample_instants_of_a_sampled_controller(paper):
    """The paper SSP names the controller's sample_period: with 10 ms set, every sample instant
    is a communication point, and the held voltage only changes there."""
    result = simulate(paper, stop_time=0.5, overrides={"controller.sample_period": 0.01})
    instants = np.arange(1, 51) * 0.01
    assert all(np.min(np.abs(result.t - instant)) < 1e-12 for instant in instants)
    V = result["controller.V_cmd"]
    changes = result.t[1:][np.diff(V) != 0]
    assert all(np.min(np.abs(instants - t)) < 1e-12 for t in changes)
