"""``tvc-cosim size`` (motor sizing against the datasheet) and ``tvc-cosim sweep`` (parameter studies)."""

from __future__ import annotations

import json
import math
import os
import sys

from cosim.catalog.load import CATALOG_PATH, ZERO_CELSIUS, load_catalog, load_datasheets
from cosim.catalog.scenarios import CORNERS, DISTURBANCES
from cosim.cli.common import UsageError, check_writable, json_safe, parse_numbers
from cosim.sizing.design import METHODS
from cosim.sizing.engines import ENGINES
from cosim.sizing.envelope import ENVELOPE_TIMEOUT
from cosim.sizing.policy import DEFAULT_POLICY, POLICIES
from cosim.sizing.study import RANGES
from cosim.sizing.sweep import RESULT_TIMEOUT


def cmd_size(args) -> int:
    from cosim.sizing.assessment import HOT_CASE, Conditions
    from cosim.sizing.cases import paper_burn
    from cosim.sizing.envelope import envelope_cases, run_envelope
    from cosim.sizing.policy import load_policy
    from cosim.sizing.report import table, write_report
    from cosim.sizing.sweep import check_workers

    check_writable(args.report, "--report", folder=True)
    if args.scheduler is None and args.workers is not None:
        check_workers(args.workers)
    if not args.timeout > 0:
        raise UsageError(f"--timeout {args.timeout} s must be > 0")
    catalog_path = args.catalog or CATALOG_PATH
    catalog, sheets = load_catalog(catalog_path), load_datasheets(catalog_path)
    if not catalog:
        raise UsageError(f"--catalog {catalog_path}: no motor in it (each motor is a [NAME] table, docs/sizing.md)")
    names = list(catalog) if args.motors == ["all"] else list(dict.fromkeys(args.motors))
    unknown = [n for n in names if n not in catalog]
    if unknown:
        raise UsageError(f"--motors: no motor {', '.join(map(repr, unknown))} in {catalog_path}; "
                         f"known: {', '.join(catalog)}")
    low, high = RANGES["burn_time_s"]
    if args.burn_time is not None and not low <= args.burn_time <= high:
        raise UsageError(f"--burn-time {args.burn_time} s must be in [{low:g}, {high:g}] s")
    if args.direction is not None and not math.isfinite(args.direction):
        raise UsageError(f"--direction {args.direction} deg must be a finite angle")
    if args.current_limit is not None and not 0 < args.current_limit < math.inf:
        raise UsageError(f"--current-limit {args.current_limit} A must be a finite current > 0")
    ambient = HOT_CASE - ZERO_CELSIUS if args.ambient is None else args.ambient
    start = HOT_CASE - ZERO_CELSIUS if args.start_temperature is None else args.start_temperature
    for option, value in (("--ambient", ambient), ("--start-temperature", start)):
        if not math.isfinite(value) or value <= -ZERO_CELSIUS:
            raise UsageError(f"{option} {value} C must be a finite temperature above absolute zero")
    if args.winding_limit is not None and not max(ambient, start) < args.winding_limit < math.inf:
        raise UsageError(f"--winding-limit {args.winding_limit} C must be finite and above the ambient {ambient:g} C "
                         f"and the start temperature {start:g} C")
    gears = list(dict.fromkeys(parse_numbers(args.gear, "--gear", "5,10,20")))
    disturbances = list(dict.fromkeys(args.disturbance or DISTURBANCES))
    corners = list(dict.fromkeys(args.corner or CORNERS))
    cases = envelope_cases(disturbances, corners, args.direction, args.burn_time, args.design)
    conditions = Conditions(args.current_limit, ambient + ZERO_CELSIUS,
                            None if args.winding_limit is None else args.winding_limit + ZERO_CELSIUS,
                            start + ZERO_CELSIUS, load_policy(args.policy))
    conditions.validate()

    def progress(runs):
        if not args.json:
            governing = next(r.result for r in runs if r.result["governing"])
            print(f"  {governing['motor']} N_g = {governing['gear_ratio']:g}: {governing['verdict']}, governed by "
                  f"{governing['disturbance']}/{governing['corner']} at {governing['direction_deg']:g} deg "
                  f"({governing['governing_check']}; {len(runs)} cases in {governing['elapsed_s']:.1f} s)",
                  file=sys.stderr)

    outcome = run_envelope(names, gears, cases, conditions, args.engine, catalog_path, args.scheduler, args.workers,
                           args.timeout, progress)
    results = [json_safe(r.result) for r in outcome.runs]
    written = []
    if args.report and outcome.runs:
        settings = {"engine": args.engine, "disturbances": disturbances, "corners": corners,
                    "direction": args.direction, "method": args.design, "current_limit": args.current_limit,
                    "ambient": ambient, "start": start, "policy": conditions.policy.describe(),
                    "burn_time": paper_burn(burn_time=args.burn_time).T_b}
        written = write_report(outcome.runs, args.report, catalog, sheets, settings)
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        print(table(results))
        for path in written:
            print(f"wrote {path}")
    if outcome.error:
        print(f"error: {outcome.error}", file=sys.stderr)
        return 1
    return 0


def cmd_sweep(args) -> int:
    from cosim.sizing.study import load_study
    from cosim.sizing.sweep import SweepStopped, check_workers, plot_sweep, run_sweep

    if args.scheduler is None:
        check_workers(args.workers)
    check_writable(args.out, "--out")
    check_writable(args.plots, "--plots", folder=True)
    study = load_study(args.config)
    try:
        summary = run_sweep(study, args.out, scheduler=args.scheduler, workers=args.workers,
                            engine=args.engine, retry_failed=args.retry_failed, max_runs=args.max_runs,
                            progress=not args.no_progress, timeout=args.timeout)
    except SweepStopped as err:           # part-way: what finished is written
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(f"{summary.path}: {summary.total} runs in the study, {summary.resumed} already done, "
          f"{summary.computed} computed now ({summary.errors} errors), {summary.remaining} left")
    if args.plots:
        for path in plot_sweep(summary.path, study, args.plots):
            print(f"wrote {path}")
    return 0


def register(subparsers) -> None:
    """Add ``size`` and ``sweep``."""

    size = subparsers.add_parser("size", help="size each catalog motor and gear ratio against its datasheet")
    size.add_argument("--motors", nargs="+", default=["all"], metavar="NAME",
                      help="catalog names, or 'all' (default)")
    size.add_argument("--gear", default="5,10,20", help="comma-separated gear ratios (default: 5,10,20)")
    size.add_argument("--engine", choices=ENGINES, default="reference",
                      help="monolithic reference (default, ~3 s per run) or FMU co-simulation (~20 s)")
    size.add_argument("--disturbance", choices=DISTURBANCES, nargs="+", metavar="KIND",
                      help="how the paper's 4 cm misalignment is applied: pure couple, body C.M. offset, "
                           f"thrust-point offset or thrust-line angle error at the nozzle ({', '.join(DISTURBANCES)}); "
                           "default: every kind")
    size.add_argument("--direction", type=float, metavar="DEG",
                      help="direction of the misalignment in body x-y [deg, 0 = +x]; default: the worst per "
                           "case, the 0, 10, ..., 170 grid refined to 1 deg at its local peaks")
    size.add_argument("--corner", choices=CORNERS, nargs="+", metavar="CORNER",
                      help=f"mass properties ({', '.join(CORNERS)}); default: both")
    size.add_argument("--current-limit", type=float, metavar="A",
                      help="the drive's current limit [A], applied in the simulation (default: the motor's peak "
                           "current)")
    size.add_argument("--ambient", type=float, metavar="C",
                      help="ambient temperature of the motor housing [deg C] (default: the hot case, docs/sizing.md)")
    size.add_argument("--start-temperature", type=float, metavar="C",
                      help="winding and housing temperature at ignition [deg C] (default: the hot case, "
                           "docs/sizing.md)")
    size.add_argument("--policy", default=DEFAULT_POLICY, metavar="NAME|PATH",
                      help=f"margin policy: {', '.join(POLICIES)} or a policy TOML file (default {DEFAULT_POLICY})")
    size.add_argument("--winding-limit", type=float, metavar="C",
                      help="allowed winding temperature [deg C] for motors whose datasheet gives none")
    size.add_argument("--catalog", metavar="PATH", help="motor catalog TOML (default: the shipped one)")
    size.add_argument("--design", choices=METHODS, default="place",
                      help="gain design: pole placement at the paper's poles (default) or LQR")
    size.add_argument("--burn-time", type=float, metavar="S", help="shorten the burn [s] (thrust unchanged)")
    size.add_argument("--scheduler", metavar="ADDRESS",
                      help="connect to this dask scheduler instead of a local cluster")
    size.add_argument("--workers", type=int, metavar="N",
                      help="local worker processes, the motor and gear pairs split into one task per worker "
                           f"(default: the cores, {os.cpu_count()})")
    size.add_argument("--timeout", type=float, default=ENVELOPE_TIMEOUT, metavar="S",
                      help="stop (exit status 1, finished motors and gears kept) when none finishes for S seconds "
                           f"(default {ENVELOPE_TIMEOUT:g})")
    size.add_argument("--json", action="store_true",
                      help="print a JSON list, one object per motor, gear, disturbance and corner")
    size.add_argument("--report", metavar="DIR",
                      help="write report.md, margins.png, torque-speed and winding-temperature PNGs")
    size.set_defaults(func=cmd_size)

    sweep = subparsers.add_parser("sweep", help="run a grid / Monte Carlo study (TOML) on dask.distributed")
    sweep.add_argument("config", help="study TOML file (see docs/sizing.md)")
    sweep.add_argument("--scheduler", metavar="ADDRESS",
                       help="connect to this dask scheduler instead of a local cluster")
    sweep.add_argument("--workers", type=int, default=2, help="local worker processes (default: 2)")
    sweep.add_argument("--out", metavar="CSV", help="results file, appended row by row (default: <study name>.csv)")
    sweep.add_argument("--engine", choices=ENGINES, help="override the study's engine")
    sweep.add_argument("--retry-failed", action="store_true", help="rerun runs recorded with status error")
    sweep.add_argument("--max-runs", type=int, metavar="N", help="compute at most N runs now (resume later)")
    sweep.add_argument("--timeout", type=float, default=RESULT_TIMEOUT, metavar="S",
                       help="stop (exit status 1, finished runs kept) when no run finishes for S seconds "
                            f"(default {RESULT_TIMEOUT:g})")
    sweep.add_argument("--plots", metavar="DIR", help="write the study's [plot] figures from the results file")
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar")
    sweep.set_defaults(func=cmd_sweep)
