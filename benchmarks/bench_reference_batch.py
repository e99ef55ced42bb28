"""Batch reference (``cosim.reference.batch``): the error study behind SIZING_RTOL, SIZING_ATOL, and
its speed against single runs.

Not a test: prints measured figures. The method, fixed before any result was looked at:

1. Error study. Every motor of ``MOTORS`` at every gear of ``GEARS``, every disturbance kind at
   both mass corners (``cosim.sizing.cases.case_scenario``, the sizing drive of the datasheet at
   the default conditions, ``cosim.sizing.drive.sizing_drive``), one direction per case (0, 60,
   120 deg in turn): 72 runs over the full 50 s burn. Each run once alone at the reference
   engine's tolerance (rtol = atol = 1e-10), and at each candidate tolerance in one
   ``simulate_batch`` of all 72 (one batch per motor). The error of a run is the largest
   relative difference of its four Table 3 figures (peak |V|, |omega_em|, |tau_em|, |I|); the
   table gives the largest over all runs, and the run. The chosen tolerance is the loosest whose
   largest error is at least ``FACTOR`` times below the issue's 0.1 %.
2. Speed. The 48 runs of one motor and gear (4 disturbances x 2 corners x 6 directions of
   ``SPEED_DIRECTIONS_DEG``, the search's 30 deg grid when this was written): single runs at 1e-10
   one after the other, against one ``simulate_batch``
   at SIZING_RTOL, SIZING_ATOL; wall times, their ratio, and the largest error of those 48.

Changed after its first result (rtol 1e-6: 0.42 on a run that runs away, whose figures also move
by 0.17 between 1e-8 and 1e-10 alone): every run, alone and batched, now ends where it diverges
(delta_FT above ``assessment.DIVERGENCE_DEG``), as sizing runs do (``engines.run_many``); the
figures compared are those up to that point. Both results are reported in docs/sizing.md.

    python benchmarks/bench_reference_batch.py [--skip-study] [--candidates 1e-6,1e-7,1e-8]
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace

from cosim.catalog.load import completed_motor, load_catalog, load_datasheets
from cosim.catalog.scenarios import CORNERS, DISTURBANCES
from cosim.reference.batch import SIZING_ATOL, SIZING_RTOL, simulate_batch
from cosim.reference.monolithic import ATOL, RTOL, simulate_reference
from cosim.sizing.assessment import DIVERGENCE_DEG, Conditions
from cosim.sizing.cases import SizingCase, case_scenario
from cosim.sizing.drive import sizing_drive

MOTORS = ("FAULHABER_3890_CR", "FAULHABER_3272_CR", "MAXON")
GEARS = (5.0, 10.0, 20.0)
STUDY_DIRECTIONS_DEG = (0.0, 60.0, 120.0)
SPEED_DIRECTIONS_DEG = (0.0, 30.0, 60.0, 90.0, 120.0, 150.0)
LIMIT = 1e-3            # the 0.1 % on every Table 3 figure
FACTOR = 5.0            # the chosen tolerance's largest error is at least this far below LIMIT
TIMED = ("FAULHABER_3890_CR", 10.0)
STOP = math.radians(DIVERGENCE_DEG)   # [rad] runs end where they diverge, as in sizing


def scenarios(name: str, N_g: float, directions) -> list:
    """The sizing runs of motor ``name`` at gear N_g [-]: every disturbance and corner, at the
    ``directions`` [deg] (a callable of the case's index giving a tuple)."""
    catalog, sheets = load_catalog(), load_datasheets()
    motor, _ = completed_motor(catalog[name], sheets[name])
    drive = sizing_drive(motor, sheets[name], Conditions())
    cases = [(d, c) for d in DISTURBANCES for c in CORNERS]
    return [replace(case_scenario(motor, N_g, SizingCase(d, corner=c), direction), drive=drive)
            for index, (d, c) in enumerate(cases) for direction in directions(index)]


def table3_error(run, single) -> float:
    """The largest relative difference of the Table 3 figures of ``run`` from those of ``single``
    (inf when the run failed)."""
    if isinstance(run, Exception):
        return float("inf")
    return max(abs(run.table3()[k] / v - 1.0) for k, v in single.table3().items())


def error_study(candidates: list[float]) -> None:
    runs = [(f"{m} N_g {g:g} {DISTURBANCES[i // 2]} {CORNERS[i % 2]} {STUDY_DIRECTIONS_DEG[i % 3]:g} deg", s)
            for m in MOTORS for g in GEARS
            for i, s in enumerate(scenarios(m, g, lambda i: (STUDY_DIRECTIONS_DEG[i % 3],)))]
    start = time.perf_counter()
    singles = [simulate_reference(s, stop_delta_ft=STOP) for _, s in runs]
    print(f"error study: {len(runs)} runs alone at rtol = atol = {RTOL:g} in {time.perf_counter() - start:.1f} s")
    print(f"{'rtol = atol':>12} {'largest error':>14} {'x below 0.1 %':>14} {'wall [s]':>9}  worst run")
    chosen = None
    for tol in sorted(candidates, reverse=True):
        start = time.perf_counter()
        batch = simulate_batch([s for _, s in runs], tol, tol, STOP)       # one batch per motor (its layout)
        elapsed = time.perf_counter() - start
        error, name = max((table3_error(run, single), name) for run, single, (name, _) in zip(batch, singles, runs))
        print(f"{tol:12.0e} {error:14.2e} {LIMIT / error:14.3g} {elapsed:9.1f}  {name}", flush=True)
        if chosen is None and error * FACTOR <= LIMIT:
            chosen = tol
    print(f"loosest tolerance at least {FACTOR:g}x below 0.1 %: {chosen:g}" if chosen else "no candidate qualifies")


def speed() -> None:
    motor, N_g = TIMED
    group = scenarios(motor, N_g, lambda i: SPEED_DIRECTIONS_DEG)
    start = time.perf_counter()
    singles = [simulate_reference(s, rtol=RTOL, atol=ATOL, stop_delta_ft=STOP) for s in group]
    single_wall = time.perf_counter() - start
    start = time.perf_counter()
    batch = simulate_batch(group, stop_delta_ft=STOP)
    batch_wall = time.perf_counter() - start
    worst = max(table3_error(run, single) for run, single in zip(batch, singles))
    print(f"speed, {len(group)} runs of {motor} at N_g {N_g:g} over the 50 s burn:")
    print(f"  single runs at rtol = atol = {RTOL:g}: {single_wall:.1f} s ({single_wall / len(group):.2f} s a run)")
    print(f"  one batch at rtol = {SIZING_RTOL:g}, atol = {SIZING_ATOL:g}: {batch_wall:.1f} s "
          f"({batch_wall / len(group):.3f} s a run)")
    print(f"  ratio {single_wall / batch_wall:.1f}x; largest Table 3 error of the batch {worst:.2e}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-study", action="store_true", help="only the speed comparison")
    parser.add_argument("--candidates", default="1e-6,1e-7,1e-8", help="tolerances of the error study")
    args = parser.parse_args()
    if not args.skip_study:
        error_study([float(c) for c in args.candidates.split(",")])
    speed()


if __name__ == "__main__":
    main()
