"""The SSPs we write are standard SSP 1.0: fmpy's schema validation accepts them, and fmpy's own
SSP simulator and ecos (ecospy) run them with every component's parameters."""

from dataclasses import replace

import numpy as np
import pytest
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import ParameterSet, read_ssd

from cosim.catalog.scenarios import paper_scenario
from cosim.master import read_system, simulate, write_ssp
from cosim.tools.isolated import run_isolated
from cosim.tools.systems import paper_system, vendor_motor_system
from tests.ecos import LOAD_ECOSPY_SOURCE

pytestmark = pytest.mark.integration
COMPARED = ("spacecraft.beta", "spacecraft.delta_FT", "spacecraft.phi", "gimbal_motor.V")


def test_the_shipped_ssps_validate_against_the_ssp_schemas(paper_build, tmp_path):
    paper = paper_system(paper_build)
    for system in (paper, vendor_motor_system(paper, paper_build / "vendor_motor.fmu")):
        read_ssd(str(write_ssp(system, tmp_path / f"{system.name}.ssp")), validate=True)   # raises if invalid


def bound_parameters(ssp) -> ParameterSet:
    """The components' inline parameter bindings of ``ssp`` as the one prefixed set fmpy applies:
    fmpy's ``simulate_ssp`` ignores ParameterBindings and applies only a ``parameter_set`` given."""
    merged = ParameterSet(name="bindings")
    merged.parameters = [replace_name(parameter, f"{component.name}.{parameter.name}")
                         for component in read_ssd(str(ssp)).system.elements
                         for binding in component.parameterBindings
                         for pset in binding.parameterValues for parameter in pset.parameters]
    return merged


def replace_name(parameter, name):
    parameter.name = name
    return parameter


def agree(theirs, ours, names=COMPARED) -> None:
    """Final values and maxima within 2e-3 of the range (O(h) between coupling schemes); fmpy
    stamps the values after a step at its start time, hence ours from the second row."""
    for name in names:
        a, b = theirs[name], ours[name][1:]
        scale = np.max(np.abs(b))
        assert abs(a[-1] - b[-1]) < 2e-3 * scale and abs(np.max(np.abs(a)) - scale) < 2e-3 * scale, name


@pytest.mark.parametrize("system", ["tvc_paper", "tvc_vendor_motor"])
def test_fmpy_simulate_ssp_runs_the_shipped_ssps_like_our_jacobi(paper_build, tmp_path, system):
    """Without any parameter set: the FMUs' own defaults are the shipped scenario's values."""
    paper = paper_system(paper_build)
    chosen = paper if system == "tvc_paper" else vendor_motor_system(paper, paper_build / "vendor_motor.fmu")
    ssp = write_ssp(chosen, tmp_path / f"{system}.ssp")
    ours = simulate(read_system(ssp), "jacobi", stop_time=1.0, step_size=1e-3)
    names = [n for n in (*COMPARED, "gimbal_motor.u_term") if n in ours.values]
    agree(simulate_ssp(str(ssp), stop_time=1.0, step_size=1e-3), ours, names)


def test_fmpy_simulate_ssp_applies_the_bound_parameters_given_as_its_set(paper_build, tmp_path):
    """A geared-up variant (N_g = 20, couples about x and y): fmpy's simulator and ours on one file."""
    base = paper_scenario()
    scenario = replace(base, N_g=20.0, spacecraft=replace(base.spacecraft, tau_couple_B=(5.0, 8.0, 0.0)))
    ssp = write_ssp(paper_system(paper_build, scenario), tmp_path / "variant.ssp")
    ours = simulate(read_system(ssp), "jacobi", stop_time=1.0, step_size=1e-3)
    agree(simulate_ssp(str(ssp), stop_time=1.0, step_size=1e-3, parameter_set=bound_parameters(ssp)), ours)
    default = simulate(read_system(paper_build / "tvc_paper.ssp"), "jacobi", stop_time=1.0, step_size=1e-3)
    assert all(abs(ours[n][-1] - default[n][-1]) > 0.05 * np.max(np.abs(ours[n])) for n in COMPARED)


ECOS = LOAD_ECOSPY_SOURCE + """
EcosSimulation = load_ecospy().EcosSimulation
sim = EcosSimulation(step_size=1e-3, ssp_path=PAYLOAD["ssp"])
sim.init()                                   # no parameter set named
rows = []
for _ in range(PAYLOAD["steps"]):
    sim.step()
    rows.append([sim.get_real(name.replace(".", "::")) for name in PAYLOAD["names"]])
couple = sim.get_real("spacecraft::tau_couple_x")
sim.terminate()
emit({"rows": rows, "couple": couple})
"""


@pytest.mark.parametrize("system", ["tvc_paper", "tvc_vendor_motor"])
def test_ecos_runs_the_shipped_ssps_like_our_jacobi(paper_build, tmp_path, system):
    """ecos applies an inline ParameterSet only when its name is given, so at most one component's
    set could apply; without a name every FMU runs on its defaults, which are the shipped
    scenario's values. ecos runs in a fresh process (it loads the Python FMUs into its host)."""
    paper = paper_system(paper_build)
    chosen = paper if system == "tvc_paper" else vendor_motor_system(paper, paper_build / "vendor_motor.fmu")
    ssp = write_ssp(chosen, tmp_path / f"{system}.ssp")
    ours = simulate(read_system(ssp), "jacobi", stop_time=1.0, step_size=1e-3)
    names = [n for n in (*COMPARED, "gimbal_motor.u_term") if n in ours.values]
    result = run_isolated(ECOS, {"ssp": str(ssp), "steps": 1000, "names": names}, timeout=300)
    assert result["couple"] == 12.64
    columns = np.array(result["rows"]).T
    agree(dict(zip(names, columns)), ours, names)
