"""Command line: ``tvc-cosim paper | linearize``."""

from __future__ import annotations

import argparse
import json
import sys
import warnings

import numpy as np

from cosim.trajectory import PAPER_TABLE2, PAPER_TABLE3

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
    from cosim.scenario import paper_scenario, reading_description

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
        from cosim.plots import paper_figures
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
    from cosim.scenario import paper_scenario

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


def build_parser() -> argparse.ArgumentParser:
    from cosim.scenario import READINGS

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
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
