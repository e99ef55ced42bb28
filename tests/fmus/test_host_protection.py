"""FMI entry points that protect the host (issue 17 items 3 and 4), through the real built FMUs.

Each case runs a host in a subprocess of its own and asserts that it exits without a signal
(returncode >= 0) and shows the one message the launcher gives:

- the bare C host of ``tests/fmus/c_host/c_host.c`` in its wrong-use modes: bad resource
  locations, fmi2FreeInstance twice, calls after fmi2FreeInstance, a NULL component, calls in a
  state FMI 2.0 does not allow them in;
- an interpreter that does not fit (no numpy, another minor version, no library at all): one
  fmi2Fatal message naming it and the fix, with logging on and off;
- an FMU whose resources are incomplete, in fmpy, libcosim (libcosimpy) and ecos (ecospy).
"""

from __future__ import annotations

import glob
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from cosim.tools.launcher import LIBPYTHON_VARIABLE, RULES_FILE, python_version, supported
from tests.ecos import LOAD_ECOSPY_SOURCE
from tests.fmus.test_launcher import NAMES, c_host, host_command, unzipped  # noqa: F401 (fixtures)
from tests.fmus.test_libcosim_fmus import SSD

pytestmark = [pytest.mark.integration,
              pytest.mark.skipif(not supported() or shutil.which("gcc") is None, reason="linux64 with gcc only")]

#: c_host mode -> what the one fmi2Error message of fmi2Instantiate says
RESOURCE_CASES = {
    "resource-null": "the resource location is NULL",
    "resource-empty": "the resource location is empty",
    "resource-relative": "'resources' is not a file URI",
    "resource-http": "'http://localhost/resources' is not a file URI",
    "resource-missing": "is not a folder (/no/such/folder/resources)",
    "resource-file": "modelDescription.xml' is not a folder",
    "resource-not-fmu": "is not the resources folder of this FMU",
}
#: c_host mode -> (number of wrong calls, what each stderr line / logged message says)
MISUSE_CASES = {
    "free-twice": (0, "was freed by fmi2FreeInstance"),
    "after-free": (6, "was freed by fmi2FreeInstance"),
    "null-component": (5, "the component is NULL"),
    "wrong-state": (8, "not allowed"),
}


def run_host(command: list[str], env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    run = subprocess.run(command, env=env or {}, capture_output=True, text=True, timeout=120)
    assert run.returncode >= 0, f"killed by signal {-run.returncode}: {run.stdout[-2000:]} {run.stderr[-2000:]}"
    return run


def logged(run: subprocess.CompletedProcess, status: int) -> list[str]:
    return [line for line in run.stdout.splitlines() if line.startswith(f"log {status} ")]


@pytest.mark.parametrize("mode", RESOURCE_CASES)
@pytest.mark.parametrize("name", NAMES)
def test_a_bad_resource_location_gives_null_and_one_error(c_host, unzipped, name, mode):  # noqa: F811
    folder, md = unzipped[name]
    run = run_host([*host_command(c_host, folder, md, name, steps=1), mode])
    assert run.returncode == 0 and "instantiate returned NULL" in run.stdout, (run.stdout, run.stderr)
    (message,) = logged(run, 3)
    assert message.startswith("log 3 logStatusError: fmi2Instantiate: ") and RESOURCE_CASES[mode] in message


@pytest.mark.parametrize("mode", MISUSE_CASES)
@pytest.mark.parametrize("name", NAMES)
def test_misuse_of_an_instance_gets_fmi2error_and_the_host_goes_on(c_host, unzipped, name, mode):  # noqa: F811
    folder, md = unzipped[name]
    run = run_host([*host_command(c_host, folder, md, name, steps=1), mode])
    assert run.returncode == 0 and run.stdout.rstrip().endswith("done"), (run.returncode, run.stdout, run.stderr)
    calls, text = MISUSE_CASES[mode]
    answered = re.findall(r"^call .* -> (\d+)$", run.stdout, re.MULTILINE)
    assert answered == ["3"] * calls                                  # every wrong call: fmi2Error
    if mode == "wrong-state":       # the instance exists: its logger gives the reason
        reasons = [line for line in logged(run, 3) if text in line]
    else:                           # no instance (any more): one line on stderr per call
        reasons = [line for line in run.stderr.splitlines() if line.startswith("tvc-cosim FMU: ") and text in line]
    assert len(reasons) == max(calls, 1), (run.stdout, run.stderr)


def other_libpythons() -> dict[str, str]:
    """Interpreters a C host might be pointed at that do not fit: kind -> libpython path."""
    version = python_version()
    found = {"missing": "/no/such/folder/libpython3.so"}
    for path in sorted(glob.glob("/usr/lib/x86_64-linux-gnu/libpython3.*.so.1.0")):
        if Path(path).name == f"libpython{version}.so.1.0" and subprocess.run(
                [f"/usr/bin/python{version}", "-c", "import numpy"], capture_output=True).returncode != 0:
            found["without numpy"] = path
    for path in sorted(glob.glob("/root/.pyenv/versions/3.*/lib/libpython3.*.so.1.0")):
        if not Path(path).name.startswith(f"libpython{version}."):
            found["another version"] = path
    return found


@pytest.mark.parametrize("logging_on", [True, False])
@pytest.mark.parametrize("kind", ["missing", "without numpy", "another version"])
def test_an_interpreter_that_does_not_fit_gives_one_fatal_also_with_logging_off(c_host, unzipped, kind,  # noqa: F811
                                                                                 logging_on):
    libpython = other_libpythons().get(kind)
    if libpython is None:
        pytest.skip(f"no libpython '{kind}' on this machine")
    folder, md = unzipped["controller"]
    run = run_host([*host_command(c_host, folder, md, "controller", steps=1),
                    "expect-null" if logging_on else "expect-null-quiet"], env={LIBPYTHON_VARIABLE: libpython})
    assert run.returncode == 0 and "instantiate returned NULL" in run.stdout, (run.stdout, run.stderr)
    (fatal,) = logged(run, 4)
    assert fatal.startswith("log 4 logStatusFatal: ") and libpython in fatal and "Fix: " in fatal
    reason = {"missing": "cannot be loaded", "without numpy": "cannot import numpy",
              "another version": f"not {python_version()}"}[kind]
    assert reason in fatal and len(logged(run, 3)) == 0


@pytest.fixture(scope="module")
def incomplete_fmu(fmus, tmp_path_factory) -> Path:
    """The controller FMU without its ``resources/tvc_rules.txt``."""
    target = tmp_path_factory.mktemp("incomplete") / "controller.fmu"
    with zipfile.ZipFile(fmus["controller"]) as source, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as out:
        for info in source.infolist():
            if info.filename != f"resources/{RULES_FILE}":
                out.writestr(info, source.read(info))
    return target


HOSTS = {
    "fmpy": """
from fmpy import simulate_fmu
try:
    simulate_fmu(FMU, stop_time=0.01, step_size=1e-3, logger=lambda *a: print("logged", a[2], a[4].decode()))
except Exception as err:
    print("refused:", err)
""",
    "libcosim": """
import pathlib
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from tests_ssd import SSD
ssd = pathlib.Path("SystemStructure.ssd")
ssd.write_text(SSD.format(name="controller", fmu=pathlib.Path(FMU).as_uri(), step=1e-3))
log_output_level(CosimLogLevel.ERROR)
try:
    CosimExecution.from_ssp_file(str(ssd))
except Exception as err:
    print("refused:", err)
""",
    "ecos": LOAD_ECOSPY_SOURCE + """
structure = load_ecospy().EcosSimulationStructure()
structure.add_model("controller", FMU)
try:
    simulation = load_ecospy().EcosSimulation(step_size=1e-3, structure=structure)
    simulation.init()
except Exception as err:
    print("refused:", err)
""",
}


@pytest.mark.parametrize("host", HOSTS)
def test_an_incomplete_fmu_in_python_hosts_fails_with_the_message_and_no_signal(incomplete_fmu, tmp_path, host):
    """libcosim through an SSD (libcosimpy's CosimLocalSlave does not check the NULL that libcosim
    returns for a failed instantiation, and add_local_slave then crashes in libcosim)."""
    code = f"FMU = {str(incomplete_fmu)!r}\n" + HOSTS[host].replace("from tests_ssd import SSD", f"SSD = {SSD!r}")
    run = subprocess.run([sys.executable, "-I", "-c", code], capture_output=True, text=True, timeout=120,
                         cwd=tmp_path)
    assert run.returncode >= 0, f"{host} killed by signal {-run.returncode}: {run.stdout[-2000:]} {run.stderr[-2000:]}"
    output = run.stdout + run.stderr
    assert "cannot read the variable rules" in output and RULES_FILE in output, output[-3000:]
