"""Shared fixtures: the FMUs and the paper system, built once per test session."""

from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent


@pytest.fixture(scope="session")
def paper_build(tmp_path_factory):
    """Folder with spacecraft.fmu, gimbal_motor.fmu, controller.fmu, faulty.fmu, discrete.fmu,
    vendor_motor.fmu, vendor_motor_l0.fmu and tvc_paper.ssp."""
    from cosim.tools.fmu_build import build_fmus
    from cosim.tools.sources import FMU_SCRIPTS, Sources
    from cosim.tools.systems import write_paper_ssp
    from cosim.tools.vendor_build import build_vendor_motor
    from tests.master.vendor_variants import build_zero_inductance_motor

    out = tmp_path_factory.mktemp("paper_build")
    scripts = {**{name: Sources().script(name) for name in FMU_SCRIPTS},
               "faulty": TESTS / "master" / "faulty" / "faulty_fmu.py",
               "discrete": TESTS / "master" / "discrete" / "discrete_fmu.py"}
    build_fmus(out, scripts)
    build_vendor_motor(out)
    build_zero_inductance_motor(out)
    write_paper_ssp(out)
    return out


#: Fixtures that build or run FMUs, start a Dask cluster or simulate a full burn: a test using any
#: of them belongs to the slow tier (``integration``) whether or not it says so itself.
INTEGRATION_FIXTURES = {"paper_build", "fmus", "model_descriptions", "toy_fmu", "model_description", "fmu_path",
                        "unzipped", "motor_factory", "full_build", "client", "couple_runs", "report", "reference",
                        "paper", "libcosim_rows", "systems"}


def pytest_collection_modifyitems(items):
    for item in items:
        if INTEGRATION_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.integration)
