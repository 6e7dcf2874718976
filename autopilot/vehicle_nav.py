"""Where the vehicle is: GPS fixes in local NED at home, the inertial navigation, the barometric altitude.

A collaborator of :class:`autopilot.vehicle.Vehicle` with its own state.  GPS
fixes go to local NED about home (pymap3d, :mod:`link.geo`); the INS
(:mod:`autopilot.estimation.inertial_nav`) dead-reckons on every sample and is
corrected by the delayed fixes; the barometer is referenced to the mean of
its first samples and averaged over each 12 Hz period (the loop's anti-alias
filter), with the report's variometer (a low-passed climb rate) beside it.
"""
from __future__ import annotations

import math

from autopilot.estimation.inertial_nav import InertialNav, InsGains
from link import geo

BARO_CLIMB_TAU_S = 0.5
BARO_REF_SAMPLES = 60


class Navigation:
    def __init__(self, vehicle):
        self.v = vehicle                   # reads the parameters and the time
        self.gps = None                    # the last finite GpsSample
        self.gps_ne: tuple[float, float] | None = None
        self.gps_d = 0.0
        self.ins = InertialNav(InsGains.from_params(vehicle.p))    # horizontal NED position/velocity (INS_*)
        self._ins_origin: tuple[float, float, float] | None = None
        self.origin: tuple[float, float, float] | None = None   # lat, lon, alt AMSL of the NED origin (home)
        self.baro_ref: float | None = None
        self._baro_acc: list[float] = []
        self._baro_sum, self._baro_n = 0.0, 0
        self.alt_m = 0.0
        self.climb_m_s = 0.0              # GPS, up +
        self.baro_climb_m_s = 0.0         # barometric, up +

    # ---- samples -------------------------------------------------------------------------------

    def baro(self, pressure_alt_m: float) -> None:
        """Every sample: the reference first, then the sum for the next 12 Hz mean."""
        if self.baro_ref is None:
            self._baro_acc.append(pressure_alt_m)
            if len(self._baro_acc) >= BARO_REF_SAMPLES:
                self.baro_ref = sum(self._baro_acc) / len(self._baro_acc)
                self._baro_acc = []
            return
        self._baro_sum += pressure_alt_m - self.baro_ref
        self._baro_n += 1

    def recalibrate_baro(self) -> None:
        self.baro_ref, self._baro_acc = None, []

    def baro_run(self, dt: float) -> None:
        """At each 12 Hz run: the mean altitude since the last run and the variometer."""
        if not self._baro_n:
            return
        alt = self._baro_sum / self._baro_n
        self._baro_sum, self._baro_n = 0.0, 0
        k = dt / (BARO_CLIMB_TAU_S + dt)
        self.baro_climb_m_s += k * ((alt - self.alt_m) / dt - self.baro_climb_m_s)
        self.alt_m = alt

    def on_gps(self, g) -> str | None:
        """A fix; returns "new origin" at the first 3D fix (home), a reason when the sample is dropped,
        else None."""
        if not all(math.isfinite(x) for x in (g.lat_deg, g.lon_deg, g.alt_m, *g.vel_n_m_s)) \
                or not (-90.0 <= g.lat_deg <= 90.0 and -180.0 <= g.lon_deg <= 180.0):
            return "a fix with a non-finite or impossible position: dropped" if g.fix_type >= 3 else None
        self.gps = g
        if g.fix_type < 3:
            return None
        new = self.origin is None
        if new:
            self.origin = (g.lat_deg, g.lon_deg, g.alt_m)
        n, e, d = geo.geodetic_to_ned(g.lat_deg, g.lon_deg, g.alt_m, *self.origin)
        self.gps_ne, self.gps_d = (n, e), d
        if self._ins_origin != self.origin:           # a new NED origin (first fix, set home): start again
            self._ins_origin = self.origin
            self.ins.reset(g.t_us, (n, e), g.vel_n_m_s[:2])
        else:
            self.ins.correct(g.t_us, (n, e), g.vel_n_m_s[:2])
        self.climb_m_s = -g.vel_n_m_s[2]
        return "new origin" if new else None

    def set_home(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> None:
        self.origin = (lat_deg, lon_deg, alt_amsl_m)
        if self.gps is not None:
            self.on_gps(self.gps)

    # ---- what the loops use --------------------------------------------------------------------

    def gps_ok(self) -> bool:
        """A 3D fix no older than FS_GPS_TO."""
        g, v = self.gps, self.v
        return g is not None and g.fix_type >= 3 and 0 <= v.t_us - g.t_us < v.p["FS_GPS_TO"] * 1e6

    def ins_ok(self) -> bool:
        return bool(self.v.p.get("INS_ENABLE", 1)) and self.ins.valid_at(self.v.t_us)

    def pos_vel(self):
        """(pos NED, vel NED) for the position loop: the INS horizontally (INS_ENABLE), else the raw GPS;
        down from the GPS.  (None, None) before the first fix."""
        if self.gps_ne is None:
            return None, None
        vel = self.gps.vel_n_m_s if self.gps is not None else None
        if self.ins_ok():
            (n, e), (vn, ve) = self.ins.pos_ne, self.ins.vel_ne
            return (n, e, self.gps_d), (vn, ve, vel[2] if vel is not None else 0.0)
        return (self.gps_ne[0], self.gps_ne[1], self.gps_d), vel

    def position_ne(self) -> tuple[float, float] | None:
        """Guidance's horizontal position: None without a fresh fix."""
        if not self.gps_ok():
            return None
        return self.ins.pos_ne if self.ins_ok() else self.gps_ne

    def climb(self) -> float:
        """Up +: the GPS climb rate with a fresh fix, else the variometer."""
        return self.climb_m_s if self.gps_ok() else self.baro_climb_m_s
