"""The plant <-> autopilot HIL wire contract (interfaces.md section 3), as frozen samples.

Messages (MAVLink 2, ``link.mavlink``):

* plant -> autopilot: ``HIL_SENSOR`` every sample, ``HIL_GPS`` at 4-5 Hz,
  ``SIM_STATE`` (ground truth, for logging only) at ``truth_rate_hz``;
* autopilot -> plant: ``HIL_ACTUATOR_CONTROLS``, one reply per ``HIL_SENSOR``,
  ``time_usec`` echoing the sensor time the command was computed from.

Time.  Sample ``k`` (k = 1, 2, ...) is stamped ``sample_time_us(k, rate_hz)``,
an integer derived from the index (1/120 s is not a whole number of
microseconds), so the autopilot's clock is exactly the plant's.

Lockstep (deterministic, pipelined).  The command computed from sample ``k``
acts on the plant from sample ``k + latency`` on, ``latency`` being a fixed,
modelled number of samples (``DEFAULT_LATENCY_SAMPLES``: computation plus servo
frame delay, 33 ms at 120 Hz: a hobby servo's 20 ms PWM frame and its start-up).  Before integrating from ``t_n`` to
``t_{n+1}`` the plant needs the reply to sample ``n - latency``; until then it
waits (bounded wall-clock timeouts; it re-sends the unanswered samples and
keeps its state).  Samples ``n - latency + 1 .. n`` may be in flight, so plant
and autopilot work in parallel instead of paying a round trip per sample, and
the trajectory depends only on the seed and the commands, never on timing.
For ``n < 1 + latency`` the initial command (disarmed, servos centred,
throttle 0) acts.

Datagrams.  A UDP datagram may carry several MAVLink frames, whole and in
order (MAVLink over UDP allows it; pymavlink, QGroundControl and MAVSDK parse
every frame of a datagram).  In lockstep the plant sends its samples ``batch``
to a datagram (``minirotor plant --batch``, default ``latency // 2``): datagram
``j`` holds the frames of samples ``(j-1)*batch + 1 .. j*batch``, each sample's
HIL_SENSOR [+ HIL_GPS] [+ SIM_STATE] in turn, the packing fixed by the sample
index, never by timing.  ``batch <= latency + 1``, so the replies the plant
needs to fill a datagram all answer earlier datagrams.  The autopilot handles
every sample of what it read and answers them all in one datagram.  Which
reply acts at which step is the latency rule above only: packing changes the
number of sends, never the trajectory.  Free-running, every sample goes alone.

The per-sample samples are immutable NamedTuples (several are built every
sample: a NamedTuple costs a fifth of a frozen dataclass to make); GpsSample
(5 Hz) stays a frozen dataclass.  The bytes on the
wire come from :mod:`link.hil_codec` (the encode/decode functions here build
pymavlink messages: the reference it is tested against).

The autopilot answers a repeated sample (same ``time_usec`` as one it already
answered) with the same reply, without running its loops again.  A new
autopilot announces itself with a HEARTBEAT to the plant port; the plant then
sends its unanswered samples there.  Re-sent samples go in the datagrams they
first went in, byte for byte.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from link import units
from link.defaults import DEFAULT_RATE_HZ  # noqa: F401  HIL_SENSOR rate, re-exported; the 12 Hz and 4 Hz loops divide it
from link.mavlink import mavlink

DEFAULT_LATENCY_SAMPLES = 4        # also the pipeline depth: 4 keeps both processes busy (x40 vs x30 at 2)
DEFAULT_GPS_RATE_HZ = 5
DEFAULT_TRUTH_RATE_HZ = 30

# HIL_SENSOR.fields_updated bits (MAVLink HIL_SENSOR_UPDATED_FLAGS)
ACCEL_BITS = 0b111
GYRO_BITS = 0b111 << 3
MAG_BITS = 0b111 << 6
ABS_PRESSURE_BIT = 1 << 9
DIFF_PRESSURE_BIT = 1 << 10
PRESSURE_ALT_BIT = 1 << 11
TEMPERATURE_BIT = 1 << 12
RESET_BIT = 1 << 31

# HIL_ACTUATOR_CONTROLS.controls indexes (interfaces.md section 3)
CH1, CH2, CH3_THROTTLE, CH4_TAIL, CH6 = 0, 1, 2, 3, 5


def sample_time_us(k: int, rate_hz: float) -> int:
    """Timestamp of sample ``k`` in integer microseconds, from the index (no drift)."""
    return int(round(k * 1_000_000 / rate_hz))


class SensorSample(NamedTuple):
    """One HIL_SENSOR.  Body axes FRD; accel is specific force (level at rest: z = -9.81)."""
    t_us: int
    accel_b_m_s2: tuple[float, float, float]
    gyro_b_rad_s: tuple[float, float, float]
    mag_b_gauss: tuple[float, float, float]
    abs_pressure_hpa: float
    diff_pressure_hpa: float
    pressure_alt_m: float
    temperature_c: float
    fields_updated: int

    time_usec = property(lambda self: self.t_us)      # read like the pymavlink message

    def get_type(self) -> str:
        return "HIL_SENSOR"


@dataclass(frozen=True, slots=True)
class GpsSample:
    """One HIL_GPS.  Position WGS-84, altitude AMSL, velocity NED."""
    t_us: int
    fix_type: int                  # GPS_FIX_TYPE: 0/1 none, 2 2D, 3 3D
    lat_deg: float
    lon_deg: float
    alt_m: float
    eph_m: float
    epv_m: float
    vel_n_m_s: tuple[float, float, float]
    satellites: int

    def get_type(self) -> str:
        return "HIL_GPS"


class ActuatorCommand(NamedTuple):
    """One HIL_ACTUATOR_CONTROLS.  Swash servos and tail -1..1, throttle 0..1."""
    t_us: int
    swash: tuple[float, float, float]   # ch1, ch2, ch6 (link.swashplate order)
    tail: float                          # ch4
    throttle: float                      # ch3
    armed: bool


INITIAL_COMMAND = ActuatorCommand(t_us=0, swash=(0.0, 0.0, 0.0), tail=0.0, throttle=0.0, armed=False)


class TruthState(NamedTuple):
    """One SIM_STATE (ground truth).  Quaternion scalar-last, T_IB convention."""
    quat: tuple[float, float, float, float]
    euler_rad: tuple[float, float, float]           # roll, pitch, yaw (3-2-1)
    accel_b_m_s2: tuple[float, float, float]
    gyro_b_rad_s: tuple[float, float, float]
    lat_deg: float
    lon_deg: float
    alt_m: float
    vel_n_m_s: tuple[float, float, float]


def encode_sensor(s: SensorSample) -> "mavlink.MAVLink_message":
    return mavlink.MAVLink_hil_sensor_message(
        s.t_us, *s.accel_b_m_s2, *s.gyro_b_rad_s, *s.mag_b_gauss,
        s.abs_pressure_hpa, s.diff_pressure_hpa, s.pressure_alt_m, s.temperature_c,
        s.fields_updated, 0)


def decode_sensor(m) -> SensorSample:
    return SensorSample(
        t_us=m.time_usec,
        accel_b_m_s2=(m.xacc, m.yacc, m.zacc),
        gyro_b_rad_s=(m.xgyro, m.ygyro, m.zgyro),
        mag_b_gauss=(m.xmag, m.ymag, m.zmag),
        abs_pressure_hpa=m.abs_pressure, diff_pressure_hpa=m.diff_pressure,
        pressure_alt_m=m.pressure_alt, temperature_c=m.temperature,
        fields_updated=m.fields_updated)


def gps_speed_cog(vn: float, ve: float) -> tuple[float, int]:
    """HIL_GPS ground speed (m/s) and course over ground (cdeg, 65535 = unknown below 0.2 m/s)."""
    speed = (vn * vn + ve * ve) ** 0.5
    cog = units.rad_to_cdeg(units.wrap_2pi(math.atan2(ve, vn))) if speed > 0.2 else 65535
    return speed, cog


def encode_gps(g: GpsSample) -> "mavlink.MAVLink_message":
    vn, ve, vd = g.vel_n_m_s
    speed, cog = gps_speed_cog(vn, ve)
    return mavlink.MAVLink_hil_gps_message(
        g.t_us, g.fix_type, units.deg_to_e7(g.lat_deg), units.deg_to_e7(g.lon_deg),
        units.m_to_mm(g.alt_m), min(65535, units.m_to_cm(g.eph_m)), min(65535, units.m_to_cm(g.epv_m)),
        min(65535, units.m_to_cm(speed)), units.m_to_cm(vn), units.m_to_cm(ve), units.m_to_cm(vd),
        min(65535, cog), g.satellites, 0, 0)


def decode_gps(m) -> GpsSample:
    return GpsSample(
        t_us=m.time_usec, fix_type=m.fix_type,
        lat_deg=units.e7_to_deg(m.lat), lon_deg=units.e7_to_deg(m.lon), alt_m=units.mm_to_m(m.alt),
        eph_m=m.eph / 100.0, epv_m=m.epv / 100.0,
        vel_n_m_s=(m.vn / 100.0, m.ve / 100.0, m.vd / 100.0), satellites=m.satellites_visible)


def encode_actuators(c: ActuatorCommand) -> "mavlink.MAVLink_message":
    controls = [0.0] * 16
    controls[CH1], controls[CH2], controls[CH6] = c.swash
    controls[CH4_TAIL] = c.tail
    controls[CH3_THROTTLE] = c.throttle
    mode = mavlink.MAV_MODE_FLAG_SAFETY_ARMED if c.armed else 0
    return mavlink.MAVLink_hil_actuator_controls_message(c.t_us, controls, mode, 0)


def decode_actuators(m) -> ActuatorCommand:
    k = m.controls
    return ActuatorCommand(
        t_us=m.time_usec, swash=(k[CH1], k[CH2], k[CH6]), tail=k[CH4_TAIL], throttle=k[CH3_THROTTLE],
        armed=bool(m.mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED))


def encode_truth(s: TruthState) -> "mavlink.MAVLink_message":
    w, x, y, z = units.quat_to_mavlink(s.quat)
    return mavlink.MAVLink_sim_state_message(
        w, x, y, z, *s.euler_rad, *s.accel_b_m_s2, *s.gyro_b_rad_s,
        s.lat_deg, s.lon_deg, s.alt_m, 0.0, 0.0, *s.vel_n_m_s,
        units.deg_to_e7(s.lat_deg), units.deg_to_e7(s.lon_deg))


def decode_truth(m) -> TruthState:
    q = units.quat_from_mavlink((m.q1, m.q2, m.q3, m.q4))
    lat = m.lat_int / 1e7 if getattr(m, "lat_int", 0) else m.lat
    lon = m.lon_int / 1e7 if getattr(m, "lon_int", 0) else m.lon
    return TruthState(
        quat=tuple(float(v) for v in q), euler_rad=(m.roll, m.pitch, m.yaw),
        accel_b_m_s2=(m.xacc, m.yacc, m.zacc), gyro_b_rad_s=(m.xgyro, m.ygyro, m.zgyro),
        lat_deg=lat, lon_deg=lon, alt_m=m.alt, vel_n_m_s=(m.vn, m.ve, m.vd))
