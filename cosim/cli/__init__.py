"""Command line: ``tvc-cosim paper | linearize | build | run | validate``."""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import numpy as np

from cosim.reference.trajectory import PAPER_TABLE2, PAPER_TABLE3

TABLE2_LABELS = {
    "phi_m_deg": "phi_m [deg]", "theta_m_deg": "theta_m [deg]", "beta_m_deg": "beta_m [deg]",
    "beta_dot_m_deg_s": "beta_dot_m [deg/s]", "beta_ddot_m_rad_s2": "beta_ddot_m [rad/s^2] (u_m)",
    "delta_ft_max_deg": "delta_FT,m [deg]", "delta_ft_mean_deg": "mean delta_FT [deg]",
    "v_z_m_s": "v_z [m/s]",
}
TABLE3_LABELS = {"V_max_V": "V_em,m [V]", "omega_em_max_rad_s": "omega_em,max [rad/s]",
                 "tau_em_max_Nm": "tau_em,m [N m]", "I_em_max_A": "I_em,m [A]"}


def format_tables(table2: dict, table3: dict) -> str:
    """Table 2 and Table 3 of a run beside the paper's numbers, with the relative difference."""
    lines = []
    for title, values, paper, labels in (("Table 2", table2, PAPER_TABLE2, TABLE2_LABELS),
                                         ("Table 3", table3, PAPER_TABLE3, TABLE3_LABELS)):
        lines.append(f"{title:30s} {'this run':>12s} {'paper':>10s} {'rel. diff':>10s}")
        for key, label in labels.items():
            diff = (values[key] - paper[key]) / paper[key]
            lines.append(f"  {label:28s} {values[key]:12.4f} {paper[key]:10.2f} {diff:+10.1%}")
        lines.append("")
    return "\n".join(lines)


def cmd_paper(args) -> int:
    from cosim.reference.monolithic import simulate_reference
    from cosim.catalog.scenarios import paper_scenario, reading_description

    scenario = paper_scenario(args.disturbance, rw_disturbance=args.rw_disturbance)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scenario.spacecraft.validate()
    trajectory = simulate_reference(scenario)
    reading = reading_description(scenario, args.disturbance)
    reading["engine"] = "monolithic reference (scipy DOP853, rtol = atol = 1e-10)"
    reading["warnings"] = [str(w.message) for w in caught]
    figures = []
    if args.plots:
        from cosim.paper.plots import paper_figures
        figures = [str(p) for p in paper_figures(trajectory, args.plots, label=args.disturbance)]
    if args.json:
        print(json.dumps({"table2": trajectory.table2(), "table3": trajectory.table3(),
                          "reading": reading}, indent=2))
    else:
        for message in reading["warnings"]:
            print(f"warning: {message}")
        print(f"Paper scenario, disturbance reading '{args.disturbance}', {reading['engine']}\n")
        print(format_tables(trajectory.table2(), trajectory.table3()))
        print("Table 2 is not reproducible under any reading tried; see docs/paper-notes.md.")
        for path in figures:
            print(f"wrote {path}")
    return 0


def cmd_linearize(args) -> int:
    from cosim.physics.linear import max_relative_difference, numerical_linear_model, paper_linear_model
    from cosim.catalog.scenarios import paper_scenario

    s = paper_scenario()
    spin = s.initial.omega_BN_B[2]
    paper = paper_linear_model(s.spacecraft, s.motor, s.N_g, spin)
    numeric = numerical_linear_model(s.spacecraft, s.motor, s.N_g, spin)
    K = np.array(s.controller.K)[None, :]
    eig = np.linalg.eigvals(paper.A - paper.B @ K)
    eig = eig[np.lexsort((eig.imag, eig.real))]
    result = {
        "A_paper": paper.A.tolist(), "B_paper": paper.B.tolist(),
        "A_numeric": numeric.A.tolist(), "B_numeric": numeric.B.tolist(),
        "max_rel_diff": max(max_relative_difference(paper.A, numeric.A),
                            max_relative_difference(paper.B, numeric.B)),
        "eig_closed_loop": [[float(e.real), float(e.imag)] for e in eig],
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    with np.printoptions(precision=6, suppress=True, linewidth=120):
        print("X = [phi, theta, omega_x, omega_y, beta, beta_dot], u = V  (paper case)\n")
        print("A, paper closed form (Eq 10):\n", paper.A)
        print("A, numerical linearization of the nonlinear model:\n", numeric.A)
        print("B, paper:", paper.B[:, 0])
        print("B, numeric:", numeric.B[:, 0])
    print(f"\nlargest relative difference over A and B: {result['max_rel_diff']:.2e}")
    print("eigenvalues of A - BK (paper K):")
    for re, im in result["eig_closed_loop"]:
        print(f"  {re:+.5f} {im:+.5f}j")
    return 0


DEFAULT_BUILD_DIR = "build"


def ensure_built(out_dir: str) -> Path:
    """Build the FMUs and tvc_paper.ssp into ``out_dir`` unless they are there and current."""
    from cosim.tools.fmu_build import build_all, check_stamps
    out = Path(out_dir)
    ssp = out / "tvc_paper.ssp"
    fmus = [out / f"{name}.fmu" for name in ("spacecraft", "gimbal_motor", "controller")]
    if not ssp.exists() or not all(f.exists() for f in fmus) or check_stamps(fmus):
        build_all(out)
    return ssp


def cmd_build(args) -> int:
    from cosim.tools.fmu_build import build_all
    for name, path in build_all(args.out).items():
        print(f"wrote {path}")
    return 0


def parse_sets(items: list[str]) -> dict:
    """``comp.var=value`` strings to a dict; numbers become floats."""
    values = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or "." not in key:
            raise SystemExit(f"--set expects component.variable=value, got {item!r}")
        try:
            values[key] = float(text)
        except ValueError:
            values[key] = text
    return values


def cmd_run(args) -> int:
    from cosim.tools.fmu_build import check_stamps
    from cosim.master import SimulationError, SystemValidationError, read_system, simulate
    from cosim.tools.systems import trajectory

    path = args.system or ensure_built(DEFAULT_BUILD_DIR)
    try:
        system = read_system(path)
        stale = check_stamps([c.source for c in system.components.values()])
        if stale:
            raise SystemValidationError(stale + ["rebuild with: tvc-cosim build"], str(path))
        result = simulate(system, args.algorithm, stop_time=args.stop, step_size=args.step,
                          overrides=parse_sets(args.set))
    except SystemValidationError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except SimulationError as err:
        print(f"error: {err}", file=sys.stderr)
        if args.out and err.result is not None:
            err.result.to_csv(args.out)
            print(f"results up to t = {err.result.t[-1]:.6g} s written to {args.out}", file=sys.stderr)
        return 1
    if args.out:
        result.to_csv(args.out)
    tr = trajectory(result, system.signals)
    figures = []
    if args.plots:
        from cosim.paper.plots import paper_figures
        figures = [str(p) for p in paper_figures(tr, args.plots, label=f"co-simulation, {args.algorithm}")]
    reading = {"system": str(path), "algorithm": args.algorithm, "step_size_s": result.step_size,
               "stop_time_s": float(result.t[-1]), "overrides": parse_sets(args.set),
               "signals": system.signals, "beta_ddot_m": "central difference of beta_dot on the macro grid",
               "engine": "co-simulation (tvc-cosim master on fmpy)"}
    if args.json:
        print(json.dumps({"table2": tr.table2(), "table3": tr.table3(), "reading": reading}, indent=2))
    else:
        print(f"{system.name}: {args.algorithm}, h = {result.step_size:g} s, {len(result.t) - 1} steps\n")
        print(format_tables(tr.table2(), tr.table3()))
        for path in ([args.out] if args.out else []) + figures:
            print(f"wrote {path}")
    return 0


def cmd_validate(args) -> int:
    from cosim.paper.validate import DEFAULT_STEPS, convergence, plot_convergence

    steps = [float(s) for s in args.steps.split(",")] if args.steps else DEFAULT_STEPS
    report = convergence(args.system or ensure_built(DEFAULT_BUILD_DIR), steps, args.algorithm, args.stop)
    if args.plot:
        report["plot"] = str(plot_convergence(report, args.plot))
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    names = list(report["max_error"])
    print(f"max |co-simulation - reference| over {report['stop_time_s']:g} s, {report['algorithm']}")
    print(f"{'h [ms]':>8s} " + " ".join(f"{n + ' [' + report['units'][n] + ']':>16s}" for n in names))
    for i, h in enumerate(report["steps_s"]):
        print(f"{h * 1e3:8.3g} " + " ".join(f"{report['max_error'][n][i]:16.3e}" for n in names))
    print(f"{'order':>8s} " + " ".join(f"{report['order'][n]:16.2f}" for n in names))
    if args.plot:
        print(f"wrote {report['plot']}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from cosim.catalog.scenarios import READINGS

    parser = argparse.ArgumentParser(prog="tvc-cosim", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    paper = sub.add_parser("paper", help="run the paper's Section 4 scenario on the monolithic reference")
    paper.add_argument("--json", action="store_true", help="print one JSON object")
    paper.add_argument("--plots", metavar="DIR", help="write Figures 5-9 as PNG files to DIR")
    paper.add_argument("--disturbance", choices=READINGS, default="couple-x",
                       help="how the 12.64 N m disturbance is applied (default: couple-x)")
    paper.add_argument("--rw-disturbance", choices=("known", "estimated"), default="known",
                       help="Eq 12 uses the true disturbance (default) or a disturbance observer")
    paper.set_defaults(func=cmd_paper)
    lin = sub.add_parser("linearize", help="Eq 10 A and B by the paper's formulas and numerically")
    lin.add_argument("--json", action="store_true")
    lin.set_defaults(func=cmd_linearize)

    build = sub.add_parser("build", help="build the three FMUs and tvc_paper.ssp")
    build.add_argument("--out", default=DEFAULT_BUILD_DIR, help="output folder (default: build)")
    build.set_defaults(func=cmd_build)

    from cosim.master import ALGORITHMS
    run = sub.add_parser("run", help="co-simulate a system (default: the paper scenario)")
    run.add_argument("system", nargs="?", help=".ssp archive or .ssd file (default: build/tvc_paper.ssp)")
    run.add_argument("--stop", type=float, help="stop time [s] (default: the system's)")
    run.add_argument("--step", type=float, help="macro step [s] (default: the system's)")
    run.add_argument("--algorithm", choices=ALGORITHMS, default="iterative",
                     help="iterative (default: second order, within 1 %% of the reference at 1 ms), "
                          "gauss-seidel (about 4x faster, first order) or jacobi (libcosim's sequence)")
    run.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE",
                     help="override a parameter or set an input (repeatable)")
    run.add_argument("--out", metavar="CSV", help="write every recorded output to CSV")
    run.add_argument("--plots", metavar="DIR", help="write Figures 5-9 of the run as PNG files to DIR")
    run.add_argument("--json", action="store_true")
    run.set_defaults(func=cmd_run)

    val = sub.add_parser("validate", help="co-simulation against the monolithic reference, by macro step")
    val.add_argument("system", nargs="?", help="the paper system (default: build/tvc_paper.ssp)")
    val.add_argument("--steps", help="comma-separated macro steps [s] (default: 0.01,0.005,0.002,0.001,0.0005)")
    val.add_argument("--algorithm", choices=ALGORITHMS, default="gauss-seidel")
    val.add_argument("--stop", type=float, help="stop time [s] (default: the system's)")
    val.add_argument("--plot", metavar="PNG", default="validate.png", help="log-log error plot (default: validate.png)")
    val.add_argument("--json", action="store_true")
    val.set_defaults(func=cmd_validate)

    from cosim.cli.sizing import register
    register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
