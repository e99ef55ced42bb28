"""The launcher (``fmus/launcher/tvc_launcher.c``) in the built FMUs: C hosts without Python, the FMI
call rules it answers with fmi2Error, and Python hosts that still work.

Every FMU runs in a process that never imported the project: the bare C host of
``tests/fmus/c_host/c_host.c`` (no libpython, a clean environment), or a fresh interpreter
(``run_isolated``).
"""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import sysconfig
import time
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from xml.etree import ElementTree

import pytest

from cosim.tools.isolated import run_isolated
from cosim.tools.launcher import INNER_SUFFIX, LIBPYTHON_VARIABLE, PYTHON_FILE, RULES_FILE, supported
from tests.fmus.harness import HARNESS

pytestmark = [pytest.mark.integration,
              pytest.mark.skipif(not supported() or shutil.which("gcc") is None, reason="linux64 with gcc only")]

C_HOST = Path(__file__).resolve().parent / "c_host" / "c_host.c"
NAMES = ("spacecraft", "gimbal_motor", "controller")
RUNS = 20
STEPS = 1000
#: FMU -> (input set to a constant before stepping, its value, output read at the end)
SIGNALS = {"spacecraft": ("M_ox", 0.3, "phi"), "gimbal_motor": ("V_cmd", 4.0, "M_ox"),
           "controller": ("phi", 0.02, "V_cmd")}


@pytest.fixture(scope="module")
def c_host(tmp_path_factory) -> Path:
    """The bare C host, compiled without libpython."""
    exe = tmp_path_factory.mktemp("c_host") / "c_host"
    subprocess.run(["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-o", str(exe), str(C_HOST),
                    "-ldl", "-lm"], check=True, capture_output=True, text=True)
    return exe


@pytest.fixture(scope="module")
def unzipped(fmus, tmp_path_factory) -> dict[str, tuple[Path, ElementTree.Element]]:
    """Each FMU extracted, with its parsed modelDescription."""
    out = {}
    for name in NAMES:
        folder = tmp_path_factory.mktemp(name)
        with zipfile.ZipFile(fmus[name]) as archive:
            archive.extractall(folder)
        out[name] = (folder, ElementTree.parse(folder / "modelDescription.xml").getroot())
    return out


def value_reference(md: ElementTree.Element, name: str) -> int:
    return next(int(v.get("valueReference")) for v in md.iter("ScalarVariable") if v.get("name") == name)


def host_command(c_host: Path, folder: Path, md: ElementTree.Element, name: str, steps: int = STEPS) -> list[str]:
    inp, value, out = SIGNALS[name]
    return [str(c_host), str(folder), md.find("CoSimulation").get("modelIdentifier"), md.get("guid"), str(steps),
            str(value_reference(md, inp)), repr(value), str(value_reference(md, out))]


def test_the_launcher_is_the_binary_and_pythonfmu_lies_beside_it(fmus, unzipped):
    for name in NAMES:
        folder, md = unzipped[name]
        identifier = md.find("CoSimulation").get("modelIdentifier")
        binaries = folder / "binaries" / "linux64"
        assert sorted(p.name for p in binaries.iterdir()) == [f"{identifier}.so", f"{identifier}{INNER_SUFFIX}"]
        symbols = subprocess.run(["nm", "-D", "--defined-only", str(binaries / f"{identifier}.so")],
                                 capture_output=True, text=True, check=True).stdout
        exported = set(re.findall(r" T (fmi2\w+)", symbols))
        inner = subprocess.run(["nm", "-D", "--defined-only", str(binaries / f"{identifier}{INNER_SUFFIX}")],
                               capture_output=True, text=True, check=True).stdout
        assert set(re.findall(r" T (fmi2\w+)", inner)) <= exported and len(exported) == 34
        assert "Py" not in subprocess.run(["nm", "-D", "--undefined-only", str(binaries / f"{identifier}.so")],
                                          capture_output=True, text=True, check=True).stdout
        python = (folder / "resources" / PYTHON_FILE).read_text()
        assert f"libpython {Path(sysconfig.get_config_var('LIBDIR'))}" in python
        rules = (folder / "resources" / RULES_FILE).read_text().splitlines()
        assert len(rules) - 1 == len(list(md.iter("ScalarVariable")))


@pytest.mark.parametrize("name", NAMES)
def test_a_bare_c_host_runs_each_fmu_20_times_without_python(c_host, unzipped, name):
    folder, md = unzipped[name]
    command = host_command(c_host, folder, md, name)
    start = time.perf_counter()
    with ThreadPoolExecutor(max_workers=2) as pool:
        runs = list(pool.map(lambda _: subprocess.run(command, env={}, capture_output=True, text=True,
                                                      timeout=60, cwd=folder), range(RUNS)))
    elapsed = time.perf_counter() - start
    print(f"{name}: {RUNS} C-host runs of {STEPS} steps in {elapsed:.1f} s")
    for run in runs:
        assert run.returncode == 0, (run.returncode, run.stdout[-2000:], run.stderr[-2000:])
        (value,) = re.findall(r"^output \d+ = (\S+)$", run.stdout, re.MULTILINE)
        assert math.isfinite(float(value)) and run.stdout.rstrip().endswith("done")
    assert len({re.findall(r"^output .*$", run.stdout, re.MULTILINE)[0] for run in runs}) == 1   # deterministic


def test_the_c_host_with_a_preloaded_libpython(c_host, unzipped):
    """A preload gives the symbols only: the launcher still initializes Python (and never finalizes)."""
    libpython = re.search(r"^libpython (.+)$", (unzipped["controller"][0] / "resources" / PYTHON_FILE).read_text(),
                          re.MULTILINE).group(1)
    for name in NAMES:
        folder, md = unzipped[name]
        run = subprocess.run(host_command(c_host, folder, md, name, steps=100), env={"LD_PRELOAD": libpython},
                             capture_output=True, text=True, timeout=60)
        assert run.returncode == 0, (run.stdout[-2000:], run.stderr[-2000:])


def test_a_missing_libpython_fails_instantiate_with_a_message_naming_it(c_host, unzipped):
    folder, md = unzipped["gimbal_motor"]
    missing = folder / "no such dir" / "libpython3.99.so"
    run = subprocess.run([*host_command(c_host, folder, md, "gimbal_motor"), "expect-null"],
                         env={LIBPYTHON_VARIABLE: str(missing)}, capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, (run.stdout, run.stderr)
    assert "instantiate returned NULL" in run.stdout
    (fatal,) = [line for line in run.stdout.splitlines() if line.startswith("log 4 logStatusFatal: ")]
    assert str(missing) in fatal and LIBPYTHON_VARIABLE in fatal


RULES_RUN = HARNESS + r'''
from fmpy.fmi1 import FMICallException
f = open_fmu(PAYLOAD["fmu"], "rules")
vr = f.vr
results = {}
def attempt(label, call):
    first = len(f.messages)
    try:
        call()
        status = 0
    except FMICallException as err:
        status = err.status
    results[label] = {"status": status, "messages": f.messages[first:]}
inp, value, out = PAYLOAD["signals"]
attempt("doStep in Initialization Mode", lambda: f.fmu.doStep(0.0, 1e-3))
f.fmu.exitInitializationMode()
attempt("doStep h = 0", lambda: f.fmu.doStep(0.0, 0.0))
attempt("doStep h = -1e-3", lambda: f.fmu.doStep(0.0, -1e-3))
attempt("doStep h = nan", lambda: f.fmu.doStep(0.0, float("nan")))
attempt("setReal fixed parameter", lambda: f.fmu.setReal([vr[PAYLOAD["parameter"]]], [1.0]))
attempt("setReal output", lambda: f.fmu.setReal([vr[out]], [1.0]))
attempt("setReal input", lambda: f.fmu.setReal([vr[inp]], [value]))
attempt("doStep", lambda: f.fmu.doStep(0.0, 1e-3))
results["output"] = f.get([out])[0]
f.fmu.terminate()
attempt("doStep after terminate", lambda: f.fmu.doStep(1e-3, 1e-3))
attempt("setReal input after terminate", lambda: f.fmu.setReal([vr[inp]], [value]))
f.fmu.reset()
attempt("setReal fixed parameter after reset", lambda: f.fmu.setReal([vr[PAYLOAD["parameter"]]], [
    PAYLOAD["parameter_value"]]))
attempt("doStep after reset", lambda: f.fmu.doStep(0.0, 1e-3))
f.fmu.enterInitializationMode()
f.fmu.exitInitializationMode()
attempt("doStep after reset and initialization", lambda: f.fmu.doStep(0.0, 1e-3))
f.fmu.terminate()
f.fmu.freeInstance()
emit(results)
'''


@pytest.mark.parametrize("name", NAMES)
def test_fmi_rule_violations_return_fmi2error_and_the_instance_goes_on(fmus, unzipped, name):
    _, md = unzipped[name]
    parameter = next(v for v in md.iter("ScalarVariable")
                     if v.get("causality") == "parameter" and v.get("variability") == "fixed"
                     and v.find("Real") is not None)
    results = run_isolated(RULES_RUN, {"fmu": str(fmus[name]), "signals": SIGNALS[name],
                                       "parameter": parameter.get("name"),
                                       "parameter_value": float(parameter.find("Real").get("start"))})
    refused = {"doStep in Initialization Mode": "before fmi2ExitInitializationMode",
               "doStep h = 0": "finite and > 0", "doStep h = -1e-3": "finite and > 0",
               "doStep h = nan": "finite and > 0",
               "setReal fixed parameter": "a fixed parameter, after fmi2ExitInitializationMode",
               "setReal output": "an output", "doStep after terminate": "after fmi2Terminate",
               "setReal input after terminate": "after fmi2Terminate",
               "doStep after reset": "before fmi2ExitInitializationMode"}
    for label, text in refused.items():
        result = results[label]
        assert result["status"] == 3, (label, result)                      # fmi2Error
        (status, category, message) = result["messages"][-1]
        assert (status, category) == (3, "logStatusError") and text in message, (label, message)
    for label in ("setReal input", "doStep", "setReal fixed parameter after reset",
                  "doStep after reset and initialization"):
        assert results[label]["status"] == 0, (label, results[label])
    assert math.isfinite(results["output"])


SIMULATE_RUN = HARNESS + r'''
import math, sys
from fmpy import simulate_fmu
result = simulate_fmu(PAYLOAD["fmu"], stop_time=0.2, step_size=1e-3, output_interval=1e-2)
names = [n for n in result.dtype.names if n != "time"]
emit({"time": float(result["time"][-1]), "finite": all(math.isfinite(float(result[n][-1])) for n in names),
      "outputs": len(names), "cosim": running_cosim()})
'''


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_simulate_fmu_in_a_fresh_interpreter(fmus, name):
    result = run_isolated(SIMULATE_RUN, {"fmu": str(fmus[name])})
    assert result["time"] == pytest.approx(0.2) and result["finite"] and result["outputs"] > 0
    assert "/resources/cosim_" in result["cosim"]                 # the FMU's own, renamed copy
