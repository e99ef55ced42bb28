"""Hostile drive parameters of the gimbal motor FMU given with ``tvc-cosim run --set``, run as a user
does (a subprocess of ``python -m cosim.cli``): the exact exit status, no traceback, one ``error:``
line, and the FMU's logged reason naming the parameter; the drive switched on runs and keeps its limit."""

import csv
import subprocess
import sys

import numpy as np
import pytest

pytestmark = pytest.mark.integration

NETWORK = ["gimbal_motor.R_ref=0.23", "gimbal_motor.R_th1=1.6", "gimbal_motor.R_th2=3.3",
           "gimbal_motor.tau_w1=50", "gimbal_motor.tau_w2=900"]
#: name: (--set values, exit status, what stderr must contain)
CASES = {
    "forward efficiency above 1": (["gimbal_motor.efficiency_forward=1.5"], 1,
                                   "parameter 'efficiency_forward' = 1.5 1: must be in (0, 1]"),
    "back efficiency 0": (["gimbal_motor.efficiency_back=0"], 1,
                          "parameter 'efficiency_back' = 0.0 1: must be in (0, 1]"),
    "negative forward efficiency": (["gimbal_motor.efficiency_forward=-0.8"], 1,
                                    "parameter 'efficiency_forward' = -0.8 1: must be in (0, 1]"),
    "negative current limit": (["gimbal_motor.current_limit=-2"], 1,
                               "parameter 'current_limit' = -2.0 A: must be >= 0"),
    "negative winding resistance": (["gimbal_motor.R_ref=-0.2"], 1, "parameter 'R_ref' = -0.2 Ohm: must be >= 0"),
    "negative thermal resistance": ([*NETWORK, "gimbal_motor.R_th2=-3.3"], 1,
                                    "parameter 'R_th2' = -3.3 K/W: must be >= 0"),
    "half a thermal network": (["gimbal_motor.R_ref=0.23", "gimbal_motor.R_th1=1.6"], 1,
                               "parameters R_th1 give a thermal network without R_th2, tau_w1, tau_w2"),
    "thermal network without R_ref": (NETWORK[1:], 1,
                                      "parameters R_th1, R_th2, tau_w1, tau_w2 give a thermal network without R_ref"),
    "start temperature 0 K": (["gimbal_motor.T_start=0"], 1, "parameter 'T_start' = 0.0 K: must be > 0"),
    "negative ambient (deg C given as K)": (["gimbal_motor.T_ambient=-10"], 1,
                                            "parameter 'T_ambient' = -10.0 K: must be > 0"),
    "torque constant negative at the start temperature": (
        ["gimbal_motor.R_ref=0.23", "gimbal_motor.T_start=400", "gimbal_motor.alpha_kt=-0.01"], 1,
        "k_t(T) = k_t (1 + alpha_kt (T - T_ref)) is not > 0 at T = 400.0 K"),
    "torque constant driven negative by the heating, part-way": (
        [*NETWORK[:3], "gimbal_motor.tau_w1=0.2", "gimbal_motor.tau_w2=900", "gimbal_motor.alpha_kt=-0.05"], 1,
        "discarded: the winding would reach T_winding = "),
    "negative hold temperature": (["gimbal_motor.T_constants_max=-5"], 1,
                                  "parameter 'T_constants_max' = -5.0 K: must be >= 0"),
    "torque constant negative at the hold temperature": (
        ["gimbal_motor.R_ref=0.23", "gimbal_motor.T_constants_max=500", "gimbal_motor.alpha_kt=-0.01"], 1,
        "k_t(T) = k_t (1 + alpha_kt (T - T_ref)) is not > 0 at T = 500.0 K"),
    "start temperature not a number": (["gimbal_motor.T_start=nan"], 2, "'T_start' is a Real, not nan"),
    "current limit not a number": (["gimbal_motor.current_limit=abc"], 2, "'current_limit' is a Real, not 'abc'"),
    "thermal time constant infinite": ([*NETWORK[:4], "gimbal_motor.tau_w2=inf"], 2, "'tau_w2' is a Real, not inf"),
}


def run(overrides, paper_build, cwd):
    argv = [sys.executable, "-m", "cosim.cli", "run", str(paper_build / "tvc_paper.ssp"), "--stop", "0.3",
            "--algorithm", "gauss-seidel", "--step", "1e-3", "--out", str(cwd / "run.csv"),
            *(arg for value in overrides for arg in ("--set", value))]
    return subprocess.run(argv, capture_output=True, text=True, timeout=600, cwd=cwd)


@pytest.mark.parametrize("case", list(CASES))
def test_hostile_drive_parameter(case, paper_build, tmp_path):
    overrides, status, reason = CASES[case]
    proc = run(overrides, paper_build, tmp_path)
    assert proc.returncode == status, proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.splitlines()
    assert lines[0].startswith("error: ") and sum(line.startswith("error:") for line in lines) == 1, proc.stderr
    assert reason in proc.stderr, proc.stderr


def test_the_drive_switched_on_runs_and_holds_its_current_limit(paper_build, tmp_path):
    proc = run([*NETWORK, "gimbal_motor.current_limit=6", "gimbal_motor.efficiency_forward=0.85",
                "gimbal_motor.efficiency_back=0.7", "gimbal_motor.T_start=330", "gimbal_motor.T_ambient=320"],
               paper_build, tmp_path)
    assert proc.returncode == 0, proc.stderr
    with (tmp_path / "run.csv").open() as handle:
        rows = list(csv.reader(handle))
    columns = {name: np.array([float(row[i]) for row in rows[1:]]) for i, name in enumerate(rows[0])}
    current, demand = columns["gimbal_motor.current [A]"], columns["gimbal_motor.current_demand [A]"]
    T_winding = columns["gimbal_motor.T_winding [K]"]
    assert np.max(np.abs(current)) == pytest.approx(6.0, rel=1e-12) and np.max(np.abs(demand)) > 6.0
    assert T_winding[0] == 330.0 and T_winding[-1] > 330.0                      # the limited current heats it


def test_the_heating_that_turns_k_t_negative_runs_on_with_the_constants_held(paper_build, tmp_path):
    heating = [*NETWORK[:3], "gimbal_motor.tau_w1=0.2", "gimbal_motor.tau_w2=900", "gimbal_motor.alpha_kt=-0.05"]
    proc = run([*heating, "gimbal_motor.T_constants_max=310"], paper_build, tmp_path)   # k_t = 0 at 318.15 K
    assert proc.returncode == 0, proc.stderr
    with (tmp_path / "run.csv").open() as handle:
        rows = list(csv.reader(handle))
    T_winding = np.array([float(row[rows[0].index("gimbal_motor.T_winding [K]")]) for row in rows[1:]])
    assert T_winding[-1] > 318.15                                   # past the zero of the linear k_t


def test_there_are_at_least_ten_cases():
    assert len(CASES) >= 10
