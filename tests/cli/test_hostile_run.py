"""Hostile input to ``run``, ``validate`` and their SSP files: each case is refused with exit status
2 and one line ``error: ...`` naming the problem, no traceback, nothing run.

The fast cases fail while the system file or the options are read, before any FMU is loaded (their
FMU files do not even exist); the integration ones need the built FMUs (``paper_build``)."""

import shutil
import zipfile
from pathlib import Path

import pytest

from cosim.cli import main
from cosim.master import write_ssd
from cosim.master.system import Component, Connector, System

BASE_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
  xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"
  xmlns:tvc="https://tvc-cosim.example/SSP/Annotations" name="h" version="1.0">
  <ssd:System name="h">
    <ssd:Elements>
      <ssd:Component name="a" source="a.fmu">
        <ssd:Connectors>
          <ssd:Connector name="y" kind="output"><ssc:Real unit="N.m"/></ssd:Connector>
          <ssd:Connector name="u" kind="input"><ssc:Real unit="N.m"/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
            <ssv:Parameter name="gain"><ssv:Real value="2.0"/></ssv:Parameter>
          </ssv:Parameters></ssv:ParameterSet>
        </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
        <ssd:Annotations><ssc:Annotation type="other.vendor"><x/></ssc:Annotation></ssd:Annotations>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="a" startConnector="y" endElement="a" endConnector="u"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:Units><ssc:Unit name="N.m"><ssc:BaseUnit kg="1" m="2" s="-2"/></ssc:Unit></ssd:Units>
  <ssd:DefaultExperiment startTime="0.0" stopTime="1.0">
    <ssd:Annotations><ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm>
      <osp:FixedStepAlgorithm baseStepSize="0.01"/></osp:Algorithm></ssc:Annotation></ssd:Annotations>
  </ssd:DefaultExperiment>
  <ssd:Annotations><ssc:Annotation type="org.tvc-cosim"><tvc:Annotations>
    <tvc:Signal role="torque" variable="a.y"/>
  </tvc:Annotations></ssc:Annotation></ssd:Annotations>
</ssd:SystemStructureDescription>
"""
GAIN = '<ssv:Real value="2.0"/>'
SIGNAL = '<tvc:Signal role="torque" variable="a.y"/>'
CONNECTOR_U = '<ssd:Connector name="u" kind="input"><ssc:Real unit="N.m"/></ssd:Connector>'
CONNECTION = '<ssd:Connection startElement="a" startConnector="y" endElement="a" endConnector="u"/>'
VENDOR_ANNOTATION = '<ssc:Annotation type="other.vendor"><x/></ssc:Annotation>'

#: case -> (replaced text of BASE_SSD, its replacement, text the error line must hold)
SSD_CASES = {
    "parameter with two values": (GAIN, GAIN + '<ssv:Integer value="3"/>', "parameter 'gain' has 2 values"),
    "parameter given twice": (GAIN + "</ssv:Parameter>",
                              GAIN + '</ssv:Parameter><ssv:Parameter name="gain"><ssv:Real value="1"/></ssv:Parameter>',
                              "parameter 'gain' is given twice"),
    "Integer value 1.5": (GAIN, '<ssv:Integer value="1.5"/>', "bad Integer value '1.5'"),
    "Boolean value maybe": (GAIN, '<ssv:Boolean value="maybe"/>', "bad Boolean value 'maybe'"),
    "Enumeration value": (GAIN, '<ssv:Enumeration value="x"/>', "ssv:Enumeration values are not supported"),
    "stop time not a number": ('stopTime="1.0"', 'stopTime="soon"', "stopTime='soon' is not a finite number"),
    "stop time nan": ('stopTime="1.0"', 'stopTime="NaN"', "stopTime='NaN' is not a finite number"),
    "start time not a number": ('startTime="0.0"', 'startTime="t0"', "startTime='t0' is not a finite number"),
    "step size missing": ('baseStepSize="0.01"', "", "osp:FixedStepAlgorithm has no baseStepSize"),
    "step size not a number": ('baseStepSize="0.01"', 'baseStepSize="1ms"', "baseStepSize='1ms' is not a finite"),
    "unit exponent not a whole number": ('m="2"', 'm="two"', "BaseUnit m='two' is not a finite number"),
    "unit factor 0": ('s="-2"', 's="-2" factor="0"', "unit 'N.m': BaseUnit factor='0'"),
    "unit without a name": ('<ssc:Unit name="N.m">', "<ssc:Unit>", "an ssc:Unit has no name"),
    "connector of no kind": (CONNECTOR_U, CONNECTOR_U.replace(' kind="input"', ""), "connector 'u' of kind None"),
    "connector of an unknown kind": (CONNECTOR_U, CONNECTOR_U.replace("input", "sideways"),
                                     "connector 'u' of kind 'sideways'"),
    "Enumeration connector": (CONNECTOR_U, CONNECTOR_U.replace('<ssc:Real unit="N.m"/>', "<ssc:Enumeration/>"),
                              "ssc:Enumeration connectors are not supported"),
    "connector defined twice": (CONNECTOR_U, CONNECTOR_U * 2, "connector 'u' is defined twice"),
    "connection without an end": (CONNECTION, CONNECTION.replace(' endConnector="u"', ""),
                                  "an ssd:Connection needs startElement"),
    "component without a source": (' source="a.fmu"', "", "needs a name and a source"),
    "nested system": ("</ssd:Elements>", '<ssd:System name="inner"/></ssd:Elements>', "nested ssd:System"),
    "our signal outside tvc:Annotations": (f"<tvc:Annotations>\n    {SIGNAL}\n  </tvc:Annotations>", SIGNAL,
                                           "Annotations/Annotation is not read by this master"),
    "our annotation on a component": (VENDOR_ANNOTATION,
                                      f'<ssc:Annotation type="org.tvc-cosim"><tvc:Annotations>{SIGNAL}'
                                      "</tvc:Annotations></ssc:Annotation>", "Annotations/Annotation is not read"),
    "unknown element of ours": (SIGNAL, '<tvc:Signals role="torque" variable="a.y"/>',
                                "tvc:Annotations holds {https://tvc-cosim.example/SSP/Annotations}Signals"),
    "signal without a variable": (SIGNAL, '<tvc:Signal role="torque"/>', "has no variable"),
    "signal role twice": (SIGNAL, SIGNAL * 2, "tvc:Signal role 'torque' is given twice"),
    "parameter link without a component": (SIGNAL, '<tvc:ParameterLink source="J_reflected" target="a.gain"/>',
                                           "source and target are component.variable"),
    "sample period without a parameter": (SIGNAL, '<tvc:SamplePeriod component="a"/>', "has no parameter"),
}

#: case -> (command line; SSD/TMP are replaced by the base SSD file and the test's folder, text of the error)
OPTION_CASES = {
    "validate: an algorithm twice": (["validate", "SSD", "--algorithms", "jacobi,adaptive,jacobi"],
                                     "--algorithms: jacobi given twice"),
    "validate: a step twice": (["validate", "SSD", "--steps", "0.01,0.005,0.01"], "--steps: 0.01 given twice"),
    "validate: an rtol twice": (["validate", "SSD", "--rtols", "1e-3,1e-3"], "--rtols: 0.001 given twice"),
    "validate: empty --steps": (["validate", "SSD", "--steps", ""], "--steps: empty list"),
    "validate: --rtols of commas only": (["validate", "SSD", "--rtols", ",,"], "--rtols: empty list"),
    "validate: empty --algorithms": (["validate", "SSD", "--algorithms", ""], "--algorithms: empty list"),
    "validate: stop 1e12": (["validate", "SSD", "--stop", "1e12"], "more than the limit of 2 GiB"),
    "validate: stop 1e6 at a 1 ms step": (["validate", "SSD", "--stop", "1e6", "--algorithms", "jacobi",
                                          "--steps", "0.001"], "GiB (points x outputs x 8 bytes)"),
    "validate: --plot in a missing folder": (["validate", "SSD", "--plot", "TMP/nowhere/v.png"],
                                             "nowhere does not exist"),
    "run: --out in a missing folder": (["run", "SSD", "--out", "TMP/nowhere/r.csv"], "nowhere does not exist"),
    "run: a folder as the system": (["run", "TMP"], "is a folder, not an .ssp archive or .ssd file"),
    "run: a damaged archive": (["run", "TMP/damaged.ssp"], "damaged.ssp"),
}


def assert_one_error_line(code: int, err: str, expected: str, status: int = 2):
    assert code == status, err
    assert err.startswith("error: ") and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1, err
    assert expected in err, err


@pytest.fixture
def base_ssd(tmp_path):
    (tmp_path / "h.ssd").write_text(BASE_SSD)
    return tmp_path / "h.ssd"


@pytest.mark.parametrize("case", SSD_CASES)
def test_a_malformed_ssd_is_one_error_line(case, tmp_path, capsys):
    old, new, expected = SSD_CASES[case]
    assert BASE_SSD.count(old) == 1, case
    (tmp_path / "h.ssd").write_text(BASE_SSD.replace(old, new))
    assert_one_error_line(main(["run", str(tmp_path / "h.ssd"), "--quiet"]), capsys.readouterr().err, expected)


def test_the_base_ssd_reads_and_fails_only_at_its_missing_fmu(base_ssd, capsys):
    """The cases above change one thing each of a file that is otherwise read in full."""
    code = main(["run", str(base_ssd), "--quiet"])
    assert_one_error_line(code, capsys.readouterr().err, f"{base_ssd.parent / 'a.fmu'}: cannot read its build stamp")


def test_an_ssv_file_that_is_no_parameter_set_is_refused(base_ssd, capsys):
    (base_ssd.parent / "p.ssv").write_text('<ssd:System xmlns:ssd="http://ssp-standard.org/SSP1/'
                                           'SystemStructureDescription" name="x"/>')
    text = base_ssd.read_text()
    start, end = text.index("<ssd:ParameterBindings>"), text.index("</ssd:ParameterBindings>")
    base_ssd.write_text(text[:start] + '<ssd:ParameterBindings><ssd:ParameterBinding source="p.ssv"/>'
                        + text[end:])
    code = main(["run", str(base_ssd), "--quiet"])
    assert_one_error_line(code, capsys.readouterr().err, "p.ssv: root element is")


@pytest.mark.parametrize("case", OPTION_CASES)
def test_bad_options_are_refused_before_any_work(case, base_ssd, capsys):
    argv, expected = OPTION_CASES[case]
    with zipfile.ZipFile(base_ssd.parent / "damaged.ssp", "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("SystemStructure.ssd", BASE_SSD * 20)
    damaged = bytearray((base_ssd.parent / "damaged.ssp").read_bytes())
    damaged[60:90] = bytes(30)                 # inside the compressed SystemStructure.ssd
    (base_ssd.parent / "damaged.ssp").write_bytes(bytes(damaged))
    argv = [arg.replace("SSD", str(base_ssd)).replace("TMP", str(base_ssd.parent)) for arg in argv]
    assert_one_error_line(main(argv), capsys.readouterr().err, expected)


def test_there_are_at_least_twenty_five_cases():
    assert len(SSD_CASES) + len(OPTION_CASES) + len(INTEGRATION_CASES) >= 25


# ------------------------------------------------------------------------------ with built FMUs

def discrete_ssd(folder, fmu, start_count) -> str:
    """One discrete.fmu component whose Integer parameter start_count is bound to ``start_count``
    (the SSD and a copy of the FMU in ``folder``)."""
    fmu = Path(shutil.copy(fmu, folder))
    a = Component("a", fmu, {"count": Connector("count", "output", "Integer")}, {"start_count": start_count})
    return str(write_ssd(System("d", folder / "d.ssd", {"a": a}, [], stop_time=0.1, step_size=0.01),
                         folder / "d.ssd"))


#: case -> (extra arguments of ``run DISCRETE``, error text); DISCRETE binds start_count = 3
INTEGRATION_CASES = {
    "--set an Integer to 1e10": (["--set", "a.start_count=1e10"], "is an FMI Integer (-2147483648..2147483647)"),
    "--set an Integer to 2^31": (["--set", "a.start_count=2147483648"], "not 2.14748e+09"),
    "--set an Integer to -2^31 - 1": (["--set", "a.start_count=-2147483649"], "is an FMI Integer"),
    "--set an Integer to 1.5": (["--set", "a.start_count=1.5"], "'start_count' is a Integer, not 1.5"),
    "--set an Integer input to 1e10": (["--set", "a.n_in=1e10"], "override 'a.n_in'"),
    "--out in a missing folder": (["--out", "TMP/nowhere/r.csv"], "does not exist; create it first"),
}


@pytest.mark.integration
@pytest.mark.parametrize("case", INTEGRATION_CASES)
def test_values_outside_the_fmi_integer_range_are_refused(case, paper_build, tmp_path, capsys):
    extra, expected = INTEGRATION_CASES[case]
    ssd = discrete_ssd(tmp_path, paper_build / "discrete.fmu", 3)
    argv = ["run", ssd, "--algorithm", "gauss-seidel", "--quiet", *[a.replace("TMP", str(tmp_path)) for a in extra]]
    assert_one_error_line(main(argv), capsys.readouterr().err, expected)


@pytest.mark.integration
def test_an_ssd_binding_outside_the_integer_range_is_refused_and_the_largest_is_taken(paper_build, tmp_path,
                                                                                      capsys):
    code = main(["run", discrete_ssd(tmp_path, paper_build / "discrete.fmu", 99999999999), "--quiet"])
    assert_one_error_line(code, capsys.readouterr().err, "parameter 'start_count' = 99999999999 is outside the "
                                                         "FMI Integer range -2147483648..2147483647")
    csv = tmp_path / "d.csv"
    assert main(["run", discrete_ssd(tmp_path, paper_build / "discrete.fmu", 2 ** 31 - 11), "--quiet",
                 "--algorithm", "gauss-seidel", "--out", str(csv)]) == 0
    last = csv.read_text().splitlines()[-1].split(",")
    assert float(last[0]) == pytest.approx(0.1) and int(float(last[1])) == 2 ** 31 - 1      # 3 + 10 steps, no wrap


@pytest.mark.integration
def test_a_bound_value_that_the_parameter_link_replaces_is_a_warning(paper_build, tmp_path, capsys):
    from cosim.master import read_system
    from cosim.tools.systems import paper_system

    for name in ("spacecraft", "gimbal_motor", "controller"):
        shutil.copy(paper_build / f"{name}.fmu", tmp_path)
    system = paper_system(tmp_path)
    system.components["spacecraft"].parameters["J_drive"] = 0.005
    ssd = write_ssd(system, tmp_path / "SystemStructure.ssd")
    assert read_system(ssd).components["spacecraft"].parameters["J_drive"] == 0.005
    assert main(["run", str(ssd), "--algorithm", "gauss-seidel", "--stop", "0.01", "--quiet"]) == 0
    err = capsys.readouterr().err
    assert ("warning: spacecraft.J_drive is bound to 0.005, but its parameter link set it to 0.00164 at "
            "initialization" in err), err
    assert main(["run", str(paper_build / "tvc_paper.ssp"), "--algorithm", "gauss-seidel", "--stop", "0.01",
                 "--quiet"]) == 0
    assert "parameter link" not in capsys.readouterr().err        # the shipped system binds the linked value
