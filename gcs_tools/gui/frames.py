"""Telemetry for the page: the vehicle's messages folded into JSON frames.

:class:`FrameBuilder` is fed every message the bridge's :meth:`Vehicle.listen`
tap received (with its wall arrival time) and, about 30 times a second, makes
one frame: the latest values (``state``) and the samples that arrived since
the previous frame, for the plots (``att``: one row per ATTITUDE; ``traj``:
one row per LOCAL_POSITION_NED).  Angles go to the page in degrees and
distances in feet where the report's figures are in feet (Figs. 21-24).

Setpoints come from the autopilot's control variables (NAMED_VALUE_FLOAT):
``phi_true``/``theta_true`` are the desired roll and pitch; the desired yaw
is ``psi_ref``, or ``yaw + psi_err`` when only the report's selected variables
are streamed (TLM_NVF_SEL 1); the altitude target is ``alt_ref``, or
``alt + alt_err`` (both errors are clamped, so these are marked approximate).
Truth is SIM_STATE, forwarded by the autopilot.
"""
from __future__ import annotations

import collections
import math

from link.units import FT_M, wrap_pi

from ..linkstats import LinkCounter

ATT_COLS = ("t", "roll", "pitch", "yaw", "roll_sp", "pitch_sp", "yaw_sp", "roll_true", "pitch_true", "yaw_true",
            "err_roll", "err_pitch", "err_yaw", "alt", "alt_sp", "alt_true")
TRAJ_COLS = ("t", "north_ft", "east_ft", "north_true_ft", "east_true_ft")
GPS_FIX = {0: "no GPS", 1: "no fix", 2: "2D fix", 3: "3D fix", 4: "DGPS", 5: "RTK float", 6: "RTK fixed"}
LANDED = {0: "unknown", 1: "on ground", 2: "in air", 3: "taking off", 4: "landing"}
LINK_LOST_S = 3.5            # QGroundControl calls a link lost after 3.5 s without a message
TRUTH_MAX_AGE_S = 0.5        # truth older than this (simulated) is not compared with the estimate
G = 9.80665


def _deg(rad):
    return None if rad is None or not math.isfinite(rad) else math.degrees(rad)


def _fin(v, nd: int = 3):
    return round(float(v), nd) if v is not None and math.isfinite(v) else None


def named_setpoints(named: dict, roll, pitch, yaw, alt) -> dict:
    """Desired roll/pitch/yaw (rad) and altitude (m) from the control variables; None where unknown."""
    def val(n):
        nv = named.get(n)
        return None if nv is None else nv.value
    sp = {"roll": val("phi_true"), "pitch": val("theta_true"), "yaw": val("psi_ref"), "alt": val("alt_ref"),
          "approx": []}
    if sp["yaw"] is None and val("psi_err") is not None and yaw is not None:
        sp["yaw"], sp["approx"] = float(wrap_pi(yaw + val("psi_err"))), sp["approx"] + ["yaw"]
    if sp["alt"] is None and val("alt_err") is not None and alt is not None:
        sp["alt"], sp["approx"] = alt + val("alt_err"), sp["approx"] + ["alt"]
    return sp


def target_ne_m(named: dict, pos_ne, mode: str | None, mission_rows: list, mission_seq: int | None):
    """The point the helicopter is steering to (north, east m from home), and how it is known.

    From the position filter's errors (``d_lat``/``d_lon`` = target - position,
    erratum A6; exact with ``dist``, within the 1 ft dead band without), else
    the current mission item in AUTO.MISSION, else None.
    """
    if pos_ne is not None and "d_lat" in named and "d_lon" in named:
        dn, de = named["d_lat"].value, named["d_lon"].value
        d = math.hypot(dn, de)
        if "dist" in named and d > 0:
            s = named["dist"].value / d
            return (pos_ne[0] + dn * s, pos_ne[1] + de * s), "position error"
        return (pos_ne[0] + dn, pos_ne[1] + de), "position error (within the dead band)"
    if mode == "AUTO.MISSION" and mission_seq is not None and 0 <= mission_seq < len(mission_rows):
        row = mission_rows[mission_seq]
        if row.get("north_ft") is not None:
            return (row["north_ft"] * FT_M, row["east_ft"] * FT_M), f"mission item {mission_seq}"
    return None, None


class LinkMonitor:
    """Link health for the page, wall time: status, messages per second, frames lost, age of the last message.

    The counts are the Vehicle's :class:`gcs_tools.linkstats.LinkCounter`,
    which sees every frame on the link; the tap the frames are built from
    holds only the types the page shows, and counting sequence gaps there
    would call every other type lost.
    """

    RATE_WINDOW_S = 2.0

    def __init__(self):
        self.last_wall: float | None = None
        self.counts: collections.deque = collections.deque()    # (wall, frames received) at each state()
        self.losses = 0           # how often the link was lost
        self._was_ok = False

    def feed(self, wall: float) -> None:
        """A message arrived at ``wall``."""
        self.last_wall = wall

    def age_s(self, wall: float) -> float | None:
        """Seconds since the last message (None before the first); safe from any thread."""
        last = self.last_wall
        return None if last is None else wall - last

    def state(self, wall: float, counter: LinkCounter) -> dict:
        """Status, rate and loss for the page (called by one thread: the server's loop)."""
        if self.counts and counter.received < self.counts[-1][1]:
            self.counts.clear()                                  # a new Vehicle (the link was re-opened)
        self.counts.append((wall, counter.received))
        while len(self.counts) > 2 and wall - self.counts[1][0] >= self.RATE_WINDOW_S:
            self.counts.popleft()
        n0, span = self.counts[0][1], wall - self.counts[0][0]
        age = self.age_s(wall)
        if age is None:
            status = "waiting"
        elif age <= LINK_LOST_S:
            status = "ok"
        else:
            status = "lost"
        if self._was_ok and status == "lost":
            self.losses += 1
        self._was_ok = status == "ok"
        return {"status": status, "age_s": _fin(age, 2),
                "rx_hz": round((counter.received - n0) / span, 1) if span > 0 else 0.0,
                "loss_pct": round(counter.loss_pct(), 2), "lost": counter.lost, "losses": self.losses}


class FrameBuilder:
    """Folds tapped messages into frames (see the module docstring)."""

    def __init__(self):
        self.link = LinkMonitor()
        self.att_rows: list = []
        self.traj_rows: list = []
        self.latest_att_ms: int | None = None
        self.truth_ned = None
        self.mission_rows: list = []

    def feed(self, msg, wall: float, v) -> None:
        """One message from the tap; ``v`` is the :class:`Vehicle` (home, named values, truth)."""
        self.link.feed(wall)
        mtype = msg.get_type()
        if mtype == "ATTITUDE":
            self._attitude(msg, v)
        elif mtype == "LOCAL_POSITION_NED":
            tn = self._truth_ne(v)
            self.traj_rows.append([round(msg.time_boot_ms / 1000.0, 3), _fin(msg.x / FT_M, 2), _fin(msg.y / FT_M, 2),
                                   None if tn is None else _fin(tn[0] / FT_M, 2),
                                   None if tn is None else _fin(tn[1] / FT_M, 2)])

    def _truth_ne(self, v):
        tr, home = v.truth, v.home
        if tr is None or home is None:
            return None
        from link.geo import geodetic_to_ned
        n, e, d = geodetic_to_ned(tr.lat_deg, tr.lon_deg, tr.alt_m, home.lat_deg, home.lon_deg, home.alt_m)
        return float(n), float(e), float(d)

    def _attitude(self, msg, v) -> None:
        t = msg.time_boot_ms / 1000.0
        self.latest_att_ms = msg.time_boot_ms
        alt = v.altitude_rel_m
        sp = named_setpoints(v.named_values, msg.roll, msg.pitch, msg.yaw, alt)
        tr = v.truth
        fresh = tr is not None and abs(t - tr.t_s) <= TRUTH_MAX_AGE_S
        errs = [None, None, None]
        true_alt = None
        if fresh:
            errs = [math.degrees(float(wrap_pi(a - b))) for a, b in
                    ((msg.roll, tr.roll_rad), (msg.pitch, tr.pitch_rad), (msg.yaw, tr.yaw_rad))]
            home = v.home
            true_alt = tr.alt_m - home.alt_m if home is not None else None
        row = [round(t, 3), _deg(msg.roll), _deg(msg.pitch), _deg(msg.yaw), _deg(sp["roll"]), _deg(sp["pitch"]),
               _deg(sp["yaw"]), _deg(tr.roll_rad) if fresh else None, _deg(tr.pitch_rad) if fresh else None,
               _deg(tr.yaw_rad) if fresh else None, *errs,
               None if alt is None else alt / FT_M, None if sp["alt"] is None else sp["alt"] / FT_M,
               None if true_alt is None else true_alt / FT_M]
        self.att_rows.append([_fin(x, 3) for x in row])

    def frame(self, v, wall: float, calibration: dict | None = None) -> dict:
        """The latest values and the samples since the last frame (which are then forgotten)."""
        att, traj = self.att_rows, self.traj_rows
        self.att_rows, self.traj_rows = [], []
        state = {"link": self.link.state(wall, v.link_stats), "t_sim": _fin(v.sim_time_s, 3),
                 "system": v.target_system or None,
                 "mode": v.mode, "armed": v.armed, "prearm": v.prearm_ok,
                 "landed": LANDED.get(v.landed_state) if v.landed_state is not None else None,
                 "calibration": calibration}
        a = v.attitude
        alt = v.altitude_rel_m
        named = v.named_values
        if a is not None:
            sp = named_setpoints(named, a.roll_rad, a.pitch_rad, a.yaw_rad, alt)
            state["att"] = {"t_ms": self.latest_att_ms, "roll_deg": _fin(_deg(a.roll_rad), 2),
                            "pitch_deg": _fin(_deg(a.pitch_rad), 2), "yaw_deg": _fin(_deg(a.yaw_rad), 2),
                            "rates_deg_s": [_fin(_deg(x), 1) for x in
                                            (a.rollspeed_rad_s, a.pitchspeed_rad_s, a.yawspeed_rad_s)]}
            state["sp"] = {"roll_deg": _fin(_deg(sp["roll"]), 2), "pitch_deg": _fin(_deg(sp["pitch"]), 2),
                           "yaw_deg": _fin(_deg(sp["yaw"]), 2), "alt_ft": _fin(sp["alt"] / FT_M if sp["alt"]
                                                                                 is not None else None, 2),
                           "approx": sp["approx"]}
            tr = v.truth
            if tr is not None and abs(a.t_s - tr.t_s) <= TRUTH_MAX_AGE_S:
                e = [math.degrees(abs(float(wrap_pi(x - y)))) for x, y in
                     ((a.roll_rad, tr.roll_rad), (a.pitch_rad, tr.pitch_rad), (a.yaw_rad, tr.yaw_rad))]
                state["est_err_deg"] = {"roll": _fin(e[0], 2), "pitch": _fin(e[1], 2), "yaw": _fin(e[2], 2),
                                        "max": _fin(max(e), 2)}
                state["truth"] = {"roll_deg": _fin(_deg(tr.roll_rad), 2), "pitch_deg": _fin(_deg(tr.pitch_rad), 2),
                                  "yaw_deg": _fin(_deg(tr.yaw_rad), 2)}
        if alt is not None:
            state["alt_m"] = _fin(alt, 2)
            state["alt_ft"] = _fin(alt / FT_M, 1)
        lp = v.local_position
        pos_ne = None if lp is None else (lp.pos_ned_m[0], lp.pos_ned_m[1])
        if pos_ne is not None:
            state["pos_ft"] = [_fin(pos_ne[0] / FT_M, 1), _fin(pos_ne[1] / FT_M, 1)]
            state["speed_m_s"] = _fin(math.hypot(lp.vel_ned_m_s[0], lp.vel_ned_m_s[1]), 2)
        mc = v.latest("MISSION_CURRENT")
        state["mission"] = {"current": None if mc is None else mc.seq, "total": getattr(mc, "total", None),
                            "reached": v.mission_reached}
        tgt, how = target_ne_m(named, pos_ne, v.mode, self.mission_rows, state["mission"]["current"])
        if tgt is not None:
            state["target_ft"] = [_fin(tgt[0] / FT_M, 1), _fin(tgt[1] / FT_M, 1)]
            state["target_from"] = how
            if pos_ne is not None:
                state["dist_ft"] = _fin(math.hypot(pos_ne[0] - tgt[0], pos_ne[1] - tgt[1]) / FT_M, 1)
        state["sensors"] = self._sensors(v)
        state["named"] = {n: _fin(nv.value, 4) for n, nv in sorted(named.items())}
        return {"type": "frame", "t_wall_ms": int(wall * 1000), "state": state, "att": att, "traj": traj}

    @staticmethod
    def _sensors(v) -> dict:
        out = {}
        imu = v.latest("SCALED_IMU")
        if imu is not None:
            out["accel_m_s2"] = [_fin(x * G / 1000.0, 3) for x in (imu.xacc, imu.yacc, imu.zacc)]
            out["gyro_deg_s"] = [_fin(math.degrees(x / 1000.0), 2) for x in (imu.xgyro, imu.ygyro, imu.zgyro)]
            out["mag_gauss"] = [_fin(x / 1000.0, 3) for x in (imu.xmag, imu.ymag, imu.zmag)]
        baro = v.latest("SCALED_PRESSURE")
        if baro is not None:
            out["press_hpa"] = _fin(baro.press_abs, 2)
            out["temp_c"] = _fin(baro.temperature / 100.0, 1)
        gps = v.latest("GPS_RAW_INT")
        if gps is not None:
            sats = None if gps.satellites_visible == 255 else gps.satellites_visible
            out["gps"] = {"fix": GPS_FIX.get(gps.fix_type, str(gps.fix_type)), "fix_type": gps.fix_type,
                          "sats": sats, "lat_deg": _fin(gps.lat / 1e7, 7), "lon_deg": _fin(gps.lon / 1e7, 7),
                          "alt_m": _fin(gps.alt / 1000.0, 2),
                          "eph_m": None if gps.eph == 65535 else _fin(gps.eph / 100.0, 2)}
        ss = v.latest("SYS_STATUS")
        if ss is not None:
            from link.mavlink import mavlink
            bits = {"gyro": mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO, "accel": mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL,
                    "mag": mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG,
                    "baro": mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE, "gps": mavlink.MAV_SYS_STATUS_SENSOR_GPS,
                    "ahrs": mavlink.MAV_SYS_STATUS_AHRS}
            out["health"] = {k: bool(ss.onboard_control_sensors_health & b) for k, b in bits.items()}
            out["battery_v"] = None if ss.voltage_battery == 65535 else _fin(ss.voltage_battery / 1000.0, 2)
        return out
