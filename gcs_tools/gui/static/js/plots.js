// Live plots (uPlot): roll, pitch, yaw as estimate, setpoint and truth; the estimator error; the altitude
// against its target (Fig. 21). And the top-down trajectory about the target with the 20 ft circle (Fig. 24).
const WINDOW_S = 30;
const TRAJ_POINTS = 1500;
const COLORS = {est: "#1f77b4", sp: "#d62728", tru: "#2ca02c", r: "#1f77b4", p: "#ff7f0e", y: "#9467bd"};
// Lines 1 px wide: without a GPU Chromium rasterises every canvas stroke in the page's renderer, and a
// stroke wider than 1 px (anti-aliased polygons rather than Skia's hairlines) over a live, jagged trace
// cost ~17 ms of the ~38 ms of CPU per frame in flight (benchmarks/gui.py: render cost per plot frame).
const LINE_PX = 1;

// att row columns (gcs_tools/gui/frames.py ATT_COLS)
const C = {t: 0, roll: 1, pitch: 2, yaw: 3, roll_sp: 4, pitch_sp: 5, yaw_sp: 6, roll_true: 7, pitch_true: 8,
           yaw_true: 9, err_roll: 10, err_pitch: 11, err_yaw: 12, alt: 13, alt_sp: 14, alt_true: 15};

function series(label, color, dash) {
  return {label, stroke: color, width: LINE_PX, spanGaps: false, dash: dash || undefined, points: {show: false}};
}

class TimePlot {
  constructor(el, title, cols, labels, colors, width) {
    this.cols = cols;
    this.data = [[], ...cols.map(() => [])];
    const opts = {
      title, width, height: 118, legend: {show: false},
      scales: {x: {time: false}},
      axes: [{size: 24}, {size: 45}],
      series: [{label: "t"}, ...labels.map((l, i) => series(l, colors[i], i === 1 ? [6, 3] : null))],
      cursor: {show: false},
    };
    this.u = new uPlot(opts, this.data, el);
  }
  push(rows) {
    for (const r of rows) {
      const t = r[C.t];
      const xs = this.data[0];
      if (xs.length && t < xs[xs.length - 1] - 1) this.clear();      // the vehicle restarted
      xs.push(t);
      this.cols.forEach((c, i) => this.data[i + 1].push(r[c]));
    }
    const xs = this.data[0];
    if (!xs.length) return;
    const t0 = xs[xs.length - 1] - WINDOW_S;
    let k = 0;
    while (k < xs.length && xs[k] < t0) k++;
    if (k > 0) this.data.forEach(a => a.splice(0, k));
  }
  clear() { this.data.forEach(a => a.length = 0); }
  draw() { this.u.batch(() => this.u.setData(this.data)); }      // drawn now, not in a microtask
}

export class Plots {
  constructor(root) {
    const w = Math.max(300, root.querySelector("#plot-roll").clientWidth || 520);
    const mk = (id, title, cols, labels, colors) =>
      new TimePlot(root.querySelector(id), title, cols, labels, colors, w);
    const est = ["estimate", "setpoint", "truth"], ec = [COLORS.est, COLORS.sp, COLORS.tru];
    this.plots = [
      mk("#plot-roll", "roll", [C.roll, C.roll_sp, C.roll_true], est, ec),
      mk("#plot-pitch", "pitch", [C.pitch, C.pitch_sp, C.pitch_true], est, ec),
      mk("#plot-yaw", "yaw", [C.yaw, C.yaw_sp, C.yaw_true], est, ec),
      mk("#plot-err", "estimate - truth", [C.err_roll, C.err_pitch, C.err_yaw], ["roll", "pitch", "yaw"],
         [COLORS.r, COLORS.p, COLORS.y]),
      mk("#plot-alt", "altitude", [C.alt, C.alt_sp, C.alt_true], ["estimate", "target", "truth"], ec),
    ];
    this.traj = new Trajectory(root.querySelector("#traj"));
    this.dirty = false;
    this.frames = 0;
  }
  push(att, traj) {
    if (att.length) { this.plots.forEach(p => p.push(att)); this.dirty = true; }
    if (traj.length) { this.traj.push(traj); this.dirty = true; }
  }
  // called from requestAnimationFrame: redraw only when samples arrived
  draw(state) {
    if (!this.dirty) return false;
    this.plots.forEach(p => p.draw());
    this.traj.draw(state);
    this.dirty = false;
    this.frames++;
    return true;
  }
}

class Trajectory {
  constructor(canvas) { this.canvas = canvas; this.est = []; this.tru = []; }
  push(rows) {
    for (const r of rows) {
      if (r[1] !== null) this.est.push([r[1], r[2]]);
      if (r[3] !== null) this.tru.push([r[3], r[4]]);
    }
    if (this.est.length > TRAJ_POINTS) this.est.splice(0, this.est.length - TRAJ_POINTS);
    if (this.tru.length > TRAJ_POINTS) this.tru.splice(0, this.tru.length - TRAJ_POINTS);
  }
  draw(state) {
    const cv = this.canvas, ctx = cv.getContext("2d"), w = cv.width, h = cv.height;
    const tgt = state && state.target_ft ? state.target_ft : null;
    const last = this.est.length ? this.est[this.est.length - 1] : [0, 0];
    const c = tgt || last;
    let span = 30;                                       // ft from the centre to the edge, at least
    for (const p of this.est.slice(-300)) span = Math.max(span, Math.abs(p[0] - c[0]) * 1.1, Math.abs(p[1] - c[1]) * 1.1);
    const s = (w / 2 - 10) / span;
    const X = e => w / 2 + (e - c[1]) * s, Y = n => h / 2 - (n - c[0]) * s;
    ctx.clearRect(0, 0, w, h);
    ctx.fillStyle = "#fafafa"; ctx.fillRect(0, 0, w, h);
    ctx.strokeStyle = "#ddd"; ctx.lineWidth = 1;
    ctx.beginPath(); ctx.moveTo(w / 2, 0); ctx.lineTo(w / 2, h); ctx.moveTo(0, h / 2); ctx.lineTo(w, h / 2); ctx.stroke();
    if (tgt) {
      ctx.strokeStyle = "#d62728"; ctx.setLineDash([5, 4]);
      ctx.beginPath(); ctx.arc(X(tgt[1]), Y(tgt[0]), 20 * s, 0, 2 * Math.PI); ctx.stroke();   // the 20 ft circle
      ctx.setLineDash([]);
      ctx.beginPath(); ctx.moveTo(X(tgt[1]) - 6, Y(tgt[0])); ctx.lineTo(X(tgt[1]) + 6, Y(tgt[0]));
      ctx.moveTo(X(tgt[1]), Y(tgt[0]) - 6); ctx.lineTo(X(tgt[1]), Y(tgt[0]) + 6); ctx.stroke();
    }
    const line = (pts, color) => {
      if (!pts.length) return;
      ctx.strokeStyle = color; ctx.lineWidth = LINE_PX; ctx.beginPath();
      pts.forEach((p, i) => (i ? ctx.lineTo(X(p[1]), Y(p[0])) : ctx.moveTo(X(p[1]), Y(p[0]))));
      ctx.stroke();
    };
    line(this.tru, "#2ca02c");
    line(this.est, "#1f77b4");
    ctx.fillStyle = "#1f77b4"; ctx.beginPath(); ctx.arc(X(last[1]), Y(last[0]), 4, 0, 2 * Math.PI); ctx.fill();
    ctx.fillStyle = "#333"; ctx.font = "11px sans-serif";
    ctx.fillText("N", w / 2 + 4, 12); ctx.fillText("E", w - 12, h / 2 - 4);
    ctx.fillText("\u00b1" + span.toFixed(0) + " ft", 6, h - 6);
  }
}
