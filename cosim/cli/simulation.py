"""``tvc-cosim build``, ``run`` (co-simulate a system) and ``validate`` (against the reference)."""

from __future__ import annotations

import json
import math
import sys

from cosim.cli.common import DEFAULT_BUILD_DIR, RunProgress, UsageError, check_writable, parse_numbers, parse_sets
from cosim.master import ALGORITHMS
from cosim.paper.tables import format_summary, format_tables


def cmd_build(args) -> int:
    from cosim.tools.fmu_build import build_all

    check_writable(args.out, "--out", folder=True)
    for path in build_all(args.out, self_contained=args.self_contained).values():
        print(f"wrote {path}")
    return 0


def _system_path(args) -> str:
    """The system of ``run`` / ``validate``: the one given, else the paper's, built if not current."""
    from cosim.tools.fmu_build import ensure_built

    return args.system or str(ensure_built(DEFAULT_BUILD_DIR))


#: Advice added to a refused run, by the kind of problem (``cosim.master.checks.KINDS``).
HINTS = {"override": "overrides are given as --set COMPONENT.VARIABLE=VALUE",
         "experiment": "the command line gives them as --step H and --stop T [s]",
         "stale": "rebuild with: tvc-cosim build"}


def cmd_run(args) -> int:
    from cosim.master import SimulationError, SystemValidationError, read_system, simulate
    from cosim.master.checks import Problem
    from cosim.paper.cosimulation import trajectory
    from cosim.tools.manifest import stale_system

    overrides = parse_sets(args.set)
    check_writable(args.out, "--out")
    check_writable(args.plots, "--plots", folder=True)
    path = _system_path(args)
    try:
        system = read_system(path)
        stale = stale_system(path, [c.source for c in system.components.values()])
        if stale:
            raise SystemValidationError([Problem("stale", problem) for problem in stale], str(path))
        stop = system.stop_time if args.stop is None else args.stop
        bar = (RunProgress(system.start_time, stop) if not args.quiet and sys.stderr.isatty()
               and stop is not None and math.isfinite(stop) else None)
        try:
            result = simulate(system, args.algorithm, stop_time=args.stop, step_size=args.step,
                              overrides=overrides, control=step_control(args), progress=bar,
                              probe=not args.no_probe)
        finally:
            if bar is not None:
                bar.close()
    except SystemValidationError as err:
        hints = [hint for kind, hint in HINTS.items() if kind in err.kinds]
        print("error: " + "; ".join([err.one_line(), *hints]), file=sys.stderr)
        return 2
    except SimulationError as err:
        print(f"error: {err}", file=sys.stderr)
        if args.out and err.result is not None:
            err.result.to_csv(args.out)
            print(f"results up to t = {err.result.t[-1]:.6g} s written to {args.out}", file=sys.stderr)
        return 1
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    if result.ended_by:
        print(f"component {result.ended_by!r} ended the simulation at t = {result.t[-1]:.6g} s "
              "(fmi2Terminated): results up to there", file=sys.stderr)
    if args.out:
        result.to_csv(args.out)
    tr = trajectory(result, system.signals)
    figures = []
    if args.plots and tr.has_tables():
        from cosim.paper.plots import paper_figures
        figures = [str(p) for p in paper_figures(tr, args.plots, label=f"co-simulation, {args.algorithm}")]
    reading = {"system": str(path), "algorithm": args.algorithm, "stop_time_s": float(result.t[-1]),
               **step_reading(result, args), "ended_by": result.ended_by, "overrides": overrides,
               "signals": system.signals, "beta_ddot_m": "central difference of beta_dot on the communication grid",
               "engine": "co-simulation (tvc-cosim master on fmpy)"}
    tables = {"table2": tr.table2(), "table3": tr.table3()} if tr.has_tables() else {"summary": result.summary()}
    if args.json:
        print(json.dumps({**tables, "reading": reading}, indent=2))
    else:
        print(f"{system.name}: {describe_steps(result)}\n")
        if tr.has_tables():
            print(format_tables(tables["table2"], tables["table3"]))
        else:
            print("no signal map for the paper's tables (and figures) in this system: every output")
            print(format_summary(tables["summary"]))
        for written in ([args.out] if args.out else []) + figures:
            print(f"wrote {written}")
    return 0


def step_control(args):
    """The adaptive algorithm's settings from ``--rtol``, ``--atol``, ``--min-step``, ``--max-step``,
    ``--order`` (each left at its default when not given)."""
    from cosim.master.adaptive import StepControl

    given = {field: getattr(args, field) for field in ("rtol", "atol", "min_step", "max_step", "order")
             if getattr(args, field) is not None}
    return StepControl(**given)


def step_reading(result, args) -> dict:
    """How the run stepped, for the JSON reading."""
    if result.algorithm != "adaptive":
        return {"step_size_s": result.step_size, "steps": len(result.t) - 1}
    h = result.step_sizes
    return {"steps": len(h), "rejected_steps": int(result.rejections.sum()),
            "step_size_min_s": float(h.min()) if len(h) else None,
            "step_size_max_s": float(h.max()) if len(h) else None, "step_control": vars(step_control(args))}


def describe_steps(result) -> str:
    """One line: the algorithm and its steps."""
    h = result.step_sizes
    if result.algorithm != "adaptive" or not len(h):
        return f"{result.algorithm}, h = {result.step_size:g} s, {len(h)} steps"
    return (f"adaptive, {len(h)} steps ({int(result.rejections.sum())} rejected), "
            f"h from {h.min():.3g} to {h.max():.3g} s")


def parse_algorithms(text: str) -> list[str]:
    """``--algorithms adaptive,gauss-seidel`` as a list of known algorithms."""
    chosen = [item.strip() for item in text.split(",") if item.strip()]
    unknown = [a for a in chosen if a not in ALGORITHMS]
    if unknown or not chosen:
        raise UsageError(f"--algorithms: {'unknown ' + ', '.join(map(repr, unknown)) if unknown else 'empty list'}; "
                         f"choose from {', '.join(ALGORITHMS)}")
    return chosen


def distinct(values: list, option: str) -> list:
    """``values`` if none is given twice; UsageError naming ``option`` otherwise."""
    twice = sorted({str(v) for v in values if values.count(v) > 1})
    if twice:
        raise UsageError(f"{option}: {', '.join(twice)} given twice; give each once")
    return values


def cmd_validate(args) -> int:
    from cosim.master import read_system
    from cosim.paper.validate import (
        DEFAULT_RTOLS,
        DEFAULT_STEPS,
        DEFAULT_STOP,
        MEMORY_LIMIT,
        accuracy,
        format_accuracy,
        memory_estimate,
        plot_accuracy,
    )

    steps = distinct(parse_numbers(args.steps, "--steps", "0.01,0.005"), "--steps") if args.steps is not None \
        else DEFAULT_STEPS
    rtols = distinct(parse_numbers(args.rtols, "--rtols", "1e-2,1e-3"), "--rtols") if args.rtols is not None \
        else DEFAULT_RTOLS
    algorithms = distinct(parse_algorithms(args.algorithms), "--algorithms") if args.algorithms is not None \
        else ALGORITHMS
    stop = DEFAULT_STOP if args.stop is None else args.stop
    if not (math.isfinite(stop) and stop > 0):
        raise UsageError(f"--stop {args.stop}: give a finite stop time > 0 s")
    check_writable(args.plot, "--plot")
    path = _system_path(args)
    needed = memory_estimate(read_system(path), algorithms, steps, rtols, stop)
    if needed > MEMORY_LIMIT:
        raise UsageError(f"--stop {stop:g}: the largest run would record about {needed / 1024 ** 3:.3g} GiB "
                         f"(points x outputs x 8 bytes), more than the limit of {MEMORY_LIMIT / 1024 ** 3:g} GiB; "
                         "give a shorter --stop or longer --steps")
    report = accuracy(path, algorithms, steps, rtols, stop)
    if args.plot:
        report["plot"] = str(plot_accuracy(report, args.plot))
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print(format_accuracy(report))
    if args.plot:
        print(f"wrote {report['plot']}")
    return 0


def add_step_control(parser) -> None:
    """The adaptive algorithm's options (defaults: cosim.master.adaptive.StepControl)."""
    from cosim.master.adaptive import StepControl

    d = StepControl()
    parser.add_argument("--rtol", type=float, help=f"adaptive: relative tolerance of the coupling error, "
                        f"against each input's peak (default {d.rtol:g})")
    parser.add_argument("--atol", type=float, help=f"adaptive: absolute tolerance, in each input's unit "
                        f"(default {d.atol:g})")
    parser.add_argument("--min-step", type=float, help=f"adaptive: smallest step [s] (default {d.min_step:g})")
    parser.add_argument("--max-step", type=float, help=f"adaptive: largest step [s] (default {d.max_step:g})")
    parser.add_argument("--order", type=int, help=f"adaptive: input extrapolation order 0-3 (default {d.order})")


def register(subparsers) -> None:
    """Add ``build``, ``run`` and ``validate``."""
    build = subparsers.add_parser("build", help="build the FMUs, the vendor motor and the shipped SSPs")
    build.add_argument("--out", default=DEFAULT_BUILD_DIR, help=f"output folder (default: {DEFAULT_BUILD_DIR})")
    build.add_argument("--self-contained", action="store_true",
                       help="each FMU also carries this Python and numpy, for C hosts without Python (linux64)")
    build.set_defaults(func=cmd_build)

    run = subparsers.add_parser("run", help="co-simulate a system (default: the paper scenario)")
    run.add_argument("system", nargs="?",
                     help=f".ssp archive or .ssd file (default: {DEFAULT_BUILD_DIR}/tvc_paper.ssp, "
                          "built if missing or stale)")
    run.add_argument("--stop", type=float, help="stop time [s] (default: the system's)")
    run.add_argument("--step", type=float, help="macro step [s]; adaptive: the first step (default: the system's)")
    run.add_argument("--algorithm", choices=ALGORITHMS, default="adaptive",
                     help="adaptive (default: variable step from an error estimate, see docs/master.md), "
                          "iterative (fixed step, second order), gauss-seidel (fixed step, first order) "
                          "or jacobi (libcosim's sequence)")
    add_step_control(run)
    run.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE",
                     help="override a parameter or set an input (repeatable)")
    run.add_argument("--out", metavar="CSV", help="write every recorded output to CSV")
    run.add_argument("--plots", metavar="DIR", help="write Figures 5-9 of the run as PNG files to DIR")
    run.add_argument("--json", action="store_true")
    run.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    run.add_argument("--no-probe", action="store_true",
                     help="trust the FMUs' declared feed-through: do not measure it before the first step")
    run.set_defaults(func=cmd_run)

    val = subparsers.add_parser("validate", help="co-simulation against the monolithic reference: error "
                                "against each algorithm's step or tolerance, and against its cost")
    val.add_argument("system", nargs="?", help=f"the paper system (default: {DEFAULT_BUILD_DIR}/tvc_paper.ssp)")
    val.add_argument("--algorithms", help=f"comma-separated (default: {','.join(ALGORITHMS)})")
    val.add_argument("--steps", help="fixed-step algorithms: comma-separated steps [s] "
                                      "(default: 0.01,0.005,0.002,0.001)")
    val.add_argument("--rtols", help="adaptive: comma-separated rtol values (default: 1e-2,3e-3,1e-3,3e-4)")
    val.add_argument("--stop", type=float, help="stop time [s] (default: 10, after every Table 2/3 peak)")
    val.add_argument("--plot", metavar="PNG", help="write the error plots to PNG")
    val.add_argument("--json", action="store_true")
    val.set_defaults(func=cmd_validate)
