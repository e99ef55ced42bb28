"""``tvc-cosim build --self-contained`` (issue 17 item 2): the FMUs run in a bare C host with every
Python of the machine out of reach, and give the default FMUs' results to the last digit.

"Out of reach" is a private mount namespace (``unshare -m``, as root) with tmpfs over every Python
installation and venv folder and ``/dev/null`` bound over every libpython, and an empty
environment (``env -i``). Inside it the default FMUs must fail with their one fatal message.
"""

from __future__ import annotations

import glob
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import pytest

from cosim.tools.fmu_build import REQUIREMENTS_FILE, build_fmus
from cosim.tools.launcher import BUNDLE, python_version, supported
from tests.fmus.test_launcher import NAMES, c_host, host_command, unzipped  # noqa: F401 (fixtures)

pytestmark = [pytest.mark.integration,
              pytest.mark.skipif(not supported() or shutil.which("gcc") is None or shutil.which("unshare") is None,
                                 reason="linux64 with gcc and unshare only")]

STEPS = 200


def python_places() -> tuple[list[str], list[str]]:
    """(folders, libpython files) of every Python of this machine: the interpreters, their standard
    libraries and this venv."""
    folders = {"/root/.pyenv", sys.prefix, sys.base_prefix, *glob.glob("/usr/lib/python3*"),
               *glob.glob("/usr/local/lib/python3*"), *glob.glob("/opt/python*")}
    patterns = ("/usr/lib/x86_64-linux-gnu/libpython3*", "/usr/local/lib/libpython3*",
                "/lib/x86_64-linux-gnu/libpython3*")
    libraries = {os.path.realpath(path) for pattern in patterns for path in glob.glob(pattern)}
    folders = {f for f in folders if os.path.isdir(f)}
    outermost = [f for f in folders if not any(f != other and f.startswith(other + "/") for other in folders)]
    return sorted(outermost), sorted(f for f in libraries if os.path.isfile(f))


def without_python(command: list[str]) -> list[str]:
    """``command`` run in a mount namespace of its own, with every Python hidden, under ``env -i``."""
    folders, libraries = python_places()
    script = ('for f in $2; do mount --bind /dev/null "$f" || exit 91; done; '
              'for d in $1; do mount -t tmpfs none "$d" || exit 90; done; shift 2; exec env -i "$@"')
    return ["unshare", "-m", "--propagation", "private", "/bin/sh", "-c", script, "_", " ".join(folders),
            " ".join(libraries), *command]


@pytest.fixture(scope="module")
def namespace_allowed() -> None:
    probe = subprocess.run(["unshare", "-m", "--propagation", "private", "true"], capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"unshare -m is not permitted here: {probe.stderr.strip()}")
    hidden = subprocess.run(without_python(["/bin/sh", "-c", "python3 -c 1 || /usr/bin/python3 -c 1"]),
                            capture_output=True, text=True, timeout=60)
    assert hidden.returncode not in (0, 90, 91), (hidden.returncode, hidden.stderr)   # no Python runs in there


@pytest.fixture(scope="module")
def self_contained(tmp_path_factory) -> dict[str, tuple[Path, Path, ElementTree.Element]]:
    """The three FMUs built with ``self_contained=True``: FMU -> (.fmu, extracted folder, modelDescription)."""
    built = build_fmus(tmp_path_factory.mktemp("self_contained"), self_contained=True)
    out = {}
    for name in NAMES:
        folder = tmp_path_factory.mktemp(f"{name}_self_contained")
        with zipfile.ZipFile(built[name]) as archive:
            archive.extractall(folder)
        for path in folder.rglob("*.so*"):      # zipfile does not restore modes
            path.chmod(0o755)
        out[name] = (built[name], folder, ElementTree.parse(folder / "modelDescription.xml").getroot())
    return out


def output_and_time(run: subprocess.CompletedProcess) -> tuple[str, float]:
    assert run.returncode == 0, (run.returncode, run.stdout[-3000:], run.stderr[-3000:])
    (output,) = re.findall(r"^output \d+ = (\S+)$", run.stdout, re.MULTILINE)
    (took,) = re.findall(r"^instantiate took (\S+) s$", run.stdout, re.MULTILINE)
    return output, float(took)


@pytest.mark.parametrize("name", NAMES)
def test_self_contained_fmus_run_without_any_python_and_match_the_default_ones(
        namespace_allowed, c_host, unzipped, self_contained, fmus, name):  # noqa: F811
    fmu, folder, md = self_contained[name]
    default_folder, default_md = unzipped[name]
    assert (folder / "resources" / BUNDLE / "lib" / f"libpython{python_version()}.so.1.0").is_file()
    first = output_and_time(subprocess.run(without_python(host_command(c_host, folder, md, name, STEPS)),
                                           capture_output=True, text=True, timeout=120))
    again = output_and_time(subprocess.run(without_python(host_command(c_host, folder, md, name, STEPS)),
                                           capture_output=True, text=True, timeout=120))
    default = output_and_time(subprocess.run(host_command(c_host, default_folder, default_md, name, STEPS), env={},
                                             capture_output=True, text=True, timeout=120))
    assert first[0] == again[0] == default[0]          # the same numbers, to the last digit
    print(f"{name}: self-contained {fmu.stat().st_size / 1e6:.1f} MB, instantiate {first[1]:.2f} s (first run), "
          f"{again[1]:.2f} s (again); default {fmus[name].stat().st_size / 1e6:.2f} MB, instantiate {default[1]:.2f} s")
    assert "numpy >= " in (folder / "documentation" / REQUIREMENTS_FILE).read_text()


def test_a_default_fmu_without_any_python_gives_one_fatal_naming_the_places(
        namespace_allowed, c_host, unzipped):  # noqa: F811
    folder, md = unzipped["gimbal_motor"]
    run = subprocess.run(without_python([*host_command(c_host, folder, md, "gimbal_motor"), "expect-null-quiet"]),
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and "instantiate returned NULL" in run.stdout, (run.stdout, run.stderr)
    (fatal,) = [line for line in run.stdout.splitlines() if line.startswith("log ")]
    assert fatal.startswith("log 4 logStatusFatal: no usable Python")
    for place in (f"resources/{BUNDLE}/lib/libpython", "(recorded at build time): no longer there",
                  "python3 on PATH", "TVC_COSIM_LIBPYTHON: not set", "--self-contained"):
        assert place in fatal, (place, fatal)
