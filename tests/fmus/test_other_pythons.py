"""Issue 17 item 6: the default FMUs, built with this Python, in fmpy under other CPython minor versions.

For each version found under pyenv, a venv with only ``pip install fmpy numpy`` (created once per session,
in parallel) runs every FMU in a clean process (``-I``, empty working directory): under 3.12 and 3.13 the
outputs of 20 steps equal those under this Python bit for bit; under 3.10 without the tomli package,
which the shipped code cannot run under, fmi2Instantiate fails with one fatal message holding the one-line refusal
(``cosim.fmi.host_python``) and the process lives on.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.fmi.host_python import python_problem
from tests.fmus.harness import HARNESS
from tests.fmus.test_non_finite_inputs import NOMINAL

PYENV = Path("/root/.pyenv/versions")
RUNS = ("3.12", "3.13")
REFUSED = ("3.10",)

_RUN = HARNESS + r'''
import json, platform, sys
result = {"python": platform.python_version(), "fmus": {}}
for name, path in PAYLOAD["fmus"].items():
    try:
        f = open_fmu(path, name)
    except Exception as exc:                  # fmpy: "Failed to instantiate model"
        result["fmus"][name] = {"error": str(exc), "messages": ALL_MESSAGES[:]}
        del ALL_MESSAGES[:]
        continue
    f.fmu.exitInitializationMode()
    outputs = [u.variable.name for u in read_model_description(path).outputs]
    rows = f.run([[i * 1e-3, 1e-3, PAYLOAD["inputs"][name]] for i in range(20)], outputs)
    result["fmus"][name] = {"outputs": outputs, "rows": rows, "messages": f.messages}
print(json.dumps(result))
'''


def interpreter(minor: str) -> Path | None:
    """The newest pyenv CPython ``minor`` (e.g. "3.12"), None if the machine has none."""
    found = sorted(PYENV.glob(f"{minor}.*/bin/python3"), key=lambda p: [int(x) for x in p.parts[-3].split(".")])
    return found[-1] if found else None


def run_fmus(python: Path, fmus: dict, tmp: Path) -> dict:
    """Run every FMU through fmpy under ``python`` in a clean process; the JSON the run printed."""
    payload = {"fmus": {name: str(path) for name, path in fmus.items()}, "inputs": NOMINAL}
    prelude = "import json, sys\nassert 'cosim' not in sys.modules\nPAYLOAD = json.loads(sys.stdin.read())\n"
    proc = subprocess.run([str(python), "-I", "-c", prelude + _RUN], input=json.dumps(payload), capture_output=True,
                          text=True, timeout=180, cwd=tmp)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.splitlines()[-1])


@pytest.fixture(scope="session")
def venvs(tmp_path_factory) -> dict[str, Path]:
    """minor version -> the python of a venv with only fmpy and numpy installed, for each version found."""
    root = tmp_path_factory.mktemp("other_pythons")
    pending = {}
    for minor in RUNS + REFUSED:
        base = interpreter(minor)
        if base is None:
            continue
        target = root / minor
        pending[minor] = subprocess.Popen(
            f"{base} -m venv {target} && {target}/bin/pip install --quiet --disable-pip-version-check fmpy numpy",
            shell=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    made = {}
    for minor, proc in pending.items():
        output, _ = proc.communicate(timeout=600)
        assert proc.returncode == 0, f"venv for {minor}: {output}"
        made[minor] = root / minor / "bin" / "python"
    return made


@pytest.fixture(scope="session")
def here(fmus, tmp_path_factory) -> dict:
    """The same run under this Python (the one that built the FMUs)."""
    return run_fmus(Path(sys.executable), fmus, tmp_path_factory.mktemp("here"))


@pytest.mark.integration
@pytest.mark.parametrize("minor", RUNS)
def test_fmus_run_under_another_python_with_the_same_outputs(fmus, venvs, here, minor, tmp_path):
    if minor not in venvs:
        pytest.skip(f"no CPython {minor} under {PYENV}")
    there = run_fmus(venvs[minor], fmus, tmp_path)
    assert there["python"].startswith(minor + ".") and here["python"] != there["python"]
    for name in fmus:
        assert "error" not in there["fmus"][name], there["fmus"][name]
        assert there["fmus"][name]["rows"] == here["fmus"][name]["rows"], name
        assert there["fmus"][name]["messages"] == here["fmus"][name]["messages"], name


@pytest.mark.integration
@pytest.mark.parametrize("minor", REFUSED)
def test_a_python_the_code_cannot_run_under_is_refused_in_one_line(fmus, venvs, minor, tmp_path):
    if minor not in venvs:
        pytest.skip(f"no CPython {minor} under {PYENV}")
    there = run_fmus(venvs[minor], fmus, tmp_path)
    for name in fmus:
        result = there["fmus"][name]
        assert result.get("error") == "Failed to instantiate model", (name, result)
        fatal = [text for status, _, text in result["messages"] if status == 4]
        assert len(fatal) == 1 and len(result["messages"]) == 1, (name, result["messages"])
        refusal = fatal[0].split("\n")[-1]
        assert refusal == (
            f'ImportError("this FMU is built for CPython 3.11 or newer (older with the tomli package) with the GIL; '
            f'the host runs CPython {there["python"]} ({venvs[minor]}): the FMU\'s code needs tomllib, new in 3.11, '
            'or the tomli package; run it in a host with such a Python")'), name


@pytest.mark.parametrize("implementation, version, gil_disabled, has_tomli, problem", [
    ("CPython", (3, 11), False, False, None),
    ("CPython", (3, 13), False, False, None),
    ("CPython", (3, 10), False, False, "the FMU's code needs tomllib, new in 3.11, or the tomli package"),
    ("CPython", (3, 10), False, True, None),            # tvc-cosim's own installation on 3.10 has tomli
    ("CPython", (3, 13), True, False, "pythonfmu's compiled wrapper cannot run in a free-threaded build"),
    ("PyPy", (3, 11), False, False, "pythonfmu's compiled wrapper runs only in CPython"),
])
def test_what_an_interpreter_needs(implementation, version, gil_disabled, has_tomli, problem):
    assert python_problem(implementation, version, gil_disabled, has_tomli) == problem
