"""``DIR/summary.md`` and ``DIR/figures/``: what a person looks at after a campaign.

Figures: each metric's distribution (``dist_METRIC.png``), each metric against
each varied value (``METRIC_vs_KEY.png``; a categorical value as a strip per
category), the metric's worst runs marked (red) and named in both.  The
summary lists the counts by status, every metric's spread, the figures, and
the worst runs of each metric with the command that replays them.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from . import table

# which end is worse, for report-flight's metrics (scripts: the larger value)
LOWER_IS_WORSE = {"alt_min_m", "landed"}
WORST_N = 5


def _float(x: str) -> float | None:
    if x in ("true", "false"):
        return 1.0 if x == "true" else 0.0
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _numeric(rows, key):
    return [(_float(r[key]), r) for r in rows if _float(r.get(key, "")) is not None]


def write_summary(out: Path) -> list[Path]:
    out = Path(out)
    meta = json.loads((out / "campaign.json").read_text())
    rows = sorted(table.read(out / "runs.csv"), key=lambda r: int(r["run_id"]))
    header = list(rows[0]) if rows else []
    vary = [k for k in meta.get("vary", []) if k in header]
    fixed_cols = {"run_id", "seed", *vary, "status", "error", "sim_s", "wall_s", "cpu_s", "truth_sha256", "pid"}
    metrics = [k for k in header if k not in fixed_cols]
    figs = _figures(out, rows, metrics, vary)
    lines = [f"# Campaign: {meta.get('mission') or 'script ' + Path(meta['script']).name}", ""]
    status = {s: sum(r["status"] == s for r in rows) for s in ("ok", "failed", "error")}
    walls = [v for v, _ in _numeric(rows, "wall_s")]
    sims = [v for v, _ in _numeric(rows, "sim_s")]
    cpus = [v for v, _ in _numeric(rows, "cpu_s")]
    lines += [f"{len(rows)} of {meta.get('runs')} runs recorded ({meta.get('mode')} mode): "
              + ", ".join(f"{n} {s}" for s, n in status.items()), ""]
    if walls and sims:
        lines += [f"Simulated {sum(sims):.0f} s in {sum(walls):.0f} s of run wall time "
                  f"(x{sum(sims) / max(sum(walls), 1e-9):.1f} real time per worker)"
                  + (f" and {sum(cpus):.0f} s of CPU (x{sum(sims) / max(sum(cpus), 1e-9):.1f} per CPU second)"
                     if cpus else "") + ".", ""]
    lines += ["Varied: " + (", ".join(f"`{k}`" for k in vary) or "nothing"), ""]
    if metrics:
        lines += ["| metric | runs | min | 5 % | median | 95 % | max | mean |", "|---|---|---|---|---|---|---|---|"]
        import numpy as np
        for m in metrics:
            vals = np.array([v for v, _ in _numeric(rows, m)])
            if not len(vals):
                lines.append(f"| {m} | 0 | | | | | | |")
                continue
            q = np.percentile(vals, [0, 5, 50, 95, 100])
            lines.append(f"| {m} | {len(vals)} | " + " | ".join(f"{x:.4g}" for x in q) + f" | {vals.mean():.4g} |")
        lines.append("")
    lines += ["## Figures", ""] + [f"![{p.stem}](figures/{p.name})" for p in figs] + [""]
    lines += ["## Worst runs", ""]
    for m in metrics:
        worst = _worst(rows, m)
        if not worst:
            continue
        lines += [f"**{m}** ({'lowest' if m in LOWER_IS_WORSE else 'highest'} first; circled in its figures)", ""]
        lines += [f"- run {r['run_id']}: {m} = {_cell(r[m])} ({_values(r, vary)}): "
                  f"`minirotor campaign replay {out} {r['run_id']}`" for r in worst]
        lines.append("")
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:
        lines += ["## Runs that did not finish", ""]
        lines += [f"- run {r['run_id']} {r['status']}: {r['error']} (`runs/{int(r['run_id']):04d}/traceback.txt`)"
                  for r in bad[:50]]
        lines.append("")
    path = out / "summary.md"
    path.write_text("\n".join(lines))
    return [path, *figs]


def _worst(rows, m: str) -> list[dict]:
    """The WORST_N finished runs of metric ``m``, worst first; none if every run has the same value, and of a
    true/false metric only the runs with the worse value."""
    vals = _numeric([r for r in rows if r["status"] != "error"], m)
    vals.sort(key=lambda vr: vr[0], reverse=m not in LOWER_IS_WORSE)
    if not vals or vals[0][0] == vals[-1][0]:
        return []
    if {v for v, _ in vals} <= {0.0, 1.0}:
        vals = [(v, r) for v, r in vals if v == vals[0][0]]
    return [r for _, r in vals[:WORST_N]]


def _cell(x: str) -> str:
    """A runs.csv cell for people: numbers to 4 significant digits."""
    v = _float(x) if x not in ("true", "false") else None
    return f"{v:.4g}" if v is not None else x


def _values(r: dict, vary) -> str:
    return ", ".join(f"{k}={_cell(r[k])}" for k in vary) or f"seed {r['seed']}"


def _figures(out: Path, rows, metrics, vary) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    d = out / "figures"
    d.mkdir(exist_ok=True)
    paths = []
    for m in metrics:
        vals = [v for v, _ in _numeric(rows, m)]
        if not vals:
            continue
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.hist(vals, bins=min(40, max(5, len(vals) // 4)), color="tab:blue", edgecolor="white")
        ax.set_xlabel(m)
        ax.set_ylabel("runs")
        worst = _worst(rows, m)
        for r in worst:
            ax.axvline(_float(r[m]), color="tab:red", lw=0.8, alpha=0.6)
        ax.set_title(f"{m}: distribution over {len(vals)} runs (red: the worst)")
        paths.append(_save(fig, d / f"dist_{m}.png", plt))
        for k in vary:
            pts = [(r[k], v, r) for v, r in _numeric(rows, m)]
            fig, ax = plt.subplots(figsize=(6, 4))
            xs = [_float(x) for x, _, _ in pts]
            if all(x is not None for x in xs):
                where = {id(r): x for x, (_, _, r) in zip(xs, pts)}
                ax.scatter(xs, [v for _, v, _ in pts], s=12)
            else:                                  # categorical: one strip per value
                cats = sorted({x for x, _, _ in pts})
                # spread across its strip (by run id, so the same table draws the same figure)
                where = {id(r): cats.index(x) + 0.3 * ((int(r["run_id"]) * 0.618034) % 1.0 - 0.5) for x, _, r in pts}
                for c in cats:
                    sel = [(where[id(r)], v) for x, v, r in pts if x == c]
                    ax.scatter([a for a, _ in sel], [b for _, b in sel], s=12)
                ax.set_xticks(range(len(cats)), cats)
            for r in worst:                        # the worst runs, circled and named as in summary.md
                x, y = where[id(r)], _float(r[m])
                ax.scatter([x], [y], s=80, facecolors="none", edgecolors="tab:red")
                ax.annotate(f"run {r['run_id']}", (x, y), textcoords="offset points", xytext=(5, 4), fontsize=7,
                            color="tab:red")
            ax.set_xlabel(k)
            ax.set_ylabel(m)
            ax.set_title(f"{m} against {k}")
            paths.append(_save(fig, d / f"{m}_vs_{k.replace('.', '_')}.png", plt))
    return paths


def _save(fig, path: Path, plt) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
