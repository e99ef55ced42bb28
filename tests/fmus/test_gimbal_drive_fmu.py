"""The built gimbal_motor FMU with the drive on (current limit, gear efficiency, R and k_t at the winding
temperature, thermal states), run through fmpy in a clean process, against the physics functions."""

from dataclasses import replace

import numpy as np
import pytest

from cosim.catalog.load import load_motor
from cosim.catalog.scenarios import paper_scenario
from cosim.fmi.interfaces import DRIVE, motor_parameters, parameter_values
from cosim.master import simulate
from cosim.physics.gimbal_motor import EFFICIENCY_SWITCH_SPEED, drive
from cosim.physics.params import DriveParams
from cosim.physics.thermal import thermal_step, winding_temperature
from cosim.tools.isolated import run_isolated
from cosim.tools.systems import paper_system
from tests.fmus.harness import HARNESS

OUTPUTS = ["M_ox", "current", "omega_em", "tau_em", "V", "current_demand", "loss", "T_winding"]
PAPER = load_motor("FAULHABER_3890_CR")
N_G = 10.0
#: every drive value on; a small winding capacity (tau_w1 2 s) so that a few steps heat it visibly
HOT = DriveParams(current_limit=12.0, efficiency_forward=0.85, efficiency_back=0.7, R_ref=0.25, alpha_kt=-0.0011,
                  R_th1=1.6, R_th2=3.3, tau_w1=2.0, tau_w2=900.0, T_start=330.0, T_ambient=320.0)
STEP = 1e-3


def inputs(count, seed):
    """(V_cmd, beta_dot) per step: saturating commands of both signs, motoring and back-driven."""
    rng = np.random.default_rng(seed)
    return [(float(v), float(w)) for v, w in zip(rng.uniform(-18.0, 18.0, count), rng.uniform(-1.5, 1.5, count))]


def as_outputs(y, T_winding):
    """The FMU's OUTPUTS from ``drive``'s outputs and the winding temperature [K]."""
    return [y.M_ox, y.current, y.omega_em, y.tau_em, y.V, y.current_demand, y.loss, T_winding]


def physics_rows(points, drive_params=HOT):
    """The outputs after each step as the physics functions give them: the loss of the step's start held."""
    T_w = T_h = drive_params.T_start
    rows = []
    for V_cmd, beta_dot in points:
        T_w, T_h = thermal_step(T_w, T_h, drive(V_cmd, beta_dot, PAPER, N_G, drive_params, T_w).loss, STEP,
                                drive_params)
        rows.append(as_outputs(drive(V_cmd, beta_dot, PAPER, N_G, drive_params, T_w), T_w))
    return rows


RUN = r'''
f = open_fmu(PAYLOAD["fmu"], "motor", PAYLOAD["params"])
try:
    f.fmu.exitInitializationMode()
except Exception as exc:                     # fmi2Fatal: no further calls
    emit({"error": str(exc), "messages": f.messages})
    raise SystemExit
steps = [[i * PAYLOAD["h"], PAYLOAD["h"], {"V_cmd": v, "beta_dot": w}] for i, (v, w) in enumerate(PAYLOAD["points"])]
initial = f.get(PAYLOAD["out"])
half = len(steps) // 2
first = f.run(steps[:half], PAYLOAD["out"])
state = f.fmu.getFMUstate()
blob = f.fmu.serializeFMUstate(state)
second = f.run(steps[half:], PAYLOAD["out"])
f.fmu.setFMUstate(state)                     # a master's rollback: the temperatures go back too
again = f.run(steps[half:], PAYLOAD["out"])
g = open_fmu(PAYLOAD["fmu"], "other", PAYLOAD["params"])
g.fmu.exitInitializationMode()
g.fmu.setFMUstate(g.fmu.deSerializeFMUstate(blob))
restored = g.run(steps[half:], PAYLOAD["out"])
emit({"error": None, "initial": initial, "rows": first + second, "again": again, "restored": restored,
      "messages": f.messages})
'''


def run_motor(fmu, params, points):
    return run_isolated(HARNESS + RUN, {"fmu": str(fmu), "params": params, "points": points, "h": STEP,
                                        "out": OUTPUTS})


def test_fmu_with_the_drive_on_equals_the_physics_step_by_step(fmus):
    points = inputs(40, seed=3)
    result = run_motor(fmus["gimbal_motor"], parameter_values(HOT, DRIVE), points)
    assert result["error"] is None and result["messages"] == []
    expected = physics_rows(points)
    assert result["initial"][-1] == HOT.T_start
    for row, want in zip(result["rows"], expected):
        assert row == pytest.approx(want, rel=1e-12, abs=1e-12)
    rows = np.array(result["rows"])
    current, demand, T_winding = rows[:, 1], rows[:, 5], rows[:, 7]
    assert np.any(np.abs(demand) > HOT.current_limit)
    assert np.max(np.abs(current)) == pytest.approx(HOT.current_limit, rel=1e-14)
    assert np.all(np.diff(T_winding) > 0) and T_winding[-1] - HOT.T_start > 0.1      # heats, and visibly
    M_ox, tau_em, omega_em = rows[:, 0], rows[:, 3], rows[:, 2]
    outside_switch = np.abs(omega_em) >= EFFICIENCY_SWITCH_SPEED * PAPER.omega_max
    back_driven, motoring = outside_switch & (tau_em * omega_em < 0), outside_switch & (tau_em * omega_em > 0)
    assert np.count_nonzero(back_driven) > 5 and np.count_nonzero(motoring) > 5
    assert np.allclose(M_ox[back_driven], N_G * tau_em[back_driven] / HOT.efficiency_back, rtol=1e-14, atol=0)
    assert np.allclose(M_ox[motoring], HOT.efficiency_forward * N_G * tau_em[motoring], rtol=1e-14, atol=0)


def test_fmu_holds_r_and_k_t_above_t_constants_max_as_the_physics_does(fmus):
    held = replace(HOT, T_constants_max=HOT.T_start + 0.05)      # passed within the 40 steps
    points = inputs(40, seed=3)
    result = run_motor(fmus["gimbal_motor"], parameter_values(held, DRIVE), points)
    assert result["error"] is None and result["messages"] == []
    expected = physics_rows(points, held)
    for row, want in zip(result["rows"], expected):
        assert row == pytest.approx(want, rel=1e-12, abs=1e-12)
    assert result["rows"][-1][-1] > held.T_constants_max
    assert expected[-1][1:7] != physics_rows(points)[-1][1:7]      # the hold changed the drive


def test_rollback_and_serialized_state_carry_the_temperatures(fmus):
    points = inputs(30, seed=11)
    result = run_motor(fmus["gimbal_motor"], parameter_values(HOT, DRIVE), points)
    assert result["error"] is None
    second = result["rows"][15:]
    assert result["again"] == second and result["restored"] == second
    assert second[-1][-1] > second[0][-1]             # the temperature moved over the repeated half


def test_drive_off_is_the_stateless_paper_motor(fmus):
    points = inputs(12, seed=5)
    result = run_motor(fmus["gimbal_motor"], {}, points)
    off = DriveParams()
    for row, (V_cmd, beta_dot) in zip(result["rows"], points):
        assert row == as_outputs(drive(V_cmd, beta_dot, PAPER, N_G), off.T_start)      # exactly, T held
    only_R = replace(off, R_ref=0.25, T_start=360.0)       # a temperature model without the network: T held
    result = run_motor(fmus["gimbal_motor"], parameter_values(only_R, DRIVE), points)
    assert result["messages"] == []
    for row, (V_cmd, beta_dot) in zip(result["rows"], points):
        assert row == pytest.approx(as_outputs(drive(V_cmd, beta_dot, PAPER, N_G, only_R, 360.0), 360.0), rel=1e-15)


@pytest.mark.parametrize("params, shown", [
    ({"efficiency_forward": 1.5}, "parameter 'efficiency_forward' = 1.5 1: must be in (0, 1]"),
    ({"efficiency_back": 0.0}, "parameter 'efficiency_back' = 0.0 1: must be in (0, 1]"),
    ({"current_limit": -3.0}, "parameter 'current_limit' = -3.0 A: must be >= 0"),
    ({"T_start": 0.0}, "parameter 'T_start' = 0.0 K: must be > 0"),
    ({"R_ref": 0.25, "R_th1": 1.6, "tau_w1": 50.0},
     "parameters R_th1, tau_w1 give a thermal network without R_th2, tau_w2"),
    ({"R_th1": 1.6, "R_th2": 3.3, "tau_w1": 50.0, "tau_w2": 900.0},
     "parameters R_th1, R_th2, tau_w1, tau_w2 give a thermal network without R_ref"),
])
def test_bad_drive_parameter_fails_initialization_with_logged_reason(fmus, params, shown):
    result = run_motor(fmus["gimbal_motor"], params, [])
    assert "fmi2ExitInitializationMode failed with status 4" in result["error"]
    errors = [text for status, _, text in result["messages"] if status == 3]
    assert any(shown in text for text in errors), errors


@pytest.mark.integration
def test_cosimulation_with_the_drive_on_maps_the_new_signals_and_heats_the_winding(fmus):
    """The paper system with the drive on (Gauss-Seidel and the adaptive master, which rolls steps
    back): the current stays within the limit, the signals V_command, current_demand, T_winding are
    there, and the winding temperature is the two-node network's under the run's own current."""
    hot = replace(HOT, current_limit=6.0, tau_w1=5.0)
    scenario = replace(paper_scenario(), drive=hot)
    fmu_dir = fmus["gimbal_motor"].parent
    system = paper_system(fmu_dir, scenario)
    assert motor_parameters(scenario).items() <= system.components["gimbal_motor"].parameters.items()
    for algorithm, step in (("gauss-seidel", 1e-3), ("adaptive", None)):
        result = simulate(system, algorithm, stop_time=2.0, step_size=step)
        t, current = result.t, result[system.signals["current"]]
        demand, T_w = result[system.signals["current_demand"]], result[system.signals["T_winding"]]
        V_command, V = result[system.signals["V_command"]], result[system.signals["V"]]
        assert np.max(np.abs(current)) == pytest.approx(hot.current_limit, rel=1e-12)
        assert np.max(np.abs(demand)) > 1.5 * hot.current_limit
        saturated = np.abs(demand) > hot.current_limit
        assert np.all(np.abs(V[saturated]) < np.minimum(np.abs(V_command[saturated]), PAPER.V_max))
        expected, _ = winding_temperature(t, current, hot.R_ref, hot.R_th1, hot.R_th2, hot.tau_w1, hot.tau_w2,
                                          hot.T_ambient, hot.alpha_R, hot.T_ref, T_start=hot.T_start)
        rise = expected[-1] - hot.T_start
        assert rise > 0.5
        # the recorded current is read after each step, the FMU's step used the one before: 0.06 % here
        assert np.max(np.abs(T_w - expected)) < 2e-3 * rise, algorithm
        assert algorithm != "adaptive" or np.sum(result.rejections) > 0          # steps were rolled back
