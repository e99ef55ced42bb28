import json
import re

import pytest

from cosim.cli import main
from cosim.paper.tables import PAPER_TABLE2, PAPER_TABLE3, format_tables

TABLE2 = {"phi_m_deg", "theta_m_deg", "beta_m_deg", "beta_dot_m_deg_s", "beta_ddot_m_rad_s2",
          "delta_ft_max_deg", "delta_ft_mean_deg", "v_z_m_s"}
TABLE3 = {"V_max_V", "omega_em_max_rad_s", "tau_em_max_Nm", "I_em_max_A"}


def test_format_tables_prints_each_figure_beside_the_papers():
    table2 = {k: 2 * v for k, v in PAPER_TABLE2.items()}
    table3 = {k: 0.5 * v for k, v in PAPER_TABLE3.items()}
    lines = format_tables(table2, table3).splitlines()
    rows = [line.split() for line in lines if re.search(r"[+-]\d+\.\d%$", line)]
    assert len(rows) == len(TABLE2) + len(TABLE3)
    assert [row[-1] for row in rows] == ["+100.0%"] * len(TABLE2) + ["-50.0%"] * len(TABLE3)
    assert [float(row[-3]) for row in rows] == pytest.approx(
        [round(v, 4) for v in (*table2.values(), *table3.values())], abs=1e-4)


@pytest.mark.integration
def test_paper_json_and_figures(tmp_path, capsys):
    assert main(["paper", "--json", "--plots", str(tmp_path)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert set(result["table2"]) == TABLE2 and set(result["table3"]) == TABLE3
    assert result["reading"]["disturbance"] == "couple-x"
    assert result["reading"]["tau_couple_B_Nm"] == [12.64, 0.0, 0.0]
    assert any("triangle" in w for w in result["reading"]["warnings"])
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert pngs == ["fig5_attitude.png", "fig6_gimbal.png", "fig7_reaction_wheels.png",
                    "fig8_torque_speed.png", "fig9_voltage_current.png"]
    assert all((tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for name in pngs)


@pytest.mark.integration
def test_paper_text_shows_the_json_figures_of_the_same_reading(capsys):
    assert main(["paper", "--disturbance", "couple-y", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["reading"]["tau_couple_B_Nm"] == [0.0, 12.64, 0.0]
    assert main(["paper", "--disturbance", "couple-y"]) == 0
    out = capsys.readouterr().out
    assert "'couple-y'" in out
    expected = format_tables(result["table2"], result["table3"])
    assert expected in out


def test_linearize_json(capsys):
    assert main(["linearize", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["max_rel_diff"] < 1e-6
    assert len(result["A_paper"]) == 6 and len(result["B_numeric"]) == 6
    assert all(re < 0 for re, im in result["eig_closed_loop"])


def test_library_errors_end_as_one_line_without_traceback(tmp_path, capsys):
    bad = tmp_path / "motors.toml"
    bad.write_text("[M]\nvoltage_V = 12\n")
    assert main(["size", "--catalog", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "missing stall_torque_Nm" in err and "Traceback" not in err


def test_malformed_set_names_the_option(tmp_path, capsys):
    assert main(["run", str(tmp_path / "x.ssd"), "--set", "no_dot=1"]) == 2
    assert "--set expects component.variable=value" in capsys.readouterr().err


@pytest.mark.parametrize("argv, option", [
    (["run", "x.ssp", "--out", "BLOCKED/out.csv"], "--out"),
    (["run", "x.ssp", "--plots", "BLOCKED/figures"], "--plots"),
    (["build", "--out", "BLOCKED/build"], "--out"),
    (["validate", "x.ssp", "--plot", "BLOCKED/v.png"], "--plot"),
    (["validate", "x.ssp", "--steps", "0.01,abc"], "--steps"),
    (["validate", "x.ssp", "--steps", "0,-1"], "--steps"),
    (["size", "--report", "BLOCKED/report"], "--report"),
    (["size", "--gear", "5,x"], "--gear"),
    (["size", "--motors", "NO_SUCH_MOTOR"], "--motors"),
    (["size", "--burn-time", "-1"], "--burn-time"),
    (["sweep", "offset_study", "--out", "BLOCKED/sweep.csv"], "--out"),
    (["sweep", "offset_study", "--plots", "BLOCKED/plots"], "--plots"),
    (["sweep", "offset_study", "--workers", "0"], "--workers"),
])
def test_bad_options_are_refused_before_any_work_in_one_line(argv, option, tmp_path, capsys):
    blocked = tmp_path / "a_file"                  # a path below a file: unwritable, even for root
    blocked.write_text("")
    assert main([arg.replace("BLOCKED", str(blocked)) for arg in argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {option}") and err.count("\n") == 1 and "Traceback" not in err
