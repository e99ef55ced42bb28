"""The paper's Table 2 and Table 3: the published figures, and a run's figures printed beside them."""

from __future__ import annotations

#: The paper's published figures (Table 2, Table 3), for side-by-side comparison.
PAPER_TABLE2 = {"phi_m_deg": 4.00, "theta_m_deg": 5.71, "beta_m_deg": 6.34, "beta_dot_m_deg_s": 13.45,
                "beta_ddot_m_rad_s2": 1.84, "delta_ft_max_deg": 9.43, "delta_ft_mean_deg": 1.16,
                "v_z_m_s": 99.88}
PAPER_TABLE3 = {"V_max_V": 4.37, "omega_em_max_rad_s": 2.34, "tau_em_max_Nm": 0.66, "I_em_max_A": 19.86}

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


def format_summary(summary: dict[str, dict]) -> str:
    """Minimum, maximum and final value of each recorded variable, with its unit."""
    lines = [f"{'variable':32s} {'min':>13s} {'max':>13s} {'final':>13s}  unit"]
    lines += [f"  {name:30s} {s['min']:13.6g} {s['max']:13.6g} {s['final']:13.6g}  {s['unit']}"
              for name, s in summary.items()]
    return "\n".join(lines)
