"""The C vendor motor replaces ours by editing the system description alone."""

import xml.etree.ElementTree as ET
from dataclasses import replace

import numpy as np
import pytest

from cosim.catalog.scenarios import paper_scenario
from cosim.master import read_system, simulate, write_ssd
from cosim.master.system import NS
from cosim.paper.cosimulation import trajectory
from cosim.reference.armature import ArmatureMotor
from cosim.reference.monolithic import simulate_reference
from cosim.tools.systems import vendor_motor_system

BURN = 10.0    # [s] the Table 3 peaks all fall in the first 2 s of the burn


@pytest.fixture(scope="module")
def systems(paper_build):
    paper = read_system(paper_build / "tvc_paper.ssp", extract_dir=paper_build / "swap")
    vendor = vendor_motor_system(paper, paper_build / "vendor_motor.fmu")
    return paper, vendor


def test_only_the_description_changes(systems, tmp_path):
    trees = {}
    for system in systems:
        path = write_ssd(system, tmp_path / f"{system.name}.ssd")
        trees[system.name] = ET.parse(path).getroot()
    a, b = trees["tvc_paper"], trees["tvc_vendor_motor"]
    components = lambda root: {c.get("name"): ET.tostring(c) for c in root.iterfind(".//ssd:Component", NS)}
    ca, cb = components(a), components(b)
    assert {k for k in ca if ca[k] != cb[k]} == {"gimbal_motor"}
    pairs = zip(a.iterfind(".//ssd:Connection", NS), b.iterfind(".//ssd:Connection", NS))
    changed = [(x.attrib, y.attrib) for x, y in pairs
               if x.attrib != y.attrib]
    assert changed and all("gimbal_motor" in (x["startElement"], x["endElement"]) for x, _ in changed)
    assert ET.tostring(a.find("ssd:DefaultExperiment", NS)) == ET.tostring(b.find("ssd:DefaultExperiment", NS))


def test_both_motors_hold_the_thrust_vector_and_their_table3_compare(systems):
    tables = {}
    for system in systems:
        tr = trajectory(simulate(system, "gauss-seidel", stop_time=BURN, step_size=1e-3), system.signals)
        tables[system.name] = (tr.table2(), tr.table3())
    (t2_ours, t3_ours), (t2_vendor, t3_vendor) = tables["tvc_paper"], tables["tvc_vendor_motor"]
    for key in t3_ours:
        # same motor data: within 20 %; a real vendor model differs (friction, gear efficiency,
        # inductance), so the figures are not identical
        assert t3_vendor[key] == pytest.approx(t3_ours[key], rel=0.2), key
    assert t3_vendor["V_max_V"] > 1.05 * t3_ours["V_max_V"]      # eta = 0.9 asks for more voltage
    assert t2_vendor["delta_ft_max_deg"] == pytest.approx(t2_ours["delta_ft_max_deg"], rel=0.05)


def test_adaptive_run_with_the_vendor_motor_matches_a_reference_with_its_armature(systems, paper_build):
    """The vendor motor's L-R armature (L/R = 0.44 ms) is a state the master cannot see: held
    inputs make its current lag. The default adaptive run still lands within 0.5 % of every
    Table 2/3 figure of the monolithic loop with the same motor equations (measured worst:
    +0.22 %, beta_ddot_m)."""
    _, vendor = systems
    burn = 50.0
    cosim = trajectory(simulate(vendor, stop_time=burn), vendor.signals)
    motor = ArmatureMotor.from_fmu(paper_build / "vendor_motor.fmu")
    reference = simulate_reference(replace(paper_scenario(), T_b=burn), armature=motor,
                                   t_eval=np.arange(round(burn / 1e-3) + 1) * 1e-3)
    for table in ("table2", "table3"):
        ours, theirs = getattr(cosim, table)(), getattr(reference, table)()
        for key, value in theirs.items():
            assert ours[key] == pytest.approx(value, rel=0.005), key
