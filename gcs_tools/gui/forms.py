"""What the page may send, checked before anything goes to the vehicle.

The page runs the same checks (the limits travel to it in the WebSocket's
``hello``), so a bad form sends nothing; the server checks again because a
request can come from elsewhere.  Every failure is a :class:`FormError` whose
text names the field and says why.  Feet appear here because the page's
mission editor and takeoff field are in the report's units (their names say so).
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from link.units import FT_M

from ..mission import MissionItem
from ..modes import MODES

FLOAT32_MAX = struct.unpack("<f", b"\xff\xff\x7f\x7f")[0]
PARAM_NAME_MAX = 16
MISSION_MAX_ITEMS = 100


class FormError(ValueError):
    """A field of a form is not a number, out of range, or unknown."""


@dataclass(frozen=True)
class Limit:
    label: str
    lo: float
    hi: float


# field -> (label with unit, min, max); sent to the page as is
LIMITS: dict[str, Limit] = {
    "lat_deg": Limit("latitude (deg)", -90.0, 90.0),
    "lon_deg": Limit("longitude (deg)", -180.0, 180.0),
    "north_ft": Limit("north of home (ft)", -10000.0, 10000.0),
    "east_ft": Limit("east of home (ft)", -10000.0, 10000.0),
    "alt_ft": Limit("altitude above home (ft)", 0.0, 400.0),       # the small-UAS ceiling
    "hold_s": Limit("hold time (s)", 0.0, 3600.0),
    "takeoff_ft": Limit("takeoff altitude (ft)", 2.0, 390.0),     # MIS_TAKEOFF_ALT 0.5 .. 120 m
}
KINDS = ("waypoint", "takeoff", "land", "rtl")
# PARAM_VALUE.param_type -> the integer range it can carry (MAV_PARAM_TYPE 1..8)
INT_RANGES = {1: (0, 255), 2: (-128, 127), 3: (0, 65535), 4: (-32768, 32767),
              5: (0, 2**32 - 1), 6: (-2**31, 2**31 - 1)}


def number(field: str, raw, limit: Limit | None = None) -> float:
    """``raw`` (a JSON number or its text) as a finite float inside ``limit``; else :class:`FormError`."""
    limit = limit if limit is not None else LIMITS.get(field)
    label = limit.label if limit is not None else field
    if isinstance(raw, bool) or raw is None:
        raise FormError(f"{label}: a number is needed")
    if isinstance(raw, str):
        text = raw.strip()
        try:
            value = float(text)
        except ValueError:
            raise FormError(f"{label}: {raw!r} is not a number") from None
    elif isinstance(raw, (int, float)):
        value = float(raw)
    else:
        raise FormError(f"{label}: a number is needed")
    if not math.isfinite(value):
        raise FormError(f"{label}: {raw!r} is not a finite number")
    if limit is not None and not limit.lo <= value <= limit.hi:
        raise FormError(f"{label}: {value:g} is outside {limit.lo:g} .. {limit.hi:g}")
    return value


def param_value(name: str, raw, param_type: int | None = None) -> float:
    """A parameter's new value: a finite number a REAL32 can hold, an integer for the integer types.

    The vehicle publishes no range for its parameters (COMPONENT_METADATA is
    unsupported), so the range of a gain is the vehicle's to check: it echoes
    the old value and says why in a STATUSTEXT.
    """
    if not name or len(name) > PARAM_NAME_MAX:
        raise FormError(f"parameter name {name!r}: 1 to {PARAM_NAME_MAX} characters")
    if param_type in INT_RANGES:
        lo, hi = INT_RANGES[param_type]
        value = number(name, raw, Limit(name, lo, hi))
        if value != int(value):
            raise FormError(f"{name}: {value:g} is not an integer")
        return value
    return number(name, raw, Limit(name, -FLOAT32_MAX, FLOAT32_MAX))


def mode_name(raw) -> str:
    names = [m.name for m in MODES]
    if raw not in names:
        raise FormError(f"mode {raw!r} is not one of {', '.join(names)}")
    return raw


def mission_items(rows, home) -> list[MissionItem]:
    """The mission editor's rows -> mission items (seq 0 first).

    A row: ``kind`` (waypoint, takeoff, land, rtl); a position either
    ``lat_deg``/``lon_deg`` or ``north_ft``/``east_ft`` from home (waypoints;
    optional for land); ``alt_ft`` above home; ``hold_s`` (waypoints).
    ``home`` (a :class:`gcs_tools.mission.Home`) is needed for offsets.
    """
    from link.geo import ned_to_geodetic

    if not isinstance(rows, list) or not rows:
        raise FormError("the mission has no items")
    if len(rows) > MISSION_MAX_ITEMS:
        raise FormError(f"the mission has {len(rows)} items; at most {MISSION_MAX_ITEMS}")
    items = []
    for i, row in enumerate(rows, start=1):
        if not isinstance(row, dict):
            raise FormError(f"item {i}: not a row")
        kind = row.get("kind")
        if kind not in KINDS:
            raise FormError(f"item {i}: kind {kind!r} is not one of {', '.join(KINDS)}")

        def num(field, _row=row, _i=i):
            try:
                return number(field, _row.get(field))
            except FormError as e:
                raise FormError(f"item {_i}: {e}") from None

        if kind == "rtl":
            items.append(MissionItem.return_to_launch())
            continue
        if kind == "takeoff":
            items.append(MissionItem.takeoff(num("alt_ft") * FT_M))
            continue
        lat = lon = math.nan
        if row.get("north_ft") not in (None, "") or row.get("east_ft") not in (None, ""):
            if home is None:
                raise FormError(f"item {i}: offsets from home need the vehicle's home position (none yet)")
            lat, lon, _ = ned_to_geodetic(num("north_ft") * FT_M, num("east_ft") * FT_M, 0.0,
                                          home.lat_deg, home.lon_deg, home.alt_m)
            lat, lon = float(lat), float(lon)
        elif row.get("lat_deg") not in (None, "") or row.get("lon_deg") not in (None, ""):
            lat, lon = num("lat_deg"), num("lon_deg")
        elif kind == "waypoint":
            raise FormError(f"item {i}: a waypoint needs lat/lon or north/east ft")
        if kind == "land":
            items.append(MissionItem.land(lat, lon))
        else:
            items.append(MissionItem.waypoint(lat, lon, num("alt_ft") * FT_M, hold_s=num("hold_s")))
    return items


def mission_rows(items: list[MissionItem], home) -> list[dict]:
    """Mission items (as downloaded) -> rows for the page, with offsets from home in feet when known."""
    from link.geo import geodetic_to_ned
    from link.mavlink import mavlink

    kinds = {mavlink.MAV_CMD_NAV_WAYPOINT: "waypoint", mavlink.MAV_CMD_NAV_TAKEOFF: "takeoff",
             mavlink.MAV_CMD_NAV_LAND: "land", mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH: "rtl"}
    rows = []
    for seq, it in enumerate(items):
        row = {"seq": seq, "kind": kinds.get(it.command, f"command {it.command}"),
               "alt_ft": _r(it.z / FT_M, 2), "hold_s": _r(it.param1, 2) if it.command == 16 else None,
               "lat_deg": None, "lon_deg": None, "north_ft": None, "east_ft": None}
        if math.isfinite(it.x) and math.isfinite(it.y) and (it.x or it.y) and it.command != 20:
            row["lat_deg"], row["lon_deg"] = round(it.x, 7), round(it.y, 7)
            if home is not None:
                n, e, _ = geodetic_to_ned(it.x, it.y, home.alt_m, home.lat_deg, home.lon_deg, home.alt_m)
                row["north_ft"], row["east_ft"] = _r(n / FT_M, 1), _r(e / FT_M, 1)
        rows.append(row)
    return rows


def _r(v: float, nd: int):
    return round(float(v), nd) if v is not None and math.isfinite(v) else None


def limits_for_page() -> dict:
    return {k: {"label": v.label, "min": v.lo, "max": v.hi} for k, v in LIMITS.items()}
