"""`tvc-cosim run` against the monolithic reference over the paper's 50 s burn at 1 ms."""

import json

import numpy as np
import pytest

from cosim.catalog.scenarios import paper_scenario
from cosim.cli import main
from cosim.reference.monolithic import simulate_reference


@pytest.fixture(scope="module")
def reference():
    tr = simulate_reference(paper_scenario(), t_eval=np.arange(50001) * 1e-3)
    return {**tr.table2(), **tr.table3()}


def run(paper_build, capsys, algorithm):
    assert main(["run", str(paper_build / "tvc_paper.ssp"), "--algorithm", algorithm, "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    return {**result["table2"], **result["table3"]}


def test_iterative_run_reproduces_table2_and_table3_within_1_percent(paper_build, capsys, reference):
    cosim = run(paper_build, capsys, "iterative")
    for key, value in reference.items():
        assert cosim[key] == pytest.approx(value, rel=0.01), key


def test_gauss_seidel_run_is_first_order_off_on_the_fastest_peaks(paper_build, capsys, reference):
    """Gauss-Seidel holds the voltage over each 1 ms step: the gimbal's initial kick (closed-loop
    poles near 15 rad/s) is late by about h/2, which shows in the rate and acceleration peaks
    (measured +0.6 % and +1.0 %); everything else is within 0.1 %."""
    cosim = run(paper_build, capsys, "gauss-seidel")
    fast = {"beta_dot_m_deg_s", "beta_ddot_m_rad_s2", "omega_em_max_rad_s"}
    for key, value in reference.items():
        assert cosim[key] == pytest.approx(value, rel=0.015 if key in fast else 1e-3), key
