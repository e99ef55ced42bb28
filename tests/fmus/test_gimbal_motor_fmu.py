"""The built gimbal_motor FMU, run through fmpy in a clean process, against gimbal_motor.drive.

The FMU calls the same function on the same floats, so outputs agree to 1e-12 (in fact exactly).
"""

import math
from dataclasses import replace

import pytest

from cosim.catalog.load import load_catalog, load_motor
from cosim.physics.gimbal_motor import drive, reflected_inertia, with_stall_current
from cosim.tools.isolated import run_isolated
from tests.fmus.harness import HARNESS

OUTPUTS = ["M_ox", "current", "omega_em", "tau_em", "V"]
PAPER = load_motor("FAULHABER_3890_CR")


def expected(V_cmd, beta_dot, motor=PAPER, N_g=10.0):
    y = drive(V_cmd, beta_dot, motor, N_g)
    return [y.M_ox, y.current, y.omega_em, y.tau_em, y.V]


def run_motor(fmu, params, points, stepped=True):
    """Initial outputs and the outputs at each (V_cmd, beta_dot) point (after a doStep if stepped)."""
    return run_isolated(HARNESS + r'''
f = open_fmu(PAYLOAD["fmu"], "motor", PAYLOAD["params"])
try:
    f.fmu.exitInitializationMode()
except Exception as exc:                     # fmi2Fatal: no further calls
    emit({"error": str(exc), "messages": f.messages})
    raise SystemExit
initial = f.get(PAYLOAD["out"])
names = ["V_max", "tau_stall", "I_stall", "omega_max", "J_rotor", "c_f", "N_g", "J_reflected"]
parameters = dict(zip(names, f.get(names)))
rows = []
for i, (V_cmd, beta_dot) in enumerate(PAYLOAD["points"]):
    f.set({"V_cmd": V_cmd, "beta_dot": beta_dot, "beta": 0.1 * i})
    if PAYLOAD["stepped"]:
        f.fmu.doStep(i * 1e-3, 1e-3)
    rows.append(f.get(PAYLOAD["out"]))
emit({"error": None, "initial": initial, "rows": rows, "parameters": parameters, "messages": f.messages,
      "cosim": running_cosim(), "unzip": str(f.fmu.unzipDirectory)})
''', {"fmu": str(fmu), "params": params, "points": points, "stepped": stepped, "out": OUTPUTS})


POINTS = [(0.0, 0.0), (5.0, 0.3), (-7.5, -1.2), (18.0, 0.0), (30.0, 2.0), (-25.0, -0.5), (3.3, 54.0)]


@pytest.mark.parametrize("stepped", [True, False], ids=["doStep", "feedthrough-without-doStep"])
def test_matches_drive_exactly(fmus, stepped):
    result = run_motor(fmus["gimbal_motor"], {}, POINTS, stepped)
    for row, (V_cmd, beta_dot) in zip(result["rows"], POINTS):
        assert row == pytest.approx(expected(V_cmd, beta_dot), rel=1e-12, abs=1e-12)
    assert result["parameters"]["J_reflected"] == pytest.approx(1.64e-3, rel=1e-12)
    assert result["parameters"]["J_reflected"] == reflected_inertia(PAPER, 10.0)
    assert result["messages"] == []
    assert result["cosim"].startswith(result["unzip"])


def test_outputs_valid_after_initialization(fmus):
    result = run_motor(fmus["gimbal_motor"], {"V_cmd": 6.0, "beta_dot": -0.4, "N_g": 20.0,
                                              "c_f": 1e-4}, [])
    motor = replace(PAPER, c_f=1e-4)
    assert result["initial"] == pytest.approx(expected(6.0, -0.4, motor, 20.0), rel=1e-12, abs=1e-12)
    assert result["parameters"]["J_reflected"] == pytest.approx(PAPER.J_rotor * 400.0, rel=1e-12)


@pytest.mark.parametrize("name", list(load_catalog()))
def test_motor_name_overrides_the_numeric_parameters(fmus, name):
    """Every catalog motor: its Table 1 values replace the numeric parameters, and the current is
    defined (a motor without a stall current gets that of its motor line, tau_stall / k1)."""
    result = run_motor(fmus["gimbal_motor"], {"motor_name": name, "V_max": 99.0}, POINTS[:3])
    entry = load_motor(name)
    motor = with_stall_current(entry)
    assert result["error"] is None
    for row, (V_cmd, beta_dot) in zip(result["rows"], POINTS):
        assert all(math.isfinite(value) for value in row)
        assert row == pytest.approx(expected(V_cmd, beta_dot, motor), rel=1e-12, abs=1e-12)
    assert result["parameters"]["V_max"] == entry.V_max
    assert result["parameters"]["I_stall"] == pytest.approx(entry.I_stall or entry.tau_stall * entry.omega_max
                                                            / entry.V_max, rel=1e-12)
    assert result["parameters"]["J_reflected"] == reflected_inertia(entry, 10.0)
    warnings = [text for status, _, text in result["messages"] if status == 1]
    missing = [label for label, value in (("I_stall", entry.I_stall), ("J_rotor", entry.J_rotor), ("c_f", entry.c_f))
               if value is None]
    assert len(warnings) == (1 if missing else 0)
    if missing:
        assert f"no {', '.join(missing)} in the catalog" in warnings[0]
        assert ("tau_stall / k1" in warnings[0]) == (entry.I_stall is None)


def test_unknown_motor_name_fails_with_the_known_names(fmus):
    result = run_motor(fmus["gimbal_motor"], {"motor_name": "NO_SUCH_MOTOR"}, [])
    assert "status 4" in result["error"]
    errors = [text for status, _, text in result["messages"] if status == 3]
    assert len(errors) == 1 and "'NO_SUCH_MOTOR'" in errors[0]
    assert all(known in errors[0] for known in load_catalog())


@pytest.mark.parametrize("name, value, shown", [
    ("N_g", 0.0, "'N_g' = 0.0 1"), ("N_g", -10.0, "'N_g' = -10.0 1"), ("V_max", -1.0, "'V_max' = -1.0 V"),
    ("tau_stall", math.nan, "'tau_stall' = nan N.m"), ("J_rotor", -1e-5, "'J_rotor' = -1e-05 kg.m2"),
])
def test_bad_parameter_fails_initialization_with_logged_reason(fmus, name, value, shown):
    result = run_motor(fmus["gimbal_motor"], {name: value}, [])
    assert "fmi2ExitInitializationMode failed with status 4" in result["error"]
    errors = [text for status, _, text in result["messages"] if status == 3]
    assert len(errors) == 1 and shown in errors[0]
