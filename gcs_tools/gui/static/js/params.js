// The searchable parameter table: [data-param=NAME] rows, each with the value the vehicle echoed
// ([data-echo]) and an input for a new one. An edit is checked here, sent, and the echo shown.
import {call} from "./api.js";
import {paramValue} from "./validate.js";

const fmt = v => (v === null || v === undefined) ? "-" : String(Number(Number(v).toPrecision(7)));

export class Params {
  constructor(root) {
    this.body = root.querySelector("#params tbody");
    this.search = root.querySelector("#param-search");
    this.error = root.querySelector("#param-error");
    this.state = root.querySelector("#params-state");
    this.rows = new Map();
    this.types = {};
    this.search.addEventListener("input", () => this.filter());
  }
  setState(text) { this.state.textContent = text ? "(" + text + ")" : ""; }
  setAll(values, types) {
    Object.assign(this.types, types || {});
    for (const [name, v] of Object.entries(values || {})) this.set(name, v);
  }
  set(name, value, paramType) {
    if (paramType !== undefined) this.types[name] = paramType;
    let row = this.rows.get(name);
    if (!row) row = this.addRow(name);
    const echo = row.querySelector("[data-echo]");
    echo.textContent = fmt(value);
    echo.dataset.value = value === null ? "" : String(value);
  }
  addRow(name) {
    const tr = document.createElement("tr");
    tr.dataset.param = name;
    tr.innerHTML = '<td class="pname"></td><td data-echo>-</td><td><input size="10" aria-label="new value"></td>' +
                   '<td><button type="button">Set</button> <span class="row-msg"></span></td>';
    tr.querySelector(".pname").textContent = name;
    const input = tr.querySelector("input");
    tr.querySelector("button").addEventListener("click", () => this.send(name, tr));
    input.addEventListener("keydown", e => { if (e.key === "Enter") this.send(name, tr); });
    // keep the table in name order
    const after = [...this.rows.keys()].sort().find(n => n > name);
    this.body.insertBefore(tr, after ? this.rows.get(after) : null);
    this.rows.set(name, tr);
    this.filter();
    return tr;
  }
  filter() {
    const q = this.search.value.trim().toUpperCase();
    for (const [name, tr] of this.rows) tr.hidden = q !== "" && !name.includes(q);
  }
  async send(name, tr) {
    const input = tr.querySelector("input"), msg = tr.querySelector(".row-msg");
    let value;
    try {
      value = paramValue(name, input.value, this.types[name]);
    } catch (e) {
      this.error.textContent = e.message + " (nothing sent)";
      msg.textContent = "not sent";
      return;
    }
    this.error.textContent = "";
    msg.textContent = "sending...";
    const t0 = performance.now();
    const r = await call("POST", "api/params/" + encodeURIComponent(name), {value});
    if (r.value !== undefined && r.value !== null) this.set(name, r.value);
    const ms = (performance.now() - t0).toFixed(0);
    if (r.ok) {
      msg.textContent = "echoed in " + ms + " ms";
      input.value = "";
    } else {
      msg.textContent = "refused";
      this.error.textContent = r.error || "refused";
    }
  }
}
