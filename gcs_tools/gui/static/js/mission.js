// The mission editor: waypoints by north/east offsets in feet from home or by lat/lon, altitude in feet
// above home, hold times; takeoff, land and RTL items. Upload works in flight; the current item is shown.
import {call} from "./api.js";
import {number} from "./validate.js";

const KINDS = ["waypoint", "takeoff", "land", "rtl"];

export class Mission {
  constructor(root) {
    this.body = root.querySelector("#mission tbody");
    this.error = root.querySelector("#mission-error");
    this.result = root.querySelector("#mission-result");
    this.state = root.querySelector("#mission-state");
    this.dirty = false;
    this.current = null;
    root.querySelector("#mission-add").addEventListener("click", () => {
      this.addRow({kind: "waypoint", north_ft: 0, east_ft: 0, alt_ft: 30, hold_s: 10});
      this.dirty = true;
    });
    root.querySelector("#mission-download").addEventListener("click", () => this.download());
    root.querySelector('[data-action="upload-mission"]').addEventListener("click", () => this.upload());
  }
  fromVehicle(items, state) {
    this.state.textContent = state ? "(" + state + ")" : "";
    if (this.dirty) { this.result.textContent = "the vehicle's mission changed: Download to see it"; return; }
    this.render(items || []);
  }
  render(items) {
    this.body.innerHTML = "";
    items.forEach(it => this.addRow(it));
    this.renumber();
    this.showCurrent(this.current);
  }
  addRow(it) {
    const tr = document.createElement("tr");
    const by = (it.north_ft !== null && it.north_ft !== undefined) || it.lat_deg === null || it.lat_deg === undefined
      ? "ne" : "ll";
    tr.innerHTML = '<td class="seq"></td><td><select class="kind">' +
      KINDS.map(k => '<option>' + k + '</option>').join("") + '</select></td>' +
      '<td><select class="by"><option value="ne">N/E ft from home</option><option value="ll">lat/lon</option></select></td>' +
      '<td><input class="a" size="11"></td><td><input class="b" size="11"></td>' +
      '<td><input class="alt" size="5"></td><td><input class="hold" size="4"></td>' +
      '<td><button type="button" class="del">Delete</button></td>';
    const q = s => tr.querySelector(s);
    q(".kind").value = KINDS.includes(it.kind) ? it.kind : "waypoint";
    q(".by").value = by;
    tr.dataset.lat = it.lat_deg ?? ""; tr.dataset.lon = it.lon_deg ?? "";
    tr.dataset.n = it.north_ft ?? ""; tr.dataset.e = it.east_ft ?? "";
    const fill = () => {
      const ne = q(".by").value === "ne";
      q(".a").value = ne ? tr.dataset.n : tr.dataset.lat;
      q(".b").value = ne ? tr.dataset.e : tr.dataset.lon;
      q(".a").placeholder = ne ? "north ft" : "lat deg";
      q(".b").placeholder = ne ? "east ft" : "lon deg";
    };
    fill();
    q(".alt").value = it.alt_ft ?? "";
    q(".hold").value = it.hold_s ?? "";
    q(".by").addEventListener("change", fill);
    tr.addEventListener("input", () => { this.dirty = true; });
    tr.addEventListener("change", () => { this.dirty = true; });
    q(".del").addEventListener("click", () => { tr.remove(); this.renumber(); this.dirty = true; });
    this.body.appendChild(tr);
    this.renumber();
  }
  renumber() { [...this.body.rows].forEach((tr, i) => { tr.querySelector(".seq").textContent = i; tr.dataset.seq = i; }); }
  showCurrent(seq) {
    this.current = seq;
    for (const tr of this.body.rows) tr.classList.toggle("current", Number(tr.dataset.seq) === seq);
  }
  // The rows as the server's forms.mission_items() takes them; throws Error on the first bad field.
  rows() {
    const out = [];
    [...this.body.rows].forEach((tr, i) => {
      const q = s => tr.querySelector(s);
      const kind = q(".kind").value, ne = q(".by").value === "ne";
      const at = (field, el) => { try { return number(field, el.value); } catch (e) { throw new Error("item " + i + ": " + e.message); } };
      const row = {kind};
      const a = q(".a").value.trim(), b = q(".b").value.trim();
      if (kind === "waypoint" || (kind === "land" && (a !== "" || b !== ""))) {
        if (ne) { row.north_ft = at("north_ft", q(".a")); row.east_ft = at("east_ft", q(".b")); }
        else { row.lat_deg = at("lat_deg", q(".a")); row.lon_deg = at("lon_deg", q(".b")); }
      }
      if (kind === "waypoint" || kind === "takeoff") row.alt_ft = at("alt_ft", q(".alt"));
      if (kind === "waypoint") row.hold_s = q(".hold").value.trim() === "" ? 0 : at("hold_s", q(".hold"));
      out.push(row);
    });
    if (!out.length) throw new Error("the mission has no items");
    return out;
  }
  async upload() {
    let items;
    try { items = this.rows(); } catch (e) { this.error.textContent = e.message + " (nothing sent)"; return; }
    this.error.textContent = "";
    this.result.textContent = "uploading " + items.length + " items...";
    const r = await call("PUT", "api/mission", {items});
    if (r.ok) {
      this.dirty = false;
      this.render(r.items);
      this.result.textContent = "uploaded: the vehicle holds " + r.items.length + " items";
    } else {
      this.result.textContent = "";
      this.error.textContent = r.error || "upload failed";
    }
  }
  async download() {
    this.result.textContent = "downloading...";
    const r = await call("GET", "api/mission?refresh=1");
    if (r.ok) { this.dirty = false; this.render(r.items); this.result.textContent = "downloaded " + r.items.length + " items"; }
    else this.error.textContent = r.error || "download failed";
  }
}
