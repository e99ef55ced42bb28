"""Co-simulation of the three FMUs against the monolithic reference: error against each
algorithm's setting and against its cost, over the first 2 s of the burn (every peak but the
attitude's falls in it)."""

import pytest

from cosim.paper.validate import accuracy, format_accuracy, plot_accuracy


@pytest.fixture(scope="module")
def report(paper_build):
    return accuracy(paper_build / "tvc_paper.ssp", algorithms=("adaptive", "gauss-seidel"),
                    steps=(4e-3, 2e-3, 1e-3), rtols=(1e-2, 1e-3), stop_time=2.0)


def runs(report, algorithm):
    return [r for r in report["runs"] if r["algorithm"] == algorithm]


def test_gauss_seidel_is_first_order_in_the_step(report):
    gs = runs(report, "gauss-seidel")
    assert [r["setting"] for r in gs] == [4e-3, 2e-3, 1e-3]
    for name in report["units"]:
        errors = [r["max_error"][name] for r in gs]
        assert errors == sorted(errors, reverse=True), name
    assert 0.8 < report["order"]["gauss-seidel"] < 1.3
    assert gs[-1]["max_error"]["delta_FT"] < 0.01                       # [deg] at 1 ms
    assert [r["fmu_steps"] for r in gs] == [3 * 500, 3 * 1000, 3 * 2000]


def test_adaptive_error_follows_its_tolerance_at_a_fraction_of_the_cost(report):
    loose, tight = runs(report, "adaptive")
    assert tight["table_error_pct"] < loose["table_error_pct"] and tight["fmu_steps"] > loose["fmu_steps"]
    assert tight["table_error_pct"] < 0.5
    gs_1ms = runs(report, "gauss-seidel")[-1]
    assert tight["table_error_pct"] < gs_1ms["table_error_pct"] and tight["fmu_steps"] < gs_1ms["fmu_steps"]


def test_table_and_plot(report, tmp_path):
    text = format_accuracy(report)
    assert "rtol 1e-03" in text and "h 4 ms" in text and "observed order" in text
    path = plot_accuracy(report, tmp_path / "accuracy.png")
    assert path.read_bytes()[:4] == b"\x89PNG"
