"""``tvc-cosim size``: the whole envelope through the real command on a real dask LocalCluster, and
hostile input to its options (``--workers``, ``--scheduler``, ``--timeout``, ``--disturbance``,
``--corner``, ...): exit status 2 and one line ``error: ...`` before any work, never a traceback."""

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cosim.catalog.scenarios import CORNERS, DISTURBANCES
from cosim.cli import main
from cosim.sizing.assessment import CHECKS
from cosim.sizing.cases import DIRECTIONS_DEG
from cosim.sizing.envelope import MAX_BRANCHES

SIZE = ["size", "--motors", "FAULHABER_3890_CR", "--gear", "10", "--burn-time", "2"]
#: case -> (argv, fragment the one error line must hold)
CASES = {
    "workers 0": ([*SIZE, "--workers", "0"], "--workers 0: a local cluster has 1 to"),
    "workers negative": ([*SIZE, "--workers", "-3"], "--workers -3: a local cluster has 1 to"),
    "workers a million": ([*SIZE, "--workers", "1000000"], "for more, start a cluster and give --scheduler"),
    "workers not a number": ([*SIZE, "--workers", "two"], "argument --workers: invalid int value: 'two'"),
    "scheduler not a url": ([*SIZE, "--scheduler", "not a url"], "is not a dask scheduler address"),
    "scheduler port not a number": ([*SIZE, "--scheduler", "tcp://127.0.0.1:port"], "is not a dask scheduler address"),
    "scheduler refuses": ([*SIZE, "--scheduler", "tcp://127.0.0.1:9"], "cannot reach the dask scheduler"),
    "timeout 0": ([*SIZE, "--timeout", "0"], "--timeout 0.0 s must be > 0"),
    "timeout nan": ([*SIZE, "--timeout", "nan"], "--timeout nan s must be > 0"),
    "timeout negative": ([*SIZE, "--timeout=-5"], "--timeout -5.0 s must be > 0"),
    "unknown disturbance": ([*SIZE, "--disturbance", "bogus"], "argument --disturbance: invalid choice: 'bogus'"),
    "one unknown disturbance of two": ([*SIZE, "--disturbance", "couple", "wind"], "invalid choice: 'wind'"),
    "disturbance without a kind": ([*SIZE, "--disturbance"], "argument --disturbance: expected at least one"),
    "unknown corner": ([*SIZE, "--corner", "sideways"], "argument --corner: invalid choice: 'sideways'"),
    "corner without a name": ([*SIZE, "--corner"], "argument --corner: expected at least one"),
    "direction inf": ([*SIZE, "--direction", "inf"], "--direction inf deg must be a finite angle"),
    "gear nan among others": (["size", "--gear", "10,nan"], "--gear: every value must be a finite number > 0"),
    "one unknown motor of two": (["size", "--motors", "FAULHABER_3890_CR", "NOPE"], "--motors: no motor 'NOPE'"),
    "catalog missing": ([*SIZE, "--catalog", "TMP/none.toml"], "none.toml"),
    "catalog not TOML": ([*SIZE, "--catalog", "TMP/bad.toml"], "bad.toml"),
    "report below a file": ([*SIZE, "--report", "TMP/a_file/report"], "--report"),
    "unknown policy": ([*SIZE, "--policy", "lenient"], "policy 'lenient' is neither a shipped policy"),
    "policy file not TOML": ([*SIZE, "--policy", "TMP/bad.toml"], "bad.toml"),
    "policy file a folder": ([*SIZE, "--policy", "TMP"], "is a folder"),
    "start temperature nan": ([*SIZE, "--start-temperature", "nan"], "--start-temperature nan C must be a finite"),
    "start temperature below absolute zero": ([*SIZE, "--start-temperature=-300"],
                                              "--start-temperature -300.0 C must be a finite temperature above"),
    "winding limit below the start temperature": ([*SIZE, "--winding-limit", "70", "--start-temperature", "80",
                                                   "--ambient", "20"], "--winding-limit 70.0 C must be finite and "
                                                                       "above the ambient 20 C and the start"),
}


@pytest.fixture
def folder(tmp_path):
    (tmp_path / "bad.toml").write_text("[this is = not toml\n")
    (tmp_path / "a_file").write_text("")
    return tmp_path


def _one_error_line(err: str) -> str:
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_is_refused_before_any_work_with_exit_2(case, folder, capsys):
    argv, fragment = CASES[case]
    start = time.monotonic()
    assert main([arg.replace("TMP", str(folder)) for arg in argv]) == 2
    assert time.monotonic() - start < 30                 # refused, or the scheduler's 10 s connect bound
    assert fragment in _one_error_line(capsys.readouterr().err)


@pytest.mark.parametrize("argv", [[*SIZE, "--workers", "0"], [*SIZE, "--scheduler", "tcp://127.0.0.1:9"]])
def test_bad_input_as_a_process_exits_2_without_a_hang(argv):
    done = subprocess.run([sys.executable, "-m", "cosim.cli", *argv], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and done.stdout == ""
    _one_error_line(done.stderr)


#: Fields of every --json object (today's, and the envelope's own).
FIELDS = ("motor", "mass_kg", "gear_ratio", "engine", "disturbance", "direction_deg", "corner", "burn_time_s",
          "direction_search", "K", "design", "conditions", "peaks", "checks", "margins", "verdict", "failing",
          "unchecked", "reasons", "rms", "energy", "winding", "attitude", "saturation_s", "table2", "table3",
          "notes", "warnings", "units", "elapsed_s", "governing", "governing_check", "policy")


@pytest.fixture(scope="module")
def envelope_run(tmp_path_factory):
    """The envelope of the paper's motor at N_g = 10 on a 2 s burn, 2 local workers: (JSON rows, report folder)."""
    out = tmp_path_factory.mktemp("envelope")
    done = subprocess.run([sys.executable, "-m", "cosim.cli", *SIZE, "--workers", "2", "--json", "--report",
                           str(out)], capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    return json.loads(done.stdout), out


@pytest.mark.integration
def test_the_envelope_is_every_disturbance_at_both_corners_each_at_its_worst_direction(envelope_run):
    rows, _ = envelope_run
    assert [(r["disturbance"], r["corner"]) for r in rows] == [(d, c) for d in DISTURBANCES for c in CORNERS]
    for r in rows:
        assert set(FIELDS) <= set(r), set(FIELDS) - set(r)
        assert set(r["margins"]) == set(CHECKS) and r["motor"] == "FAULHABER_3890_CR" and r["gear_ratio"] == 10
        search = {s["direction_deg"]: s for s in r["direction_search"]}
        assert set(DIRECTIONS_DEG) <= set(search)
        assert len(DIRECTIONS_DEG) < len(search) <= len(DIRECTIONS_DEG) + 8 * MAX_BRANCHES
        assert all(0 <= d < 180 and d == round(d) for d in search)
        assert r["direction_deg"] in search and r["burn_time_s"] == 2.0
        worst = search[r["direction_deg"]]
        assert worst["verdict"] == r["verdict"]
        known = [m for m in r["margins"].values() if m is not None]
        assert worst["smallest_margin"] == pytest.approx(min(known))
        same_verdict = [s["smallest_margin"] for s in search.values()
                        if (s["verdict"] == "fail") == (r["verdict"] == "fail") and s["smallest_margin"] is not None]
        assert min(known) == pytest.approx(min(same_verdict))
        if r["verdict"] == "fail":
            assert r["governing_check"] in (*r["failing"], "error", "divergence")
    governing = [r for r in rows if r["governing"]]
    assert len(governing) == 1
    g = governing[0]

    def key(r):
        return (r["verdict"] == "fail", -min((m for m in r["margins"].values() if m is not None), default=math.inf))
    assert key(g) == max(map(key, rows))


@pytest.mark.integration
def test_the_report_names_the_governing_case_and_check(envelope_run):
    rows, out = envelope_run
    g = next(r for r in rows if r["governing"])
    names = sorted(p.name for p in out.iterdir())
    assert names == ["margins.png", "report.md", "torque_speed_FAULHABER_3890_CR.png",
                     "winding_FAULHABER_3890_CR.png"]
    text = (out / "report.md").read_text()
    assert "**Recommendation:**" in text and "## Verdicts" in text and "## Every case" in text
    assert f"| FAULHABER_3890_CR | 10 | {g['disturbance']}, {g['corner']} | {g['direction_deg']:g} | " \
           f"{g['governing_check']} |" in text
    assert text.count("| FAULHABER_3890_CR | 10 |") == 1 + len(rows)       # governing table + every case
    assert "## Thermal and drive data" in text and "max. winding temperature (`T_winding_max`)" in text
    assert all((out / n).stat().st_size > 10_000 for n in names if n.endswith(".png"))


@pytest.mark.integration
def test_one_worker_gives_the_same_rows(envelope_run, capsys):
    """--workers 1 and a restriction to one case: the same row as in the whole envelope."""
    rows, _ = envelope_run
    assert main([*SIZE, "--workers", "1", "--json", "--disturbance", "thrust-angle", "--corner", "burnout"]) == 0
    (alone,) = json.loads(capsys.readouterr().out)
    whole = next(r for r in rows if (r["disturbance"], r["corner"]) == ("thrust-angle", "burnout"))
    for field in ("direction_deg", "direction_search", "margins", "verdict", "peaks", "table3"):
        assert alone[field] == whole[field], field


@pytest.mark.integration
def test_a_scheduler_without_workers_stops_with_exit_1_in_bounded_time(capsys):
    from distributed import LocalCluster

    with LocalCluster(n_workers=0, processes=False, dashboard_address=":0") as cluster:
        start = time.monotonic()
        code = main([*SIZE, "--scheduler", cluster.scheduler_address, "--timeout", "3", "--json"])
        elapsed = time.monotonic() - start
    assert code == 1 and elapsed < 60
    captured = capsys.readouterr()
    line = _one_error_line(captured.err)
    assert "no motor and gear finished within 3 s" in line and cluster.scheduler_address in line
    assert "0 of 1 motor and gear pairs finished" in line and json.loads(captured.out) == []


@pytest.mark.integration
def test_a_lost_worker_is_one_error_line_exit_1_and_the_finished_pairs_kept(tmp_path):
    """Two workers, two gears (one task each): once one gear is reported, the workers are killed while
    the other runs (no retry: allowed-failures 0). The command ends with exit status 1, one error line
    naming the lost pair, and the first pair in the report."""
    import os
    import signal

    import psutil

    from cosim.sizing.cluster import ProcessCluster

    env = {"PYTHONPATH": str(Path(__file__).resolve().parents[2]), "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "0"}
    cluster = ProcessCluster(2, env=env, timeout=120)
    with cluster as address:
        workers = psutil.Process(cluster.processes[1].pid)          # ``dask worker``: the nanny of the worker
        command = subprocess.Popen([sys.executable, "-m", "cosim.cli", "size", "--motors", "FAULHABER_3890_CR",
                                    "--gear", "10,20", "--burn-time", "8", "--disturbance", "couple", "--direction",
                                    "90", "--scheduler", address, "--report", str(tmp_path), "--timeout", "300"],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        first = command.stderr.readline()
        assert "FAULHABER_3890_CR N_g = " in first, first
        done, lost = ("10", "20") if "N_g = 10:" in first else ("20", "10")
        for child in workers.children(recursive=True):
            os.kill(child.pid, signal.SIGKILL)
        out, err = command.communicate(timeout=300)
    assert command.returncode == 1, err
    assert "Traceback" not in err
    errors = [line for line in err.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1 and err.strip().splitlines()[-1] == errors[0], err
    assert f"FAULHABER_3890_CR N_g = {lost} lost" in errors[0] and "1 of 2 motor and gear pairs finished" in errors[0]
    text = (tmp_path / "report.md").read_text()
    assert f"| FAULHABER_3890_CR | {done} | couple, " in text and f"| FAULHABER_3890_CR | {lost} |" not in text
    assert "wrote" in out
