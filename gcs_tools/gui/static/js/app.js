// The page: one WebSocket of frames from the GUI server, drawn on requestAnimationFrame.
import {wsUrl} from "./api.js";
import {setLimits} from "./validate.js";
import {drawAttitude} from "./attitude.js";
import {Plots} from "./plots.js";
import {Params} from "./params.js";
import {Mission} from "./mission.js";
import {Controls} from "./controls.js";

const $ = s => document.querySelector(s);
const field = name => document.querySelector('[data-field="' + name + '"]');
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
  const link = $("#link");
  link.className = "link-" + L.status;
  $("#link-status").textContent = L.status === "ok" ? "ok" : L.status === "lost" ? "LOST" : "waiting for the vehicle";
  $("#link-detail").textContent = L.status === "waiting" ? (s.error || s.url || "") :
    (L.rx_hz ?? 0) + " msg/s, loss " + f(L.loss_pct, 1) + " %" + (L.status === "lost" ? ", silent " + f(L.age_s, 1) + " s, reconnecting" : "") +
    (L.losses ? ", lost " + L.losses + "x" : "");
  $("#sysid").textContent = s.system ?? "?";
  $("#tsim").textContent = f(s.t_sim, 1);
  field("mode").textContent = s.mode ?? "?";
  const armed = field("armed");
  armed.textContent = s.armed === true ? "ARMED" : s.armed === false ? "disarmed" : "?";
  armed.className = s.armed ? "armed" : "";
  $("#prearm").textContent = s.prearm === true ? "OK" : s.prearm === false ? "not ready" : "?";
  $("#landed").textContent = s.landed || "";
  const a = s.att, sp = s.sp || {}, tr = s.truth || {};
  if (a) {
    field("roll_deg").textContent = f(a.roll_deg, 1);
    field("pitch_deg").textContent = f(a.pitch_deg, 1);
    field("yaw_deg").textContent = f(a.yaw_deg, 1);
    if (a.t_ms !== lastShownAtt) {
      lastShownAtt = a.t_ms;
      metrics.shown.push([a.t_ms, Date.now()]);
      if (metrics.shown.length > 3000) metrics.shown.splice(0, 1000);
    }
  }
  $("#sp-roll").textContent = f(sp.roll_deg); $("#sp-pitch").textContent = f(sp.pitch_deg);
  $("#sp-yaw").textContent = f(sp.yaw_deg) + ((sp.approx || []).includes("yaw") ? "~" : "");
  $("#tr-roll").textContent = f(tr.roll_deg); $("#tr-pitch").textContent = f(tr.pitch_deg); $("#tr-yaw").textContent = f(tr.yaw_deg);
  field("est_err_deg").textContent = s.est_err_deg ? f(s.est_err_deg.max, 2) : "no truth";
  field("alt_m").textContent = f(s.alt_m, 2);
  $("#alt-ft").textContent = f(s.alt_ft, 1);
  $("#alt-sp").textContent = f(sp.alt_ft, 1) + ((sp.approx || []).includes("alt") ? "~" : "");
  $("#dist").textContent = f(s.dist_ft, 1);
  $("#target-from").textContent = s.target_from ? "(target from " + s.target_from + ")" : "(no target)";
  const se = s.sensors || {}, g = se.gps;
  field("gps").textContent = g ? g.fix + ", " + (g.sats ?? "?") + " sats" : "?";
  const v3 = (v, nd) => v ? v.map(x => f(x, nd)).join("  ") : "-";
  $("#s-accel").textContent = v3(se.accel_m_s2, 2);
  $("#s-gyro").textContent = v3(se.gyro_deg_s, 2);
  $("#s-mag").textContent = v3(se.mag_gauss, 3);
  $("#s-baro").textContent = se.press_hpa !== undefined ? f(se.press_hpa, 2) + " hPa, " + f(se.temp_c, 1) + " \u00b0C" : "-";
  $("#s-gps").textContent = g ? g.fix + ", " + (g.sats ?? "?") + " satellites, " + f(g.lat_deg, 7) + " " + f(g.lon_deg, 7) +
    ", " + f(g.alt_m, 1) + " m, eph " + f(g.eph_m, 2) + " m" : "-";
  $("#s-health").textContent = se.health ? Object.entries(se.health).map(([k, ok]) => k + (ok ? " ok" : " BAD")).join(", ") : "-";
  if (s.mission) {
    mission.showCurrent(s.mission.current);
    const m = s.mission;
    $("#mission-current").textContent = m.current === null ? "" : "current item " + m.current +
      (m.total ? " of " + m.total : "") + (m.reached !== null ? ", last reached " + m.reached : "");
  }
  controls.update(s);
  drawAttitude($("#adi"), a, s.sp);
  if (plots.draw(s)) metrics.plot_frames = plots.frames;
  metrics.render_ms += performance.now() - t0;
  if (helloSeen && metrics.t_ready_ms === null) {
    metrics.t_ready_ms = performance.now();
    document.body.dataset.ready = "1";
  }
}

connect();
requestAnimationFrame(render);
