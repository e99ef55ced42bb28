"""The built spacecraft FMU, run through fmpy in a clean process, against cosim.physics.spacecraft.

The reference integrates ``spacecraft_rhs`` in this process with scipy's DOP853 (rtol = atol =
1e-12) over each interval where the FMU's inputs are held, so it is the exact zero-order-hold
solution up to ~1e-12. The FMU integrates with Dormand-Prince 5(4) at its ``tolerance``; the
comparisons of the equations run it at 1e-12 and compare outputs to 1e-8, which any modelling
difference (a sign, a term, a parameter) would exceed by orders of magnitude. Its error at the
default tolerance is measured on its own (``test_error_control_...``).
"""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cosim.physics.params import InitialState, SpacecraftParams
from cosim.physics.spacecraft import initial_state, outputs, spacecraft_rhs
from cosim.tools.isolated import run_isolated
from tests.fmus.harness import HARNESS

OUTPUTS = ["phi", "theta", "psi", "omega_x", "omega_y", "omega_z", "beta", "beta_dot",
           "h_rx", "h_ry", "delta_FT", "dv_z"]
ANGLES = [0, 1, 2]        # columns compared modulo 2 pi
H = 1e-3                  # [s] communication step
TOL = 1e-8                # see the module docstring
DEFAULT_TOLERANCE = 1e-6  # the FMU's default ``tolerance``

# a non-trivial configuration: the paper's default couple, C.M. and thrust-point offsets, tilted start
FMU_PARAMS = {"J_drive": 1.64e-3, "tau_couple_x": 12.64, "y_s": 0.01, "rho_nT_x": 0.005,
              "phi0": 0.05, "theta0": -0.03, "psi0": 3.1, "omega_x0": 0.1, "omega_y0": -0.05,
              "beta0": 0.01, "beta_dot0": 0.2, "h_rx0": 0.02, "h_ry0": -0.01, "tolerance": 1e-12}
PARAMS = SpacecraftParams(J_drive=1.64e-3, tau_couple_B=(12.64, 0.0, 0.0), y_s=0.01,
                          rho_nT=(0.005, 0.0, 0.0))
INITIAL = InitialState(phi=0.05, theta=-0.03, psi=3.1, omega_BN_B=(0.1, -0.05, 6.0), beta=0.01,
                       beta_dot=0.2, h_rw=(0.02, -0.01))


def _row(x: np.ndarray) -> list[float]:
    y = outputs(x, PARAMS)
    return [y.phi, y.theta, y.psi, *map(float, y.omega_BN_B), y.beta, y.beta_dot, y.h_rx, y.h_ry,
            y.delta_FT, y.dv_z]


def reference(segments, params=PARAMS, initial=INITIAL) -> np.ndarray:
    """Outputs every H of the exact zero-order-hold solution; segments: (t0, n_steps, inputs, params)."""
    x, rows = initial_state(initial), []
    for t0, n_steps, inputs, p in segments:
        t_eval = t0 + H * np.arange(1, n_steps + 1)
        sol = solve_ivp(spacecraft_rhs, (t0, t_eval[-1]), x, method="DOP853", rtol=1e-12, atol=1e-12,
                        t_eval=t_eval, args=(inputs["M_ox"], inputs["tau_rx"], inputs["tau_ry"], p or params))
        assert sol.success
        rows += [_row(xi) for xi in sol.y.T]
        x = sol.y[:, -1]
    return np.array(rows)


def assert_close(actual, expected, tol=TOL):
    diff = np.asarray(actual, dtype=float) - np.asarray(expected, dtype=float)
    diff[..., ANGLES] = np.angle(np.exp(1j * diff[..., ANGLES]))
    assert np.max(np.abs(diff)) < tol


def held_inputs(k: int) -> dict[str, float]:
    """Tabulated inputs of hold interval k (100 ms long)."""
    t = 0.1 * k
    return {"M_ox": 0.6 * math.sin(2.0 * t), "tau_rx": 0.15 * math.cos(1.3 * t),
            "tau_ry": -0.1 + 0.05 * math.sin(t)}


def run_fmu(fmu, steps, params=FMU_PARAMS, extra=""):
    """Steps [[t, h, inputs], ...] of the FMU in a clean process; returns the isolated run's result."""
    return run_isolated(HARNESS + r'''
import importlib.util
working_tree = importlib.util.find_spec("cosim").origin    # what a plain 'import cosim' would load
f = open_fmu(PAYLOAD["fmu"], "sc", PAYLOAD["params"])
f.fmu.exitInitializationMode()
initial = f.get(PAYLOAD["out"])
rows = f.run(PAYLOAD["steps"], PAYLOAD["out"])
more = {}
''' + extra + r'''
emit({"initial": initial, "rows": rows, "messages": f.messages, "cosim": running_cosim(),
      "working_tree": working_tree, "unzip": str(f.fmu.unzipDirectory), **more})
''', {"fmu": str(fmu), "params": params, "steps": steps, "out": OUTPUTS})


def test_matches_physics_with_tabulated_inputs_and_runs_its_own_cosim(fmus):
    per_hold, n_holds = 100, 20                                         # 2 s at 1 ms
    steps = [[i * H, H, held_inputs(i // per_hold)] for i in range(per_hold * n_holds)]
    result = run_fmu(fmus["spacecraft"], steps)
    expected = reference([(k * per_hold * H, per_hold, held_inputs(k), None) for k in range(n_holds)])
    assert_close(result["rows"], expected)
    assert_close(result["initial"], _row(initial_state(INITIAL)), tol=1e-15)
    # the FMU ran its shipped cosim although the editable install would resolve to the working tree
    assert result["working_tree"].endswith("cosim/__init__.py")
    assert not result["working_tree"].startswith(result["unzip"])
    assert result["cosim"].startswith(str(result["unzip"]))
    # only the (accepted) triangle-inequality warning; no stamp mismatch
    assert [(status, "triangle inequality" in text) for status, _, text in result["messages"]] == [(1, True)]


@pytest.mark.parametrize("h", [1e-3, 1e-2, 0.1])
def test_error_control_at_the_default_tolerance_for_short_and_long_steps(fmus, h):
    """At the default tolerance the error over the 2 s tabulated sequence stays within 50 x the
    tolerance whatever the communication step, and the internal step follows the dynamics: long
    communication steps cost fewer right-hand sides per simulated second (measured: about 7000,
    700 and 170 per s at 1 ms, 10 ms and 0.1 s)."""
    per_hold, n_holds = round(0.1 / h), 20
    steps = [[i * h, h, held_inputs(i // per_hold)] for i in range(per_hold * n_holds)]
    result = run_fmu(fmus["spacecraft"], steps, params={**FMU_PARAMS, "tolerance": DEFAULT_TOLERANCE}, extra=r'''
more = {"counts": f.fmu.getInteger([f.vr["rhs_evaluations"], f.vr["rejected_steps"]])}
''')
    exact = reference([(k * 0.1, 100, held_inputs(k), None) for k in range(n_holds)])
    every = round(h / H)
    diff = np.array(result["rows"]) - exact[every - 1::every]
    diff[:, ANGLES] = np.angle(np.exp(1j * diff[:, ANGLES]))
    error = np.max(np.abs(diff))
    evaluations, rejected = result["counts"]
    print(f"h = {h:g} s: max output error {error:.2e}, {evaluations / 2.0:.0f} right-hand sides per "
          f"simulated second, {rejected} internal steps rejected")
    assert error < 50 * DEFAULT_TOLERANCE
    assert evaluations / 2.0 < {1e-3: 7500, 1e-2: 1000, 0.1: 400}[h]


def test_outputs_valid_after_initialization_and_no_feedthrough(fmus):
    result = run_fmu(fmus["spacecraft"], [], extra=r'''
f.set({"M_ox": 5.0, "tau_rx": -0.2, "tau_ry": 0.2})      # no doStep: outputs must not move
more = {"after_set": f.get(PAYLOAD["out"])}
''')
    expected = _row(initial_state(INITIAL))
    assert result["initial"] == expected
    assert result["after_set"] == expected


def test_variable_step_sizes_agree_with_constant_steps(fmus):
    inputs = {"M_ox": 0.4, "tau_rx": 0.1, "tau_ry": -0.1}
    pattern = [1e-3, 3e-3, 0.5e-3, 0.5e-3]           # 5 ms per cycle
    steps, t = [], 0.0
    for _ in range(100):
        for h in pattern:
            steps.append([t, h, inputs])
            t += h
    variable = np.array(run_fmu(fmus["spacecraft"], steps)["rows"])[len(pattern) - 1::len(pattern)]
    constant = np.array(run_fmu(fmus["spacecraft"], [[i * H, H, inputs] for i in range(500)])["rows"])
    assert_close(variable, constant[4::5], tol=1e-9)
    assert_close(variable, reference([(0.0, 500, inputs, None)])[4::5], tol=TOL)


def test_thrust_stops_at_burn_time_inside_a_step(fmus):
    T_b = 10.5e-3                                   # inside the 11th step
    inputs = {"M_ox": 0.1, "tau_rx": 0.0, "tau_ry": 0.0}
    result = run_fmu(fmus["spacecraft"], [[i * H, H, inputs] for i in range(20)],
                     params={**FMU_PARAMS, "T_b": T_b})
    rows = np.array(result["rows"])
    x = initial_state(INITIAL)
    burn = solve_ivp(spacecraft_rhs, (0.0, T_b), x, method="DOP853", rtol=1e-12, atol=1e-12,
                     args=(0.1, 0.0, 0.0, PARAMS)).y[:, -1]
    coast = solve_ivp(spacecraft_rhs, (T_b, 20 * H), burn, method="DOP853", rtol=1e-12, atol=1e-12,
                      args=(0.1, 0.0, 0.0, replace(PARAMS, F_T=0.0))).y[:, -1]
    assert_close(rows[-1], _row(coast), tol=1e-12)
    dv = rows[:, OUTPUTS.index("dv_z")]
    assert dv[9] < dv[10] == pytest.approx(_row(burn)[-1], abs=1e-12)   # grows until T_b ...
    assert np.all(dv[11:] == dv[10])                                       # ... then stays


def test_state_round_trip_and_serialization_are_bit_identical(fmus):
    inputs = [{"M_ox": 0.3 * math.sin(i), "tau_rx": 0.01 * i, "tau_ry": -0.05} for i in range(30)]
    result = run_isolated(HARNESS + r'''
a = open_fmu(PAYLOAD["fmu"], "a", {"theta0": 0.02})
a.fmu.exitInitializationMode()
steps = [[i * 1e-3, 1e-3, u] for i, u in enumerate(PAYLOAD["inputs"])]
a.run(steps[:10], PAYLOAD["out"])
state = a.fmu.getFMUstate()
blob = a.fmu.serializeFMUstate(state)
first = a.run(steps[10:], PAYLOAD["out"])
a.fmu.setFMUstate(state)
again = a.run(steps[10:], PAYLOAD["out"])
b = open_fmu(PAYLOAD["fmu"], "b", {"m_s": 300.0, "theta0": -0.4})     # other parameters and state
b.fmu.exitInitializationMode()
b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
restored = b.run(steps[10:], PAYLOAD["out"])
emit({"first": first, "again": again, "restored": restored})
''', {"fmu": str(fmus["spacecraft"]), "inputs": inputs, "out": OUTPUTS})
    assert result["again"] == result["first"]
    assert result["restored"] == result["first"]


@pytest.mark.parametrize("name, value, shown", [
    ("m_s", -1.0, "m_s = -1.0"), ("m_n", 0.0, "m_n = 0.0"), ("I_s2", -10.0, "I_s2 = -10.0"),
    ("I_n1", math.nan, "'I_n1' = nan kg.m2"), ("z_n", -0.2, "z_n = -0.2"),
    ("T_b", -1.0, "'T_b' = -1.0 s"), ("max_internal_step", 0.0, "'max_internal_step' = 0.0 s"),
    ("tolerance", -1e-6, "'tolerance' = -1e-06"),
])
def test_bad_parameter_fails_initialization_with_logged_reason(fmus, name, value, shown):
    result = run_isolated(HARNESS + r'''
f = open_fmu(PAYLOAD["fmu"], "sc", {PAYLOAD["name"]: PAYLOAD["value"]})
try:
    f.fmu.exitInitializationMode()
    error = None
except Exception as exc:                      # fmpy raises FMICallException on fmi2Fatal
    error = str(exc)
emit({"error": error, "messages": f.messages})  # no further FMI calls after fmi2Fatal
''', {"fmu": str(fmus["spacecraft"]), "name": name, "value": value})
    assert "fmi2ExitInitializationMode failed with status 4" in result["error"]
    errors = [text for status, _, text in result["messages"] if status == 3]
    assert len(errors) == 1 and shown in errors[0]


@pytest.mark.parametrize("params, inputs, cause", [
    ({"tolerance": 1e-300}, {}, "rtol = 1e-300, atol = 1e-300 cannot be met"),
    ({}, {"tau_ry": math.nan}, "the input tau_ry = nan N.m is not finite"),
])
def test_a_discarded_step_logs_its_cause_time_and_state(fmus, params, inputs, cause):
    """doStep returns fmi2Discard, with one fmi2Discard message naming the step, the cause and the state."""
    result = run_isolated(HARNESS + r'''
f = open_fmu(PAYLOAD["fmu"], "sc", PAYLOAD["params"])
f.fmu.exitInitializationMode()
f.set(PAYLOAD["inputs"])
try:
    f.fmu.doStep(0.25, 1e-3)
    status = 0
except Exception as exc:                      # fmpy raises FMICallException on fmi2Discard
    status = getattr(exc, "status", str(exc))
emit({"status": status, "messages": f.messages})
''', {"fmu": str(fmus["spacecraft"]), "params": params, "inputs": inputs})
    assert result["status"] == 2                                    # fmi2Discard
    discards = [text for status, _, text in result["messages"] if status == 2]
    assert len(discards) == 1, result["messages"]
    assert discards[0].startswith("doStep from t = 0.25 s by 0.001 s discarded: ") and cause in discards[0]
    integration_failed = "the internal integration over [0.25, 0.251] s failed: " in discards[0]
    assert integration_failed == ("state at t = 0.25 s: q0 = 1, q1 = 0" in discards[0]) == ("tolerance" in params)
