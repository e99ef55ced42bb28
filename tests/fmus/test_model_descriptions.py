"""modelDescription.xml of the three built FMUs, and the physics_hash stamp (stale detection)."""

import shutil
import subprocess
import sys

import pytest
from fmpy.validation import validate_fmu

from cosim.tools.fmu_build import (DEFAULT_SCRIPTS, ROOT, build_all, build_fmus, check_stamps, fmu_stamp,
                         physics_hash, run_isolated, shipped_files)
from tests.fmus.harness import HARNESS

NAMES = ["spacecraft", "gimbal_motor", "controller"]
# output -> direct feed-through inputs (the contract with the master)
DEPENDENCIES = {
    "spacecraft": {name: [] for name in ("phi", "theta", "psi", "omega_x", "omega_y", "omega_z", "beta",
                                         "beta_dot", "h_rx", "h_ry", "delta_FT", "dv_z")},
    "gimbal_motor": {name: ["V_cmd", "beta_dot"] for name in ("M_ox", "current", "omega_em", "tau_em", "V")},
    "controller": {"V_cmd": ["phi", "theta", "omega_x", "omega_y", "beta", "beta_dot"],
                   "tau_rx": ["h_rx"], "tau_ry": ["h_ry"]},
}


def test_the_default_build_makes_all_three(fmus):
    assert list(fmus) == NAMES == list(DEFAULT_SCRIPTS)
    assert all(path.is_file() for path in fmus.values())


def test_build_all_writes_the_fmus_and_the_paper_system(tmp_path):
    built = build_all(tmp_path)
    assert list(built) == NAMES + ["vendor_motor", "tvc_paper", "tvc_vendor_motor"]
    assert all(path.is_file() and path.parent == tmp_path for path in built.values())
    assert built["tvc_paper"].name == "tvc_paper.ssp"
    assert check_stamps([built[name] for name in NAMES + ["vendor_motor"]]) == []   # vendor: unstamped


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validation_reports_nothing(fmus, name):
    assert validate_fmu(str(fmus[name])) == []


def test_fmpy_validate_cli(fmus):
    for path in fmus.values():
        cli = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(path)],
                             capture_output=True, text=True, check=True)
        assert cli.stdout.strip() == "No problems found."


@pytest.mark.parametrize("name", NAMES)
def test_units_on_every_real_and_declared_dependencies(model_descriptions, name):
    md = model_descriptions[name]
    variables = list(md.iter("ScalarVariable"))
    reals = [sv for sv in variables if sv.find("Real") is not None]
    assert reals and all(sv.find("Real").get("unit") for sv in reals)
    assert {u.get("name") for u in md.iter("Unit")} == {sv.find("Real").get("unit") for sv in reals}
    names = {str(i + 1): sv.get("name") for i, sv in enumerate(variables)}
    outputs = {names[u.get("index")]: sorted(names[i] for i in u.get("dependencies").split())
               for u in md.find("ModelStructure/Outputs")}
    assert outputs == {out: sorted(deps) for out, deps in DEPENDENCIES[name].items()}
    assert all("dependencies" in u.attrib for u in md.find("ModelStructure/Outputs"))


def test_stamps_are_current_and_equal(fmus):
    stamps = {fmu_stamp(path) for path in fmus.values()}
    assert stamps == {physics_hash()}
    assert check_stamps(fmus.values()) == []


def test_a_stale_fmu_is_detected(fmus, tmp_path):
    """A build from modified physics carries another stamp: check_stamps and the FMU itself say so."""
    staged = tmp_path / "tree"
    for rel in shipped_files(ROOT):
        (staged / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / rel, staged / rel)
    with open(staged / "cosim/physics/gimbal_motor.py", "a", encoding="utf-8") as source:
        source.write("\n# a change after the last build\n")
    script = ROOT / DEFAULT_SCRIPTS["gimbal_motor"]
    stale = build_fmus(tmp_path / "out", {"gimbal_motor": script}, root=staged)["gimbal_motor"]
    assert fmu_stamp(stale) == physics_hash(staged) != physics_hash()
    problems = check_stamps([fmus["spacecraft"], stale])
    assert len(problems) == 2
    assert str(stale) in problems[0] and "rebuild" in problems[0]
    assert "different builds" in problems[1]
    # at run time: a process that loaded the current spacecraft FMU first runs its cosim for both,
    # and the stale motor FMU warns at initialization
    result = run_isolated(HARNESS + r'''
sc = open_fmu(PAYLOAD["current"], "sc")
sc.fmu.exitInitializationMode()
motor = open_fmu(PAYLOAD["stale"], "motor")
motor.fmu.exitInitializationMode()
emit({"sc": sc.messages, "motor": motor.messages})
''', {"current": str(fmus["spacecraft"]), "stale": str(stale)})
    assert not any("physics_hash" in text for _, _, text in result["sc"])
    warnings = [text for status, _, text in result["motor"] if status == 1]
    assert len(warnings) == 1 and fmu_stamp(stale) in warnings[0] and physics_hash() in warnings[0]
