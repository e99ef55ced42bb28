"""Benchmark: the default master with each of the three gimbal motors (issue 18, item 4).

For our motor (``build/tvc_paper.ssp``), the C vendor motor (``build/tvc_vendor_motor.ssp``) and
its zero-inductance variant with the u_cmd dependency undeclared (``vendor_motor_l0.fmu``, built
here by tests/master/vendor_variants.py and wired like the vendor motor), prints:

- the default run (``simulate``, adaptive): steps, rejections, FMU calls (counted in a separate
  run, as benchmarks/bench_master.py does), wall time, the warnings of the run;
- Gauss-Seidel at ``--reference-step`` (default 0.1 ms, about 5 min a motor over the 50 s burn)
  as the reference: its wall time, and the relative error of every Table 2/3 figure of the
  default run against it, and the largest.

Not a test; run ``python benchmarks/bench_vendor_motors.py [--stop 50] [--reference-step 1e-4]``
after ``tvc-cosim build`` (which writes ``build/``). A run that fails is reported with its error and
the benchmark goes on to the next motor.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.bench_master import counted_calls  # noqa: E402
from cosim.master import SimulationError, read_system, simulate  # noqa: E402
from cosim.master.system import System  # noqa: E402
from cosim.paper.cosimulation import trajectory  # noqa: E402
from tests.master.vendor_variants import build_zero_inductance_motor, zero_inductance_system  # noqa: E402

BURN, REFERENCE_STEP = 50.0, 1e-4


def arguments(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=BURN, help="burn length [s] (default 50)")
    parser.add_argument("--reference-step", type=float, default=REFERENCE_STEP,
                        help="Gauss-Seidel step of the reference [s] (default 1e-4)")
    parser.add_argument("--build", type=Path, default=ROOT / "build", help="folder written by tvc-cosim build")
    args = parser.parse_args(argv)
    if not (math.isfinite(args.stop) and args.stop > 0):
        parser.exit(2, f"error: --stop must be a positive number of seconds, not {args.stop:g}\n")
    if not (math.isfinite(args.reference_step) and 0 < args.reference_step <= args.stop):
        parser.exit(2, f"error: --reference-step must be in (0, --stop = {args.stop:g}] s, "
                       f"not {args.reference_step:g}\n")
    missing = [name for name in ("tvc_paper.ssp", "tvc_vendor_motor.ssp") if not (args.build / name).is_file()]
    if missing:
        parser.exit(2, f"error: {', '.join(missing)} not in {args.build}: run `tvc-cosim build` first\n")
    return args


def figures(system: System, result) -> dict[str, float]:
    """The Table 2 and Table 3 figures of a run."""
    tr = trajectory(result, system.signals)
    return {**tr.table2(), **tr.table3()}


def relative_errors(run: dict[str, float], reference: dict[str, float]) -> dict[str, float]:
    return {key: abs(run[key] - value) / abs(value) if value else abs(run[key]) for key, value in reference.items()}


def bench(system: System, stop: float, reference_step: float) -> None:
    print(f"\n{system.name}")
    started = time.perf_counter()
    try:
        default = simulate(system, stop_time=stop)
    except SimulationError as err:
        print(f"  default run FAILED after {time.perf_counter() - started:.2f} s: {err}")
        return
    wall = time.perf_counter() - started
    calls = counted_calls(system, stop)
    print(f"  default (adaptive): {len(default.step_sizes)} steps, {int(default.rejections.sum())} rejected, "
          f"{sum(calls.values())} FMU calls ({', '.join(f'{k} {v}' for k, v in sorted(calls.items()))}), "
          f"{wall:.2f} s")
    for warning in default.warnings:
        print(f"  warning: {warning}")
    started = time.perf_counter()
    try:
        reference = simulate(system, "gauss-seidel", stop_time=stop, step_size=reference_step)
    except SimulationError as err:
        print(f"  reference FAILED after {time.perf_counter() - started:.1f} s: {err}")
        return
    print(f"  reference: Gauss-Seidel at {reference_step:g} s, {time.perf_counter() - started:.1f} s")
    errors = relative_errors(figures(system, default), figures(system, reference))
    print("  relative error: " + ", ".join(f"{key} {value:.1e}" for key, value in errors.items()))
    worst = max(errors, key=errors.get)
    print(f"  largest: {errors[worst]:.2e} ({worst})")


def main(argv: list[str] | None = None) -> None:
    args = arguments(argv)
    print(f"Burn: {args.stop:g} s; reference: Gauss-Seidel at {args.reference_step:g} s")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        paper = read_system(args.build / "tvc_paper.ssp", extract_dir=out / "paper")
        vendor = read_system(args.build / "tvc_vendor_motor.ssp", extract_dir=out / "vendor")
        zero_inductance = zero_inductance_system(paper, build_zero_inductance_motor(out))
        for system in (paper, vendor, zero_inductance):
            bench(system, args.stop, args.reference_step)


if __name__ == "__main__":
    main()
