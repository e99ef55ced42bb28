"""Stress: run ``tvc-cosim run --algorithm gauss-seidel --stop 5`` many times, count the failed exits.

Not a test; run ``python benchmarks/stress_cli.py [SYSTEM] [--runs N] [--jobs J]``. Each run is a
fresh ``python -m cosim.cli`` process of this checkout (so a crash at exit, after the result was
printed, counts as a failure). Prints the number of non-zero exits, the exit codes seen, and an
excerpt of the stderr of the first failure. The system defaults to ``build/tvc_paper.ssp`` of the
checkout, built first with ``tvc-cosim build`` if missing.
"""

from __future__ import annotations

import argparse
import collections
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SYSTEM = ROOT / "build" / "tvc_paper.ssp"


def tvc_cosim(*args: str) -> subprocess.CompletedProcess:
    """``tvc-cosim ARGS`` as a fresh process of this checkout's ``cosim``."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    return subprocess.run([sys.executable, "-m", "cosim.cli", *args], capture_output=True, text=True, env=env,
                          cwd=ROOT)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("system", nargs="?", type=Path, default=DEFAULT_SYSTEM,
                        help=f"an already-built system (default: {DEFAULT_SYSTEM.relative_to(ROOT)})")
    parser.add_argument("--runs", type=int, default=100, help="number of runs (default: 100)")
    parser.add_argument("--jobs", type=int, default=1, help="runs at the same time (default: 1)")
    parser.add_argument("--stop", default="5", help="stop time [s] (default: 5)")
    args = parser.parse_args(argv)

    if not args.system.is_file():
        if args.system != DEFAULT_SYSTEM:
            parser.error(f"{args.system}: no such system")
        print(f"building {args.system.parent} first", flush=True)
        built = tvc_cosim("build", "--out", str(args.system.parent))
        if built.returncode != 0:
            print(built.stderr, file=sys.stderr)
            return 2
    command = ("run", str(args.system), "--algorithm", "gauss-seidel", "--stop", args.stop)
    start = time.perf_counter()
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        runs = list(pool.map(lambda _: tvc_cosim(*command), range(args.runs)))
    elapsed = time.perf_counter() - start
    codes = collections.Counter(run.returncode for run in runs)
    failures = [run for run in runs if run.returncode != 0]
    print(f"tvc-cosim {' '.join(command)}: {args.runs} runs in {elapsed:.0f} s ({args.jobs} at a time)")
    print(f"non-zero exits: {len(failures)}")
    print("exit codes seen: " + ", ".join(f"{code} x{count}" for code, count in sorted(codes.items())))
    if failures:
        print("stderr of the first failure (last 40 lines):")
        print("\n".join(failures[0].stderr.splitlines()[-40:]))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
