"""Co-simulation of the three FMUs against the monolithic reference, over the full 50 s burn."""

import pytest

from cosim.paper.validate import convergence, plot_convergence


@pytest.fixture(scope="module")
def report(paper_build):
    return convergence(paper_build / "tvc_paper.ssp", steps=(4e-3, 2e-3, 1e-3))


def test_delta_ft_error_below_a_hundredth_of_a_degree_at_1ms(report):
    assert report["steps_s"][-1] == 1e-3
    assert report["max_error"]["delta_FT"][-1] < 0.01


def test_observed_order_at_least_0_9(report):
    for name, order in report["order"].items():
        assert order >= 0.9, name
    for name, errors in report["max_error"].items():
        assert errors == sorted(errors, reverse=True), name       # monotone in h


def test_convergence_plot(report, tmp_path):
    path = plot_convergence(report, tmp_path / "convergence.png")
    assert path.read_bytes()[:4] == b"\x89PNG"
