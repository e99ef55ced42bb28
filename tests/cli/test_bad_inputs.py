"""Every command refuses bad input with one line ``error: ...`` on stderr and exit status 2: no
traceback, nothing run. A list of problems with a system file is that one line, problems joined
by "; "."""

import zipfile

import pytest

from cosim.cli import main

pytestmark = pytest.mark.integration

PAPER = "PAPER"            # placeholders, replaced by the test's files
BLOCKED = "BLOCKED"        # a path below a plain file: unwritable, even for root
CASES = {
    "run: missing system": ["run", "TMP/none.ssp"],
    "run: not a zip": ["run", "TMP/junk.ssp"],
    "run: malformed XML": ["run", "TMP/broken.ssd"],
    "run: archive without an SSD": ["run", "TMP/empty.ssp"],
    "run: corrupt FMU in the system": ["run", "TMP/corrupt/SystemStructure.ssd"],
    "run: stop nan": ["run", PAPER, "--stop", "nan"],
    "run: stop inf": ["run", PAPER, "--stop", "inf"],
    "run: stop 1e12": ["run", PAPER, "--stop", "1e12"],
    "run: stop before start": ["run", PAPER, "--stop", "-1"],
    "run: step 0": ["run", PAPER, "--step", "0"],
    "run: negative step": ["run", PAPER, "--step=-1e-3"],
    "run: stop off the step grid": ["run", PAPER, "--algorithm", "gauss-seidel", "--stop", "0.0015", "--step", "0.001"],
    "run: rtol 0": ["run", PAPER, "--rtol", "0"],
    "run: extrapolation order 7": ["run", PAPER, "--order", "7"],
    "run: min step above max step": ["run", PAPER, "--min-step", "1", "--max-step", "0.1"],
    "run: max step nan": ["run", PAPER, "--max-step", "nan"],
    "run: step not a number": ["run", PAPER, "--step", "fast"],
    "run: --set without a dot": ["run", PAPER, "--set", "no_dot=1"],
    "run: --set unknown component": ["run", PAPER, "--set", "ghost.x=1"],
    "run: --set unknown variable": ["run", PAPER, "--set", "spacecraft.nope=1"],
    "run: --set an output": ["run", PAPER, "--set", "spacecraft.phi=1"],
    "run: --set a connected input": ["run", PAPER, "--set", "spacecraft.M_ox=1"],
    "run: --set a link target": ["run", PAPER, "--set", "spacecraft.J_drive=1"],
    "run: --set a calculated parameter": ["run", PAPER, "--set", "gimbal_motor.J_reflected=1"],
    "run: --set text for a Real": ["run", PAPER, "--set", "spacecraft.m_s=heavy"],
    "run: unknown algorithm": ["run", PAPER, "--algorithm", "bogus"],
    "run: unknown option": ["run", PAPER, "--frobnicate"],
    "run: unwritable --out": ["run", PAPER, "--out", f"{BLOCKED}/out.csv"],
    "run: unwritable --plots": ["run", PAPER, "--plots", f"{BLOCKED}/figures"],
    "validate: missing system": ["validate", "TMP/none.ssp", "--steps", "0.01"],
    "validate: steps not numbers": ["validate", PAPER, "--steps", "abc"],
    "validate: step 0": ["validate", PAPER, "--steps", "0"],
    "validate: unwritable --plot": ["validate", PAPER, "--plot", f"{BLOCKED}/v.png"],
    "validate: unknown algorithm": ["validate", PAPER, "--algorithms", "adaptive,bogus"],
    "validate: rtol not a number": ["validate", PAPER, "--rtols", "tight"],
    "validate: stop nan": ["validate", PAPER, "--stop", "nan"],
    "build: unwritable --out": ["build", "--out", f"{BLOCKED}/build"],
    "size: unknown motor": ["size", "--motors", "NOPE"],
    "size: gear not a number": ["size", "--gear", "x"],
    "size: gear 0": ["size", "--gear", "0"],
    "size: burn time 0": ["size", "--burn-time", "0"],
    "size: missing catalog": ["size", "--catalog", "TMP/none.toml"],
    "size: malformed catalog": ["size", "--catalog", "TMP/bad.toml"],
    "size: catalog entry without a value": ["size", "--catalog", "TMP/incomplete.toml"],
    "size: unwritable --report": ["size", "--report", f"{BLOCKED}/report"],
    "size: unknown engine": ["size", "--engine", "bogus"],
    "size: unknown disturbance": ["size", "--disturbance", "bogus"],
    "sweep: missing study": ["sweep", "TMP/none.toml"],
    "sweep: malformed study": ["sweep", "TMP/bad.toml"],
    "sweep: unknown study parameter": ["sweep", "TMP/unknown_parameter.toml"],
    "sweep: study with a missing catalog": ["sweep", "TMP/missing_catalog.toml"],
    "sweep: no workers": ["sweep", "offset_study", "--workers", "0"],
    "sweep: unreachable scheduler": ["sweep", "offset_study", "--scheduler", "tcp://127.0.0.1:9", "--max-runs", "1",
                                     "--out", "TMP/unreachable.csv"],
    "sweep: unwritable --out": ["sweep", "offset_study", "--out", f"{BLOCKED}/s.csv"],
    "paper: unknown disturbance": ["paper", "--disturbance", "bogus"],
}


@pytest.fixture(scope="module")
def files(paper_build, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bad_inputs")
    (tmp / "junk.ssp").write_bytes(b"not a zip")
    (tmp / "broken.ssd").write_text("<ssd:SystemStructureDescription")
    with zipfile.ZipFile(tmp / "empty.ssp", "w") as archive:
        archive.writestr("other.txt", "")
    with zipfile.ZipFile(paper_build / "tvc_paper.ssp") as archive:
        archive.extractall(tmp / "corrupt")
    (tmp / "corrupt" / "controller.fmu").write_bytes(b"not an FMU")
    (tmp / "bad.toml").write_text("[this is = not toml\n")
    (tmp / "incomplete.toml").write_text("[M]\nvoltage_V = 12\n")
    (tmp / "unknown_parameter.toml").write_text('[study]\nname = "u"\n[fixed]\n"spacecraft.mass" = 3\n')
    (tmp / "missing_catalog.toml").write_text('[study]\nname = "m"\ncatalog = "nowhere.toml"\n')
    (tmp / "a_file").write_text("")
    return tmp


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_is_an_error_line_and_exit_2(case, files, paper_build, capsys):
    argv = [arg.replace("TMP", str(files)).replace(BLOCKED, str(files / "a_file"))
            .replace(PAPER, str(paper_build / "tvc_paper.ssp")) for arg in CASES[case]]
    assert main(argv) == 2, case
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1, err


def test_there_are_at_least_forty_cases():
    assert len(CASES) >= 40
