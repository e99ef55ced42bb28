"""SSP reading and writing, and the checks of a system against model descriptions (no FMU, no build)."""

import zipfile
from pathlib import Path

import pytest
from fmpy.model_description import BaseUnit, CoSimulation, ModelDescription, ScalarVariable, SimpleType, Unit

from cosim.master import SystemValidationError, read_system, simulate, write_ssd, write_ssp
from cosim.master.checks import Problem, bound_value, check_system, load_model_descriptions
from cosim.master.ssp import read_ssd
from cosim.master.system import Component, Connection, Connector, System


def messages(problems) -> list[str]:
    """The messages of ``Problem`` records."""
    return [problem.message for problem in problems]


def full_system(folder: Path) -> System:
    """Two components with every kind of connector and parameter, links, signals and an experiment."""
    motor = Component("motor", folder / "motor.fmu",
                      {"beta": Connector("beta", "input", unit="rad"), "tau": Connector("tau", "output", unit="N.m"),
                       "J_rotor": Connector("J_rotor", "parameter", unit="kg.m2"),
                       "J_reflected": Connector("J_reflected", "calculatedParameter", unit="kg.m2"),
                       "poles": Connector("poles", "parameter", "Integer"),
                       "on": Connector("on", "parameter", "Boolean"),
                       "label": Connector("label", "parameter", "String")},
                      {"J_rotor": 1 / 3, "poles": 4, "on": True, "label": "a < b & 'c'", "R": 1e-300})
    craft = Component("craft", folder / "craft.fmu",
                      {"tau": Connector("tau", "input", unit="N.m"), "beta": Connector("beta", "output", unit="rad"),
                       "J_drive": Connector("J_drive", "parameter", unit="kg.m2")},
                      {"J_drive": 0.1, "off": False})
    return System("tvc", folder / "tvc.ssd", {"motor": motor, "craft": craft},
                  [Connection("motor", "tau", "craft", "tau"), Connection("craft", "beta", "motor", "beta")],
                  start_time=0.25, stop_time=50.0, step_size=1e-3,
                  signals={"beta": "craft.beta", "tau": "motor.tau"},
                  parameter_links=[Connection("motor", "J_reflected", "craft", "J_drive")])


def assert_same_system(read: System, written: System, folder: Path):
    assert read.name == written.name
    assert list(read.components) == list(written.components)
    for name, component in written.components.items():
        back = read.components[name]
        assert back.source == folder / Path(component.source).name
        assert back.connectors == component.connectors
        assert back.parameters == component.parameters
        assert [type(v) for v in back.parameters.values()] == [type(v) for v in component.parameters.values()]
    assert read.connections == written.connections
    assert (read.start_time, read.stop_time, read.step_size) == (written.start_time, written.stop_time,
                                                                 written.step_size)
    assert read.signals == written.signals
    assert read.parameter_links == written.parameter_links


def test_ssd_round_trip_keeps_everything(tmp_path):
    system = full_system(tmp_path)
    path = write_ssd(system, tmp_path / "tvc.ssd")
    back = read_ssd(path)
    assert back.path == path
    assert_same_system(back, system, tmp_path)
    text = path.read_text()
    assert '<ssv:Real value="0.3333333333333333" />' in text          # repr: floats come back exactly
    assert 'baseStepSize="0.001"' in text and 'numWorkerThreads="0"' in text


def test_ssp_archive_round_trip_carries_the_fmus(tmp_path):
    system = full_system(tmp_path)
    for name in ("motor", "craft"):
        (tmp_path / f"{name}.fmu").write_bytes(name.encode() * 10)
    archive = write_ssp(system, tmp_path / "tvc.ssp")
    with zipfile.ZipFile(archive) as z:
        assert sorted(z.namelist()) == ["SystemStructure.ssd", "craft.fmu", "motor.fmu"]
    back = read_system(archive, extract_dir=tmp_path / "x")
    assert back.path == archive                                  # messages name the archive
    assert_same_system(back, system, tmp_path / "x")
    assert (tmp_path / "x" / "motor.fmu").read_bytes() == b"motor" * 10


def test_optional_parts_stay_absent(tmp_path):
    bare = System("bare", tmp_path / "bare.ssd", {"a": Component("a", tmp_path / "a.fmu")}, [])
    text = write_ssd(bare, tmp_path / "bare.ssd").read_text()
    assert "stopTime" not in text and "FixedStepAlgorithm" not in text and "ssd:Annotations" not in text
    back = read_system(tmp_path / "bare.ssd")
    assert (back.start_time, back.stop_time, back.step_size, back.signals, back.parameter_links) == (0.0, None, None,
                                                                                                   {}, [])
    assert back.components["a"].parameters == {} and back.components["a"].connectors == {}


def test_parameters_from_an_ssv_file(tmp_path):
    write_ssd(System("s", tmp_path / "s.ssd", {"a": Component("a", tmp_path / "a.fmu")}, []), tmp_path / "s.ssd")
    (tmp_path / "a.ssv").write_text(
        '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" '
        'name="p"><ssv:Parameters><ssv:Parameter name="k"><ssv:Integer value="7"/></ssv:Parameter>'
        '<ssv:Parameter name="on"><ssv:Boolean value="1"/></ssv:Parameter></ssv:Parameters></ssv:ParameterSet>')
    text = (tmp_path / "s.ssd").read_text().replace(
        "<ssd:Connectors />", '<ssd:ParameterBindings><ssd:ParameterBinding source="a.ssv"/></ssd:ParameterBindings>')
    (tmp_path / "s.ssd").write_text(text)
    assert read_system(tmp_path / "s.ssd").components["a"].parameters == {"k": 7, "on": True}


BAD_FILES = {     # file name, content, start of the one problem reported
    "malformed XML": ("s.ssd", "<ssd:SystemStructureDescription", "malformed XML in {path}: "),
    "wrong root": ("s.ssd", "<SystemStructure/>", "{path}: root element is SystemStructure, not "
                                                  "ssd:SystemStructureDescription"),
    "no system": ("s.ssd", '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/'
                           'SystemStructureDescription" name="x"/>', "{path}: no ssd:System"),
    "not a zip": ("s.ssp", "not a zip", "{path} is not an SSP (zip) archive"),
}


@pytest.mark.parametrize("case", BAD_FILES)
def test_bad_files_are_named(tmp_path, case):
    name, content, message = BAD_FILES[case]
    path = tmp_path / name
    path.write_text(content)
    with pytest.raises(SystemValidationError) as err:
        read_system(path)
    assert len(err.value.problems) == 1 and err.value.problems[0].startswith(message.format(path=path))


def test_missing_files_are_named(tmp_path):
    with pytest.raises(SystemValidationError, match=r"system file not found: .*nothing\.ssp"):
        read_system(tmp_path / "nothing.ssp")
    with zipfile.ZipFile(tmp_path / "empty.ssp", "w") as z:
        z.writestr("other.txt", "")
    with pytest.raises(SystemValidationError, match=r"empty\.ssp has no SystemStructure\.ssd"):
        read_system(tmp_path / "empty.ssp")
    write_ssd(System("s", tmp_path / "s.ssd", {"a": Component("a", tmp_path / "a.fmu")}, []), tmp_path / "s.ssd")
    bindings = '<ssd:ParameterBindings><ssd:ParameterBinding source="gone.ssv"/></ssd:ParameterBindings>'
    text = (tmp_path / "s.ssd").read_text().replace("<ssd:Connectors />", bindings)
    (tmp_path / "s.ssd").write_text(text)
    with pytest.raises(SystemValidationError) as err:
        read_system(tmp_path / "s.ssd")
    assert err.value.problems == [f"file not found: {tmp_path / 'gone.ssv'}"]


def test_bad_parameter_value_names_file_and_parameter(tmp_path):
    system = System("s", tmp_path / "s.ssd", {"a": Component("a", tmp_path / "a.fmu", parameters={"k": 1.5})}, [])
    path = write_ssd(system, tmp_path / "s.ssd")
    path.write_text(path.read_text().replace('value="1.5"', 'value="fast"'))
    with pytest.raises(SystemValidationError) as err:
        read_system(path)
    assert err.value.problems == [f"{path}: component 'a': parameter 'k': bad Real value 'fast'"]


# ------------------------------------------------------------------------------ checks

def variable(name, causality, unit=None, kind="Real", declared=None):
    return ScalarVariable(name=name, valueReference=0, type=kind, causality=causality, unit=unit, declaredType=declared)


def description(*variables):
    return ModelDescription(modelVariables=list(variables), coSimulation=CoSimulation(modelIdentifier="m"))


def checked_pair(tmp_path):
    """full_system's components as fmpy model descriptions, consistent with it."""
    torque = SimpleType(name="Torque", unit="N.m")
    motor = description(variable("beta", "input", "rad"), variable("tau", "output", declared=torque),
                        variable("J_rotor", "parameter", "kg.m2"),
                        variable("J_reflected", "calculatedParameter", "kg.m2"),
                        variable("poles", "parameter", kind="Integer"), variable("on", "parameter", kind="Boolean"),
                        variable("label", "parameter", kind="String"), variable("R", "parameter", "Ohm"))
    craft = description(variable("tau", "input", "N.m"), variable("beta", "output", "rad"),
                        variable("J_drive", "parameter", "kg.m2"), variable("off", "parameter", kind="Boolean"),
                        variable("M_ox", "input", "N.m"))
    return full_system(tmp_path), {"motor": motor, "craft": craft}


def test_check_system_passes_a_consistent_system_and_lists_every_problem(tmp_path):
    system, descriptions = checked_pair(tmp_path)
    assert check_system(system, descriptions, settable={"craft.M_ox"}) == []
    warnings = []
    assert check_system(system, descriptions, warnings=warnings) == []          # FMI: it keeps its start value
    assert warnings == ["input craft.M_ox is neither connected nor set: it keeps its start value None"]
    system.components["craft"].connectors["beta"] = Connector("beta", "input", unit="deg")
    system.connections.append(Connection("motor", "beta", "craft", "tau"))
    system.parameter_links.append(Connection("craft", "beta", "motor", "J_rotor"))
    system.signals["ghost"] = "craft.nope"
    problems = check_system(system, descriptions, settable={"craft.M_ox"})
    assert messages(problems) == [
        "component 'craft': connector 'beta' has kind 'input' but the FMU declares causality 'output'",
        "component 'craft': connector 'beta' has unit 'deg', the FMU 'rad'",
        "connection motor.beta -> craft.tau: causality input -> input, expected output -> input",
        "connection motor.beta -> craft.tau: units 'rad' and 'N.m' differ and 'rad' has no unit definition",
        "connection motor.beta -> craft.tau: input craft.tau is connected twice",
        "parameter link craft.beta -> motor.J_rotor: causality output -> parameter, expected calculatedParameter "
        "-> parameter",
        "signal 'ghost': no variable 'craft.nope'"]


def test_unreadable_fmus_and_misnamed_overrides_are_listed_before_the_run(tmp_path, monkeypatch):
    (tmp_path / "junk.fmu").write_bytes(b"not a zip")
    system = System("s", tmp_path / "s.ssd", {"gone": Component("gone", tmp_path / "gone.fmu"),
                                              "junk": Component("junk", tmp_path / "junk.fmu")}, [],
                    stop_time=1.0, step_size=0.1)
    descriptions, problems = load_model_descriptions(system)
    assert descriptions == {}
    assert [p.kind for p in problems] == ["fmu", "fmu"]
    assert problems[0].message == f"component 'gone': FMU not found: {tmp_path / 'gone.fmu'}"
    assert problems[1].message.startswith(f"component 'junk': cannot read {tmp_path / 'junk.fmu'}: ")

    _, descriptions = checked_pair(tmp_path)
    monkeypatch.setattr("cosim.master.execution.load_model_descriptions", lambda system: (descriptions, []))
    system = full_system(tmp_path)
    with pytest.raises(SystemValidationError) as err:
        simulate(system, overrides={"craft.M_ox": 0.0, "craft.m_sc": 1.0, "ghost.x": 2.0})
    assert err.value.problems == ["override 'craft.m_sc': component 'craft' has no variable 'm_sc'",
                                  "override 'ghost.x': no component 'ghost'"]
    assert str(tmp_path / "tvc.ssd") in str(err.value)


# ------------------------------------------------------------------------------ units and types

def with_units(md, **units):
    """``md`` with unit definitions: name -> BaseUnit keyword arguments."""
    md.unitDefinitions = [Unit(name=name, baseUnit=BaseUnit(**base)) for name, base in units.items()]
    return md


NM = {"kg": 1, "m": 2, "s": -2}


def torque_pair(start_unit, end_unit, **definitions):
    source = with_units(description(variable("y", "output", start_unit)), **definitions)
    sink = with_units(description(variable("u", "input", end_unit)), **definitions)
    system = System("s", Path("s.ssd"), {"a": Component("a", Path("a.fmu")), "b": Component("b", Path("b.fmu"))},
                    [Connection("a", "y", "b", "u")])
    return system, {"a": source, "b": sink}


def test_units_are_compared_by_definition_not_by_name():
    assert check_system(*torque_pair("Nm", "N.m", **{"Nm": NM, "N.m": NM})) == []
    scaled = check_system(*torque_pair("mN.m", "N.m", **{"mN.m": {**NM, "factor": 1e-3}, "N.m": NM}))
    assert messages(scaled) == ["connection a.y -> b.u: units 'mN.m' -> 'N.m' are one dimension with factor 0.001; "
                      "this master does not scale connections: give both ends one unit"]
    other = check_system(*torque_pair("N.m", "A", **{"N.m": NM, "A": {"A": 1}}))
    assert messages(other) == ["connection a.y -> b.u: unit mismatch 'N.m' -> 'A' (different dimensions)"]
    warnings = []
    assert check_system(*torque_pair(None, "N.m", **{"N.m": NM}), warnings=warnings) == []
    assert warnings == ["connection a.y -> b.u: start has no unit; taken as 'N.m'"]


def test_bound_types_must_match_the_fmu_variable(tmp_path):
    system, descriptions = checked_pair(tmp_path)
    system.components["craft"].parameters.update({"J_drive": True, "off": 1.0})
    system.components["motor"].parameters.update({"poles": 2.5, "label": 3})
    assert messages(check_system(system, descriptions, settable={"craft.M_ox"})) == [
        "component 'motor': parameter 'poles' is bound to the float 2.5, but the FMU variable is Integer",
        "component 'motor': parameter 'label' is bound to the int 3, but the FMU variable is String",
        "component 'craft': parameter 'J_drive' is bound to the bool True, but the FMU variable is Real",
        "component 'craft': parameter 'off' is bound to the float 1.0, but the FMU variable is Boolean"]


SSD_WITH_UNITS = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" name="u" version="1.0">
  <ssd:System name="u">
    <ssd:Elements>
      <ssd:Component name="motor" source="motor.fmu">
        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="own"><ssv:Parameters>
            <ssv:Parameter name="L"><ssv:Real value="90" unit="uH"/></ssv:Parameter>
            <ssv:Parameter name="R"><ssv:Real value="0.5"/></ssv:Parameter>
          </ssv:Parameters></ssv:ParameterSet>
        </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="motor" source="other.fmu"/>
    </ssd:Elements>
    <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
      <ssv:ParameterSet version="1.0" name="system"><ssv:Parameters>
        <ssv:Parameter name="motor.R"><ssv:Real value="9.0"/></ssv:Parameter>
        <ssv:Parameter name="motor.k"><ssv:Real value="0.02"/></ssv:Parameter>
        <ssv:Parameter name="ghost.x"><ssv:Real value="1.0"/></ssv:Parameter>
      </ssv:Parameters></ssv:ParameterSet>
    </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
  </ssd:System>
  <ssd:Units>
    <ssc:Unit name="uH"><ssc:BaseUnit kg="1" m="2" s="-2" A="-2" factor="1e-6"/></ssc:Unit>
  </ssd:Units>
</ssd:SystemStructureDescription>
"""


def test_value_units_system_bindings_and_duplicate_names(tmp_path):
    (tmp_path / "u.ssd").write_text(SSD_WITH_UNITS)
    system = read_system(tmp_path / "u.ssd")
    motor = system.components["motor"]
    assert motor.parameters == {"L": 90.0, "R": 0.5, "k": 0.02}        # the component's own R wins
    assert motor.parameter_units == {"L": "uH"}
    assert messages(system.problems) == ["component 'motor' is defined twice",
                               "system parameter binding 'ghost.x': no component 'ghost'"]
    md = with_units(description(variable("L", "parameter", "H"), variable("R", "parameter", "Ohm"),
                                variable("k", "parameter", "1")),
                    H={"kg": 1, "m": 2, "s": -2, "A": -2}, Ohm={"kg": 1, "m": 2, "s": -3, "A": -2})
    assert bound_value(system, "motor", "L", md) == (pytest.approx(9e-5), None)
    assert bound_value(system, "motor", "R", md) == (0.5, None)
    motor.parameter_units["R"] = "uH"
    assert bound_value(system, "motor", "R", md)[1] == Problem(
        "unit-mismatch", "component 'motor': parameter 'R' = 0.5 uH: the FMU variable is in 'Ohm', of another "
        "dimension")
