"""No dask process outlives the sweep that started it, however the sweep ends: SIGINT, SIGTERM or
SIGKILL of a process that runs a sweep on a ``ProcessCluster`` or on ``tvc-cosim sweep``'s
LocalCluster; every process it started is gone within seconds."""

import os
import signal
import subprocess
import sys
import time

import psutil
import pytest

from tests import REPO

pytestmark = pytest.mark.integration

LONG_STUDY = """
[study]
name = "long"
[fixed]
burn_time_s = 20
"controller.gains" = "paper"
[grid]
offset.angle_deg = [0, 30, 60, 90, 120, 150, 180, 210]
"""

#: A sweep of LONG_STUDY (argv[1]) on a ProcessCluster of 2 workers, results to argv[2].
PROCESS_CLUSTER_SWEEP = f"""
import sys
from distributed import Client
from cosim.sizing.cluster import ProcessCluster
from cosim.sizing.study import load_study
from cosim.sizing.sweep import run_sweep
with ProcessCluster(2, env={{"PYTHONPATH": {str(REPO)!r}}}, timeout=120) as address, Client(address) as client:
    run_sweep(load_study(sys.argv[1]), sys.argv[2], client=client, progress=False)
"""


def _alive(process: psutil.Process) -> bool:
    try:
        return process.is_running() and process.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def _started_sweep(command: list[str], out, timeout: float = 180.0) -> tuple[subprocess.Popen, list[psutil.Process]]:
    """Start ``command``, wait until its sweep has opened the results file ``out``, and return it
    with every process it started by then (its descendants, dask scheduler and workers)."""
    parent = subprocess.Popen(command, cwd=out.parent, env={**os.environ, "PYTHONPATH": str(REPO)},
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + timeout
    while not out.exists():
        if parent.poll() is not None:
            pytest.fail(f"the sweep ended before it started (exit {parent.returncode}): {parent.stderr.read()[-2000:]}")
        if time.monotonic() > deadline:
            parent.kill()
            pytest.fail(f"the sweep did not start within {timeout:g} s")
        time.sleep(0.2)
    children = psutil.Process(parent.pid).children(recursive=True)
    return parent, children


def _assert_all_end(parent: subprocess.Popen, children: list[psutil.Process], signum: int) -> None:
    """Send ``signum`` to the sweep (SIGINT: to its process group, as Ctrl-C in a terminal does;
    its own session holds the sweep and what it started) and assert that all of it ends."""
    if signum == signal.SIGINT:
        os.killpg(parent.pid, signum)
    else:
        parent.send_signal(signum)
    parent.wait(timeout=60)
    deadline = time.monotonic() + 30
    while any(map(_alive, children)) and time.monotonic() < deadline:
        time.sleep(0.2)
    survivors = [" ".join(p.cmdline())[:120] for p in children if _alive(p)]
    for process in children:                    # leave nothing behind if the assertion fails
        if _alive(process):
            process.kill()
    assert not survivors, f"after {signal.Signals(signum).name} of the sweep these kept running: {survivors}"


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_process_cluster_ends_with_its_parent(tmp_path, signum):
    (tmp_path / "long.toml").write_text(LONG_STUDY)
    out = tmp_path / "long.csv"
    parent, children = _started_sweep([sys.executable, "-c", PROCESS_CLUSTER_SWEEP, "long.toml", "long.csv"], out)
    commands = [" ".join(p.cmdline()) for p in children]
    assert sum("scheduler" in c for c in commands) == 1 and sum("worker" in c for c in commands) >= 1, commands
    _assert_all_end(parent, children, signum)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_local_cluster_of_the_cli_ends_with_it(tmp_path, signum):
    """Ctrl-C (SIGINT) also ends the command with exit status 1 and one error line saying how
    many runs are written; SIGTERM and SIGKILL end it as they end any process."""
    (tmp_path / "long.toml").write_text(LONG_STUDY)
    out = tmp_path / "long.csv"
    parent, children = _started_sweep([sys.executable, "-m", "cosim.cli", "sweep", "long.toml", "--out", "long.csv",
                                       "--no-progress", "--workers", "2"], out)
    assert len(children) >= 2, [p.cmdline() for p in children]           # the two worker processes
    _assert_all_end(parent, children, signum)
    err = parent.stderr.read().decode()
    if signum == signal.SIGINT:
        assert parent.returncode == 1 and "Traceback" not in err, err
        assert len(err.strip().splitlines()) == 1 and err.startswith("error: interrupted after "), err
        assert "rerun to resume" in err
    else:
        assert parent.returncode == -signum
