"""Telemetry: message builders from a :class:`VehicleSnapshot`, and a per-link stream scheduler.

Builders are pure functions ``snapshot -> message``.  :class:`StreamScheduler`
keeps, for every link separately, an interval per message; ``due(t_us)`` says
which messages each link should get now.  Rates start at :data:`DEFAULT_HZ`
(interfaces.md 4: everything QGroundControl and MAVSDK show is streamed
unasked), change with SET_MESSAGE_INTERVAL (per message) and
REQUEST_DATA_STREAM (ArduPilot's stream groups, :data:`DATA_STREAMS`), and a
rate set on a link stays set for that link: REQUEST_DATA_STREAM does not
override a rate given with SET_MESSAGE_INTERVAL, and HEARTBEAT is never part
of a data stream.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field

from link import units
from link.hil_codec import SimState
from link.mavlink import mavlink

from .fast_pack import fast
from .modes import Mode, available_modes_monitor_msg, current_mode_msg, decode
from .vehicle_port import VehicleSnapshot

UINT16_MAX = 0xFFFF
TWO_PI = 2.0 * math.pi
INT16_MAX = 0x7FFF

S = mavlink  # bit and enum names


def _i(v: float, lo: int, hi: int, nan: int = 0) -> int:
    if v is None or not math.isfinite(v):
        return nan
    r = int(round(v))
    return lo if r < lo else hi if r > hi else r


def boot_ms(s: VehicleSnapshot) -> int:
    return (s.t_us // 1000) & 0xFFFFFFFF


# the streamed messages: packed by .fast_pack (pymavlink's bytes)
_ATTITUDE = fast(mavlink.MAVLink_attitude_message)
_ATTITUDE_QUATERNION = fast(mavlink.MAVLink_attitude_quaternion_message)
_GLOBAL_POSITION_INT = fast(mavlink.MAVLink_global_position_int_message)
_LOCAL_POSITION_NED = fast(mavlink.MAVLink_local_position_ned_message)
_GPS_RAW_INT = fast(mavlink.MAVLink_gps_raw_int_message)
_VFR_HUD = fast(mavlink.MAVLink_vfr_hud_message)
_SERVO_OUTPUT_RAW = fast(mavlink.MAVLink_servo_output_raw_message)
_SCALED_IMU = fast(mavlink.MAVLink_scaled_imu_message)
_SCALED_PRESSURE = fast(mavlink.MAVLink_scaled_pressure_message)
_NAMED_VALUE_FLOAT = fast(mavlink.MAVLink_named_value_float_message)
_HEARTBEAT = fast(mavlink.MAVLink_heartbeat_message)
_SYS_STATUS = fast(mavlink.MAVLink_sys_status_message)
_BATTERY_STATUS = fast(mavlink.MAVLink_battery_status_message)
_EXTENDED_SYS_STATE = fast(mavlink.MAVLink_extended_sys_state_message)
_HOME_POSITION = fast(mavlink.MAVLink_home_position_message)
SYSTEM_TIME = fast(mavlink.MAVLink_system_time_message)
_SIM_STATE = fast(mavlink.MAVLink_sim_state_message)


# -- builders ---------------------------------------------------------------------------------
def heartbeat(s: VehicleSnapshot):
    base = S.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | S.MAV_MODE_FLAG_STABILIZE_ENABLED
    m = decode(s.custom_mode)
    if m is not None and (m.name.startswith("AUTO") or m is Mode.OFFBOARD):
        base |= S.MAV_MODE_FLAG_AUTO_ENABLED | S.MAV_MODE_FLAG_GUIDED_ENABLED
    if s.armed:
        base |= S.MAV_MODE_FLAG_SAFETY_ARMED
    status = s.system_status
    if s.armed and status == S.MAV_STATE_STANDBY:
        status = S.MAV_STATE_ACTIVE
    return _HEARTBEAT(S.MAV_TYPE_HELICOPTER, S.MAV_AUTOPILOT_GENERIC, base, int(s.custom_mode) & 0xFFFFFFFF,
                      status, 3)


SENSORS_PRESENT = (S.MAV_SYS_STATUS_SENSOR_3D_GYRO | S.MAV_SYS_STATUS_SENSOR_3D_ACCEL
                   | S.MAV_SYS_STATUS_SENSOR_3D_MAG | S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
                   | S.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE | S.MAV_SYS_STATUS_SENSOR_GPS
                   | S.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | S.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
                   | S.MAV_SYS_STATUS_SENSOR_YAW_POSITION | S.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
                   | S.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
                   | S.MAV_SYS_STATUS_AHRS | S.MAV_SYS_STATUS_GEOFENCE | S.MAV_SYS_STATUS_PREARM_CHECK)
CONTROL_BITS = (S.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | S.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
                | S.MAV_SYS_STATUS_SENSOR_YAW_POSITION | S.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
                | S.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS)


def sys_status(s: VehicleSnapshot):
    """Present/enabled/health bits; the geofence is always healthy (MAVProxy prints "fence breach" otherwise).

    errors_count1 / errors_count2 carry the scheduler's missed deadlines (slips) and overruns,
    errors_count3 the faults the flight core caught in its 120 Hz path;
    errors_comm is filled by the router (malformed input on all links).
    """
    health = CONTROL_BITS | S.MAV_SYS_STATUS_GEOFENCE
    for ok, bit in ((s.gyro_ok, S.MAV_SYS_STATUS_SENSOR_3D_GYRO), (s.accel_ok, S.MAV_SYS_STATUS_SENSOR_3D_ACCEL),
                    (s.mag_ok, S.MAV_SYS_STATUS_SENSOR_3D_MAG),
                    (s.baro_ok, S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | S.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE),
                    (s.gps_ok, S.MAV_SYS_STATUS_SENSOR_GPS), (s.estimator_ok, S.MAV_SYS_STATUS_AHRS),
                    (s.prearm_ok, S.MAV_SYS_STATUS_PREARM_CHECK)):
        if ok:
            health |= bit
    present = SENSORS_PRESENT
    if math.isfinite(s.battery_voltage_v):
        present |= S.MAV_SYS_STATUS_SENSOR_BATTERY
        health |= S.MAV_SYS_STATUS_SENSOR_BATTERY
    return _SYS_STATUS(
        present, present, health & present, _i(s.load_pct * 10, 0, 1000),
        _i(s.battery_voltage_v * 1000, 0, UINT16_MAX - 1, UINT16_MAX), _i(s.battery_current_a * 100, -1, INT16_MAX, -1),
        max(-1, min(100, int(s.battery_remaining_pct))), 0, 0,
        _i(s.sched_slips, 0, UINT16_MAX), _i(s.sched_overruns, 0, UINT16_MAX), _i(s.core_faults, 0, UINT16_MAX),
        0, 0, 0, 0)


def attitude(s: VehicleSnapshot):
    p, q, r = s.rates_b_rad_s
    return _ATTITUDE(boot_ms(s), s.roll_rad, s.pitch_rad, s.yaw_rad, p, q, r)


def attitude_quaternion(s: VehicleSnapshot):
    w, x, y, z = units.quat_to_mavlink_floats(s.q_xyzw)
    p, q, r = s.rates_b_rad_s
    return _ATTITUDE_QUATERNION(boot_ms(s), w, x, y, z, p, q, r, [0.0, 0.0, 0.0, 0.0])


def _e7(deg: float) -> int:
    return 0 if deg is None or not math.isfinite(deg) else units.deg_to_e7(deg)


def _rel_alt_m(s: VehicleSnapshot) -> float:
    if s.home_alt_amsl_m is not None and math.isfinite(s.alt_amsl_m):
        return s.alt_amsl_m - s.home_alt_amsl_m
    return -s.pos_ned_m[2]


def _hdg_cdeg(yaw_rad: float) -> int:
    if not math.isfinite(yaw_rad):
        return UINT16_MAX
    return units.rad_to_cdeg(float(yaw_rad) % TWO_PI) % 36000          # units.wrap_2pi, as a float


def global_position_int(s: VehicleSnapshot):
    """GLOBAL_POSITION_INT, or None before the first fix (PX4 sends none until its global position is valid:
    a ground station would draw 0, 0 off the coast of Africa)."""
    if not (math.isfinite(s.lat_deg) and math.isfinite(s.lon_deg)):
        return None
    vn, ve, vd = s.vel_ned_m_s
    return _GLOBAL_POSITION_INT(
        boot_ms(s), _e7(s.lat_deg), _e7(s.lon_deg), _i(s.alt_amsl_m * 1000, -2**31, 2**31 - 1),
        _i(_rel_alt_m(s) * 1000, -2**31, 2**31 - 1), _i(vn * 100, -32768, 32767), _i(ve * 100, -32768, 32767),
        _i(vd * 100, -32768, 32767), _hdg_cdeg(s.yaw_rad))


def local_position_ned(s: VehicleSnapshot):
    """LOCAL_POSITION_NED (from home), or None while there is no home: before the first fix it would be 0, 0."""
    if s.home_lat_deg is None:
        return None
    return _LOCAL_POSITION_NED(boot_ms(s), *s.pos_ned_m, *s.vel_ned_m_s)


def gps_raw_int(s: VehicleSnapshot):
    vn, ve, _ = s.gps_vel_ned_m_s
    speed = math.hypot(vn, ve)
    cog = _hdg_cdeg(math.atan2(ve, vn)) if speed > 0.1 else UINT16_MAX
    return _GPS_RAW_INT(
        s.t_us, s.gps_fix_type, _e7(s.gps_lat_deg), _e7(s.gps_lon_deg), _i(s.gps_alt_amsl_m * 1000, -2**31, 2**31 - 1),
        _i(s.gps_eph_m * 100, 0, UINT16_MAX - 1, UINT16_MAX), _i(s.gps_epv_m * 100, 0, UINT16_MAX - 1, UINT16_MAX),
        _i(speed * 100, 0, UINT16_MAX - 1, UINT16_MAX), cog, min(255, s.gps_satellites), 0, 0, 0, 0, 0, 0)


def vfr_hud(s: VehicleSnapshot):
    vn, ve, vd = s.vel_ned_m_s
    heading = _hdg_cdeg(s.yaw_rad)
    return _VFR_HUD(s.airspeed_m_s, math.hypot(vn, ve),
                                           0 if heading == UINT16_MAX else heading // 100,
                                           _i(s.throttle_pct, 0, 100), s.alt_amsl_m, -vd)


def battery_status(s: VehicleSnapshot):
    cells = [UINT16_MAX] * 10
    if math.isfinite(s.battery_voltage_v):
        cells[0] = _i(s.battery_voltage_v * 1000, 0, UINT16_MAX - 1)
    return _BATTERY_STATUS(
        0, S.MAV_BATTERY_FUNCTION_ALL, S.MAV_BATTERY_TYPE_LIPO, INT16_MAX, cells,
        _i(s.battery_current_a * 100, -1, INT16_MAX, -1), -1, -1, max(-1, min(100, int(s.battery_remaining_pct))),
        0, S.MAV_BATTERY_CHARGE_STATE_OK, [0, 0, 0, 0], 0, 0)


def extended_sys_state(s: VehicleSnapshot):
    return _EXTENDED_SYS_STATE(S.MAV_VTOL_STATE_UNDEFINED, s.landed_state)


def home_position(s: VehicleSnapshot):
    """HOME_POSITION, or None while there is no home."""
    if s.home_lat_deg is None or s.home_lon_deg is None:
        return None
    alt = s.home_alt_amsl_m if s.home_alt_amsl_m is not None else 0.0
    return _HOME_POSITION(_e7(s.home_lat_deg), _e7(s.home_lon_deg), _i(alt * 1000, -2**31, 2**31 - 1),
                          0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, s.t_us)


def servo_output_raw(s: VehicleSnapshot):
    ch = (list(s.servo_us) + [0] * 16)[:16]
    return _SERVO_OUTPUT_RAW(s.t_us & 0xFFFFFFFF, 0, *[_i(c, 0, UINT16_MAX) for c in ch])


def scaled_imu(s: VehicleSnapshot):
    ax, ay, az = (_i(a / units.G0_M_S2 * 1000, -32768, 32767) for a in s.accel_b_m_s2)
    gx, gy, gz = (_i(g * 1000, -32768, 32767) for g in s.gyro_b_rad_s)
    mx, my, mz = (_i(m * 1000, -32768, 32767) for m in s.mag_b_gauss)
    temp = _i(s.temperature_c * 100, -32768, 32767)
    return _SCALED_IMU(boot_ms(s), ax, ay, az, gx, gy, gz, mx, my, mz, temp or 1)


def scaled_pressure(s: VehicleSnapshot):
    temp = _i(s.temperature_c * 100, -32768, 32767)
    return _SCALED_PRESSURE(boot_ms(s), s.abs_pressure_hpa, s.diff_pressure_hpa, temp or 1, 0)


def named_value_floats(s: VehicleSnapshot, names: Callable[[str], bool] | None = None) -> list:
    """One NAMED_VALUE_FLOAT per control variable (names cut to 10 characters), filtered by ``names``."""
    return [_NAMED_VALUE_FLOAT(boot_ms(s), n.encode()[:10], float(v))
            for n, v in s.control_vars if names is None or names(n)]


def current_mode(s: VehicleSnapshot):
    return current_mode_msg(s.custom_mode, s.intended_mode)


def available_modes_monitor(s: VehicleSnapshot):
    return available_modes_monitor_msg(0)


def sim_state(s: VehicleSnapshot):
    """The plant's truth as it came: SimState's fields (link.hil_codec) packed by fast_pack, or the message."""
    m = s.sim_state
    return _SIM_STATE(*m.fields) if type(m) is SimState else m


# -- the stream table -----------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Stream:
    msg_id: int
    name: str
    default_hz: float
    data_stream: int | None     # REQUEST_DATA_STREAM group, None = not in any (HEARTBEAT)


_D = S
STREAMS: tuple[Stream, ...] = (
    Stream(0, "HEARTBEAT", 1.0, None),
    Stream(1, "SYS_STATUS", 1.0, _D.MAV_DATA_STREAM_EXTENDED_STATUS),
    Stream(30, "ATTITUDE", 12.0, _D.MAV_DATA_STREAM_EXTRA1),
    Stream(31, "ATTITUDE_QUATERNION", 12.0, _D.MAV_DATA_STREAM_EXTRA1),
    Stream(33, "GLOBAL_POSITION_INT", 4.0, _D.MAV_DATA_STREAM_POSITION),
    Stream(32, "LOCAL_POSITION_NED", 4.0, _D.MAV_DATA_STREAM_POSITION),
    Stream(24, "GPS_RAW_INT", 2.0, _D.MAV_DATA_STREAM_EXTENDED_STATUS),
    Stream(74, "VFR_HUD", 4.0, _D.MAV_DATA_STREAM_EXTRA2),
    Stream(147, "BATTERY_STATUS", 1.0, _D.MAV_DATA_STREAM_EXTENDED_STATUS),
    Stream(245, "EXTENDED_SYS_STATE", 1.0, _D.MAV_DATA_STREAM_EXTENDED_STATUS),
    Stream(242, "HOME_POSITION", 0.5, _D.MAV_DATA_STREAM_EXTRA3),
    Stream(42, "MISSION_CURRENT", 1.0, _D.MAV_DATA_STREAM_EXTENDED_STATUS),
    Stream(36, "SERVO_OUTPUT_RAW", 4.0, _D.MAV_DATA_STREAM_RC_CHANNELS),
    Stream(26, "SCALED_IMU", 4.0, _D.MAV_DATA_STREAM_RAW_SENSORS),
    Stream(29, "SCALED_PRESSURE", 2.0, _D.MAV_DATA_STREAM_RAW_SENSORS),
    Stream(251, "NAMED_VALUE_FLOAT", 4.0, _D.MAV_DATA_STREAM_RAW_CONTROLLER),
    Stream(108, "SIM_STATE", 4.0, _D.MAV_DATA_STREAM_EXTRA1),
    Stream(436, "CURRENT_MODE", 1.0, _D.MAV_DATA_STREAM_EXTENDED_STATUS),
    Stream(437, "AVAILABLE_MODES_MONITOR", 0.2, _D.MAV_DATA_STREAM_EXTENDED_STATUS),
)
BY_ID: dict[int, Stream] = {s.msg_id: s for s in STREAMS}
DATA_STREAMS: dict[int, tuple[int, ...]] = {}
for _s in STREAMS:
    if _s.data_stream is not None:
        DATA_STREAMS.setdefault(_s.data_stream, ())
        DATA_STREAMS[_s.data_stream] += (_s.msg_id,)

BUILDERS: dict[int, Callable] = {
    0: heartbeat, 1: sys_status, 30: attitude, 31: attitude_quaternion, 33: global_position_int,
    32: local_position_ned, 24: gps_raw_int, 74: vfr_hud, 147: battery_status, 245: extended_sys_state,
    242: home_position, 36: servo_output_raw, 26: scaled_imu, 29: scaled_pressure, 436: current_mode,
    437: available_modes_monitor, 108: sim_state,
}
"""msg id -> builder(snapshot) (MISSION_CURRENT and NAMED_VALUE_FLOAT are built by the router)."""

ATTITUDE_ONLY = frozenset({mavlink.MAVLINK_MSG_ID_ATTITUDE, mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION})
"""The streams whose builders read the snapshot's ``t_us``, attitude and rates only (ATTITUDE,
ATTITUDE_QUATERNION, the 12 Hz ones): at a tick when nothing else is due, a snapshot of those fields
is enough (VehicleEdge.attitude_snapshot, GroundServices.tick ``attitude_only``)."""


def _interval_us(hz: float) -> int:
    return 0 if hz <= 0 else max(1, int(round(1e6 / hz)))


@dataclass
class _LinkStreams:
    interval_us: dict[int, int]               # 0 = off
    next_us: dict[int, int] = field(default_factory=dict)
    explicit: set[int] = field(default_factory=set)   # set by SET_MESSAGE_INTERVAL


class StreamScheduler:
    """Which message is due on which link; rates per link.

    ``due(t_us)`` returns ``{link_id: [msg_id, ...]}``.  A stream's first
    emission is at the first tick after its link is added; later ones every
    interval from there (a late tick does not make a burst: the next
    deadline moves to one interval after the late one when more than one
    interval was missed).
    """

    def __init__(self, default_hz: dict[int, float] | None = None):
        self.default_hz = {s.msg_id: s.default_hz for s in STREAMS}
        if default_hz:
            self.default_hz.update(default_hz)
        self.links: dict[Hashable, _LinkStreams] = {}
        # (earliest deadline on any link, the earliest of the streams not in ATTITUDE_ONLY); None = work it out
        self._next_due: tuple[float, float] | None = None

    def add_link(self, link_id: Hashable) -> None:
        if link_id not in self.links:
            self.links[link_id] = _LinkStreams({i: _interval_us(hz) for i, hz in self.default_hz.items()})
            self._next_due = None

    def remove_link(self, link_id: Hashable) -> None:
        self.links.pop(link_id, None)
        self._next_due = None

    def next_due_us(self, beyond_attitude: bool = False) -> float:
        """The earliest time any stream is due on any link (-inf: now; inf: nothing is streamed);
        ``beyond_attitude``: any stream not in :data:`ATTITUDE_ONLY`.

        ``due(t_us)`` returns nothing before it, so a caller can skip building a snapshot (or build
        only the attitude before the second one).
        """
        if self._next_due is None:
            nxt = full = math.inf
            for ls in self.links.values():
                for msg_id, iv in ls.interval_us.items():
                    if iv > 0:
                        n = ls.next_us.get(msg_id, -math.inf)     # never sent: due now
                        nxt = min(nxt, n)
                        if msg_id not in ATTITUDE_ONLY:
                            full = min(full, n)
            self._next_due = (nxt, full)
        return self._next_due[beyond_attitude]

    def set_default(self, msg_id: int, hz: float) -> None:
        """A new default rate (from a parameter): applied to every link still at the old default."""
        old = _interval_us(self.default_hz.get(msg_id, 0.0))
        self.default_hz[msg_id] = hz
        self._next_due = None
        new = _interval_us(hz)
        for ls in self.links.values():
            if msg_id not in ls.explicit and ls.interval_us.get(msg_id) == old:
                ls.interval_us[msg_id] = new
                ls.next_us.pop(msg_id, None)

    def interval_us(self, link_id: Hashable, msg_id: int) -> int:
        """Current interval (0 = off, -1 = not a stream)."""
        ls = self.links.get(link_id)
        if ls is None or msg_id not in ls.interval_us:
            return -1
        return ls.interval_us[msg_id]

    def set_interval(self, link_id: Hashable, msg_id: int, interval_us: float) -> bool:
        """SET_MESSAGE_INTERVAL semantics: -1 off, 0 default, >0 microseconds.  False if not streamable."""
        if msg_id not in self.default_hz:
            return False
        self.add_link(link_id)
        self._next_due = None
        ls = self.links[link_id]
        if interval_us < 0:
            ls.interval_us[msg_id] = 0
        elif interval_us == 0:
            ls.interval_us[msg_id] = _interval_us(self.default_hz[msg_id])
        else:
            ls.interval_us[msg_id] = max(1, int(interval_us))
        ls.explicit.add(msg_id)
        ls.next_us.pop(msg_id, None)
        return True

    def request_data_stream(self, link_id: Hashable, stream_id: int, rate_hz: int, start: bool) -> None:
        """REQUEST_DATA_STREAM: a group at ``rate_hz`` (or stopped); explicitly set messages are left alone."""
        self.add_link(link_id)
        self._next_due = None
        ls = self.links[link_id]
        if stream_id == S.MAV_DATA_STREAM_ALL:
            ids = [s.msg_id for s in STREAMS if s.data_stream is not None]
        else:
            ids = list(DATA_STREAMS.get(stream_id, ()))
        for i in ids:
            if i in ls.explicit:
                continue
            ls.interval_us[i] = _interval_us(rate_hz) if start and rate_hz > 0 else 0
            ls.next_us.pop(i, None)

    def due(self, t_us: int) -> dict[Hashable, list[int]]:
        out: dict[Hashable, list[int]] = {}
        if t_us < self.next_due_us():
            return out
        soonest = full = math.inf         # every stream has its next deadline after this: next_due_us()
        for link_id, ls in self.links.items():
            msgs = []
            next_us = ls.next_us
            for msg_id, iv in ls.interval_us.items():
                if iv <= 0:
                    continue
                nxt = next_us.get(msg_id)
                if nxt is None or t_us >= nxt:
                    msgs.append(msg_id)
                    if nxt is None or t_us - nxt >= iv:
                        nxt = next_us[msg_id] = t_us + iv
                    else:
                        nxt = next_us[msg_id] = nxt + iv
                if nxt < soonest:
                    soonest = nxt
                if nxt < full and msg_id not in ATTITUDE_ONLY:
                    full = nxt
            if msgs:
                out[link_id] = msgs
        self._next_due = (soonest, full)
        return out
