"""The built controller FMU, run through fmpy in a clean process, against cosim.physics.controller.

The FMU calls voltage_command and wheel_torques on the same floats, so outputs agree to 1e-12
(in fact exactly).
"""

import math

import numpy as np
import pytest

from cosim.physics.controller import voltage_command, wheel_torques
from cosim.physics.params import ControllerParams
from cosim.tools.isolated import run_isolated
from tests.fmus.harness import HARNESS

INPUTS = ["phi", "theta", "omega_x", "omega_y", "beta", "beta_dot", "h_rx", "h_ry"]
OUTPUTS = ["V_cmd", "tau_rx", "tau_ry"]
PAPER = ControllerParams(tau_d=(12.64, 0.0))


def law(u: dict, p: ControllerParams = PAPER) -> list[float]:
    X = np.array([u[name] for name in INPUTS[:6]])
    return [voltage_command(X, p), *wheel_torques(u["h_rx"], u["h_ry"], *p.tau_d, p)]


def random_inputs(n: int, seed: int = 1) -> list[dict]:
    rng = np.random.default_rng(seed)
    scale = np.array([0.1, 0.1, 0.3, 0.3, 0.1, 0.5, 0.5, 3.0])   # saturates V and the wheels sometimes
    return [dict(zip(INPUTS, map(float, scale * rng.standard_normal(8)))) for _ in range(n)]


def run_controller(fmu, params, steps, extra=""):
    """Initial outputs and the outputs after each [t, h, inputs] step, in a clean process."""
    return run_isolated(HARNESS + r'''
f = open_fmu(PAYLOAD["fmu"], "ctrl", PAYLOAD["params"])
try:
    f.fmu.exitInitializationMode()
except Exception as exc:                     # fmi2Fatal: no further calls
    emit({"error": str(exc), "messages": f.messages})
    raise SystemExit
initial = f.get(PAYLOAD["out"])
rows = f.run(PAYLOAD["steps"], PAYLOAD["out"])
more = {}
''' + extra + r'''
emit({"error": None, "initial": initial, "rows": rows, "messages": f.messages,
      "cosim": running_cosim(), "unzip": str(f.fmu.unzipDirectory), **more})
''', {"fmu": str(fmu), "params": params, "steps": steps, "out": OUTPUTS})


def test_continuous_outputs_match_the_physics_exactly(fmus):
    inputs = random_inputs(50)
    result = run_controller(fmus["controller"], {}, [[i * 1e-3, 1e-3, u] for i, u in enumerate(inputs)],
                            extra=r'''
f.set(PAYLOAD["steps"][0][2])                # feed-through: new inputs show without a doStep
more = {"fed_through": f.get(PAYLOAD["out"])}
''')
    # outputs read after doStep(t_i) belong to t_i + h and still see the inputs set before it
    for row, u in zip(result["rows"], inputs):
        assert row == pytest.approx(law(u), rel=1e-12, abs=1e-12)
    assert result["fed_through"] == pytest.approx(law(inputs[0]), rel=1e-12, abs=1e-12)
    assert result["initial"] == pytest.approx(law(dict.fromkeys(INPUTS, 0.0)), rel=1e-12, abs=1e-12)
    assert result["messages"] == [] and result["cosim"].startswith(result["unzip"])


def test_outputs_valid_after_initialization(fmus):
    u = random_inputs(1, seed=7)[0]
    params = {"K_phi": 10.0, "tau_dy": 3.0, "gamma": 2.0, "spin": 5.0}
    result = run_controller(fmus["controller"], {**params, **u}, [])
    p = ControllerParams(K=(10.0, *PAPER.K[1:]), gamma=2.0, spin=5.0, tau_d=(12.64, 3.0))
    assert result["initial"] == pytest.approx(law(u, p), rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("h", [1e-3, 3e-3], ids=["aligned", "unaligned"])
def test_sample_and_hold(fmus, h):
    """Samples at the first communication point at or after k * sample_period, held in between.

    At a communication point where a sample is due the outputs follow the current inputs; the
    held value is the law of the inputs set there before the doStep that leaves it.
    """
    period, n = 5e-3, 40
    inputs = random_inputs(n, seed=3)
    times = np.cumsum([0.0] + [h] * n)            # accumulated, with rounding errors
    result = run_controller(fmus["controller"], {"sample_period": period, **inputs[0]},
                            [[float(t), h, u] for t, u in zip(times, inputs)])
    assert result["initial"] == pytest.approx(law(inputs[0]), rel=1e-12, abs=1e-12)
    held, last, samples = None, None, 0
    for i, row in enumerate(result["rows"]):       # row i is read at times[i + 1]
        k_now, k_next = (math.floor(round(t / period, 9)) for t in times[i:i + 2])
        if last is None or k_now > last:          # doStep(times[i]) takes the sample
            held, last, samples = law(inputs[i]), k_now, samples + 1
        assert row == pytest.approx(law(inputs[i]) if k_next > last else held, rel=1e-12, abs=1e-12)
    assert samples == math.ceil(n * h / period)


def test_state_round_trip_and_serialization_with_sample_and_hold(fmus):
    steps = [[i * 1e-3, 1e-3, u] for i, u in enumerate(random_inputs(30, seed=5))]
    result = run_isolated(HARNESS + r'''
a = open_fmu(PAYLOAD["fmu"], "a", {"sample_period": 4e-3})
a.fmu.exitInitializationMode()
a.run(PAYLOAD["steps"][:6], PAYLOAD["out"])                 # mid hold: held values and index matter
state = a.fmu.getFMUstate()
blob = a.fmu.serializeFMUstate(state)
first = a.run(PAYLOAD["steps"][6:], PAYLOAD["out"])
a.fmu.setFMUstate(state)
again = a.run(PAYLOAD["steps"][6:], PAYLOAD["out"])
b = open_fmu(PAYLOAD["fmu"], "b", {"sample_period": 0.0, "K_phi": 1.0})   # other parameters
b.fmu.exitInitializationMode()
b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
restored = b.run(PAYLOAD["steps"][6:], PAYLOAD["out"])
emit({"first": first, "again": again, "restored": restored})
''', {"fmu": str(fmus["controller"]), "steps": steps, "out": OUTPUTS})
    assert result["again"] == result["first"]
    assert result["restored"] == result["first"]
    assert len({tuple(row) for row in result["first"]}) < len(result["first"])   # really held


@pytest.mark.parametrize("name, value, shown", [
    ("tau_Rm", 0.0, "tau_Rm = 0.0"), ("gamma", -1.0, "gamma = -1.0"), ("V_max", 0.0, "V_max = 0.0"),
    ("spin", math.nan, "'spin' = nan rad/s"), ("sample_period", -1e-3, "'sample_period' = -0.001 s"),
])
def test_bad_parameter_fails_initialization_with_logged_reason(fmus, name, value, shown):
    result = run_controller(fmus["controller"], {name: value}, [])
    assert "fmi2ExitInitializationMode failed with status 4" in result["error"]
    errors = [text for status, _, text in result["messages"] if status == 3]
    assert len(errors) == 1 and shown in errors[0]
