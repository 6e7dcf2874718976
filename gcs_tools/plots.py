"""The report's flight-test figures (Figs. 21-24) and an estimate-vs-truth figure, from a tlog.

Figures are in feet, since they reproduce the report's (interfaces.md 5):

* ``fig21_altitude.png``: altitude above home against the desired 30 ft;
* ``fig22_speed.png``: horizontal and vertical speed;
* ``fig23_orientation.png``: roll, pitch, yaw against their desired values;
* ``fig24_trajectory.png``: the ground track about the target with the 20 ft circle;
* ``fig_attitude_truth.png``: the estimated attitude (ATTITUDE) against the
  plant's truth (SIM_STATE, forwarded by the autopilot), and the error.

Time is the vehicle's simulated time (``time_boot_ms``).  SIM_STATE carries no
time, so each one takes the latest simulated time seen before it (the
autopilot sends a SYSTEM_TIME of the truth's own sample just before it); the
attitude error is taken at the sparser stream's times (:func:`attitude_error`).  Desired
values come from the autopilot's NAMED_VALUE_FLOAT control variables:
``alt_ref`` (m), ``phi_true`` / ``theta_true`` (the report's desired roll and
pitch, rad), ``psi_ref`` (rad); ATTITUDE_TARGET is used when those are absent.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pymap3d

from link.units import FT_M, quat_from_mavlink, wrap_pi

from . import tlog
from .errors import FormatError
from .mission import Home

ALT_DESIRED_FT = 30.0
CIRCLE_FT = 20.0                 # the report's circle: 20 ft DIAMETER (Sec. VI.F, Fig. 24)
DESIRED_NAMES = {"alt": ("alt_ref",), "roll": ("phi_true", "phi_des", "roll_des"),
                 "pitch": ("theta_true", "theta_des", "pitch_des"), "yaw": ("psi_ref", "psi_des", "yaw_des")}


@dataclass
class Series:
    """Samples of one quantity: ``t_s`` (N,) simulated seconds, ``v`` (N, k) values."""

    t_s: np.ndarray
    v: np.ndarray

    def __len__(self) -> int:
        return len(self.t_s)


def _series(rows: list) -> Series:
    if not rows:
        return Series(np.zeros(0), np.zeros((0, 1)))
    a = np.asarray(rows, dtype=float)
    return Series(a[:, 0], a[:, 1:])


@dataclass
class FlightLog:
    """What the plots and the summary need from one tlog (SI units, radians)."""

    attitude: Series                 # roll, pitch, yaw (estimated)
    position: Series                 # lat deg, lon deg, alt AMSL m, alt above home m, vn, ve, vd m/s
    truth: Series                    # roll, pitch, yaw, lat, lon, alt AMSL, vn, ve, vd
    attitude_target: Series          # roll, pitch, yaw from ATTITUDE_TARGET
    named: dict[str, Series] = field(default_factory=dict)
    home: Home | None = None
    statustexts: list[tuple[float, str]] = field(default_factory=list)

    def desired(self, what: str) -> Series | None:
        for name in DESIRED_NAMES[what]:
            if name in self.named and len(self.named[name]):
                return self.named[name]
        return None


def read_tlog(path: str | Path, target_system: int | None = None) -> FlightLog:
    """Read the messages the figures need from a tlog written by ``record`` (or MAVProxy, QGC)."""
    p = Path(path)
    if not p.is_file():
        raise FormatError(f"no such tlog: {p}")
    types = ["ATTITUDE", "GLOBAL_POSITION_INT", "SIM_STATE", "HOME_POSITION", "NAMED_VALUE_FLOAT",
             "ATTITUDE_TARGET", "HEARTBEAT", "STATUSTEXT", "SYSTEM_TIME", "LOCAL_POSITION_NED"]
    try:
        mlog = tlog.messages(p, types)
    except OSError as e:
        raise FormatError(f"cannot open tlog {p}: {e}") from None
    att, pos, tru, tgt, txt = [], [], [], [], []
    named: dict[str, list] = {}
    home = None
    t_now = None
    sysid = target_system
    try:
        for m in mlog:
            src, comp = m.get_srcSystem(), m.get_srcComponent()
            if sysid is None:
                if m.get_type() == "HEARTBEAT" and comp == 1 and m.type != 6:   # 6 = MAV_TYPE_GCS
                    sysid = src
                else:
                    continue
            if src != sysid:
                continue
            tb = getattr(m, "time_boot_ms", None)
            if tb is not None:
                t_now = tb / 1000.0
            mt = m.get_type()
            if mt == "ATTITUDE":
                att.append((t_now, m.roll, m.pitch, m.yaw))
            elif mt == "GLOBAL_POSITION_INT":
                if m.lat == 0 and m.lon == 0:
                    continue                      # no position yet (before the first GPS fix)
                pos.append((t_now, m.lat / 1e7, m.lon / 1e7, m.alt / 1000.0, m.relative_alt / 1000.0,
                            m.vx / 100.0, m.vy / 100.0, m.vz / 100.0))
            elif mt == "SIM_STATE" and t_now is not None:
                lat, lon = (m.lat_int / 1e7, m.lon_int / 1e7) if (m.lat_int or m.lon_int) else (m.lat, m.lon)
                tru.append((t_now, m.roll, m.pitch, m.yaw, lat, lon, m.alt, m.vn, m.ve, m.vd))
            elif mt == "HOME_POSITION":
                home = Home(m.latitude / 1e7, m.longitude / 1e7, m.altitude / 1000.0)
            elif mt == "NAMED_VALUE_FLOAT":
                name = m.name.rstrip("\x00") if isinstance(m.name, str) else m.name.decode().rstrip("\x00")
                named.setdefault(name, []).append((t_now, m.value))
            elif mt == "ATTITUDE_TARGET":
                x, y, z, w = quat_from_mavlink(m.q)
                roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
                pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
                yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
                tgt.append((t_now, roll, pitch, yaw))
            elif mt == "STATUSTEXT":
                txt.append((t_now if t_now is not None else 0.0, m.text))
    finally:
        mlog.close()
    if sysid is None:
        raise FormatError(f"{p}: no vehicle HEARTBEAT in this tlog")
    log = FlightLog(_series(att), _series(pos), _series(tru), _series(tgt),
                    {k: _series(v) for k, v in named.items()}, home, txt)
    if log.home is None and len(log.position):
        lat, lon, alt, rel = log.position.v[0, :4]
        log.home = Home(float(lat), float(lon), float(alt - rel))
    return log


def _ned(lat, lon, alt, origin: Home) -> np.ndarray:
    n, e, d = pymap3d.geodetic2ned(np.asarray(lat), np.asarray(lon), np.asarray(alt),
                                   origin.lat_deg, origin.lon_deg, origin.alt_m)
    return np.column_stack([np.atleast_1d(n), np.atleast_1d(e), np.atleast_1d(d)])


def _in(t: np.ndarray, window) -> np.ndarray:
    if window is None:
        return np.ones(len(t), dtype=bool)
    return (t >= window[0]) & (t <= window[1])


def summarize(log: FlightLog, target: Home | None = None, window: tuple[float, float] | None = None,
              alt_desired_m: float = ALT_DESIRED_FT * FT_M) -> dict:
    """Hover statistics over ``window`` (simulated s; default the whole log).

    Returns the 95th-percentile horizontal distance from ``target`` (default
    home), the altitude band, and the RMS attitude error of the estimate
    against truth, in metres / feet / degrees.  Truth positions (SIM_STATE)
    are used when the log has them, otherwise the estimate.
    """
    out: dict = {"window_s": list(window) if window else None}
    home = log.home
    target = target or home
    if home is None:
        raise FormatError("the tlog has neither HOME_POSITION nor GLOBAL_POSITION_INT")
    src = "truth" if len(log.truth) else "estimate"
    if src == "truth":
        t, lat, lon, alt = log.truth.t_s, log.truth.v[:, 3], log.truth.v[:, 4], log.truth.v[:, 5]
    else:
        t, lat, lon, alt = log.position.t_s, log.position.v[:, 0], log.position.v[:, 1], log.position.v[:, 2]
    sel = _in(t, window)
    out["position_source"] = src
    if sel.any():
        ned = _ned(lat[sel], lon[sel], alt[sel], target)
        horiz = np.hypot(ned[:, 0], ned[:, 1])
        alt_rel = alt[sel] - home.alt_m
        out.update({
            "horizontal_error_p95_m": float(np.percentile(horiz, 95)),
            "horizontal_error_p95_ft": float(np.percentile(horiz, 95) / FT_M),
            "horizontal_error_max_ft": float(horiz.max() / FT_M),
            "altitude_min_ft": float(alt_rel.min() / FT_M), "altitude_max_ft": float(alt_rel.max() / FT_M),
            "altitude_mean_ft": float(alt_rel.mean() / FT_M),
            "altitude_error_max_ft": float(np.abs(alt_rel - alt_desired_m).max() / FT_M),
            "samples": int(sel.sum()),
        })
    t_err, err = attitude_error(log)
    sel = _in(t_err, window)
    if sel.any():
        rms = np.degrees(np.sqrt(np.mean(err[sel] ** 2, axis=0)))
        out["attitude_rms_error_deg"] = {name: float(rms[k]) for k, name in enumerate(("roll", "pitch", "yaw"))}
        out["attitude_rms_error_max_deg"] = float(rms.max())      # the worst axis (issue 10's figure)
    return out


def attitude_error(log: FlightLog) -> tuple[np.ndarray, np.ndarray]:
    """(times s, (N, 3) estimated - true roll, pitch, yaw in rad, wrapped) where both series overlap.

    Compared at the times of the sparser series, the denser one interpolated to them: interpolating
    a sparse series adds its own error (truth at 4 Hz interpolated onto a 12 Hz estimate reads about
    2 deg of hover motion as estimator error).  The report flight streams the truth at the plant's
    30 Hz and the estimate at 60 Hz, so nearly every truth sample meets the estimate of its own sample.
    """
    if not (len(log.attitude) and len(log.truth)):
        return np.zeros(0), np.zeros((0, 3))
    est, tru = log.attitude, log.truth
    if len(tru.t_s) <= len(est.t_s):
        t, sparse, dense, sign = tru.t_s, tru.v[:, :3], est, -1.0
    else:
        t, sparse, dense, sign = est.t_s, est.v[:, :3], tru, 1.0
    sel = (t >= dense.t_s[0]) & (t <= dense.t_s[-1])
    t = t[sel]
    other = np.column_stack([np.interp(t, dense.t_s, np.unwrap(dense.v[:, k])) for k in range(3)])
    return t, wrap_pi(sign * (sparse[sel] - other))


# ---------------------------------------------------------------------------------------
# figures
# ---------------------------------------------------------------------------------------
def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_flight(log: FlightLog, out_dir: str | Path, target: Home | None = None,
                alt_desired_ft: float = ALT_DESIRED_FT, circle_ft: float = CIRCLE_FT,
                window: tuple[float, float] | None = None) -> list[Path]:
    """Write the five PNGs into ``out_dir``; return their paths."""
    plt = _plt()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    home = log.home
    if home is None:
        raise FormatError("the tlog has neither HOME_POSITION nor GLOBAL_POSITION_INT: nothing to plot against")
    target = target or home
    paths = []

    def shade(ax):
        if window:
            ax.axvspan(window[0], window[1], color="0.9", zorder=0, label="hover window")

    # Fig. 21: altitude
    fig, ax = plt.subplots(figsize=(7, 4))
    shade(ax)
    if len(log.position):
        ax.plot(log.position.t_s, log.position.v[:, 3] / FT_M, label="estimated")
    if len(log.truth):
        ax.plot(log.truth.t_s, (log.truth.v[:, 5] - home.alt_m) / FT_M, label="true", lw=0.8)
    ax.axhline(alt_desired_ft, color="k", ls="--", label=f"desired {alt_desired_ft:g} ft")
    des = log.desired("alt")
    if des is not None:
        ax.plot(des.t_s, des.v[:, 0] / FT_M, color="0.4", ls=":", label="altitude reference")
    ax.set(xlabel="time (s)", ylabel="altitude above home (ft)", title="Fig. 21: altitude")
    ax.grid(True)
    ax.legend(loc="best")
    paths.append(_save(fig, out / "fig21_altitude.png"))

    # Fig. 22: speed
    fig, ax = plt.subplots(figsize=(7, 4))
    shade(ax)
    if len(log.position):
        v = log.position.v
        ax.plot(log.position.t_s, np.hypot(v[:, 4], v[:, 5]) / FT_M, label="horizontal (estimated)")
        ax.plot(log.position.t_s, -v[:, 6] / FT_M, label="climb rate (estimated)", lw=0.8)
    if len(log.truth):
        v = log.truth.v
        ax.plot(log.truth.t_s, np.hypot(v[:, 6], v[:, 7]) / FT_M, label="horizontal (true)", lw=0.8)
    ax.set(xlabel="time (s)", ylabel="speed (ft/s)", title="Fig. 22: speed")
    ax.grid(True)
    ax.legend(loc="best")
    paths.append(_save(fig, out / "fig22_speed.png"))

    # Fig. 23: orientation against desired
    fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    for k, (what, label) in enumerate((("roll", "roll"), ("pitch", "pitch"), ("yaw", "yaw"))):
        ax = axes[k]
        shade(ax)
        if len(log.attitude):
            ax.plot(log.attitude.t_s, _angle_deg(log.attitude.v[:, k], k == 2), label="estimated")
        des = log.desired(what)
        if des is not None:
            ax.plot(des.t_s, _angle_deg(des.v[:, 0], k == 2), "--", label="desired")
        elif len(log.attitude_target):
            ax.plot(log.attitude_target.t_s, _angle_deg(log.attitude_target.v[:, k], k == 2), "--", label="desired")
        ax.set_ylabel(f"{label} (deg)")
        ax.grid(True)
        ax.legend(loc="best", fontsize="small")
    axes[0].set_title("Fig. 23: orientation")
    axes[-1].set_xlabel("time (s)")
    paths.append(_save(fig, out / "fig23_orientation.png"))

    # Fig. 24: trajectory about the target with the 20 ft circle
    fig, ax = plt.subplots(figsize=(6, 6))
    if len(log.position):
        ned = _ned(log.position.v[:, 0], log.position.v[:, 1], log.position.v[:, 2], target) / FT_M
        ax.plot(ned[:, 1], ned[:, 0], label="estimated")
        ax.plot(ned[0, 1], ned[0, 0], "go", label="start")
    if len(log.truth):
        ned = _ned(log.truth.v[:, 3], log.truth.v[:, 4], log.truth.v[:, 5], target) / FT_M
        ax.plot(ned[:, 1], ned[:, 0], lw=0.8, label="true")
    a = np.linspace(0, 2 * np.pi, 200)
    r = circle_ft / 2.0
    ax.plot(r * np.sin(a), r * np.cos(a), "k--", label=f"{circle_ft:g} ft diameter circle")
    ax.plot(0, 0, "k+", ms=12, label="target")
    ax.set(xlabel="east of target (ft)", ylabel="north of target (ft)", title="Fig. 24: trajectory")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True)
    ax.legend(loc="best", fontsize="small")
    paths.append(_save(fig, out / "fig24_trajectory.png"))

    # Estimated vs true attitude
    fig, axes = plt.subplots(4, 1, figsize=(7, 9), sharex=True)
    for k, name in enumerate(("roll", "pitch", "yaw")):
        ax = axes[k]
        if len(log.attitude):
            ax.plot(log.attitude.t_s, _angle_deg(log.attitude.v[:, k], k == 2), label="estimated (ATTITUDE)")
        if len(log.truth):
            ax.plot(log.truth.t_s, _angle_deg(log.truth.v[:, k], k == 2), lw=0.8, label="true (SIM_STATE)")
        ax.set_ylabel(f"{name} (deg)")
        ax.grid(True)
        ax.legend(loc="best", fontsize="small")
    ax = axes[3]
    t_err, err = attitude_error(log)
    if len(t_err):
        for k, name in enumerate(("roll", "pitch", "yaw")):
            ax.plot(t_err, np.degrees(err[:, k]), lw=0.8, label=name)
        ax.legend(loc="best", fontsize="small")
    ax.set(xlabel="time (s)", ylabel="error (deg)")
    ax.grid(True)
    axes[0].set_title("Estimated vs true attitude")
    paths.append(_save(fig, out / "fig_attitude_truth.png"))
    return paths


def _angle_deg(rad: np.ndarray, unwrap: bool) -> np.ndarray:
    """Degrees; a heading is unwrapped so that crossing +-180 deg draws no vertical jumps."""
    return np.degrees(np.unwrap(rad) if unwrap and len(rad) else rad)


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    return path


def write_summary(summary: dict, out_dir: str | Path) -> tuple[Path, Path]:
    """``summary.json`` and a human-readable ``summary.txt``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    pj = out / "summary.json"
    pj.write_text(json.dumps(summary, indent=2) + "\n")
    lines = []
    if "horizontal_error_p95_ft" in summary:
        lines.append(f"95 % horizontal error: {summary['horizontal_error_p95_ft']:.1f} ft "
                     f"({summary['horizontal_error_p95_m']:.2f} m), max {summary['horizontal_error_max_ft']:.1f} ft "
                     f"[{summary.get('position_source')}]")
        lines.append(f"altitude band: {summary['altitude_min_ft']:.1f} .. {summary['altitude_max_ft']:.1f} ft "
                     f"(mean {summary['altitude_mean_ft']:.1f} ft, worst error {summary['altitude_error_max_ft']:.1f} ft)")
    rms = summary.get("attitude_rms_error_deg")
    if rms:
        lines.append("attitude RMS error vs truth: " + ", ".join(f"{k} {v:.2f} deg" for k, v in rms.items()))
    for k in ("window_s", "wall_s", "speedup", "result"):
        if summary.get(k) is not None:
            lines.append(f"{k}: {summary[k]}")
    pt = out / "summary.txt"
    pt.write_text("\n".join(lines) + "\n")
    return pj, pt
