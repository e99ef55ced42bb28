"""A plain (non-editable) install carries everything the tool needs: it builds and runs anywhere."""

import json
import subprocess
import sys
import zipfile

import pytest

from tests import REPO

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The wheel of the checkout, unpacked: what ``pip install .`` puts into site-packages."""
    tmp = tmp_path_factory.mktemp("install")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(tmp / "wheel"),
                    str(REPO)], check=True, capture_output=True, text=True, cwd=tmp)
    (wheel,) = (tmp / "wheel").glob("tvc_cosim-*.whl")
    site = tmp / "site"
    with zipfile.ZipFile(wheel) as archive:
        archive.extractall(site)
    return site


def tvc_cosim(site, cwd, *args) -> subprocess.CompletedProcess:
    """``tvc-cosim ARGS`` on the installed package alone, in ``cwd`` (not the checkout)."""
    code = ("import sys; sys.path.insert(0, sys.argv.pop(1)); import cosim, cosim.cli; "
            "print('cosim from', cosim.__file__, file=sys.stderr); sys.exit(cosim.cli.main(sys.argv[1:]))")
    return subprocess.run([sys.executable, "-c", code, str(site), *args], capture_output=True, text=True, cwd=cwd)


def test_the_wheel_carries_the_fmu_sources_and_the_data(installed):
    for rel in ("cosim/_fmus/spacecraft/spacecraft_fmu.py", "cosim/_fmus/gimbal_motor/gimbal_motor_fmu.py",
                "cosim/_fmus/controller/controller_fmu.py", "cosim/_fmus/launcher/tvc_launcher.c",
                "cosim/_fmus/vendor_motor_c/modelDescription.xml",
                "cosim/_fmus/vendor_motor_c/sources/vendor_motor_fmi2.c",
                "cosim/catalog/motors.toml",
                "cosim/sizing/studies/offset_study.toml"):
        assert (installed / rel).is_file(), rel
    assert not (installed / "fmus").exists() and not (installed / "tests").exists()


def test_build_and_run_from_another_directory(installed, tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    built = tvc_cosim(installed, elsewhere, "build", "--out", "fmus_here")
    assert built.returncode == 0, built.stderr
    assert f"cosim from {installed}" in built.stderr
    assert (elsewhere / "fmus_here" / "tvc_paper.ssp").is_file()
    run = tvc_cosim(installed, tmp_path, "run", str(elsewhere / "fmus_here" / "tvc_paper.ssp"),
                    "--algorithm", "gauss-seidel", "--stop", "0.05", "--json")
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout)
    assert result["reading"]["stop_time_s"] == pytest.approx(0.05)
    assert result["table3"]["V_max_V"] > 0
