// Arm, disarm, mode, takeoff, land, RTL, mission start, and the calibrations with their guidance.
import {call} from "./api.js";
import {number} from "./validate.js";
import {setText} from "./dom.js";

const SIMPLE = ["arm", "disarm", "land", "rtl", "mission-start", "calibrate-gyro", "calibrate-mag", "calibrate-level"];

export class Controls {
  constructor(root) {
    this.error = root.querySelector("#flight-error");
    this.result = root.querySelector("#flight-result");
    this.modeSelect = root.querySelector("#mode-select");
    this.guide = root.querySelector("#cal-guide");
    this.calProgress = root.querySelector("#cal-progress");
    this.calState = root.querySelector("#cal-state");
    for (const a of SIMPLE) {
      root.querySelector('[data-action="' + a + '"]').addEventListener("click", () => this.send(a, {}));
    }
    root.querySelector("#takeoff-form").addEventListener("submit", e => {
      e.preventDefault();
      let alt;
      try { alt = number("takeoff_ft", e.target.alt_ft.value); }
      catch (err) { this.error.textContent = err.message + " (nothing sent)"; return; }
      this.send("takeoff", {alt_ft: alt});
    });
    this.modeChosen = false;               // the select follows the vehicle's mode until the user picks one
    this.modeSelect.addEventListener("change", () => { this.modeChosen = true; });
    root.querySelector("#mode-form").addEventListener("submit", e => {
      e.preventDefault();
      this.modeChosen = false;
      this.send("mode", {mode: this.modeSelect.value});
    });
  }
  setModes(modes) {
    this.modeSelect.innerHTML = modes.map(m => "<option>" + m + "</option>").join("");
  }
  async send(action, body) {
    this.error.textContent = "";
    this.result.textContent = action + "...";
    const r = await call("POST", "api/command/" + action, body);
    if (r.ok) this.result.textContent = r.text || action + ": accepted";
    else { this.result.textContent = ""; this.error.textContent = action + ": " + (r.error || "refused"); }
  }
  // the calibration panel: what to do now, and how far it has gone
  update(s) {
    if (!this.modeChosen && s.mode && this.modeSelect.value !== s.mode &&
        [...this.modeSelect.options].some(o => o.value === s.mode)) this.modeSelect.value = s.mode;
    const inAir = s.landed === "in air";
    const hover = inAir && (s.mode === "POSCTL" || s.mode === "AUTO.LOITER");
    let g = "Gyro and level: disarmed and standing still (2 s). ";
    if (hover) g += "Magnetometer: hovering in " + s.mode + ": press it and the helicopter spins 400\u00b0 by itself (about 13 s).";
    else if (s.armed) g += "Magnetometer: hover in POSCTL or AUTO.LOITER first (in SITL nobody can turn the helicopter by hand; it spins itself in the hover).";
    else g += "Magnetometer: in SITL take off and hover (POSCTL or AUTO.LOITER) first, then press it: the helicopter spins itself. On the ground the vehicle waits 60 s for a hand rotation.";
    setText(this.guide, g);
    const c = s.calibration;
    if (!c) return;
    if (this.calProgress.value !== (c.progress ?? 0)) this.calProgress.value = c.progress ?? 0;
    let t = c.kind + ": " + c.state;
    if (c.progress !== null && c.state === "running") t += " " + Math.round(100 * c.progress) + " %";
    if (c.turned_deg !== null && c.turned_deg !== undefined) t += " (turned " + c.turned_deg.toFixed(0) + "\u00b0)";
    if (c.text) t += " \u2014 " + c.text;
    setText(this.calState, t);
    if (this.calState.dataset.state !== c.state) this.calState.dataset.state = c.state;
  }
}
