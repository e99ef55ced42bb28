"""`tvc-cosim run` against the monolithic reference: the default (adaptive) run over the paper's
50 s burn, and the fixed-step algorithms at 1 ms over its first 10 s (every Table 2/3 peak falls
in the first 2 s; the mean and v_z are taken over the same 10 s on both sides)."""

import json
from dataclasses import replace

import numpy as np
import pytest

from cosim.catalog.scenarios import paper_scenario
from cosim.cli import main
from cosim.reference.monolithic import simulate_reference

FIXED_STEP_BURN = 10.0   # [s]


def tables(burn):
    tr = simulate_reference(replace(paper_scenario(), T_b=burn), t_eval=np.arange(round(burn * 1e3) + 1) * 1e-3)
    return {**tr.table2(), **tr.table3()}


@pytest.fixture(scope="module")
def reference():
    return tables(50.0)


@pytest.fixture(scope="module")
def reference_10s():
    return tables(FIXED_STEP_BURN)


def run(paper_build, capsys, algorithm=None):
    chosen = ["--algorithm", algorithm, "--stop", str(FIXED_STEP_BURN)] if algorithm else []
    assert main(["run", str(paper_build / "tvc_paper.ssp"), *chosen, "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    return {**result["table2"], **result["table3"]}, result["reading"]


def test_default_run_is_adaptive_and_within_half_a_percent_of_every_table_figure(paper_build, capsys, reference):
    cosim, reading = run(paper_build, capsys)
    assert reading["algorithm"] == "adaptive" and reading["steps"] < 5000
    for key, value in reference.items():
        assert cosim[key] == pytest.approx(value, rel=0.005), key


def test_iterative_run_reproduces_table2_and_table3_within_1_percent(paper_build, capsys, reference_10s):
    cosim, _ = run(paper_build, capsys, "iterative")
    for key, value in reference_10s.items():
        assert cosim[key] == pytest.approx(value, rel=0.01), key


def test_gauss_seidel_run_is_first_order_off_on_the_fastest_peaks(paper_build, capsys, reference_10s):
    """Gauss-Seidel holds the voltage over each 1 ms step: the gimbal's initial kick (closed-loop
    poles near 15 rad/s) is late by about h/2, which shows in the rate and acceleration peaks
    (measured +0.6 % and +1.0 %); everything else is within 0.1 %."""
    cosim, _ = run(paper_build, capsys, "gauss-seidel")
    fast = {"beta_dot_m_deg_s", "beta_ddot_m_rad_s2", "omega_em_max_rad_s"}
    for key, value in reference_10s.items():
        assert cosim[key] == pytest.approx(value, rel=0.015 if key in fast else 1e-3), key
