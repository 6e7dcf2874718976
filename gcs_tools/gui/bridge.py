"""The GUI's one ground-station connection: a :class:`gcs_tools.Vehicle`, watched and re-made when lost.

A supervisor thread opens the link, waits for the vehicle, asks for the
streams the page plots (SET_MESSAGE_INTERVAL: ATTITUDE and SIM_STATE at
30 Hz, ...), reads the parameter list and the mission, and does it all again
when the link comes back after a loss (a restarted vehicle forgets the rates).
The server's event loop calls :meth:`Bridge.poll` about 30 times a second: it
drains the vehicle's message tap into a :class:`FrameBuilder` and returns the
frame and the events (parameter echoes, STATUSTEXT, mission) to broadcast.
Requests from the page (:meth:`command`, :meth:`set_param`, :meth:`upload`)
are blocking gcs_tools calls, run by the server in worker threads.
"""
from __future__ import annotations

import threading
import time

from link.mavlink import mavlink
from link.units import FT_M

from ..errors import GcsError, NoVehicle, Timeout
from ..vehicle import Vehicle
from . import forms
from .calibration import PARAMS as CAL_PARAMS, CalibrationTracker
from .frames import LINK_LOST_S, FrameBuilder

# message id -> Hz asked for on connect (the page's plots want >= 20 Hz)
STREAMS_HZ = {
    mavlink.MAVLINK_MSG_ID_ATTITUDE: 30.0, mavlink.MAVLINK_MSG_ID_SIM_STATE: 30.0,
    mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 10.0, mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 10.0,
    mavlink.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: 10.0, mavlink.MAVLINK_MSG_ID_SCALED_IMU: 10.0,
    mavlink.MAVLINK_MSG_ID_SCALED_PRESSURE: 5.0, mavlink.MAVLINK_MSG_ID_GPS_RAW_INT: 5.0,
}
# the types the frames are built from (the link panel's counts come from every frame: Vehicle.link_stats)
TAPPED = ("ATTITUDE", "LOCAL_POSITION_NED", "PARAM_VALUE", "HEARTBEAT", "SIM_STATE", "GLOBAL_POSITION_INT",
          "SYS_STATUS", "GPS_RAW_INT", "SCALED_IMU", "SCALED_PRESSURE", "NAMED_VALUE_FLOAT", "MISSION_CURRENT",
          "MISSION_ITEM_REACHED", "STATUSTEXT", "EXTENDED_SYS_STATE", "HOME_POSITION", "VFR_HUD", "COMMAND_ACK",
          "MISSION_ACK", "SERVO_OUTPUT_RAW", "BATTERY_STATUS", "ATTITUDE_QUATERNION", "CURRENT_MODE")
RECONNECT_TCP_S = 5.0
MAX_EVENTS = 500


class Bridge:
    def __init__(self, url: str, *, target_system: int | None = None):
        self.url = url
        self.target_system = target_system
        self.vehicle: Vehicle | None = None
        self.error: str | None = None
        self.frames = FrameBuilder()
        self.calibration = CalibrationTracker()
        self.params: dict[str, float] = {}
        self.param_types: dict[str, int] = {}
        self.params_state = "waiting for the vehicle"
        self.mission: list[dict] = []
        self.mission_state = "waiting for the vehicle"
        self._events: list[dict] = []
        self._lock = threading.RLock()          # events, params, mission
        self._mission_lock = threading.Lock()   # one mission transfer at a time
        self._stop = threading.Event()
        self._resync = threading.Event()
        self._tap = None
        self._tap_cm = None
        self._last_text = None
        self._thread = threading.Thread(target=self._supervise, name="gui-bridge", daemon=True)

    # ---- lifetime --------------------------------------------------------------------------
    def open(self) -> None:
        """Open the link (raises :class:`NoVehicle` when the URL cannot be opened) and start supervising."""
        self._open_vehicle()
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=3.0)
        self._close_vehicle()

    def _open_vehicle(self) -> None:
        v = Vehicle.open(self.url, target_system=self.target_system)
        cm = v.listen(*TAPPED)
        self._tap = cm.__enter__()
        self._tap_cm, self.vehicle = cm, v

    def _close_vehicle(self) -> None:
        v, cm = self.vehicle, self._tap_cm
        self.vehicle, self._tap_cm, self._tap = None, None, None
        if cm is not None:
            cm.__exit__(None, None, None)
        if v is not None:
            v.close()

    def _supervise(self) -> None:
        synced = False
        while not self._stop.is_set():
            v = self.vehicle
            if v is None:
                try:
                    self._open_vehicle()
                    self.error = None
                except NoVehicle as e:
                    self.error = str(e)
                    self._stop.wait(1.0)
                continue
            if not v.connected:
                self._stop.wait(0.2)
                continue
            age = self.frames.link.age_s(time.time())
            if age is None or age > LINK_LOST_S:
                synced = False
                if self.url.startswith("tcp:") and age is not None and age > RECONNECT_TCP_S:
                    self._close_vehicle()              # a TCP link does not come back by itself
                self._stop.wait(0.2)
                continue
            if not synced or self._resync.is_set():
                self._resync.clear()
                synced = self._sync(v)
            self._stop.wait(0.2)

    def _sync(self, v: Vehicle) -> bool:
        """Ask for the streams, read the parameters and the mission; True when done."""
        try:
            for msg_id, hz in STREAMS_HZ.items():
                v.set_message_interval(msg_id, hz)
        except GcsError as e:
            self.error = f"stream rates: {e}"
        with self._lock:
            self.params_state = "loading"
        self._event({"type": "params_state", "state": "loading"})
        try:
            values = v.param_list(timeout_s=30.0)
        except GcsError as e:
            with self._lock:
                self.params_state = f"failed: {e}"
            self._event({"type": "params_state", "state": self.params_state})
            return False
        with self._lock:
            self.params, self.params_state = dict(values), "complete"
        self._event({"type": "params", "values": dict(values), "types": dict(self.param_types),
                     "state": "complete"})
        self.refresh_mission()
        return True

    # ---- the event loop's side --------------------------------------------------------------
    def _event(self, ev: dict) -> None:
        with self._lock:
            self._events.append(ev)
            del self._events[:-MAX_EVENTS]

    def poll(self) -> list[dict]:
        """Drain the tap; return the messages for every page (a frame when anything arrived)."""
        v, tap = self.vehicle, self._tap
        out: list[dict] = []
        if v is not None and tap is not None:
            msgs = v.drain(tap)
            wall = time.time()
            for m in msgs:
                self.frames.feed(m, wall, v)
                mtype = m.get_type()
                if mtype == "PARAM_VALUE":
                    self._param_value(m, v)
                elif mtype == "ATTITUDE":
                    self.calibration.on_attitude(m.time_boot_ms / 1000.0, m.yaw)
            for st in self._new_statustexts(v):
                self.calibration.on_statustext(st.text)
                out.append({"type": "statustext", "t_sim": round(st.t_s, 2), "severity": st.severity,
                            "text": st.text})
            with self._lock:
                out = self._events + out
                self._events = []
            fr = self.frames.frame(v, wall, self.calibration.as_dict())
            fr["state"]["url"], fr["state"]["error"] = self.url, self.error
            out.append(fr)
        else:
            with self._lock:
                out, self._events = self._events, []
            out.append({"type": "frame", "t_wall_ms": int(time.time() * 1000), "att": [], "traj": [],
                        "state": {"link": {"status": "waiting"}, "url": self.url, "error": self.error}})
        return out

    def _param_value(self, m, v) -> None:
        name = m.param_id.decode("utf-8", "replace") if isinstance(m.param_id, bytes) else str(m.param_id)
        name = name.rstrip("\x00")
        value = v.params.get(name, float(m.param_value))      # gcs_tools' decoded value
        with self._lock:
            changed = self.params.get(name) != value or name not in self.params
            self.params[name] = value
            self.param_types[name] = m.param_type
        if changed or self.params_state == "complete":
            self._event({"type": "param", "name": name, "value": value, "param_type": m.param_type})

    def _new_statustexts(self, v) -> list:
        texts = v.statustexts
        if self._last_text is None:
            new = texts
        else:
            idx = next((i for i in range(len(texts) - 1, -1, -1) if texts[i] is self._last_text), None)
            new = texts if idx is None else texts[idx + 1:]
        if texts:
            self._last_text = texts[-1]
        return new

    # ---- requests from the page (worker threads) ----------------------------------------------
    def _v(self) -> Vehicle:
        v = self.vehicle
        if v is None or not v.connected:
            raise NoVehicle(f"no vehicle on {self.url} yet")
        return v

    def command(self, action: str, body: dict) -> dict:
        """One of the page's buttons; returns a short result for the page, raises GcsError / FormError."""
        v = self._v()
        if action == "arm":
            v.arm()
        elif action == "disarm":
            v.disarm(force=bool(body.get("force")))
        elif action == "takeoff":
            v.takeoff(forms.number("takeoff_ft", body.get("alt_ft")) * FT_M)
        elif action == "land":
            v.land()
        elif action == "rtl":
            v.rtl()
        elif action == "mode":
            v.set_mode(forms.mode_name(body.get("mode")))
        elif action == "mission-start":
            v.mission_start()
        elif action.startswith("calibrate-") and action[10:] in CAL_PARAMS:
            return self._calibrate(v, action[10:])
        else:
            raise forms.FormError(f"unknown action {action!r}")
        return {"ok": True, "text": f"{action}: accepted"}

    def _calibrate(self, v: Vehicle, kind: str) -> dict:
        a = v.attitude
        self.calibration.start(kind, v.sim_time_s, a.yaw_rad if a else None,
                               in_air=v.landed_state == mavlink.MAV_LANDED_STATE_IN_AIR)
        try:
            v.command_long(mavlink.MAV_CMD_PREFLIGHT_CALIBRATION, *CAL_PARAMS[kind])
        except Timeout as e:                     # a long one (60 s by hand) outlives the ACK wait: keep watching
            return {"ok": True, "text": f"calibrate-{kind}: still running ({e.detail})"}
        except GcsError as e:
            self.calibration.command_result(False, str(e))
            raise
        self.calibration.command_result(True, "accepted")
        return {"ok": True, "text": f"calibrate-{kind}: accepted"}

    def set_param(self, name: str, raw) -> dict:
        """PARAM_SET through gcs_tools; the result carries the value the vehicle echoed."""
        with self._lock:
            known = name in self.params
            ptype = self.param_types.get(name)
        if not known and self.params_state == "complete":
            raise forms.FormError(f"{name}: no such parameter on the vehicle")
        value = forms.param_value(name, raw, ptype)
        v = self._v()
        t0 = time.monotonic()
        try:
            echo = v.param_set(name, value)
        except GcsError as e:
            return {"ok": False, "name": name, "error": str(e), "value": v.params.get(name),
                    "elapsed_ms": round((time.monotonic() - t0) * 1000, 1)}
        return {"ok": True, "name": name, "value": echo, "elapsed_ms": round((time.monotonic() - t0) * 1000, 1)}

    def refresh_mission(self) -> list[dict]:
        v = self._v()
        with self._mission_lock:
            try:
                items = v.mission_download()
            except GcsError as e:
                self.mission_state = f"download failed: {e}"
                self._event({"type": "mission", "items": self.mission, "state": self.mission_state})
                raise
            rows = forms.mission_rows(items, v.home)
        with self._lock:
            self.mission, self.mission_state = rows, "on the vehicle"
            self.frames.mission_rows = rows
        self._event({"type": "mission", "items": rows, "state": self.mission_state})
        return rows

    def upload(self, rows) -> list[dict]:
        """Validate the editor's rows, upload them (in flight too), and return the mission read back."""
        v = self._v()
        items = forms.mission_items(rows, v.home)
        with self._mission_lock:
            v.mission_upload(items)
        return self.refresh_mission()

    def snapshot(self) -> dict:
        """What a page that just connected needs besides the frames."""
        with self._lock:
            return {"params": dict(self.params), "types": dict(self.param_types), "params_state": self.params_state,
                    "mission": list(self.mission), "mission_state": self.mission_state,
                    "statustexts": [{"t_sim": round(s.t_s, 2), "severity": s.severity, "text": s.text}
                                    for s in (self.vehicle.statustexts[-30:] if self.vehicle else [])]}
