"""What the vehicle reports: the telemetry snapshot, the landed state, the status line.

A mixin of :class:`autopilot.vehicle.Vehicle`; everything here only reads its state.
"""
from __future__ import annotations

import math

from autopilot import estimation
from autopilot.control.controller import telemetry_selection
from autopilot.services import vehicle_port as vp
from autopilot.services.modes import Mode
from link import geo
from link.mavlink import mavlink

GPS_LOST_US = 1_500_000


class Reporting:
    _geo: geo.LocalGeodetic | None = None

    def _local_geo(self) -> geo.LocalGeodetic:
        """Geodetic <-> NED about the current origin (home): pymap3d, linearised per 100 m cube (link.geo)."""
        g = self._geo
        if g is None or g.origin != tuple(float(v) for v in self.origin):
            g = self._geo = geo.LocalGeodetic(*self.origin)
        return g

    def _geodetic_of(self, n_m: float, e_m: float) -> tuple[float, float]:
        """lat/lon of a local NED point."""
        lat, lon, _ = self._local_geo().to_geodetic(n_m, e_m, 0.0)
        return lat, lon

    def landed_state(self) -> int:
        g = self.guidance
        if not self.armed or not g.in_air:
            if self.armed and g.mode == Mode.AUTO_TAKEOFF:
                return mavlink.MAV_LANDED_STATE_TAKEOFF
            return mavlink.MAV_LANDED_STATE_ON_GROUND
        if g.mode == Mode.AUTO_LAND:
            return mavlink.MAV_LANDED_STATE_LANDING
        return mavlink.MAV_LANDED_STATE_IN_AIR

    def snapshot(self) -> vp.VehicleSnapshot:
        """Everything the telemetry streams report, now (see VehicleSnapshot)."""
        g, e, s, gps = self.guidance, self.estimate, self.sensor, self.gps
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
        if self.origin is not None:
            # horizontal position/velocity: the INS (INS_ENABLE) or the GPS fix (the report's position
            # source); altitude the barometer
            n, ea = self.gps_ne or (0.0, 0.0)
            lat, lon = (gps.lat_deg, gps.lon_deg) if self.gps_ne else self.origin[:2]
            if self.gps_ne and self._ins_ok():
                (n, ea), (vn, ve) = self.ins.pos_ne, self.ins.vel_ne
                lat, lon = self._geodetic_of(n, ea)
                kw["vel_ned_m_s"] = (vn, ve, gps.vel_n_m_s[2])
            kw.update(lat_deg=lat, lon_deg=lon, alt_amsl_m=self.origin[2] + self.alt_m, pos_ned_m=(n, ea, -self.alt_m),
                      home_lat_deg=self.origin[0], home_lon_deg=self.origin[1], home_alt_amsl_m=self.origin[2])
        o = self.output
        if o is not None:
            pwm = lambda v: int(round(1500 + 500 * max(-1.0, min(1.0, v))))  # noqa: E731
            thr = o.throttle if self.armed else 0.0
            kw.update(servo_us=(pwm(o.swash[0]), pwm(o.swash[1]), int(round(1000 + 1000 * thr)), pwm(o.tail),
                                0, pwm(o.swash[2]), 0, 0),
                      throttle_pct=100.0 * thr,
                      control_vars=tuple(telemetry_selection(o.telemetry, int(self.p["TLM_NVF_SEL"])).items()))
        failing = self.prearm_failure()
        sched = self.scheduler.summary()
        gps_ok = gps is not None and gps.fix_type >= 3 and self.t_us - gps.t_us < GPS_LOST_US
        return vp.VehicleSnapshot(
            t_us=self.t_us, armed=self.armed, custom_mode=int(g.mode),
            system_status=(mavlink.MAV_STATE_CRITICAL if self.armed and (g.gps_lost or self.gcs_lost_since)
                           else mavlink.MAV_STATE_ACTIVE if self.armed else mavlink.MAV_STATE_STANDBY),
            landed_state=self.landed_state(), gps_ok=gps_ok,
            estimator_ok=e is not None and self.est_invalid_since is None,
            prearm_ok=self.armed or failing is None,      # the checks are for arming; once armed they passed
            mission_state=mavlink.MISSION_STATE_COMPLETE if g.mission_done and g.mission else None,
            sched_slips=sum(t["slips"] for t in sched.values()),
            sched_overruns=sum(t["overruns"] for t in sched.values()),
            sim_state=self.truth, **kw)

    def status_line(self) -> str:
        g = self.guidance
        err = (f"{math.hypot(self.gps_ne[0] - g.hold_ne[0], self.gps_ne[1] - g.hold_ne[1]):5.2f} m"
               if self.gps_ne else "no GPS ")
        return (f"{g.mode.name:<12} {'ARMED' if self.armed else 'disarmed':<8} alt {self.alt_m:6.2f} m  "
                f"pos err {err}  est {estimation.EST_TYPE(self.est_type).name}  t {self.t_us / 1e6:7.1f} s")


