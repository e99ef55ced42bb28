import csv

import pytest

from cosim.cli import main
from cosim.sizing.study import STUDIES_DIR, SweepError, load_study, parse_study
from cosim.sizing.sweep import HEADER, run_sweep

SMALL = """
[study]
name = "small"
[fixed]
burn_time_s = 2
"controller.gains" = "paper"
[grid]
offset.kind = ["body", "couple"]
offset.angle_deg = [0, 90]
"""


@pytest.fixture(scope="module")
def client():
    """A real dask.distributed LocalCluster: 2 worker processes, 1 thread each."""
    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as c:
        yield c


def _study(tmp_path, text=SMALL, name="study.toml"):
    path = tmp_path / name
    path.write_text(text)
    return load_study(path)


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_small_sweep_writes_one_row_per_run(tmp_path, client):
    study = _study(tmp_path)
    out = tmp_path / "small.csv"
    summary = run_sweep(study, out, client=client, progress=False)
    rows = _rows(out)
    assert summary.total == summary.computed == len(rows) == 4 and summary.errors == 0
    assert list(rows[0]) == HEADER
    assert {r["run_id"] for r in rows} == {r["run_id"] for r in study.runs()}
    assert all(r["status"] == "ok" and r["verdict"] in ("pass", "fail") for r in rows)
    assert {(r["offset.kind"], float(r["offset.angle_deg"])) for r in rows} == \
        {("body", 0.0), ("body", 90.0), ("couple", 0.0), ("couple", 90.0)}
    assert all(float(r["delta_ft_max_deg"]) > 0 and r["margin_tau_em"] != "" for r in rows)


def test_resume_computes_only_the_missing_runs(tmp_path, client):
    study = _study(tmp_path)
    out = tmp_path / "resume.csv"
    first = run_sweep(study, out, client=client, max_runs=1, progress=False)     # "interrupted" after 1
    assert (first.computed, first.remaining) == (1, 3)
    with open(out, "a") as f:                                                    # a torn last write
        f.write("deadbeef,ok,,pa")
    second = run_sweep(study, out, client=client, progress=False)
    assert (second.resumed, second.computed, second.remaining) == (1, 3, 0)
    third = run_sweep(study, out, client=client, progress=False)
    assert third.computed == 0 and third.resumed == 4
    ids = [r["run_id"] for r in _rows(out)]
    assert len(ids) == len(set(ids)) == 4


def test_failed_run_is_recorded_with_its_error(tmp_path, client):
    study = _study(tmp_path, SMALL.replace('[grid]', '[grid]\n"spacecraft.m_s" = [150.0, -1.0]'))
    out = tmp_path / "errors.csv"
    summary = run_sweep(study, out, client=client, progress=False)
    rows = _rows(out)
    bad = [r for r in rows if r["status"] == "error"]
    assert summary.errors == len(bad) == 4 and len(rows) == 8
    assert all("ParameterError" in r["error"] and "m_s = -1.0" in r["error"] for r in bad)
    # not retried on resume, retried with retry_failed (rows replaced, not duplicated)
    assert run_sweep(study, out, client=client, progress=False).computed == 0
    again = run_sweep(study, out, client=client, retry_failed=True, progress=False)
    assert again.computed == 4 and len(_rows(out)) == 8


def test_config_validation_names_the_unknown_parameter(tmp_path):
    did_you_mean = r"\[grid\]: unknown parameter 'offset.angle' \(did you mean 'offset.angle_deg'"
    with pytest.raises(SweepError, match=did_you_mean):
        _study(tmp_path, '[grid]\n"offset.angle" = [0, 90]\n')
    with pytest.raises(SweepError, match=r"unknown parameter 'spacecraft.mass'"):
        parse_study({"fixed": {"spacecraft": {"mass": 3.0}}})


def test_config_validation_lists_every_problem():
    with pytest.raises(SweepError) as err:
        parse_study({"study": {"engine": "fast", "colour": 1}, "fixed": {"motor": "NOPE", "gear_ratio": "ten"},
                     "random": {"spacecraft.F_T": {"dist": "uniform", "low": 330, "high": 300}},
                     "grid": {"offset.kind": ["body", "sideways"]}})
    message = str(err.value)
    for fragment in ("engine = 'fast'", "unknown key 'colour'", "motor = 'NOPE'", "gear_ratio = 'ten'",
                     "low = 330 must be < high = 300", "'sideways' is not one of"):
        assert fragment in message


def test_monte_carlo_draws_are_reproducible():
    motors = ["MAXON", "FAULHABER_3890_CR"]
    data = {"study": {"seed": 3, "samples": 5}, "random": {"spacecraft.F_T": {"dist": "normal", "mean": 316, "std": 5},
                                                            "motor": {"dist": "choice", "values": motors}}}
    a, b = parse_study(data).runs(), parse_study(data).runs()
    assert [r["run_id"] for r in a] == [r["run_id"] for r in b] and len({r["run_id"] for r in a}) == 5
    assert len({r["spacecraft.F_T"] for r in a}) == 5


def test_offset_study_ships_and_validates():
    study = load_study("offset_study")                  # a shipped study, by name
    assert study.source == str(STUDIES_DIR / "offset_study.toml")
    runs = study.runs()
    assert len(runs) == 3 * 12 * 2
    assert {r["offset.kind"] for r in runs} == {"body", "thrust-point", "couple"}


@pytest.mark.integration
def test_sweep_cli_with_local_cluster(tmp_path, capsys):
    config = tmp_path / "cli.toml"
    config.write_text(SMALL.replace('offset.angle_deg = [0, 90]', 'offset.angle_deg = [0]')
                      + '[plot]\nx = "offset.angle_deg"\ngroup = ["offset.kind"]\nmetrics = ["delta_ft_max_deg"]\n')
    out = tmp_path / "cli.csv"
    assert main(["sweep", str(config), "--out", str(out), "--workers", "2", "--no-progress",
                 "--plots", str(tmp_path)]) == 0
    assert "2 runs in the study, 0 already done, 2 computed now (0 errors)" in capsys.readouterr().out
    assert len(_rows(out)) == 2 and (tmp_path / "small.png").exists()
