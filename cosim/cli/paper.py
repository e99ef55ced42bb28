"""``tvc-cosim paper`` (the paper scenario on the monolithic reference) and ``tvc-cosim linearize``."""

from __future__ import annotations

import json
import warnings

import numpy as np

from cosim.catalog.scenarios import READINGS, paper_scenario, reading_description
from cosim.paper.tables import format_tables


def cmd_paper(args) -> int:
    from cosim.reference.monolithic import simulate_reference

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


def register(subparsers) -> None:
    """Add ``paper`` and ``linearize``."""
    paper = subparsers.add_parser("paper", help="run the paper's Section 4 scenario on the monolithic reference")
    paper.add_argument("--json", action="store_true", help="print one JSON object")
    paper.add_argument("--plots", metavar="DIR", help="write Figures 5-9 as PNG files to DIR")
    paper.add_argument("--disturbance", choices=READINGS, default="couple-x",
                       help="how the 12.64 N m disturbance is applied (default: couple-x)")
    paper.add_argument("--rw-disturbance", choices=("known", "estimated"), default="known",
                       help="Eq 12 uses the true disturbance (default) or a disturbance observer")
    paper.set_defaults(func=cmd_paper)
    lin = subparsers.add_parser("linearize", help="Eq 10 A and B by the paper's formulas and numerically")
    lin.add_argument("--json", action="store_true")
    lin.set_defaults(func=cmd_linearize)
