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
from link import geo

class Reporter:
    def __init__(self, vehicle):
        self.v = vehicle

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
        g, e, s, gps = v.guidance, v.flown_attitude(), v.sensor, v.gps
        kw = {}
        if e is not None:
            kw.update(roll_rad=e.euler_rad[0], pitch_rad=e.euler_rad[1], yaw_rad=e.euler_rad[2], q_xyzw=e.quat,
                      rates_b_rad_s=e.rates_b_rad_s)
        if s is not None:
            kw.update(accel_b_m_s2=s.accel_b_m_s2, gyro_b_rad_s=s.gyro_b_rad_s, mag_b_gauss=s.mag_b_gauss,
                      abs_pressure_hpa=s.abs_pressure_hpa, diff_pressure_hpa=s.diff_pressure_hpa,
                      temperature_c=s.temperature_c,
                      airspeed_m_s=math.sqrt(max(0.0, 2.0 * s.diff_pressure_hpa * 100.0 / 1.225)))
        if gps is not None:
            kw.update(gps_fix_type=gps.fix_type, gps_satellites=gps.satellites, gps_lat_deg=gps.lat_deg,
                      gps_lon_deg=gps.lon_deg, gps_alt_amsl_m=gps.alt_m, gps_eph_m=gps.eph_m, gps_epv_m=gps.epv_m,
                      gps_vel_ned_m_s=gps.vel_n_m_s, vel_ned_m_s=gps.vel_n_m_s)
        if v.origin is not None:
            # horizontal position/velocity: the INS (INS_ENABLE) or the GPS fix (the report's position
            # source); altitude the barometer
            n, ea = v.gps_ne or (0.0, 0.0)
            lat, lon = (gps.lat_deg, gps.lon_deg) if v.gps_ne else v.origin[:2]
            if v.gps_ne and v.ins_ok():
                (n, ea), (vn, ve) = v.nav.ins.pos_ne, v.nav.ins.vel_ne
                lat, lon = self._geodetic_of(n, ea)
                kw["vel_ned_m_s"] = (vn, ve, gps.vel_n_m_s[2])
            kw.update(lat_deg=lat, lon_deg=lon, alt_amsl_m=v.origin[2] + v.alt_m, pos_ned_m=(n, ea, -v.alt_m),
                      home_lat_deg=v.origin[0], home_lon_deg=v.origin[1], home_alt_amsl_m=v.origin[2])
        o = v.output
        if o is not None:
            pwm = lambda x: int(round(1500 + 500 * max(-1.0, min(1.0, x))))  # noqa: E731
            thr = o.throttle if v.armed else 0.0
            kw.update(servo_us=(pwm(o.swash[0]), pwm(o.swash[1]), int(round(1000 + 1000 * thr)), pwm(o.tail),
                                0, pwm(o.swash[2]), 0, 0),
                      throttle_pct=100.0 * thr,
                      control_vars=tuple(telemetry_selection(o.telemetry, int(v.p["TLM_NVF_SEL"])).items()))
        failing = v.prearm_failure()
        sched = v.scheduler.stats.values()
        return dict(
            kw, t_us=v.t_us, armed=v.armed, mode=g.mode,
            health=(Health.CRITICAL if v.armed and (g.gps_lost or v.gcs_lost_since)
                    else Health.ACTIVE if v.armed else Health.STANDBY),
            landed=self.landed(), gps_ok=v.gps_ok(),
            estimator_ok=e is not None and v.est_invalid_since is None,
            prearm_ok=v.armed or failing is None,      # the checks are for arming; once armed they passed
            mission_complete=bool(g.mission_done and g.mission),
            sched_slips=sum(t.slips for t in sched), sched_overruns=sum(t.overruns for t in sched), core_faults=v.faults,
            sim_state=v.truth, sim_state_t_us=v.truth_t_us)

    def status_line(self) -> str:
        v = self.v
        g = v.guidance
        err = (f"{math.hypot(v.gps_ne[0] - g.hold_ne[0], v.gps_ne[1] - g.hold_ne[1]):5.2f} m"
               if v.gps_ne else "no GPS ")
        return (f"{g.mode.name:<12} {'ARMED' if v.armed else 'disarmed':<8} alt {v.alt_m:6.2f} m  "
                f"pos err {err}  est {estimation.EST_TYPE(v.att.est_type).name}  t {v.t_us / 1e6:7.1f} s")
