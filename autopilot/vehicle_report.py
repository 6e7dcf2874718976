"""What the vehicle reports: the telemetry fields, the landed state, the status line.

A collaborator of :class:`autopilot.vehicle.Vehicle` that only reads it.
:meth:`Reporter.fields` gives the keyword arguments of the services'
``VehicleSnapshot`` in the core's own types (``mode``, ``health``, ``landed``,
``mission_complete``); the edge (:mod:`autopilot.services.vehicle_edge`) turns
those into MAVLink's numbers.
"""
from __future__ import annotations

import math

from autopilot import estimation
from autopilot.control.controller import telemetry_selection
from autopilot.vehicle_types import FlightMode, Health, Landed


def _pwm(x: float) -> int:
    """A servo command -1..1 as PWM microseconds (1000..2000)."""
    return int(round(1500 + 500 * max(-1.0, min(1.0, x))))


def _attitude(e) -> dict:
    roll, pitch, yaw = e.euler_rad
    return {"roll_rad": roll, "pitch_rad": pitch, "yaw_rad": yaw, "q_xyzw": e.quat, "rates_b_rad_s": e.rates_b_rad_s}


class Reporter:
    def __init__(self, vehicle):
        self.v = vehicle

    def attitude_fields(self) -> dict:
        """The flown attitude's part of :meth:`fields` ({} without an estimate)."""
        e = self.v.flown_attitude()
        return {} if e is None else _attitude(e)

    def _geodetic_of(self, n_m: float, e_m: float) -> tuple[float, float]:
        """lat/lon of a local NED point (pymap3d, linearised per 100 m cube: link.geo.LocalGeodetic)."""
        lat, lon, _ = self.v.nav.local_geo().to_geodetic(n_m, e_m, 0.0)
        return lat, lon

    def landed(self) -> Landed:
        v = self.v
        g = v.guidance
        if not v.armed or not g.in_air:
            if v.armed and g.mode == FlightMode.AUTO_TAKEOFF:
                return Landed.TAKEOFF
            return Landed.ON_GROUND
        if g.mode == FlightMode.AUTO_LAND:
            return Landed.LANDING
        return Landed.IN_AIR

    def fields(self) -> dict:
        """Everything the telemetry streams report, now (the VehicleSnapshot fields, core-typed)."""
        v = self.v
        g, e, s, nav = v.guidance, v.flown_attitude(), v.sensor, v.nav
        gps, origin, armed = nav.gps, nav.origin, v.armed
        sched = v.scheduler.stats.values()
        kw = {"t_us": v.t_us, "armed": armed, "mode": g.mode,
              "health": (Health.CRITICAL if armed and (g.gps_lost or v.gcs_lost_since)
                         else Health.ACTIVE if armed else Health.STANDBY),
              "landed": self.landed(), "gps_ok": nav.gps_ok(),
              "estimator_ok": e is not None and v.att.invalid_since is None,
              "prearm_ok": armed or v.prearm_failure() is None,   # the checks are for arming; once armed they passed
              "mission_complete": bool(g.mission_done and g.mission),
              "sched_slips": sum(t.slips for t in sched), "sched_overruns": sum(t.overruns for t in sched),
              "core_faults": v.faults, "sim_state": v.truth, "sim_state_t_us": v.truth_t_us}
        if e is not None:
            kw.update(_attitude(e))
        if s is not None:
            kw["accel_b_m_s2"], kw["gyro_b_rad_s"], kw["mag_b_gauss"] = s.accel_b_m_s2, s.gyro_b_rad_s, s.mag_b_gauss
            kw["abs_pressure_hpa"], kw["diff_pressure_hpa"] = s.abs_pressure_hpa, s.diff_pressure_hpa
            kw["temperature_c"] = s.temperature_c
            kw["airspeed_m_s"] = math.sqrt(max(0.0, 2.0 * s.diff_pressure_hpa * 100.0 / 1.225))
        if gps is not None:
            kw["gps_fix_type"], kw["gps_satellites"] = gps.fix_type, gps.satellites
            kw["gps_lat_deg"], kw["gps_lon_deg"], kw["gps_alt_amsl_m"] = gps.lat_deg, gps.lon_deg, gps.alt_m
            kw["gps_eph_m"], kw["gps_epv_m"] = gps.eph_m, gps.epv_m
            kw["gps_vel_ned_m_s"] = kw["vel_ned_m_s"] = gps.vel_n_m_s
        if origin is not None:
            # horizontal position/velocity: the INS (INS_ENABLE) or the GPS fix (the report's position
            # source); altitude the barometer
            gps_ne, alt = nav.gps_ne, nav.alt_m
            n, ea = gps_ne or (0.0, 0.0)
            lat, lon = (gps.lat_deg, gps.lon_deg) if gps_ne else origin[:2]
            if gps_ne and nav.ins_ok():
                ins = nav.ins
                (n, ea), (vn, ve) = ins.pos_ne, ins.vel_ne
                lat, lon = self._geodetic_of(n, ea)
                kw["vel_ned_m_s"] = (vn, ve, gps.vel_n_m_s[2])
            kw["lat_deg"], kw["lon_deg"], kw["alt_amsl_m"], kw["pos_ned_m"] = lat, lon, origin[2] + alt, (n, ea, -alt)
            kw["home_lat_deg"], kw["home_lon_deg"], kw["home_alt_amsl_m"] = origin
        o = v.output
        if o is not None:
            sw, thr = o.swash, o.throttle if armed else 0.0
            kw["servo_us"] = (_pwm(sw[0]), _pwm(sw[1]), int(round(1000 + 1000 * thr)), _pwm(o.tail), 0, _pwm(sw[2]),
                              0, 0)
            kw["throttle_pct"] = 100.0 * thr
            kw["control_vars"] = tuple(telemetry_selection(o.telemetry, int(v.p["TLM_NVF_SEL"])).items())
        return kw

    def status_line(self) -> str:
        v = self.v
        g = v.guidance
        err = (f"{math.hypot(v.gps_ne[0] - g.hold_ne[0], v.gps_ne[1] - g.hold_ne[1]):5.2f} m"
               if v.gps_ne else "no GPS ")
        return (f"{g.mode.name:<12} {'ARMED' if v.armed else 'disarmed':<8} alt {v.alt_m:6.2f} m  "
                f"pos err {err}  est {estimation.EST_TYPE(v.att.est_type).name}  t {v.t_us / 1e6:7.1f} s")
