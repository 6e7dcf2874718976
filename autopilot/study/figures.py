"""The report's Figs. 1-10 (Sec. III and IV.C) from a study run, plus Figs. 11-12 for the MEKF."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .run import euler_errors_deg, tilt_error_deg

AXES = ("roll $\\phi$", "pitch $\\theta$", "yaw $\\psi$")


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _euler_plot(plt, t, series, title, ylabel, path):
    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for i, ax in enumerate(axs):
        for label, y, style in series:
            ax.plot(t, y[:, i], style, lw=0.8, label=label)
        ax.set_ylabel(f"{AXES[i]} {ylabel}")
        ax.grid(True, alpha=0.3)
    axs[0].set_title(title)
    axs[0].legend(loc="upper right", fontsize=8)
    axs[-1].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_figures(log: dict, res: dict, out: Path, thrust: tuple | None = None) -> list[str]:
    """Write fig01..fig10 (+ fig11, fig12) PNGs into ``out``; returns the file names."""
    plt = _plt()
    from autopilot.estimation.rotations import dcm_to_euler, quat_to_dcm
    t = np.asarray(log["t_s"])
    truth = "euler_true" in log                  # optional in a log (interfaces.md section 8)
    eu_t = np.degrees(np.asarray(log["euler_true"])) if truth else None
    files = []

    def euler_of(name):
        return np.degrees(dcm_to_euler(quat_to_dcm(res[name]["quat"])))

    # Fig. 1: true orientation and angular velocities (only with truth; the rates panel only with rates_true)
    if truth:
        rates = "rates_true" in log
        fig, axs = plt.subplots(2 if rates else 1, 1, figsize=(8, 6 if rates else 3.5), sharex=True,
                                squeeze=False)
        axs = axs[:, 0]
        for i, lab in enumerate(AXES):
            axs[0].plot(t, eu_t[:, i], lw=0.9, label=lab)
        axs[0].set_ylabel("Euler angles (deg)")
        axs[0].set_title("Fig. 1. True orientation" + (" and angular velocities" if rates else ""))
        axs[0].legend(fontsize=8)
        if rates:
            for i, lab in enumerate(("p", "q", "r")):
                axs[1].plot(t, np.degrees(log["rates_true"][:, i]), lw=0.9, label=lab)
            axs[1].set_ylabel("body rates (deg/s)")
            axs[1].legend(fontsize=8)
        axs[-1].set_xlabel("time (s)")
        for a in axs:
            a.grid(True, alpha=0.3)
        fig.tight_layout()
        files.append("fig01_truth.png")
        fig.savefig(out / files[-1], dpi=110)
        plt.close(fig)

    # Fig. 2: measurements including noise
    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    g = -np.asarray(log["accel_b_m_s2"]) / 9.80665
    for i, lab in enumerate("xyz"):
        axs[0].plot(t, g[:, i], lw=0.5, label=f"$g_{{{lab}B}}$")
        axs[1].plot(t, log["mag_b"][:, i], lw=0.5, label=f"$m_{{{lab}B}}$")
        axs[2].plot(t, np.degrees(log["gyro_b_rad_s"][:, i]), lw=0.5, label="pqr"[i])
    axs[0].set_ylabel("gravity -f (g)")
    axs[1].set_ylabel("magnetic (G)")
    axs[2].set_ylabel("gyro (deg/s)")
    axs[0].set_title("Fig. 2. Measurements including noise")
    for a in axs:
        a.legend(fontsize=7, loc="upper right")
        a.grid(True, alpha=0.3)
    axs[-1].set_xlabel("time (s)")
    fig.tight_layout()
    files.append("fig02_measurements.png")
    fig.savefig(out / files[-1], dpi=110)
    plt.close(fig)

    specs = [
        (3, "triad", "TRIAD Euler angle estimates", "fig03_triad_estimates.png", False),
        (4, "quest", "QUEST Euler angle estimates", "fig04_quest_estimates.png", False),
        (5, "triad", "TRIAD Euler angle errors", "fig05_triad_errors.png", True),
        (6, "quest", "QUEST Euler angle errors", "fig06_quest_errors.png", True),
        (7, "quest_pseudo", "QUEST with pseudo-vector estimates", "fig07_quest_pseudo_estimates.png", False),
        (8, "gyro_tilt_compass", "Gyro-compensated Euler angles", "fig08_gyro_tilt_compass_estimates.png", False),
        (9, "quest_pseudo", "QUEST with pseudo-vector errors", "fig09_quest_pseudo_errors.png", True),
        (10, "gyro_tilt_compass", "Gyro-compensated Euler angle errors", "fig10_gyro_tilt_compass_errors.png", True),
        (11, "mekf", "MEKF (beyond the report) Euler angle errors", "fig11_mekf_errors.png", True),
    ]
    for num, name, title, fname, is_err in specs:
        if name not in res or (is_err and not truth):
            continue
        if not truth:
            _euler_plot(plt, t, [(name, euler_of(name), "r-")], f"Fig. {num}. {title}", "(deg)", out / fname)
        elif is_err:
            e = euler_errors_deg(res[name]["quat"], log["euler_true"])
            _euler_plot(plt, t, [(name, e, "-")], f"Fig. {num}. {title}", "error (deg)", out / fname)
        else:
            _euler_plot(plt, t, [("true", eu_t, "k-"), (name, euler_of(name), "r-")],
                        f"Fig. {num}. {title}", "(deg)", out / fname)
        files.append(fname)

    if thrust is not None:                 # Fig. 12: the thrust-only variant, tilt errors
        tlog, tres = thrust
        fig, ax = plt.subplots(figsize=(8, 4))
        for name in ("gyro_tilt_compass", "quest_pseudo", "mekf"):
            if name in tres:
                ax.plot(tlog["t_s"], tilt_error_deg(tres[name]["quat"], tlog["quat_true"]), lw=0.8, label=name)
        ax.set_title("Fig. 12. Thrust-only accelerometer (GPS velocity given): tilt error")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("tilt error (deg)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        files.append("fig12_thrust_tilt_errors.png")
        fig.savefig(out / files[-1], dpi=110)
        plt.close(fig)
    return files
