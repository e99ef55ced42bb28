"""tvc-cosim run and validate on the built paper system."""

import json
import os
import pty
import re
import select
import subprocess
import sys

import numpy as np

from cosim.cli import main
from cosim.master import write_ssd
from tests.master.test_master import faulty_system


def test_run_json_matches_the_paper_command_shape(paper_build, tmp_path, capsys):
    csv = tmp_path / "results.csv"
    assert main(["run", str(paper_build / "tvc_paper.ssp"), "--stop", "1", "--json", "--out", str(csv)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert set(result) == {"table2", "table3", "reading"}
    assert set(result["table3"]) == {"V_max_V", "omega_em_max_rad_s", "tau_em_max_Nm", "I_em_max_A"}
    reading = result["reading"]
    assert reading["algorithm"] == "adaptive" and reading["step_control"]["rtol"] == 1e-3
    assert 0 < reading["step_size_min_s"] < reading["step_size_max_s"] <= 0.1
    header = csv.read_text().splitlines()[0]
    assert header.startswith("t [s],spacecraft.phi [rad]") and "gimbal_motor.current [A]" in header
    rows = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert len(rows) == reading["steps"] + 1 and rows[-1, 0] == 1.0


def test_run_with_overrides_changes_the_result(paper_build, capsys):
    main(["run", str(paper_build / "tvc_paper.ssp"), "--stop", "1", "--json"])
    base = json.loads(capsys.readouterr().out)["table3"]
    main(["run", str(paper_build / "tvc_paper.ssp"), "--stop", "1", "--json", "--set", "gimbal_motor.N_g=20"])
    geared = json.loads(capsys.readouterr().out)["table3"]
    assert geared["omega_em_max_rad_s"] > 1.5 * base["omega_em_max_rad_s"]


def test_failed_run_writes_the_results_so_far(paper_build, tmp_path, capsys):
    ssd = write_ssd(faulty_system(paper_build), paper_build / "faulty.ssd")
    csv = tmp_path / "partial.csv"
    code = main(["run", str(ssd), "--algorithm", "gauss-seidel", "--set", "faulty.u=1", "--set", "faulty.t_nan=0.5",
                 "--out", str(csv)])
    err = capsys.readouterr().err
    assert code == 1
    assert "component 'faulty'" in err and "variable 'y_lag'" in err and "t = 0.51 s" in err
    assert len(np.loadtxt(csv, delimiter=",", skiprows=1)) == 51


def test_failed_adaptive_run_names_the_failure_and_keeps_the_results(paper_build, tmp_path, capsys):
    """Nothing is connected, so the adaptive steps grow to the largest step: the NaN from
    t = 0.5 s is named at the first point after it, every point before it kept."""
    ssd = write_ssd(faulty_system(paper_build), paper_build / "faulty.ssd")
    csv = tmp_path / "partial.csv"
    code = main(["run", str(ssd), "--set", "faulty.u=1", "--set", "faulty.t_nan=0.5", "--out", str(csv)])
    err = capsys.readouterr().err
    assert code == 1 and "component 'faulty'" in err and "variable 'y_lag'" in err
    rows = np.loadtxt(csv, delimiter=",", skiprows=1)
    failed_at = float(re.search(r"t = ([0-9.e+-]+) s", err).group(1))
    assert 0.4 <= rows[-1, 0] <= 0.5 < failed_at <= rows[-1, 0] + 0.1 + 1e-9 and np.isfinite(rows).all()


def test_bad_system_exits_2_with_every_problem(tmp_path, capsys):
    (tmp_path / "bad.ssd").write_text("<not-xml")
    assert main(["run", str(tmp_path / "bad.ssd")]) == 2
    assert "malformed XML" in capsys.readouterr().err


def test_validate_json_and_plot(paper_build, tmp_path, capsys):
    png = tmp_path / "accuracy.png"
    assert main(["validate", str(paper_build / "tvc_paper.ssp"), "--algorithms", "adaptive,jacobi",
                 "--steps", "0.004", "--rtols", "1e-2", "--stop", "1", "--json", "--plot", str(png)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert [(r["algorithm"], r["setting"]) for r in report["runs"]] == [("adaptive", 1e-2), ("jacobi", 0.004)]
    assert all(set(r["max_error"]) == {"phi", "theta", "beta", "delta_FT", "V"} for r in report["runs"])
    assert report["runs"][1]["fmu_steps"] == 3 * 250
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_a_system_without_the_paper_signals_prints_every_output(paper_build, capsys):
    ssd = write_ssd(faulty_system(paper_build), paper_build / "plain.ssd")
    assert main(["run", str(ssd), "--algorithm", "gauss-seidel", "--set", "faulty.u=2", "--stop", "0.5",
                 "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert set(result) == {"summary", "reading"}
    lag = result["summary"]["faulty.y_lag"]
    assert lag["unit"] == "N.m" and lag["min"] == 0.0 and 0.7 < lag["final"] < 1.0   # 2 (1 - 0.99^50)
    assert main(["run", str(ssd), "--set", "faulty.u=2", "--stop", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "every output" in out and "faulty.y_lag" in out and "Table 2" not in out


def test_missing_step_and_stop_name_where_they_come_from(paper_build, capsys):
    system = faulty_system(paper_build)
    system.step_size = system.stop_time = None
    ssd = write_ssd(system, paper_build / "no_experiment.ssd")
    assert main(["run", str(ssd), "--set", "faulty.u=1"]) == 2
    err = capsys.readouterr().err
    assert "step size None s" in err and "baseStepSize" in err and "stopTime" in err
    assert "--step H and --stop T" in err and "Traceback" not in err
    for stop in ("nan", "inf", "1e12"):
        assert main(["run", str(ssd), "--set", "faulty.u=1", "--step", "0.01", "--stop", stop]) == 2
        assert "Traceback" not in capsys.readouterr().err


def run_on_a_terminal(args):
    """``tvc-cosim`` in a subprocess whose stderr is a pseudo-terminal; returns (exit code, stderr)."""
    primary, secondary = pty.openpty()
    process = subprocess.run([sys.executable, "-m", "cosim.cli", *args], stderr=secondary,
                             stdout=subprocess.DEVNULL, timeout=300)
    os.close(secondary)
    chunks = []
    while select.select([primary], [], [], 0.2)[0]:
        try:
            chunk = os.read(primary, 65536)
        except OSError:                      # the terminal closed
            break
        if not chunk:
            break
        chunks.append(chunk)
    os.close(primary)
    return process.returncode, b"".join(chunks).decode()


def test_run_shows_a_progress_bar_on_a_terminal_unless_quiet(paper_build):
    paper = str(paper_build / "tvc_paper.ssp")
    code, err = run_on_a_terminal(["run", paper, "--stop", "2"])
    assert code == 0
    final = err.replace("\r\n", "\n").split("\r")[-1]
    assert re.search(r"100%\|[#\u2588]{30}\| t = 2\.000 of 2 s, \d+ steps, \d+ steps/s", final), err
    code, err = run_on_a_terminal(["run", paper, "--stop", "2", "--quiet"])
    assert code == 0 and "steps/s" not in err
