"""Issue 17 item 5: a Real input that is not finite makes fmi2DoStep return fmi2Discard, naming the input,
and integrates nothing, in all three FMUs (built, run through fmpy in a process that never imported
the project). pythonfmu 0.7 has no path to fmi2Error, so the refusal is a discard.

For every Real input and every value in ``BAD``, one case, starting from an FMU state saved after a few
finite steps: read every output, set the input to the bad value, doStep (must be discarded with one
message naming the input), read every output again (those without a declared direct dependency on the
input are unchanged, those with one are NaN), set the input back (every output as before), doStep with
the finite inputs: bit-identical to the same step without the failed call.
"""

import math

import pytest

from cosim.tools.isolated import run_isolated
from tests.fmus.harness import HARNESS

BAD = [math.nan, math.inf, -math.inf]

#: finite inputs held during the warm-up and the checked steps, per FMU
NOMINAL = {
    "spacecraft": {"M_ox": 0.4, "tau_rx": 0.05, "tau_ry": -0.03},
    "gimbal_motor": {"V_cmd": 6.0, "beta_dot": 0.2, "beta": 0.01},
    "controller": {"phi": 0.01, "theta": -0.02, "omega_x": 0.03, "omega_y": -0.01, "beta": 0.002,
                   "beta_dot": 0.05, "h_rx": 0.1, "h_ry": -0.2},
}

_CASES = HARNESS + r'''
import math
from fmpy.fmi1 import FMICallException

md = read_model_description(PAYLOAD["fmu"])
units = {v.name: v.unit for v in md.modelVariables}
outputs = [u.variable.name for u in md.outputs]
direct = {u.variable.name: {d.name for d in (u.dependencies or [])} for u in md.outputs}
nominal, h = PAYLOAD["nominal"], 1e-3
f = open_fmu(PAYLOAD["fmu"], "nonfinite")
f.fmu.exitInitializationMode()
f.run([[i * h, h, nominal] for i in range(5)], outputs)
t = 5 * h
saved = f.fmu.getFMUState()
reference = f.run([[t, h, nominal]], outputs)[0]
cases = []
for name in nominal:
    for bad in PAYLOAD["bad"]:
        f.fmu.setFMUState(saved)
        before = f.get(outputs)
        f.set({name: bad})
        del f.messages[:]
        try:
            f.fmu.doStep(t, h)
            status = 0
        except FMICallException as exc:
            status = exc.status
        after = f.get(outputs)
        messages = list(f.messages)
        f.set({name: nominal[name]})
        restored = f.get(outputs)
        following = f.run([[t, h, nominal]], outputs)[0]
        cases.append({"input": name, "bad": bad, "unit": units[name], "status": status, "messages": messages,
                      "before": before, "after": after, "restored": restored, "following": following})
emit({"outputs": outputs, "direct": {k: sorted(v) for k, v in direct.items()}, "reference": reference,
      "cases": cases})
'''


@pytest.mark.integration
@pytest.mark.parametrize("fmu_name", sorted(NOMINAL))
def test_non_finite_input_is_discarded_named_and_not_integrated(fmus, fmu_name):
    result = run_isolated(_CASES, {"fmu": str(fmus[fmu_name]), "nominal": NOMINAL[fmu_name], "bad": BAD})
    outputs, direct = result["outputs"], result["direct"]
    assert len(result["cases"]) == len(NOMINAL[fmu_name]) * len(BAD)
    for case in result["cases"]:
        where = f"{fmu_name}: input {case['input']} = {case['bad']}"
        assert case["status"] == 2, where                                       # fmi2Discard
        discards = [text for status, _, text in case["messages"] if status == 2]
        assert len(discards) == 1 and len(case["messages"]) == 1, (where, case["messages"])
        assert discards[0] == (f"doStep from t = 0.005 s by 0.001 s discarded: the input {case['input']} = "
                               f"{case['bad']!r} {case['unit']} is not finite; nothing was integrated"), where
        for output, before, after in zip(outputs, case["before"], case["after"]):
            if case["input"] in direct[output]:
                assert math.isnan(after), (where, output, after)
            else:
                assert after == before, (where, output)
        assert case["restored"] == case["before"], where
        assert case["following"] == result["reference"], where
