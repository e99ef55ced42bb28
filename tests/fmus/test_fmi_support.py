"""Tests of cosim.fmi.slave and cosim.tools.fmu_build on the toy FMU (tests/fmus/toy/toy_fmu.py).

The pytest process imports ``cosim``; an FMU loaded here would run the host's
``cosim`` instead of its own copy (pythonfmu shares the interpreter). All
checks that execute the FMU therefore run through ``cosim.tools.fmu_build.run_isolated``
in a fresh interpreter that never imported the project.
"""

import json
import math
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy.validation import validate_fmu
from pythonfmu import Fmi2Causality, Fmi2Variability, Real

from cosim.fmi.slave import STAMP_FILE, TvcSlave
from cosim.fmi.units import UnitReal, si_exponents
from cosim.tools.fmu_build import build_fmus
from cosim.tools.isolated import run_isolated
from cosim.tools.launcher import LAUNCHER_COPY, supported
from cosim.tools.manifest import combined_hash, fmu_inputs
from cosim.tools.sources import Sources
from tests import REPO
from tests.fmus.harness import HARNESS
from tests.fmus.toy.toy_fmu import rk4_substeps

TOY = Path(__file__).parent / "toy" / "toy_fmu.py"
DEFAULTS = {"mass": 2.0, "damping": 0.3, "stiffness": 5.0, "x0": 0.1, "v0": -0.2}

# the toy's inputs and outputs, on top of the shared fmpy harness of the isolated runs
TOY_HARNESS = HARNESS + r'''
TOY_OUT = ["position", "accel_demand"]

def outputs(f):
    return f.get(TOY_OUT)

def run(f, n, t0=0.0, h=1e-3):
    return f.run([[t0 + i * h, h, {"force": 0.25 * (i + 1)}] for i in range(n)], TOY_OUT)
'''


@pytest.fixture(scope="module")
def toy_fmu(tmp_path_factory):
    """Build the toy FMU once for this module."""
    return build_fmus(tmp_path_factory.mktemp("fmus"), {"toy": TOY})["toy"]


@pytest.fixture(scope="module")
def model_description(toy_fmu):
    with zipfile.ZipFile(toy_fmu) as archive:
        return ElementTree.fromstring(archive.read("modelDescription.xml"))


def reference_outputs(x, v, force, p):
    """Return [position, accel_demand] of the toy from its state and input."""
    return [x, (force - p["damping"] * v - p["stiffness"] * x) / p["mass"]]


# ---------------------------------------------------------------- modelDescription
def test_fmpy_validation_reports_nothing(toy_fmu):
    assert validate_fmu(str(toy_fmu)) == []
    cli = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(toy_fmu)],
                         capture_output=True, text=True, check=True)
    assert cli.stdout.strip() == "No problems found."


def test_units_capabilities_and_stamp(toy_fmu, model_description):
    md = model_description
    children = [child.tag for child in md]
    assert children.index("UnitDefinitions") == children.index("CoSimulation") + 1
    cosim = md.find("CoSimulation").attrib
    assert (cosim["needsExecutionTool"], cosim["canGetAndSetFMUstate"], cosim["canSerializeFMUstate"]) \
        == ("false", "true", "true")
    reals = [sv.find("Real") for sv in md.iter("ScalarVariable") if sv.find("Real") is not None]
    assert reals and all("unit" in real.attrib for real in reals)
    declared = {unit.get("name"): unit.find("BaseUnit").attrib for unit in md.iter("Unit")}
    assert set(declared) == {real.get("unit") for real in reals}
    assert declared["N.s/m"] == {"kg": "1", "s": "-1"}
    # the stamp is the hash of everything the FMU was built from; the archive ships exactly that
    # code, under the FMU's own package name (imports renamed, nothing else changed)
    stamp = next(sv for sv in md.iter("ScalarVariable") if sv.get("name") == "build_hash")
    assert (stamp.get("causality"), stamp.get("variability")) == ("local", "constant")
    sources = Sources()
    inputs = fmu_inputs(sources, TOY)
    assert stamp.find("String").get("start") == combined_hash(inputs)
    package = f"cosim_{combined_hash(inputs)[:12]}"
    with zipfile.ZipFile(toy_fmu) as archive:
        assert json.loads(archive.read(f"resources/{package}/{STAMP_FILE}"))["inputs"] == inputs
        shipped = {name.removeprefix(f"resources/{package}/"): archive.read(name).decode()
                   for name in archive.namelist() if name.startswith(f"resources/{package}/")
                   and not name.endswith(STAMP_FILE)}
        script = archive.read(f"resources/toy_fmu_{package[6:]}.py").decode()
        launcher = archive.read(f"resources/{LAUNCHER_COPY}").decode() if supported() else None
    assert sorted(shipped) == sorted(path.relative_to(sources.package_dir).as_posix()
                                     for path in sources.shipped_files())
    for rel, text in shipped.items():
        assert text == (sources.package_dir / rel).read_text().replace("from cosim.", f"from {package}."), rel
    assert script == TOY.read_text().replace("from cosim.", f"from {package}.")
    assert launcher in (None, sources.launcher_source.read_text())    # the source its binary is built from


def test_model_structure(model_description):
    variables = list(model_description.iter("ScalarVariable"))
    index = {sv.get("name"): str(i + 1) for i, sv in enumerate(variables)}
    parameters = sorted(int(index[sv.get("name")]) for sv in variables if sv.get("causality") == "parameter")
    structure = model_description.find("ModelStructure")
    outputs = {u.get("index"): u.get("dependencies") for u in structure.find("Outputs")}
    assert outputs == {index["position"]: "", index["accel_demand"]: index["force"]}
    initial = {u.get("index"): u.get("dependencies") for u in structure.find("InitialUnknowns")}
    assert initial == {
        index["position"]: " ".join(map(str, parameters)),
        index["accel_demand"]: " ".join(map(str, sorted(parameters + [int(index["force"])]))),
    }


# ---------------------------------------------------------------- runtime (isolated fmpy)
def test_outputs_after_initialization_feedthrough_and_own_cosim(toy_fmu):
    params = {"mass": 4.0, "x0": 0.3, "v0": 0.7, "force": 1.5}
    result = run_isolated(TOY_HARNESS + r'''
import sys
f = open_fmu(PAYLOAD["fmu"], "toy", PAYLOAD["params"])
f.fmu.exitInitializationMode()
init = outputs(f)
f.set({"force": -2.0})                        # no doStep: only the feed-through output may change
after_set = outputs(f)
emit({"init": init, "after_set": after_set, "messages": f.messages,
      "hash": f.fmu.getString([f.vr["build_hash"]])[0].decode(),
      "cosim": running_cosim(), "unzip": str(f.fmu.unzipDirectory)})
''', {"fmu": str(toy_fmu), "params": params})
    p = {**DEFAULTS, **params}
    assert result["init"] == reference_outputs(p["x0"], p["v0"], p["force"], p)
    assert result["after_set"] == reference_outputs(p["x0"], p["v0"], -2.0, p)
    assert result["messages"] == []
    assert len(result["hash"]) == 64
    assert Path(result["cosim"]).is_relative_to(Path(result["unzip"]) / "resources")


def test_state_get_set_and_serialize_round_trip(toy_fmu):
    result = run_isolated(TOY_HARNESS + r'''
a = open_fmu(PAYLOAD["fmu"], "a", {"mass": 3.0})
a.fmu.exitInitializationMode()
run(a, 2)                             # mid sample-and-hold period: counter and held force matter
state = a.fmu.getFMUstate()
blob = a.fmu.serializeFMUstate(state)
first = run(a, 7, t0=2e-3)
a.fmu.setFMUstate(state)
again = run(a, 7, t0=2e-3)
b = open_fmu(PAYLOAD["fmu"], "b", {"mass": 9.0})               # different parameters
b.fmu.exitInitializationMode()
b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
restored = run(b, 7, t0=2e-3)
emit({"first": first, "again": again, "restored": restored, "size": len(blob)})
''', {"fmu": str(toy_fmu)})
    assert result["again"] == result["first"]
    assert result["restored"] == result["first"]
    assert len(set(map(tuple, result["first"]))) == 7


@pytest.mark.parametrize("mass, shown", [(-1.0, "-1.0"), (math.nan, "nan")])
def test_bad_parameter_fails_initialization_with_logged_reason(toy_fmu, mass, shown):
    result = run_isolated(TOY_HARNESS + r'''
f = open_fmu(PAYLOAD["fmu"], "toy", {"mass": PAYLOAD["mass"]})
try:
    f.fmu.exitInitializationMode()
    error = None
except Exception as exc:                      # fmpy raises FMICallException on fmi2Fatal
    error = str(exc)
emit({"error": error, "messages": f.messages})  # no further FMI calls after fmi2Fatal
''', {"fmu": str(toy_fmu), "mass": mass})
    assert "fmi2ExitInitializationMode failed with status 4" in result["error"]
    errors = [(category, text) for status, category, text in result["messages"] if status == 3]
    assert len(errors) == 1 and errors[0][0] == "logStatusError"
    assert "'mass'" in errors[0][1] and f"= {shown} kg" in errors[0][1]


def test_the_host_cosim_does_not_shadow_the_fmu_copy(toy_fmu):
    """A process that imported the project's cosim first still runs the FMU on the FMU's own copy."""
    result = run_isolated(f"sys.path.insert(0, {str(REPO)!r})\nimport cosim.fmi.slave\n" + TOY_HARNESS + r'''
f = open_fmu(PAYLOAD["fmu"], "toy")
f.fmu.exitInitializationMode()
slave = sys.modules[slave_module("toy_fmu").Toy.__mro__[1].__module__]
emit({"messages": f.messages, "host": sys.modules["cosim"].__file__, "slave": slave.__file__,
      "unzip": str(f.fmu.unzipDirectory)})
''', {"fmu": str(toy_fmu)})
    assert Path(result["host"]) == REPO / "cosim" / "__init__.py"
    slave = Path(result["slave"])
    assert slave.is_relative_to(Path(result["unzip"]) / "resources") and slave.parts[-3].startswith("cosim_")
    assert result["messages"] == []


def test_libcosim_serial_stepping(toy_fmu):
    n_steps = 25
    result = run_isolated(HARNESS + r'''
import os, sys, threading
os.sched_setaffinity(0, {0})      # one CPU before libcosimc loads: no parallel worker pool
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave
log_output_level(CosimLogLevel.ERROR)
execution = CosimExecution.from_step_size(1_000_000)          # fixed-step algorithm, 1 ms [ns]
index = execution.add_local_slave(CosimLocalSlave(fmu_path=PAYLOAD["fmu"], instance_name="toy"))
observer = CosimObserver.create_last_value()
execution.add_observer(observer)
vr = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
execution.real_initial_value(index, vr["mass"], 3.0)
execution.real_initial_value(index, vr["force"], 1.0)
toy = slave_module("toy_fmu").Toy                              # the FMU's class lives in this interpreter
threads, advance = set(), toy.advance
def traced(self, t, h):
    threads.add(threading.get_native_id())
    return advance(self, t, h)
toy.advance = traced
ok = execution.step(PAYLOAD["n"])
emit({"ok": ok, "time": execution.status().current_time, "threads": len(threads),
      "main": threading.get_native_id() in threads,
      "out": observer.last_real_values(index, [vr["position"], vr["accel_demand"]]),
      "hash": [s.decode() for s in observer.last_string_values(index, [vr["build_hash"]])],
      "cosim": running_cosim()})
''', {"fmu": str(toy_fmu), "n": n_steps})
    assert result["ok"] and result["time"] == n_steps * 1_000_000
    assert result["threads"] == 1 and not result["main"]   # one libcosim thread, not Python's main thread
    assert len(result["hash"][0]) == 64 and "libcosim_" in result["cosim"]
    # reference: the same slave class run directly (no FMU) in this process
    sys.path.insert(0, str(TOY.parent))
    try:
        from toy_fmu import Toy
    finally:
        sys.path.remove(str(TOY.parent))
        sys.modules.pop("toy_fmu", None)
    ref = Toy(instance_name="ref")
    ref.mass, ref.force = 3.0, 1.0
    ref.exit_initialization_mode()
    for i in range(n_steps):
        ref.do_step(i * 1e-3, 1e-3)
    refs = {v.name: vr for vr, v in ref.vars.items()}
    expected = ref.get_real([refs["position"], refs["accel_demand"]])
    assert result["out"] == pytest.approx(expected, rel=1e-12, abs=1e-15)


# ---------------------------------------------------------------- in-process units
def test_rk4_is_fourth_order():
    def decay(t, x, rate):
        return -rate * x
    errors = [abs(rk4_substeps(decay, 0.0, np.array([1.0]), 1.0, n, 2.0)[0] - math.exp(-2.0)) for n in (16, 32)]
    assert math.log2(errors[0] / errors[1]) == pytest.approx(4.0, abs=0.15)


def test_registration_rules():
    class Bad(TvcSlave):
        def update_outputs(self):
            pass

        def advance(self, current_time, step_size):
            return True

    slave = Bad(instance_name="bad")
    slave.a = slave.y = 0.0
    with pytest.raises(TypeError, match="UnitReal"):
        slave.register_variable(Real("a", causality=Fmi2Causality.input, variability=Fmi2Variability.continuous))
    out = dict(causality=Fmi2Causality.output, variability=Fmi2Variability.continuous)
    with pytest.raises(ValueError, match="depends_on"):
        slave.register_variable(UnitReal("y", "m", **out))
    slave.register_variable(UnitReal("y", "m", **out), depends_on=("nope",))
    with pytest.raises(ValueError, match="not inputs"):
        slave.to_xml()
    assert si_exponents("kg.m2/s2") == {"kg": 1, "m": 2, "s": -2}
    with pytest.raises(ValueError):
        si_exponents("furlong")
