"""``minirotor study estimators``: the report's estimator study (Figs. 1-10), or every estimator over a log."""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

STATS = ("roll_rms_deg", "pitch_rms_deg", "yaw_rms_deg", "roll_max_deg", "pitch_max_deg", "yaw_max_deg",
         "tilt_rms_deg", "tilt_max_deg")


def _parser(prog: str) -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=prog, description=__doc__)
    sub = ap.add_subparsers(dest="study", required=True)
    e = sub.add_parser("estimators", help="run the seven attitude estimators (report Sec. III-IV)",
                       description="Without --input: generate the report's simulation study (seeded), "
                                   "run every estimator, write Figs. 1-12, results.md, results.json and "
                                   "estimates.npz. With --input LOG.npz (interfaces.md section 8): run every "
                                   "estimator over the log.")
    e.add_argument("--input", type=Path, help="sensor log .npz (interfaces.md section 8)")
    e.add_argument("--out", type=Path, default=Path("out/study"), help="output directory (default out/study)")
    e.add_argument("--seed", type=int, default=1, help="noise seed (default 1)")
    e.add_argument("--duration", type=float, default=60.0, help="study length, s (default 60)")
    e.add_argument("--rate", type=float, default=100.0,
                   help="sample rate, Hz (default 100: the rate the report's per-step gains are read at)")
    e.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    e.add_argument("--no-progress", action="store_true", help="no progress bar")
    return ap


def _progress(total: int, disable: bool):
    from tqdm import tqdm
    return tqdm(total=total, unit="upd", desc="estimators", disable=disable, file=sys.stderr)


def _table(res: dict, title: str) -> str:
    lines = [f"### {title}", "",
             "| estimator | roll RMS | pitch RMS | yaw RMS | roll max | pitch max | yaw max | tilt RMS | us/update |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for name, r in res.items():
        if "roll_rms_deg" in r:
            lines.append(f"| {name} | {r['roll_rms_deg']:.2f} | {r['pitch_rms_deg']:.2f} | {r['yaw_rms_deg']:.2f} | "
                         f"{r['roll_max_deg']:.1f} | {r['pitch_max_deg']:.1f} | {r['yaw_max_deg']:.1f} | "
                         f"{r['tilt_rms_deg']:.2f} | {r['us_per_update']:.1f} |")
        else:
            lines.append(f"| {name} | - | - | - | - | - | - | - | {r['us_per_update']:.1f} |")
    return "\n".join(lines) + "\n"


def _json(res: dict) -> dict:
    out = {}
    for name, r in res.items():
        d = {k: r[k] for k in STATS if k in r}
        d["us_per_update"] = r["us_per_update"]
        d["valid_fraction"] = float(np.mean(r["valid"]))
        out[name] = d
    return out


def load_log(path: Path) -> dict:
    """A sensor log of interfaces.md section 8: the required arrays checked, the optional ones where given.

    Required: ``t_s`` (N,) increasing, ``gyro_b_rad_s`` / ``accel_b_m_s2`` / ``mag_b`` (N,3), ``mag_i`` (3,),
    all finite.  Optional: ``quat_true`` (N,4) for error statistics and the error figures, ``gps_t_s`` (M,)
    with ``gps_vel_n_m_s`` (M,3) for the aided estimators, ``rates_true`` (N,3) for Fig. 1.
    """
    try:
        with np.load(path, allow_pickle=False) as z:
            log = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise SystemExit(f"{path}: not a readable .npz ({exc})")
    need = ("t_s", "gyro_b_rad_s", "accel_b_m_s2", "mag_b", "mag_i")
    missing = [k for k in need if k not in log]
    if missing:
        raise SystemExit(f"{path}: missing arrays {missing} (interfaces.md section 8)")
    n = len(log["t_s"]) if log["t_s"].ndim == 1 else -1
    shapes = {"t_s": (n,), "gyro_b_rad_s": (n, 3), "accel_b_m_s2": (n, 3), "mag_b": (n, 3), "mag_i": (3,),
              "quat_true": (n, 4), "rates_true": (n, 3)}
    if "gps_t_s" in log or "gps_vel_n_m_s" in log:
        if not ("gps_t_s" in log and "gps_vel_n_m_s" in log):
            raise SystemExit(f"{path}: gps_t_s and gps_vel_n_m_s go together (interfaces.md section 8)")
        m = len(log["gps_t_s"]) if log["gps_t_s"].ndim == 1 else -1
        shapes.update(gps_t_s=(m,), gps_vel_n_m_s=(m, 3))
    for k, shape in shapes.items():
        if k not in log:
            continue
        a = log[k]
        if a.shape != shape or min(shape) < 0:
            raise SystemExit(f"{path}: {k} has shape {a.shape}, expected {shape}")
        if not np.issubdtype(a.dtype, np.number) or not np.all(np.isfinite(a)):
            raise SystemExit(f"{path}: {k} must hold finite numbers")
        log[k] = a.astype(float)
    if n < 2 or not np.all(np.diff(log["t_s"]) > 0):
        raise SystemExit(f"{path}: t_s must hold at least 2 strictly increasing times")
    if not np.linalg.norm(log["mag_i"]) > 0:
        raise SystemExit(f"{path}: mag_i must not be zero")
    if "quat_true" in log:
        from autopilot.estimation.rotations import quat_to_euler
        log["euler_true"] = quat_to_euler(log["quat_true"])
    return log


def main(argv=None, prog: str = "minirotor study") -> int:
    args = _parser(prog).parse_args(argv)
    from .run import run_all
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    if args.input is not None:
        log = load_log(args.input)
        t = log["t_s"]
        rate = float(1.0 / np.median(np.diff(t))) if len(t) > 1 else args.rate
        with _progress(7 * len(t), args.no_progress) as bar:
            res = run_all(log, rate_hz=rate, progress=bar)
        np.savez_compressed(out / "estimates.npz", t_s=t, **{f"quat_{k}": r["quat"] for k, r in res.items()},
                            **{f"valid_{k}": r["valid"] for k, r in res.items()})
        (out / "results.json").write_text(json.dumps({"input": str(args.input), "rate_hz": rate,
                                                      "estimators": _json(res)}, indent=2))
        print(_table(res, f"{args.input} ({len(t)} samples, {rate:.1f} Hz)"))
        if not args.no_figures:
            from .figures import write_figures
            write_figures(log, res, out)
        print(f"wrote {out / 'estimates.npz'} and {out / 'results.json'}")
        return 0

    if not (args.duration > 0 and args.rate > 0 and math.isfinite(args.duration) and math.isfinite(args.rate)):
        raise SystemExit("--duration and --rate must be positive")
    from .data import generate
    log = generate(seed=args.seed, duration_s=args.duration, rate_hz=args.rate, variant="report")
    tlog = generate(seed=args.seed + 1000, duration_s=args.duration, rate_hz=args.rate, variant="thrust")
    n = len(log["t_s"])
    with _progress(7 * n * 2, args.no_progress) as bar:
        res = run_all(log, rate_hz=args.rate, progress=bar)
        tres = run_all(tlog, rate_hz=args.rate, progress=bar)
    np.savez_compressed(out / "estimates.npz", t_s=log["t_s"], quat_true=log["quat_true"],
                        **{f"quat_{k}": r["quat"] for k, r in res.items()},
                        **{f"thrust_quat_{k}": r["quat"] for k, r in tres.items()},
                        thrust_quat_true=tlog["quat_true"])
    files = [] if args.no_figures else __import__("autopilot.study.figures", fromlist=["x"]).write_figures(
        log, res, out, thrust=(tlog, tres))
    meta = {"seed": args.seed, "duration_s": args.duration, "rate_hz": args.rate,
            "statistics_from_s": 5.0,
            "sensors": {"accel_noise_g": 0.30, "mag_noise_frac": 0.02, "gyro_noise_deg_s": 0.25,
                        "gyro_bias_deg_s": 0.25},
            "prefilters_s": {"accel": 0.125, "mag": 0.125, "gyro": 0.075},
            "quest_pseudo_weights": [0.01, 0.07, 1.97], "alpha": 0.02}
    (out / "results.json").write_text(json.dumps({"study": meta, "estimators": _json(res),
                                                  "thrust_only": _json(tres)}, indent=2))
    md = ["# Estimator study (report Sec. III-IV)", "",
          f"seed {args.seed}, {args.duration:g} s at {args.rate:g} Hz; errors in degrees from t = 5 s; "
          "us/update measured in this run (this machine, one Python process).", "",
          _table(res, "Report study (accelerometer sees gravity + 0.30 g noise)"),
          _table(tres, "Thrust-only variant (accelerometer sees rotor thrust only; GPS velocity 5 Hz given)"),
          "Figures: " + ", ".join(files), ""]
    (out / "results.md").write_text("\n".join(md))
    print("\n".join(md))
    print(f"wrote {out}/results.md, results.json, estimates.npz and {len(files)} figures")
    return 0


if __name__ == "__main__":
    sys.exit(main())
