import json

import numpy as np
import pytest

from cosim.catalog.load import load_catalog, load_motor
from cosim.cli import main
from cosim.reference.trajectory import Trajectory
from cosim.sizing.assessment import QUANTITIES, assess, verdict
from cosim.sizing.cases import motor_scenario, paper_burn, size_one
from cosim.sizing.engines import run

LIMITS = {"V": 18.0, "omega_em": 540.0, "tau_em": 2.65, "current": 79.0}


def test_verdict_names_the_exceeded_limits():
    peaks = {"V": 4.0, "omega_em": 600.0, "tau_em": 3.0, "current": 20.0}
    v = verdict(peaks, LIMITS)
    assert v["verdict"] == "fail" and v["failing"] == ["omega_em", "tau_em"]
    assert v["margins"]["omega_em"] == pytest.approx((540 - 600) / 540)
    assert v["margins"]["tau_em"] < 0 < v["margins"]["V"]
    assert any("stall torque" in r for r in v["reasons"]) and any("no-load speed" in r for r in v["reasons"])


def test_verdict_without_stall_current_leaves_current_unchecked():
    v = verdict({"V": 4.0, "omega_em": 2.0, "tau_em": 0.5, "current": None}, {**LIMITS, "current": None})
    assert v["verdict"] == "pass" and v["unchecked"] == ["current"] and v["margins"]["current"] is None


def test_verdict_saturation_and_divergence_fail():
    peaks = {"V": 18.0, "omega_em": 2.0, "tau_em": 0.5, "current": 20.0}
    assert verdict(peaks, LIMITS, saturation_s=0.5)["verdict"] == "pass"
    v = verdict(peaks, LIMITS, saturation_s=3.0, divergence="diverged: delta_FT exceeded 30 deg at t = 41 s")
    assert v["verdict"] == "fail" and v["failing"] == ["saturation", "divergence"]
    assert any("41 s" in r for r in v["reasons"])


def test_verdict_rejects_misnamed_quantities():
    with pytest.raises(ValueError, match="voltage"):
        verdict({"voltage": 1.0}, LIMITS)


def test_diverging_trajectory_is_a_fail_that_says_so():
    s = motor_scenario(paper_burn(burn_time=2.0), load_motor("FAULHABER_3890_CR"), 10.0)
    t = np.linspace(0.0, 2.0, 201)
    signals = {name: np.zeros_like(t) for name in ("phi", "theta", "beta", "beta_dot", "beta_ddot", "dv_z",
                                                    "omega_em", "tau_em", "current")}
    signals["delta_FT"] = np.radians(40.0) * t / 2.0      # crosses 30 deg at 1.5 s
    signals["V"] = np.full_like(t, 18.0)                   # saturated throughout
    a = assess(Trajectory(t, signals), s)
    assert a["verdict"] == "fail" and "divergence" in a["failing"] and "saturation" in a["failing"]
    assert any("exceeded 30 deg at t = 1.5" in r for r in a["reasons"])
    assert a["saturation_s"] == pytest.approx(2.0)


def test_weak_motor_fails_with_negative_margins(tmp_path):
    weak = tmp_path / "weak.toml"
    weak.write_text('[WEAK]\nmass_kg = 0.1\nstall_torque_Nm = 0.3\nno_load_speed_rad_s = 2.0\nvoltage_V = 12\n'
                    'stall_current_A = 5\n')
    r = size_one(load_catalog(weak)["WEAK"], 10.0, burn_time=5.0).result
    assert r["verdict"] == "fail"
    assert {"tau_em", "omega_em"} <= set(r["failing"])
    assert all(r["margins"][q] < 0 for q in ("tau_em", "omega_em"))
    assert r["unchecked"] == []


def test_paper_motor_short_burn_figures():
    r = size_one(load_motor("FAULHABER_3890_CR"), 10.0, burn_time=5.0).result
    assert r["verdict"] == "pass" and r["unchecked"] == [] and r["failing"] == []
    assert set(r["peaks"]) == set(QUANTITIES)
    assert r["energy"]["copper_loss_W"] > 0 and r["rms"]["current_A"] <= r["peaks"]["current"]
    assert r["rms"]["tau_em_Nm"] <= r["peaks"]["tau_em"]


def test_motor_without_stall_current_has_null_current_figures():
    r = size_one(load_motor("MAXON"), 10.0, burn_time=2.0).result
    assert r["peaks"]["current"] is None and r["margins"]["current"] is None
    assert r["unchecked"] == ["current"] and r["energy"]["copper_loss_W"] is None
    assert any("taken as 0" in n for n in r["notes"])


def test_gearmotor_is_noted():
    r = size_one(load_motor("BOSCH_F006B20092"), 5.0, burn_time=1.0).result
    assert any("gearmotor" in n for n in r["notes"])


def test_unknown_engine():
    with pytest.raises(ValueError, match="unknown engine 'magic'"):
        run(paper_burn(burn_time=1.0), "magic")


def test_size_cli_json(capsys):
    assert main(["size", "--motors", "FAULHABER_3890_CR", "--gear", "10", "--json", "--burn-time", "5"]) == 0
    results = json.loads(capsys.readouterr().out)
    assert len(results) == 1
    r = results[0]
    for key in ("motor", "gear_ratio", "K", "peaks", "limits", "margins", "verdict", "attitude", "rms",
                "energy", "failing", "unchecked", "notes"):
        assert key in r
    assert r["motor"] == "FAULHABER_3890_CR" and r["gear_ratio"] == 10.0 and len(r["K"]) == 6
    assert set(r["margins"]) == {"V", "omega_em", "tau_em", "current"}
    assert r["limits"]["current"] == 79.0


def test_size_cli_report_and_text(tmp_path, capsys):
    assert main(["size", "--motors", "FAULHABER_3890_CR", "MAXON", "--gear", "5,10", "--burn-time", "2",
                 "--report", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "FAULHABER_3890_CR" in out and "unchecked: current" in out
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["margins.png", "report.md", "torque_speed_FAULHABER_3890_CR.png", "torque_speed_MAXON.png"]
    assert "![margins](margins.png)" in (tmp_path / "report.md").read_text()


def test_size_cli_unknown_motor(capsys):
    assert main(["size", "--motors", "NOPE", "--burn-time", "1"]) == 2
    assert "no motor 'NOPE'" in capsys.readouterr().err
