"""Shared fixtures: the FMUs and the paper system, built once per test session."""

from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent


@pytest.fixture(scope="session")
def paper_build(tmp_path_factory):
    """Folder with spacecraft.fmu, gimbal_motor.fmu, controller.fmu, faulty.fmu, vendor_motor.fmu
    and tvc_paper.ssp."""
    from cosim.tools.fmu_build import DEFAULT_SCRIPTS, ROOT, build_fmus
    from cosim.tools.systems import write_paper_ssp
    from cosim.tools.vendor_build import build_vendor_motor

    out = tmp_path_factory.mktemp("paper_build")
    scripts = {**{name: ROOT / script for name, script in DEFAULT_SCRIPTS.items()},
               "faulty": TESTS / "master" / "faulty" / "faulty_fmu.py"}
    build_fmus(out, scripts)
    build_vendor_motor(out)
    write_paper_ssp(out)
    return out
