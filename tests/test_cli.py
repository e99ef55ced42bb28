import json

from cosim.cli import main

TABLE2 = {"phi_m_deg", "theta_m_deg", "beta_m_deg", "beta_dot_m_deg_s", "beta_ddot_m_rad_s2",
          "delta_ft_max_deg", "delta_ft_mean_deg", "v_z_m_s"}
TABLE3 = {"V_max_V", "omega_em_max_rad_s", "tau_em_max_Nm", "I_em_max_A"}


def test_paper_json_and_figures(tmp_path, capsys):
    assert main(["paper", "--json", "--plots", str(tmp_path)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert set(result["table2"]) == TABLE2 and set(result["table3"]) == TABLE3
    assert result["reading"]["disturbance"] == "couple-x"
    assert result["reading"]["tau_couple_B_Nm"] == [12.64, 0.0, 0.0]
    assert any("triangle" in w for w in result["reading"]["warnings"])
    assert all(v >= 0 for v in (*result["table2"].values(), *result["table3"].values()))
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert pngs == ["fig5_attitude.png", "fig6_gimbal.png", "fig7_reaction_wheels.png",
                    "fig8_torque_speed.png", "fig9_voltage_current.png"]
    assert all((tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for name in pngs)


def test_paper_table_text_shows_paper_numbers(capsys):
    assert main(["paper", "--disturbance", "couple-y"]) == 0
    out = capsys.readouterr().out
    assert "Table 2" in out and "Table 3" in out and "19.86" in out and "couple-y" in out


def test_linearize_json(capsys):
    assert main(["linearize", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["max_rel_diff"] < 1e-6
    assert len(result["A_paper"]) == 6 and len(result["B_numeric"]) == 6
    assert all(re < 0 for re, im in result["eig_closed_loop"])
