"""Hostile parameter values given to the FMUs with ``tvc-cosim run --set``, run as a user does (a
subprocess of ``python -m cosim.cli``): the exact exit status, no traceback and no Python warning
in stderr, and for a failure one ``error:`` line followed by the FMU's own logged reason."""

import csv
import math
import re
import subprocess
import sys

import pytest

from cosim.catalog.load import load_catalog

pytestmark = pytest.mark.integration

#: A Python warning as printed to stderr (``file.py:67: RuntimeWarning: ...``), e.g. from numpy inside an FMU.
PYTHON_WARNING = re.compile(r":\d+: \w*Warning: ")

#: Every catalog motor runs (exit 0) with a finite current, with or without a stall current.
MOTORS = {f"motor {name}": ([f"gimbal_motor.motor_name={name}"], 0, None) for name in load_catalog()}
#: name: (--set values, exit status, what the FMU's logged reason must contain)
CASES = {
    **MOTORS,
    "motor name empty: the numeric parameters": (["gimbal_motor.motor_name="], 0, None),
    "unknown motor name": (["gimbal_motor.motor_name=NO_SUCH_MOTOR"], 1,
                           "parameter 'motor_name' = 'NO_SUCH_MOTOR': unknown motor; known: FAULHABER_3272_CR"),
    "tolerance that cannot be met": (["spacecraft.tolerance=1e-300"], 1,
                                     "discarded: the internal integration over [0.0, 0.001] s failed"),
    "negative body mass": (["spacecraft.m_s=-150"], 1, "m_s = -150.0 must be > 0"),
    "zero body mass": (["spacecraft.m_s=0"], 1, "m_s = 0.0 must be > 0"),
    "negative axial inertia": (["spacecraft.I_s1=-24"], 1, "I_s1 = -24.0 must be > 0"),
    "zero tolerance": (["spacecraft.tolerance=0"], 1, "parameter 'tolerance' = 0.0 1: must be > 0"),
    "negative internal step": (["spacecraft.max_internal_step=-1"], 1,
                               "parameter 'max_internal_step' = -1.0 s: must be > 0"),
    "zero gear ratio": (["gimbal_motor.N_g=0"], 1, "parameter 'N_g' = 0.0 1: must be > 0"),
    "negative rated voltage": (["gimbal_motor.V_max=-12"], 1, "parameter 'V_max' = -12.0 V: must be > 0"),
    "negative rotor inertia": (["gimbal_motor.J_rotor=-1e-5"], 1, "parameter 'J_rotor' = -1e-05 kg.m2: must be >= 0"),
    "zero voltage limit of the controller": (["controller.V_max=0"], 1, "V_max = 0.0 must be > 0"),
    "two bad values in one FMU": (["spacecraft.m_s=-1", "spacecraft.z_n=-0.2"], 1, "m_s = -1.0 must be > 0; z_n"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_hostile_parameter(case, paper_build, tmp_path):
    overrides, status, reason = CASES[case]
    out = tmp_path / "run.csv"
    argv = [sys.executable, "-m", "cosim.cli", "run", str(paper_build / "tvc_paper.ssp"), "--stop", "0.5",
            "--out", str(out), *(arg for value in overrides for arg in ("--set", value))]
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert proc.returncode == status, proc.stderr
    assert "Traceback" not in proc.stderr and not PYTHON_WARNING.search(proc.stderr), proc.stderr
    if status == 0:
        with out.open() as handle:
            rows = list(csv.reader(handle))
        current = rows[0].index("gimbal_motor.current [A]")
        assert float(rows[-1][0]) == pytest.approx(0.5)
        assert all(math.isfinite(float(value)) for row in rows[1:] for value in row)
        assert max(abs(float(row[current])) for row in rows[1:]) > 0.0
        return
    lines = proc.stderr.splitlines()
    assert lines[0].startswith("error: ") and sum(line.startswith("error:") for line in lines) == 1, proc.stderr
    assert reason in proc.stderr, proc.stderr


def test_there_are_at_least_ten_cases():
    assert len(CASES) >= 10
