"""The FMUs as a host reuses them: many runs, instances and executions in one process that does
not import the project; failures that end as an FMI status with a logged message, never a crash."""

import zipfile

import pytest

from cosim.tools.isolated import run_isolated
from tests.fmus.harness import HARNESS

NAMES = ("spacecraft", "gimbal_motor", "controller")
OUTPUT = {"spacecraft": "omega_z", "gimbal_motor": "M_ox", "controller": "V_cmd"}
INPUTS = {"spacecraft": {"M_ox": 0.2}, "gimbal_motor": {"V_cmd": 3.0, "beta_dot": 0.1},
          "controller": {"phi": 0.01, "beta": -0.02}}


@pytest.mark.parametrize("name", NAMES)
def test_ten_simulate_fmu_runs_in_one_process(fmus, name):
    result = run_isolated(r'''
import fmpy
finals = []
for _ in range(10):
    rows = fmpy.simulate_fmu(PAYLOAD["fmu"], stop_time=0.2, output_interval=0.01, start_values=PAYLOAD["inputs"],
                             output=[PAYLOAD["out"]])
    finals.append(float(rows[PAYLOAD["out"]][-1]))
emit(finals)
''', {"fmu": str(fmus[name]), "out": OUTPUT[name], "inputs": INPUTS[name]})
    assert len(result) == 10 and len(set(result)) == 1 and result[0] != 0.0


def test_three_libcosim_executions_of_the_paper_system(paper_build, tmp_path):
    with zipfile.ZipFile(paper_build / "tvc_paper.ssp") as archive:
        archive.extractall(tmp_path / "ssp")
    result = run_isolated(r'''
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
log_output_level(CosimLogLevel.ERROR)
finals = []
for _ in range(3):
    ex = CosimExecution.from_ssp_file(PAYLOAD["ssp"])
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    index = ex.slave_index_from_instance_name("spacecraft")
    refs = {v.name.decode(): v.reference for v in ex.slave_variables(index)}
    assert ex.step(200)
    finals.append(list(observer.last_real_values(index, [refs["beta"], refs["delta_FT"]])))
emit(finals)
''', {"ssp": str(tmp_path / "ssp")})
    assert len(result) == 3 and result[0] == result[1] == result[2] and result[0][0] != 0.0


@pytest.mark.parametrize("name", NAMES)
def test_instantiate_free_cycles_and_reset_give_bit_identical_runs(fmus, name):
    result = run_isolated(HARNESS + r'''
def one_run(f):
    f.fmu.exitInitializationMode()
    return f.run([[i * 1e-3, 1e-3, PAYLOAD["inputs"]] for i in range(50)], [PAYLOAD["out"]])

runs = []
for cycle in range(4):                                   # instantiate -> run -> free, four times
    f = open_fmu(PAYLOAD["fmu"], f"cycle{cycle}")
    runs.append(one_run(f))
    f.fmu.terminate()
    f.fmu.freeInstance()
f = open_fmu(PAYLOAD["fmu"], "reset")                    # fmi2Reset, then the same run again
first = one_run(f)
f.fmu.reset()
f.fmu.setupExperiment(startTime=0.0)
f.fmu.enterInitializationMode()
second = one_run(f)
emit({"runs": runs, "first": first, "second": second})
''', {"fmu": str(fmus[name]), "out": OUTPUT[name], "inputs": INPUTS[name]})
    assert all(run == result["runs"][0] for run in result["runs"])
    assert result["second"] == result["first"] == result["runs"][0]
    assert result["first"][-1][0] != 0.0
    if name == "spacecraft":                              # a state that moves: reset really restarts it
        assert len({tuple(row) for row in result["first"]}) == len(result["first"])


def test_an_fmu_failing_at_instantiation_returns_null_with_its_reason(fmus, tmp_path):
    """Resources without the motor catalog: fmi2Instantiate logs why and returns NULL; the
    process goes on and a sound FMU instantiates after it."""
    broken = tmp_path / "broken.fmu"
    with zipfile.ZipFile(fmus["gimbal_motor"]) as source, zipfile.ZipFile(broken, "w") as target:
        for item in source.infolist():
            if not item.filename.endswith("catalog/motors.toml"):
                target.writestr(item, source.read(item))
    result = run_isolated(HARNESS + r'''
try:
    open_fmu(PAYLOAD["broken"], "broken")
    error = None
except Exception as exc:
    error = str(exc)
good = open_fmu(PAYLOAD["good"], "good", {"V_cmd": 3.0})
good.fmu.exitInitializationMode()
emit({"error": error, "log": ALL_MESSAGES, "M_ox": good.get(["M_ox"])[0]})
''', {"broken": str(broken), "good": str(fmus["gimbal_motor"])})
    assert result["error"] == "Failed to instantiate model"
    fatal = [text for status, _, text in result["log"] if status == 4]
    assert fatal and "motor catalog not found" in fatal[0]
    assert result["M_ox"] > 0.0


@pytest.mark.parametrize("stage", ["initialization", "mid-run"])
def test_a_failure_is_a_logged_fmi_status_and_the_process_goes_on(paper_build, stage):
    params = {"bias": float("nan")} if stage == "initialization" else {"t_fatal": 0.01}
    result = run_isolated(HARNESS + r'''
f = open_fmu(PAYLOAD["fmu"], "faulty", PAYLOAD["params"])
status = None
try:
    f.fmu.exitInitializationMode()
    f.run([[i * 1e-3, 1e-3, {"u": 1.0}] for i in range(20)], ["y_lag"])
except Exception as exc:                                 # fmpy's FMICallException carries the status
    status = getattr(exc, "status", None)
again = open_fmu(PAYLOAD["fmu"], "again")                # a fresh instance of the same FMU still works
again.fmu.exitInitializationMode()
rows = again.run([[i * 1e-3, 1e-3, {"u": 1.0}] for i in range(5)], ["y_lag"])
emit({"status": status, "messages": f.messages, "rows": rows})
''', {"fmu": str(paper_build / "faulty.fmu"), "params": params})
    assert result["status"] == 4
    texts = [text for status, _, text in result["messages"] if status >= 3]
    expected = "'bias' = nan" if stage == "initialization" else "deliberate exception"
    assert texts and any(expected in text for text in texts)
    assert result["rows"][-1][0] > 0.0
