"""A dask.distributed cluster of separate processes (``dask scheduler``, ``dask worker``) on this host.

For tests and benchmarks of sweeps against a real scheduler: the scheduler and the workers are OS
processes of their own on 127.0.0.1 with free ports, and the workers get a temporary directory
of their own (TMPDIR and --local-directory), so nothing the client writes to its temporary
directory is visible to them, and a cache of their own (``TVC_COSIM_CACHE``). Stopped (process
group terminated, then killed) on exit. On Linux each process is also started with the parent
death signal SIGKILL (``prctl(PR_SET_PDEATHSIG)``, set before ``dask`` runs; the worker processes of
``dask worker`` exit with it, their parent), so none outlives this process however it ends (SIGTERM,
SIGINT, SIGKILL). The kernel sends it when the *thread* that started the cluster ends: start it
from the thread that keeps it.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from cosim.physics.errors import CosimError
from cosim.tools.cache import CACHE_VARIABLE

#: Run ``python -m dask ...`` with SIGKILL as the parent death signal; argv[1] is the parent's pid
#: (checked after the prctl call: a parent gone before it would send no signal).
_LAUNCH = """\
import ctypes, os, runpy, signal, sys
if sys.platform.startswith("linux"):
    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # 1 = PR_SET_PDEATHSIG
    if os.getppid() != int(sys.argv[1]):
        os._exit(1)
sys.argv = ["dask", *sys.argv[2:]]
runpy.run_module("dask", run_name="__main__", alter_sys=True)
"""


class ClusterError(CosimError, RuntimeError):
    """The scheduler or the workers did not start in time; the message carries their output."""


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class ProcessCluster:
    """``with ProcessCluster(2) as address:`` a scheduler and ``n_workers`` single-threaded worker
    processes; ``address`` is the scheduler's tcp://127.0.0.1:<port>. ``env`` adds environment
    variables of the processes (e.g. PYTHONPATH); ``timeout`` [s] bounds the start-up."""

    def __init__(self, n_workers: int = 2, env: dict[str, str] | None = None, timeout: float = 60.0):
        self.n_workers, self.timeout = n_workers, timeout
        self.env = {**os.environ, **(env or {})}
        self.processes: list[subprocess.Popen] = []
        self.address = f"tcp://127.0.0.1:{free_port()}"
        self.worker_dir = Path(tempfile.mkdtemp(prefix="tvc-cosim-worker-"))
        self._logs = tempfile.TemporaryDirectory(prefix="tvc-cosim-cluster-")

    def _start(self, name: str, args: list[str], env: dict[str, str]) -> None:
        with open(Path(self._logs.name) / f"{name}.log", "wb") as log:     # the child keeps its own handle
            self.processes.append(subprocess.Popen([sys.executable, "-c", _LAUNCH, str(os.getpid()), *args],
                                                   stdout=log, stderr=subprocess.STDOUT, env=env,
                                                   start_new_session=True))

    def _output(self) -> str:
        return "\n".join(f"--- {p.name}\n{p.read_text(errors='replace')[-2000:]}"
                         for p in sorted(Path(self._logs.name).glob("*.log")))

    def __enter__(self) -> str:
        from distributed import Client
        port = self.address.rsplit(":", 1)[1]
        self._start("scheduler", ["scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard"], self.env)
        worker_env = {**self.env, "TMPDIR": str(self.worker_dir), CACHE_VARIABLE: str(self.worker_dir / "cache")}
        self._start("workers", ["worker", self.address, "--nworkers", str(self.n_workers), "--nthreads", "1",
                                "--host", "127.0.0.1", "--no-dashboard", "--local-directory", str(self.worker_dir)],
                    worker_env)
        deadline = time.monotonic() + self.timeout
        try:
            while True:
                try:
                    with Client(self.address, timeout=5) as client:
                        client.wait_for_workers(self.n_workers, timeout=max(1.0, deadline - time.monotonic()))
                    return self.address
                except (OSError, TimeoutError) as err:
                    if time.monotonic() > deadline or any(p.poll() is not None for p in self.processes):
                        raise ClusterError(f"dask cluster at {self.address} did not start within {self.timeout:g} s "
                                           f"({err}):\n{self._output()}") from None
                    time.sleep(0.5)
        except BaseException:
            self.__exit__(None, None, None)
            raise

    def __exit__(self, *exc) -> None:
        for process in reversed(self.processes):          # workers first, then the scheduler
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGTERM)
        for process in reversed(self.processes):
            try:
                process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait(timeout=5)
        self.processes.clear()
        self._logs.cleanup()
        shutil.rmtree(self.worker_dir, ignore_errors=True)
