"""Geodesy shared by the plant and the autopilot: local NED frames and the geomagnetic field.

Both come from maintained libraries (interfaces.md section 5): pymap3d for
WGS-84 geodetic <-> local NED, pygeomag (the World Magnetic Model) for the
field.  The field is evaluated at a fixed epoch, not today's date, so runs are
reproducible; plant and autopilot use the same epoch and so the same model.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pymap3d
from pygeomag import GeoMag

from link.defaults import DEFAULT_HOME  # noqa: F401  the report's flight-test field, re-exported

WMM_EPOCH_YEAR = 2026.0


@lru_cache(maxsize=1)
def _wmm() -> GeoMag:
    return GeoMag()


@lru_cache(maxsize=64)
def _field(lat_deg: float, lon_deg: float, alt_m: float, year: float) -> tuple[float, float, float]:
    r = _wmm().calculate(glat=lat_deg, glon=lon_deg, alt=alt_m / 1000.0, time=year,
                         allow_date_outside_lifespan=True)
    return (r.x, r.y, r.z)


def magnetic_field_ned_nt(lat_deg: float, lon_deg: float, alt_m: float,
                          year: float = WMM_EPOCH_YEAR) -> np.ndarray:
    """Geomagnetic field (north, east, down) in nT at a WGS-84 point (WMM)."""
    return np.array(_field(round(lat_deg, 4), round(lon_deg, 4), round(alt_m, 0), year))


def declination_rad(lat_deg: float, lon_deg: float, alt_m: float = 0.0,
                    year: float = WMM_EPOCH_YEAR) -> float:
    """Magnetic declination D (east positive): true heading = magnetic heading + D (erratum E12)."""
    n, e, _ = magnetic_field_ned_nt(lat_deg, lon_deg, alt_m, year)
    return math.atan2(e, n)


def geodetic_to_ned(lat_deg, lon_deg, alt_m, lat0_deg, lon0_deg, alt0_m) -> np.ndarray:
    """WGS-84 point -> local NED (m) about the origin (lat0, lon0, alt0)."""
    n, e, d = pymap3d.geodetic2ned(lat_deg, lon_deg, alt_m, lat0_deg, lon0_deg, alt0_m)
    return np.array([float(n), float(e), float(d)])


def ned_to_geodetic(n_m, e_m, d_m, lat0_deg, lon0_deg, alt0_m) -> tuple[float, float, float]:
    """Local NED (m) about the origin -> WGS-84 (lat deg, lon deg, alt m)."""
    lat, lon, alt = pymap3d.ned2geodetic(n_m, e_m, d_m, lat0_deg, lon0_deg, alt0_m)
    return float(lat), float(lon), float(alt)


def parse_home(text: str) -> tuple[float, float, float, float]:
    """``LAT,LON,ALT_M,HEADING_DEG`` (the ``--home`` option) -> tuple, with a clear error."""
    parts = text.split(",")
    if len(parts) != 4:
        raise ValueError(f"--home wants LAT,LON,ALT_M,HEADING_DEG, got {text!r}")
    lat, lon, alt, hdg = (float(p) for p in parts)
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise ValueError(f"--home latitude/longitude out of range: {text!r}")
    return lat, lon, alt, hdg


class LocalGeodetic:
    """Local NED (m) about an origin <-> WGS-84, at a few microseconds a conversion (pymap3d: ~400 us).

    Space is cut into cubes of ``cell_m``; in each, the conversion is pymap3d's
    at the cube's centre plus its first-order Taylor term (the Jacobian from
    pymap3d by central differences over +-1 m), worked out once per cube the
    vehicle visits.  Within a 100 m cube the neglected second-order term is
    under 1e-8 deg (1 mm) and 1 mm of altitude (tests/link/test_geo_local.py,
    pymap3d the reference).  Each result depends on its input only, not on
    the order of calls.
    """

    def __init__(self, lat0_deg: float, lon0_deg: float, alt0_m: float, cell_m: float = 100.0):
        self.origin = (float(lat0_deg), float(lon0_deg), float(alt0_m))
        self.cell_m = float(cell_m)
        self._cells: dict[tuple[int, int, int], tuple] = {}

    def _cell(self, key: tuple[int, int, int]) -> tuple:
        c = self._cells.get(key)
        if c is None:
            if len(self._cells) > 4096:
                self._cells.clear()
            lat0, lon0, alt0 = self.origin
            centre = tuple(k * self.cell_m for k in key)
            g0 = pymap3d.ned2geodetic(*centre, lat0, lon0, alt0)
            jac = []                                  # d(lat, lon, alt) / d(n, e, d)
            for axis in range(3):
                hi = list(centre)
                lo = list(centre)
                hi[axis] += 1.0
                lo[axis] -= 1.0
                gh = pymap3d.ned2geodetic(*hi, lat0, lon0, alt0)
                gl = pymap3d.ned2geodetic(*lo, lat0, lon0, alt0)
                jac.append(tuple((float(a) - float(b)) / 2.0 for a, b in zip(gh, gl)))
            (a, d, g), (b, e, h), (c_, f, i) = jac     # columns: d/dn, d/de, d/dd
            det = a * (e * i - f * h) - b * (d * i - f * g) + c_ * (d * h - e * g)
            inv = ((e * i - f * h) / det, (c_ * h - b * i) / det, (b * f - c_ * e) / det,
                   (f * g - d * i) / det, (a * i - c_ * g) / det, (c_ * d - a * f) / det,
                   (d * h - e * g) / det, (b * g - a * h) / det, (a * e - b * d) / det)
            c = (centre, tuple(float(v) for v in g0), (a, b, c_, d, e, f, g, h, i), inv)
            self._cells[key] = c
        return c

    def _key(self, n: float, e: float, d: float) -> tuple[int, int, int]:
        s = self.cell_m
        return (round(n / s), round(e / s), round(d / s))

    def to_geodetic(self, n_m: float, e_m: float, d_m: float) -> tuple[float, float, float]:
        """Local NED -> (lat deg, lon deg, alt m): :func:`ned_to_geodetic` about the origin."""
        (cn, ce, cd), (lat, lon, alt), j, _ = self._cell(self._key(n_m, e_m, d_m))
        dn, de, dd = n_m - cn, e_m - ce, d_m - cd
        return (lat + j[0] * dn + j[1] * de + j[2] * dd, lon + j[3] * dn + j[4] * de + j[5] * dd,
                alt + j[6] * dn + j[7] * de + j[8] * dd)

    def to_ned(self, lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, float, float]:
        """WGS-84 -> local NED: :func:`geodetic_to_ned` about the origin."""
        key = (0, 0, 0)
        for _ in range(3):                 # the cube of the point: from the origin's, then the point's own
            (cn, ce, cd), (lat, lon, alt), _, k = self._cell(key)
            dl, dg, da = lat_deg - lat, lon_deg - lon, alt_m - alt
            ned = (cn + k[0] * dl + k[1] * dg + k[2] * da, ce + k[3] * dl + k[4] * dg + k[5] * da,
                   cd + k[6] * dl + k[7] * dg + k[8] * da)
            new = self._key(*ned)
            if new == key:
                break
            key = new
        return ned
