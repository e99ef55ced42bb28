"""The paper's Figures 5-9 from a Trajectory, as PNG files (matplotlib, Agg backend)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.reference.trajectory import Trajectory


def _figure(rows: int):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(rows, 1, figsize=(7, 2.6 * rows), sharex=True, squeeze=False)
    return plt, fig, axes[:, 0]


def _save(plt, fig, axes, path: Path, title: str) -> Path:
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def paper_figures(tr: Trajectory, out_dir: str | Path, label: str = "") -> list[Path]:
    """Write fig5..fig9 PNGs of a run to ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t, deg = tr.t, np.degrees
    suffix = f" ({label})" if label else ""
    written = []

    plt, fig, ax = _figure(2)
    ax[0].plot(t, deg(tr["delta_FT"]), label=r"$\delta_{FT}$")
    ax[0].set_ylabel("thrust deviation [deg]")
    ax[1].plot(t, deg(tr["phi"]), label=r"$\varphi$")
    ax[1].plot(t, deg(tr["theta"]), label=r"$\theta$")
    ax[1].set_ylabel("body attitude [deg]")
    written.append(_save(plt, fig, ax, out / "fig5_attitude.png", "Fig 5: thrust deviation and body attitude" + suffix))

    plt, fig, ax = _figure(2)
    ax[0].plot(t, deg(tr["beta"]), label=r"$\beta$")
    ax[0].set_ylabel("gimbal angle [deg]")
    ax[1].plot(t, deg(tr["beta_dot"]), label=r"$\dot\beta$")
    ax[1].set_ylabel("gimbal rate [deg/s]")
    written.append(_save(plt, fig, ax, out / "fig6_gimbal.png", "Fig 6: gimbal angle and rate" + suffix))

    plt, fig, ax = _figure(2)
    ax[0].plot(t, tr["h_rx"], label=r"$h_{rx}$")
    ax[0].plot(t, tr["h_ry"], label=r"$h_{ry}$")
    ax[0].set_ylabel("RW momentum [N m s]")
    ax[1].plot(t, tr["tau_rx"], label=r"$\tau_{rx}$")
    ax[1].plot(t, tr["tau_ry"], label=r"$\tau_{ry}$")
    ax[1].set_ylabel("RW torque on body [N m]")
    written.append(_save(plt, fig, ax, out / "fig7_reaction_wheels.png", "Fig 7: reaction wheels" + suffix))

    plt, fig, ax = _figure(2)
    ax[0].plot(t, tr["M_ox"], label=r"gimbal $M_{o,x}$")
    ax[0].plot(t, tr["tau_em"], label=r"motor $\tau_{em}$")
    ax[0].set_ylabel("torque [N m]")
    ax[1].plot(t, tr["beta_dot"], label=r"gimbal $\dot\beta$")
    ax[1].plot(t, tr["omega_em"], label=r"motor $\omega_{em}$")
    ax[1].set_ylabel("speed [rad/s]")
    written.append(_save(plt, fig, ax, out / "fig8_torque_speed.png",
                         "Fig 8: gimbal and motor torque and speed" + suffix))

    plt, fig, ax = _figure(2)
    ax[0].plot(t, tr["V"], label=r"$V_{em}$")
    ax[0].set_ylabel("motor voltage [V]")
    ax[1].plot(t, tr["current"], label=r"$I_{em}$")
    ax[1].set_ylabel("motor current [A]")
    written.append(_save(plt, fig, ax, out / "fig9_voltage_current.png", "Fig 9: motor voltage and current" + suffix))
    return written
