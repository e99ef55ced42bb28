"""Builders of one folder take turns and write every artifact under a temporary name: two
``tvc-cosim run`` on a fresh ``build/`` at once both succeed, and a failed build leaves no
staging folder behind."""

import os
import subprocess
import sys
import tempfile
import zipfile

import pytest

from cosim.tools.cache import CACHE_VARIABLE
from cosim.tools.fmu_build import LOCK_FILE, build_fmus
from tests import REPO

ARTIFACTS = ("spacecraft.fmu", "gimbal_motor.fmu", "controller.fmu", "vendor_motor.fmu", "tvc_paper.ssp",
             "tvc_vendor_motor.ssp", "manifest.json")


def artifact_times(build) -> dict[str, int]:
    return {name: (build / name).stat().st_mtime_ns for name in ARTIFACTS}


@pytest.mark.integration
def test_two_runs_on_a_fresh_build_folder_at_once(tmp_path):
    env = {**os.environ, CACHE_VARIABLE: str(tmp_path / "cache"), "PYTHONPATH": str(REPO)}
    command = [sys.executable, "-m", "cosim.cli", "run", "--stop", "0.5", "--quiet"]
    processes = [subprocess.Popen(command, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True) for _ in range(2)]
    outputs = [process.communicate(timeout=1200) for process in processes]
    assert [process.returncode for process in processes] == [0, 0], outputs
    assert all("Traceback" not in err for _, err in outputs)
    build = tmp_path / "build"
    for name in ARTIFACTS:
        if name.endswith((".fmu", ".ssp")):
            with zipfile.ZipFile(build / name) as archive:
                assert archive.testzip() is None, name
    assert sorted(p.name for p in build.iterdir()) == sorted([*ARTIFACTS, LOCK_FILE])   # no partial file left
    built = artifact_times(build)
    third = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert third.returncode == 0, third.stderr
    assert artifact_times(build) == built                                              # the third built nothing


def test_a_failed_build_leaves_no_staging_folder(tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    broken = tmp_path / "broken_fmu.py"
    broken.write_text("raise RuntimeError('cannot describe me')\n")       # pythonfmu imports the staged script
    out = tmp_path / "out"
    with pytest.raises(RuntimeError, match="cannot describe me"):
        build_fmus(out, {"broken": broken})
    assert sorted(p.name for p in out.iterdir()) == [LOCK_FILE]
    assert list((tmp_path / "tmp").iterdir()) == []
