// The page: one WebSocket of frames from the GUI server, drawn on requestAnimationFrame.
import {wsUrl} from "./api.js";
import {setLimits} from "./validate.js";
import {drawAttitude} from "./attitude.js";
import {Plots} from "./plots.js";
import {Params} from "./params.js";
import {Mission} from "./mission.js";
import {Controls} from "./controls.js";
import {el, setClass, setText} from "./dom.js";

const $ = s => document.querySelector(s);
const field = name => el('[data-field="' + name + '"]');
const f = (v, nd = 1) => (v === null || v === undefined) ? "-" : Number(v).toFixed(nd);
const SEVERITY = ["EMERGENCY", "ALERT", "CRITICAL", "ERROR", "WARNING", "NOTICE", "INFO", "DEBUG"];

// test and measurement hooks (tests/gui): when the page became usable, what was shown when
const metrics = window.__gui = {t_ready_ms: null, t_module_ms: performance.now(), t_ws_open_ms: null,
                                t_hello_ms: null, frames_rx: 0, renders: 0, plot_frames: 0, shown: [], ws_opens: 0,
                                render_ms: 0};

const plots = new Plots(document);
const params = new Params(document);
const mission = new Mission(document);
const controls = new Controls(document);
let state = null, dirty = false, lastShownAtt = null, helloSeen = false;

function connect() {
  const ws = new WebSocket(wsUrl());
  ws.onopen = () => { metrics.ws_opens++; metrics.t_ws_open_ms ??= performance.now(); setServerLink(true); };
  ws.onmessage = ev => handle(JSON.parse(ev.data));
  ws.onclose = () => { setServerLink(false); setTimeout(connect, 1000); };
  ws.onerror = () => {};
}

function setServerLink(up) {
  const b = $("#banner");
  b.hidden = up;
  b.textContent = up ? "" : "The GUI server does not answer: reconnecting...";
}

function handle(m) {
  switch (m.type) {
    case "hello":
      setLimits(m.limits);
      controls.setModes(m.modes);
      params.setAll(m.params, m.types); params.setState(m.params_state);
      mission.fromVehicle(m.mission, m.mission_state);
      $("#statustext").innerHTML = "";
      (m.statustexts || []).forEach(addText);
      helloSeen = true;
      metrics.t_hello_ms ??= performance.now();
      break;
    case "frame":
      metrics.frames_rx++;
      state = m.state;
      plots.push(m.att, m.traj);
      dirty = true;
      break;
    case "params": params.setAll(m.values, m.types); params.setState(m.state); break;
    case "params_state": params.setState(m.state); break;
    case "param": params.set(m.name, m.value, m.param_type); break;
    case "mission": mission.fromVehicle(m.items, m.state); break;
    case "statustext": addText(m); break;
  }
}

function addText(t) {
  const ol = $("#statustext"), li = document.createElement("li");
  const sev = SEVERITY[t.severity] || String(t.severity);
  li.className = "sev-" + sev.toLowerCase();
  li.textContent = f(t.t_sim, 1) + " s " + sev + ": " + t.text;
  ol.prepend(li);
  while (ol.children.length > 100) ol.lastChild.remove();
}

function render() {
  requestAnimationFrame(render);
  if (!dirty || !state) return;
  dirty = false;
  const t0 = performance.now();
  const s = state;
  metrics.renders++;
  const L = s.link || {status: "waiting"};
  setClass("#link", "link-" + L.status);
  setText("#link-status", L.status === "ok" ? "ok" : L.status === "lost" ? "LOST" : "waiting for the vehicle");
  setText("#link-detail", L.status === "waiting" ? (s.error || s.url || "") :
    (L.rx_hz ?? 0) + " msg/s, loss " + f(L.loss_pct, 1) + " %" + (L.status === "lost" ? ", silent " + f(L.age_s, 1) + " s, reconnecting" : "") +
    (L.losses ? ", lost " + L.losses + "x" : ""));
  setText("#sysid", String(s.system ?? "?"));
  setText("#tsim", f(s.t_sim, 1));
  setText(field("mode"), s.mode ?? "?");
  const armed = field("armed");
  setText(armed, s.armed === true ? "ARMED" : s.armed === false ? "disarmed" : "?");
  setClass(armed, s.armed ? "armed" : "");
  setText("#prearm", s.prearm === true ? "OK" : s.prearm === false ? "not ready" : "?");
  setText("#landed", s.landed || "");
  const a = s.att, sp = s.sp || {}, tr = s.truth || {};
  if (a) {
    setText(field("roll_deg"), f(a.roll_deg, 1));
    setText(field("pitch_deg"), f(a.pitch_deg, 1));
    setText(field("yaw_deg"), f(a.yaw_deg, 1));
    if (a.t_ms !== lastShownAtt) {
      lastShownAtt = a.t_ms;
      metrics.shown.push([a.t_ms, Date.now()]);
      if (metrics.shown.length > 3000) metrics.shown.splice(0, 1000);
    }
  }
  setText("#sp-roll", f(sp.roll_deg)); setText("#sp-pitch", f(sp.pitch_deg));
  setText("#sp-yaw", f(sp.yaw_deg) + ((sp.approx || []).includes("yaw") ? "~" : ""));
  setText("#tr-roll", f(tr.roll_deg)); setText("#tr-pitch", f(tr.pitch_deg)); setText("#tr-yaw", f(tr.yaw_deg));
  setText(field("est_err_deg"), s.est_err_deg ? f(s.est_err_deg.max, 2) : "no truth");
  setText(field("alt_m"), f(s.alt_m, 2));
  setText("#alt-ft", f(s.alt_ft, 1));
  setText("#alt-sp", f(sp.alt_ft, 1) + ((sp.approx || []).includes("alt") ? "~" : ""));
  setText("#dist", f(s.dist_ft, 1));
  setText("#target-from", s.target_from ? "(target from " + s.target_from + ")" : "(no target)");
  const se = s.sensors || {}, g = se.gps;
  setText(field("gps"), g ? g.fix + ", " + (g.sats ?? "?") + " sats" : "?");
  const v3 = (v, nd) => v ? v.map(x => f(x, nd)).join("  ") : "-";
  setText("#s-accel", v3(se.accel_m_s2, 2));
  setText("#s-gyro", v3(se.gyro_deg_s, 2));
  setText("#s-mag", v3(se.mag_gauss, 3));
  setText("#s-baro", se.press_hpa !== undefined ? f(se.press_hpa, 2) + " hPa, " + f(se.temp_c, 1) + " \u00b0C" : "-");
  setText("#s-gps", g ? g.fix + ", " + (g.sats ?? "?") + " satellites, " + f(g.lat_deg, 7) + " " + f(g.lon_deg, 7) +
    ", " + f(g.alt_m, 1) + " m, eph " + f(g.eph_m, 2) + " m" : "-");
  setText("#s-health", se.health ? Object.entries(se.health).map(([k, ok]) => k + (ok ? " ok" : " BAD")).join(", ") : "-");
  if (s.mission) {
    mission.showCurrent(s.mission.current);
    const m = s.mission;
    setText("#mission-current", m.current === null ? "" : "current item " + m.current +
      (m.total ? " of " + m.total : "") + (m.reached !== null ? ", last reached " + m.reached : ""));
  }
  controls.update(s);
  drawAttitude(el("#adi"), a, s.sp);
  if (plots.draw(s)) metrics.plot_frames = plots.frames;
  metrics.render_ms += performance.now() - t0;
  if (helloSeen && metrics.t_ready_ms === null) {
    metrics.t_ready_ms = performance.now();
    document.body.dataset.ready = "1";
  }
}

connect();
requestAnimationFrame(render);
