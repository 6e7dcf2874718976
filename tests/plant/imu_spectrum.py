"""The HIL accelerometer's spectrum in hover against sampling theory (shared by the test and the picture).

``hover_spectrum`` flies the pure model (report sensors, trimmed hover, rotor at
speed, or on the ground with the rotor stopped), returns the one-sided amplitude
spectrum of the accelerometer error (measured - truth) per axis, and the
predicted lines: each rotor harmonic's frequency from the mean rotor speed of the
run, folded at the HIL rate, with its amplitude after the anti-alias filter and
the block average (plant.imu.line_gain).
"""
from __future__ import annotations

import numpy as np
from scipy import signal

from link.hil import INITIAL_COMMAND
from plant.imu import alias_hz, line_gain
from plant.model import Helicopter

RATE_HZ = 120.0
# (name, harmonic of the main rotor or "tail", axis, amplitude attribute, share on that axis)
LINES = (("1/rev", 1.0, 0, "vib_1rev_m_s2", 1.0), ("2/rev", 2.0, 2, "vib_2rev_m_s2", 1.0),
         ("tail", None, 1, "vib_tail_m_s2", 1.0))


def hover_spectrum(rotor: bool = True, seconds: float = 40.0, seed: int = 3, sensors: str = "report"):
    h = Helicopter(sensors=sensors, seed=seed, rate_hz=RATE_HZ)
    if rotor:
        h.reset_hover(30.0)
        cmd = h.hover_trim()
    else:
        cmd = INITIAL_COMMAND
    err, rpm = [], []
    for _ in range(int(seconds * RATE_HZ)):
        s, _, t = h.step(cmd)
        err.append(np.subtract(s.accel_b_m_s2, t.accel_b_m_s2))
        rpm.append(h.rotor_rpm)
    e = np.array(err)
    f, pxx = signal.welch(e - e.mean(axis=0), fs=RATE_HZ, nperseg=1024, axis=0, scaling="spectrum")
    amp = np.sqrt(2.0 * pxx)                           # amplitude of a sinusoid in its bin (flat-top ~)
    f_rot = float(np.mean(rpm)) / 60.0
    lines = []
    prof = h.profile
    for name, k, axis, attr, share in LINES:
        f_line = f_rot * (k if k is not None else h.P.TR_GEAR)
        a0 = getattr(prof, attr) * share * (float(np.mean(rpm)) / (h.P.MR_OMEGA_NOM * 30 / np.pi)) ** 2
        lines.append({"name": name, "axis": axis, "f_hz": f_line, "alias_hz": alias_hz(f_line, RATE_HZ),
                      "amp_m_s2": a0 * line_gain(prof, f_line, RATE_HZ)})
    return f, amp, pxx, lines, e


def band_amplitude(f, pxx, axis, f0, half_width=1.5):
    """Amplitude of a line from the power in +-half_width around f0 (robust to the head-speed jitter)."""
    sel = np.abs(f - f0) <= half_width
    return float(np.sqrt(2.0 * pxx[sel, axis].sum()))


def save_picture(path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    f, amp, pxx, lines, _ = hover_spectrum(True)
    f0, amp0, _, _, _ = hover_spectrum(False)
    fig, axs = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for k, ax in enumerate(axs):
        ax.semilogy(f, amp[:, k], label="hover, rotor at speed")
        ax.semilogy(f0, amp0[:, k], label="rotor stopped (floor)", color="0.5")
        for ln in lines:
            if ln["axis"] == k:
                ax.axvline(ln["alias_hz"], color="r", ls="--", lw=0.8)
                ax.text(ln["alias_hz"], ax.get_ylim()[1] * 0.3,
                        f" {ln['name']} {ln['f_hz']:.1f} Hz -> {ln['alias_hz']:.1f} Hz", color="r", fontsize=8)
        ax.set_ylabel(f"accel {'xyz'[k]} m/s^2")
        ax.grid(True, which="both", alpha=0.3)
    axs[0].legend(loc="lower left", fontsize=8)
    axs[-1].set_xlabel("frequency of the 120 Hz HIL samples, Hz (dashed: predicted alias of each rotor line)")
    fig.suptitle("report profile: HIL accelerometer error spectrum (plant.imu, 1080 Hz inside, RC 50 Hz)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


if __name__ == "__main__":
    import sys
    save_picture(sys.argv[1] if len(sys.argv) > 1 else "docs/img/imu_spectrum.png")
