"""Sweep throughput on dask.distributed with 1 and 2 workers, and the per-task overhead.

Not a test: prints measured figures. The same N reference runs (shortened burn, the paper's
couple at N directions) are swept once per worker count on an already started cluster of
separate processes (``dask scheduler`` and ``dask worker``, ``cosim.sizing.cluster``; start-up
time reported separately), so the figures are the scheduler, the shipped catalog and the runs.
Each sweep is repeated ``--repeat`` times on its cluster and the shortest counts, as ``timeit``
does: on this VM the same sweep scatters by 15 % from one try to the next. All times are printed.

    python benchmarks/bench_sweep.py [--runs 16] [--burn-time 20] [--workers 1,2] [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from distributed import Client, wait

from cosim.sizing.cluster import ProcessCluster
from cosim.sizing.study import parse_study
from cosim.sizing.sweep import HEADER, read_results, run_sweep

REPO = Path(__file__).resolve().parents[1]
TIMEOUT = 120.0     # [s] the longest wait for the cluster (start-up, a trivial task, the batch)


def _trivial(x):
    return x


def study(runs: int, burn_time: float):
    """N runs of the paper scenario with the couple at N directions, burn shortened to burn_time [s]."""
    return parse_study({"study": {"name": "bench"}, "fixed": {"burn_time_s": burn_time},
                        "grid": {"offset.angle_deg": [360.0 * k / runs for k in range(runs)]}})


def measure(workers: int, runs: int, burn_time: float, repeat: int) -> dict:
    """Start-up [s], sweep wall time [s], runs per second, trivial-task round trip [ms] and
    trivial-task throughput [tasks/s] on a scheduler and ``workers`` worker processes."""
    start = time.perf_counter()
    with ProcessCluster(workers, env={"PYTHONPATH": str(REPO)}) as address, Client(address) as client:
        client.wait_for_workers(workers, timeout=TIMEOUT)
        startup = time.perf_counter() - start
        client.run(lambda: __import__("cosim.sizing.sweep"))          # imports done in every worker
        round_trips = []
        for i in range(100):
            t0 = time.perf_counter()
            client.submit(_trivial, i, pure=False).result(timeout=TIMEOUT)
            round_trips.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        batch = client.map(_trivial, range(2000), pure=False)
        wait(batch, timeout=TIMEOUT)
        client.gather(batch)
        batch_s = time.perf_counter() - t0
        walls = []
        for attempt in range(repeat):
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                summary = run_sweep(study(runs, burn_time), Path(tmp) / "bench.csv", client=client, progress=False)
                walls.append(time.perf_counter() - t0)
                failed = [r for r in read_results(summary.path, HEADER) if r["status"] == "error"]
            if summary.computed != runs or failed:
                for row in failed:
                    print(f"run {row['run_id']} (offset.angle_deg = {row['offset.angle_deg']}) failed: {row['error']}",
                          file=sys.stderr)
                sys.exit(f"error: sweep {attempt + 1} of {repeat} on {workers} worker(s): {summary.computed} of "
                         f"{runs} runs computed, {len(failed)} failed (listed above)")
    wall = min(walls)
    return {"workers": workers, "startup_s": startup, "wall_s": wall, "walls_s": walls, "runs_per_s": runs / wall,
            "round_trip_ms": 1e3 * statistics.median(round_trips), "trivial_tasks_per_s": 2000 / batch_s}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=16, help="runs per sweep (default 16)")
    parser.add_argument("--burn-time", type=float, default=20.0, help="burn time per run [s] (default 20)")
    parser.add_argument("--workers", default="1,2", help="worker counts to compare (default 1,2)")
    parser.add_argument("--repeat", type=int, default=3,
                        help="sweeps per worker count; the shortest counts (default 3)")
    args = parser.parse_args()
    results = [measure(int(w), args.runs, args.burn_time, args.repeat) for w in args.workers.split(",")]
    print(f"{args.runs} reference runs, {args.burn_time:g} s burn each, best of {args.repeat} sweeps")
    print(f"{'workers':>7s} {'start-up [s]':>12s} {'sweep [s]':>10s} {'runs/s':>8s} "
          f"{'round trip [ms]':>15s} {'trivial tasks/s':>15s}")
    for r in results:
        print(f"{r['workers']:7d} {r['startup_s']:12.2f} {r['wall_s']:10.2f} {r['runs_per_s']:8.3f} "
              f"{r['round_trip_ms']:15.2f} {r['trivial_tasks_per_s']:15.0f}   all sweeps: "
              + ", ".join(f"{w:.2f}" for w in r["walls_s"]) + " s")
    base = results[0]
    for r in results[1:]:
        print(f"speed-up {r['workers']} vs {base['workers']} worker(s): {r['runs_per_s'] / base['runs_per_s']:.2f}x "
              f"(ideal {r['workers'] / base['workers']:.0f}x)")


if __name__ == "__main__":
    main()
