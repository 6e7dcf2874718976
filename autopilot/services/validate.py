"""One validation layer for every number that enters from a link: declarative field specs, one checker.

Each message or command the services accept has a table of the fields its
handler reads.  A :class:`Num` says what a field may hold:

* ``nan``: NaN is allowed only where MAVLink defines it as "unset / keep
  current" (COMMAND_LONG params, mission item params, x/y "here").  The
  integer "unset" (INT32_MAX in COMMAND_INT / MISSION_ITEM_INT x/y, INT16_MAX
  in MANUAL_CONTROL) is mapped to NaN by the decoders before the check, and
  only there.
* ``lo`` .. ``hi``: the physical range; ``hi_param`` takes the upper bound
  from a parameter (``sym``: the range is -param .. +param), so a ground
  station can see and change it (NAV_ALT_MAX, NAV_DIST_MAX, NAV_SPD_LIM).
* ``special``: values with a MAVLink meaning outside the range (-1 = default).

Anything else (inf, NaN where it means nothing, out of range) is refused
before the vehicle sees it: commands with MAV_RESULT_DENIED, mission items
with MAV_MISSION_INVALID_PARAMn / _X / _Y / _Z (7), the rest with a STATUSTEXT
only (messages without a reply).  The text names the field.  Positions get two
more checks, both against home: the horizontal distance (NAV_DIST_MAX) and
the altitude above home (below NAV_ALT_MAX, above -:data:`ALT_BELOW_HOME_M`).
PARAM_SET is checked against the parameter table (:meth:`ParamDef.check`).
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from link.mavlink import mavlink

from autopilot.params import BY_NAME as PARAM_TABLE

C = mavlink
INF = math.inf
EARTH_RADIUS_M = 6_371_008.8          # mean radius (IUGG): the distance check needs no better
ALT_BELOW_HOME_M = 100.0              # lowest target below home (no terrain data: a physical sanity floor)
ALT_AMSL_MIN_M, ALT_AMSL_MAX_M = -500.0, 10_000.0   # before home is known: the atmosphere a rotor flies in
ACCEL_MAX_M_S2 = 20.0                 # offboard acceleration feed-forward (about 2 g)
YAW_RATE_MAX_RAD_S = 2 * math.pi
ANGLE_MAX = 360.0                     # yaw fields: degrees (or radians) within one turn either way
U8, U16, U24 = 255.0, 65535.0, 16_777_215.0


@dataclass(frozen=True, slots=True)
class Num:
    """What one field may hold (see the module docstring)."""

    label: str
    lo: float = -INF
    hi: float = INF
    nan: bool = True
    hi_param: str | None = None
    sym: bool = False
    special: tuple[float, ...] = ()
    integer: bool = False

    def bounds(self, limits: "Limits") -> tuple[float, float]:
        hi = self.hi if self.hi_param is None else min(self.hi, limits.param(self.hi_param))
        lo = -hi if self.sym else self.lo
        return lo, hi

    def problem(self, v: float, limits: "Limits") -> str | None:
        """None if ``v`` is acceptable, else why not (for the STATUSTEXT)."""
        if v is None or math.isnan(v):
            return None if self.nan else "NaN not allowed"
        if not math.isfinite(v):
            return f"{v} not allowed"
        if v in self.special:
            return None
        lo, hi = self.bounds(limits)
        if not lo <= v <= hi:
            return f"{v:g} outside {lo:g}..{hi:g}"
        if self.integer and v != int(v):
            return f"{v:g} not an integer"
        return None


@dataclass(frozen=True, slots=True)
class Place:
    """The position a spec carries: which fields are lat / lon / altitude, and how the altitude is meant.

    ``alt_frame``: "amsl", "relative" or "frame" (from the message's frame).
    ``here``: NaN lat/lon means "the current position".  ``near_home``: the
    point must lie within NAV_DIST_MAX of home (when home is known).
    """

    lat: str = "x"
    lon: str = "y"
    alt: str = "z"
    alt_frame: str = "frame"
    here: bool = True
    near_home: bool = True
    ceiling: bool = True


@dataclass(frozen=True, slots=True)
class Spec:
    name: str
    fields: Mapping[str, Num] = field(default_factory=dict)
    place: Place | None = None
    place_unless: tuple[str, float] | None = None     # (attribute, value) that makes the position unused


@dataclass(frozen=True, slots=True)
class Refusal:
    """Why a message was refused: the field (attribute) and the text for the STATUSTEXT."""

    field: str
    text: str


class Limits:
    """The context of a check: the parameter values (limits) and home (lat, lon, alt AMSL) if known."""

    def __init__(self, params: Mapping | None = None, home: tuple[float, float, float] | None = None):
        self.params = params
        self.home = home

    def param(self, name: str) -> float:
        v = None
        if self.params is not None:
            try:
                v = self.params.get(name)
            except Exception:  # a mapping without .get
                v = None
        if v is None or not math.isfinite(v):
            v = PARAM_TABLE[name].default
        return float(v)

    @classmethod
    def of(cls, params, snapshot) -> "Limits":
        s = snapshot
        home = None
        if s is not None and s.home_lat_deg is not None and s.home_lon_deg is not None:
            home = (s.home_lat_deg, s.home_lon_deg, s.home_alt_amsl_m if s.home_alt_amsl_m is not None else math.nan)
        return cls(params, home)


def distance_m(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    """Great-circle distance (haversine)."""
    p1, p2 = math.radians(lat1), math.radians(lat2)
    dp, dl = p2 - p1, math.radians(lon2 - lon1)
    a = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2 * EARTH_RADIUS_M * math.asin(min(1.0, math.sqrt(a)))


# -- field kinds used in the tables ---------------------------------------------------------------
def _lat(here: bool = True) -> Num:
    return Num("x (latitude)", -90.0, 90.0, nan=here)


def _lon(here: bool = True) -> Num:
    return Num("y (longitude)", -180.0, 180.0, nan=here)


ALT = Num("z (altitude)", nan=True)                      # the range is checked against home (Place)
YAW_DEG = Num("param4 (yaw)", -ANGLE_MAX, ANGLE_MAX)
SPEED = Num("speed", -1.0, hi_param="NAV_SPD_LIM")       # < 0 (-1): the default speed
RADIUS = Num("param3 (radius)", hi_param="NAV_DIST_MAX", sym=True)
ANY_U8 = dict(lo=0.0, hi=U8, integer=True)
POSITION = Place()


def _opt(label: str, lo: float = 0.0, hi: float = U8, integer: bool = True) -> Num:
    return Num(label, lo, hi, integer=integer)


# -- COMMAND_LONG / COMMAND_INT (attributes of autopilot.services.commands.Command) ---------------------
# Commands with a position read x/y (degrees, NaN = unset) and z; the others read r5/r6 (param5/6 as sent).
COMMANDS: dict[int, Spec] = {
    C.MAV_CMD_COMPONENT_ARM_DISARM: Spec("ARM_DISARM", {
        "p1": Num("param1 (arm)", 0, 1, nan=False, integer=True),
        "p2": Num("param2 (force)", 0, 65535)}),
    C.MAV_CMD_DO_SET_MODE: Spec("DO_SET_MODE", {
        "p1": Num("param1 (base mode)", nan=False, **ANY_U8), "p2": Num("param2 (custom mode)", nan=False, **ANY_U8),
        "p3": _opt("param3 (sub mode)")}),
    C.MAV_CMD_DO_SET_STANDARD_MODE: Spec("DO_SET_STANDARD_MODE", {
        "p1": Num("param1 (standard mode)", nan=False, **ANY_U8)}),
    C.MAV_CMD_NAV_TAKEOFF: Spec("NAV_TAKEOFF", {
        "p1": Num("param1 (pitch)", -90.0, 90.0), "p4": YAW_DEG, "x": _lat(), "y": _lon(), "z": ALT},
        Place(near_home=False)),
    C.MAV_CMD_NAV_LAND: Spec("NAV_LAND", {      # lands where it is: x/y/z are not read, only range-checked
        "p1": Num("param1 (abort alt)", -ALT_BELOW_HOME_M, hi_param="NAV_ALT_MAX"),
        "p2": _opt("param2 (land mode)", 0, 2), "p4": YAW_DEG, "x": _lat(), "y": _lon(), "z": ALT}),
    C.MAV_CMD_NAV_RETURN_TO_LAUNCH: Spec("NAV_RETURN_TO_LAUNCH"),
    C.MAV_CMD_MISSION_START: Spec("MISSION_START", {
        "p1": _opt("param1 (first item)", 0, U16), "p2": _opt("param2 (last item)", -1, U16)}),
    C.MAV_CMD_DO_REPOSITION: Spec("DO_REPOSITION", {
        "p1": Num("param1 (speed)", -1.0, hi_param="NAV_SPD_LIM"), "p2": _opt("param2 (flags)"),
        "p3": Num("param3 (radius)", 0.0, hi_param="NAV_DIST_MAX"), "p4": YAW_DEG,
        "x": _lat(), "y": _lon(), "z": ALT}, POSITION),
    C.MAV_CMD_DO_SET_HOME: Spec("DO_SET_HOME", {
        "p1": _opt("param1 (use current)", 0, 1), "x": _lat(), "y": _lon(), "z": ALT},
        Place(alt_frame="amsl", ceiling=False), ("p1", 1.0)),
    C.MAV_CMD_DO_CHANGE_SPEED: Spec("DO_CHANGE_SPEED", {
        "p1": _opt("param1 (speed type)", 0, 3), "p2": Num("param2 (speed)", 0.0, hi_param="NAV_SPD_LIM",
                                                             special=(-1.0, -2.0)),
        "p3": Num("param3 (throttle)", -2.0, 100.0)}),
    C.MAV_CMD_DO_SET_MISSION_CURRENT: Spec("DO_SET_MISSION_CURRENT", {
        "p1": Num("param1 (item)", 0, U16, nan=False, integer=True), "p2": _opt("param2 (reset)", 0, 1)}),
    C.MAV_CMD_PREFLIGHT_CALIBRATION: Spec("PREFLIGHT_CALIBRATION", {
        "p1": _opt("param1 (gyro)"), "p2": _opt("param2 (mag)"), "p3": _opt("param3 (baro)"),
        "p4": _opt("param4 (radio)"), "r5": _opt("param5 (accel/level)"), "r6": _opt("param6"),
        "z": _opt("param7")}),
    C.MAV_CMD_PREFLIGHT_STORAGE: Spec("PREFLIGHT_STORAGE", {
        "p1": _opt("param1 (params)", -1, 3), "p2": _opt("param2 (mission)", -1, 3)}),
    C.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: Spec("PREFLIGHT_REBOOT_SHUTDOWN", {
        "p1": _opt("param1 (autopilot)", 0, 3), "p2": _opt("param2 (computer)", 0, 3)}),
    C.MAV_CMD_REQUEST_MESSAGE: Spec("REQUEST_MESSAGE", {
        "p1": Num("param1 (message id)", 0, U24, nan=False, integer=True),
        "p2": Num("param2", -1, U24, integer=True)}),
    C.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: Spec("REQUEST_AUTOPILOT_CAPABILITIES", {"p1": _opt("param1", 0, 1)}),
    C.MAV_CMD_REQUEST_PROTOCOL_VERSION: Spec("REQUEST_PROTOCOL_VERSION", {"p1": _opt("param1", 0, 1)}),
    C.MAV_CMD_SET_MESSAGE_INTERVAL: Spec("SET_MESSAGE_INTERVAL", {
        "p1": Num("param1 (message id)", 0, U24, nan=False, integer=True),
        "p2": Num("param2 (interval us)", -1, 1e9)}),
    C.MAV_CMD_GET_MESSAGE_INTERVAL: Spec("GET_MESSAGE_INTERVAL", {
        "p1": Num("param1 (message id)", 0, U24, nan=False, integer=True)}),
    C.MAV_CMD_GET_HOME_POSITION: Spec("GET_HOME_POSITION"),
}

# -- mission items (attributes of autopilot.services.mission_items.MissionItem) --------------------------
MISSION_CODES = {"param1": C.MAV_MISSION_INVALID_PARAM1, "param2": C.MAV_MISSION_INVALID_PARAM2,
                 "param3": C.MAV_MISSION_INVALID_PARAM3, "param4": C.MAV_MISSION_INVALID_PARAM4,
                 "lat_deg": C.MAV_MISSION_INVALID_PARAM5_X, "lon_deg": C.MAV_MISSION_INVALID_PARAM6_Y,
                 "alt_m": C.MAV_MISSION_INVALID_PARAM7}
_ITEM_POS = {"lat_deg": Num("x (latitude)", -90.0, 90.0), "lon_deg": Num("y (longitude)", -180.0, 180.0),
             "alt_m": Num("z (altitude)")}
_ITEM_PLACE = Place("lat_deg", "lon_deg", "alt_m")
_ITEM_YAW = Num("param4 (yaw)", -ANGLE_MAX, ANGLE_MAX)
_ITEM_RADIUS = Num("param3 (radius)", hi_param="NAV_DIST_MAX", sym=True)
MISSION_ITEMS: dict[int, Spec] = {
    C.MAV_CMD_NAV_WAYPOINT: Spec("NAV_WAYPOINT", {
        "param1": Num("param1 (hold s)", 0.0, 86400.0), "param2": Num("param2 (accept radius)", 0.0, hi_param="NAV_DIST_MAX"),
        "param3": Num("param3 (pass radius)", hi_param="NAV_DIST_MAX", sym=True), "param4": _ITEM_YAW,
        **_ITEM_POS}, _ITEM_PLACE),
    C.MAV_CMD_NAV_LOITER_UNLIM: Spec("NAV_LOITER_UNLIM", {"param3": _ITEM_RADIUS, "param4": _ITEM_YAW, **_ITEM_POS},
                                     _ITEM_PLACE),
    C.MAV_CMD_NAV_LOITER_TIME: Spec("NAV_LOITER_TIME", {
        "param1": Num("param1 (time s)", 0.0, 86400.0), "param2": _opt("param2 (heading req)", 0, 1),
        "param3": _ITEM_RADIUS, "param4": Num("param4 (xtrack)", -ANGLE_MAX, ANGLE_MAX), **_ITEM_POS}, _ITEM_PLACE),
    C.MAV_CMD_NAV_LAND: Spec("NAV_LAND", {
        "param1": Num("param1 (abort alt)", -ALT_BELOW_HOME_M, hi_param="NAV_ALT_MAX"),
        "param2": _opt("param2 (land mode)", 0, 2), "param4": _ITEM_YAW, **_ITEM_POS},
        Place("lat_deg", "lon_deg", "alt_m", ceiling=False)),
    C.MAV_CMD_NAV_TAKEOFF: Spec("NAV_TAKEOFF", {"param1": Num("param1 (pitch)", -90.0, 90.0), "param4": _ITEM_YAW,
                                                **_ITEM_POS}, _ITEM_PLACE),
    C.MAV_CMD_NAV_RETURN_TO_LAUNCH: Spec("NAV_RETURN_TO_LAUNCH"),
    C.MAV_CMD_DO_JUMP: Spec("DO_JUMP", {"param1": Num("param1 (target)", 0, U16, nan=False, integer=True),
                                        "param2": Num("param2 (repeat)", -1, U16, integer=True)}),
    C.MAV_CMD_DO_CHANGE_SPEED: Spec("DO_CHANGE_SPEED", {
        "param1": _opt("param1 (speed type)", 0, 3),
        "param2": Num("param2 (speed)", 0.0, hi_param="NAV_SPD_LIM", special=(-1.0, -2.0)),
        "param3": Num("param3 (throttle)", -2.0, 100.0)}),
}

# -- messages without a reply: (attribute, Num, type_mask bit or 0) ------------------------------------------
_XY = Num("position x/y", hi_param="NAV_DIST_MAX", sym=True, nan=False)
_V = Num("velocity", hi_param="NAV_SPD_LIM", sym=True, nan=False)
_A = Num("acceleration", -ACCEL_MAX_M_S2, ACCEL_MAX_M_S2, nan=False)
_TAIL = (("vx", _V, 8), ("vy", _V, 16), ("vz", _V, 32), ("afx", _A, 64), ("afy", _A, 128), ("afz", _A, 256),
         ("yaw", Num("yaw", -2 * math.pi, 2 * math.pi), 1024),
         ("yaw_rate", Num("yaw_rate", -YAW_RATE_MAX_RAD_S, YAW_RATE_MAX_RAD_S), 2048))
MESSAGES: dict[str, tuple] = {
    "SET_POSITION_TARGET_LOCAL_NED": (("x", _XY, 1), ("y", _XY, 2),
                                      ("z", Num("position z", -INF, ALT_BELOW_HOME_M, nan=False), 4), *_TAIL),
    "SET_POSITION_TARGET_GLOBAL_INT": (("lat_int", Num("lat_int", -9e8, 9e8, nan=False), 1),
                                       ("lon_int", Num("lon_int", -1.8e9, 1.8e9, nan=False), 2),
                                       ("alt", Num("alt", nan=False), 4), *_TAIL),
    "MANUAL_CONTROL": tuple((a, Num(a, -1000, 1000, special=(0x7FFF,)), 0) for a in ("x", "y", "z", "r")),
    "RC_CHANNELS_OVERRIDE": tuple((f"chan{i}_raw", Num(f"chan{i}_raw", 500, 2500, special=(0, 0xFFFF, 0xFFFE)), 0)
                                  for i in range(1, 19)),
}


# -- the checks ------------------------------------------------------------------------------------------------
def _fields(obj, fields: Mapping[str, Num], limits: Limits) -> Refusal | None:
    for attr, num in fields.items():
        why = num.problem(getattr(obj, attr), limits)
        if why is not None:
            return Refusal(attr, f"{num.label} {why}")
    return None


def _place(obj, place: Place, limits: Limits, frame: int | None) -> Refusal | None:
    lat, lon, alt = (getattr(obj, a) for a in (place.lat, place.lon, place.alt))
    if math.isnan(lat) != math.isnan(lon) or (math.isnan(lat) and not place.here):
        return Refusal(place.lat, "x/y (position) incomplete")
    home = limits.home
    if place.near_home and home is not None and not math.isnan(lat):
        d, dmax = distance_m(home[0], home[1], lat, lon), limits.param("NAV_DIST_MAX")
        if d > dmax:
            return Refusal(place.lat, f"x/y {d / 1000:.1f} km from home, max {dmax:g} m")
    if math.isnan(alt):
        return None
    kind = place.alt_frame
    if kind == "frame":
        kind = "relative" if frame in (C.MAV_FRAME_GLOBAL_RELATIVE_ALT, C.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT) else "amsl"
    home_alt = home[2] if home is not None and math.isfinite(home[2]) else None
    rel = alt if kind == "relative" else (alt - home_alt if home_alt is not None else None)
    if rel is None:
        if not ALT_AMSL_MIN_M <= alt <= ALT_AMSL_MAX_M:
            return Refusal(place.alt, f"z (altitude) {alt:g} m outside {ALT_AMSL_MIN_M:g}..{ALT_AMSL_MAX_M:g} AMSL")
        return None
    top = limits.param("NAV_ALT_MAX") if place.ceiling else ALT_AMSL_MAX_M
    if not -ALT_BELOW_HOME_M <= rel <= top:
        return Refusal(place.alt, f"z (altitude) {rel:g} m above home outside {-ALT_BELOW_HOME_M:g}..{top:g}")
    return None


def check_spec(spec: Spec, obj, limits: Limits, frame: int | None = None) -> Refusal | None:
    """The first problem with ``obj`` under ``spec``, or None."""
    r = _fields(obj, spec.fields, limits)
    unused = spec.place_unless is not None and getattr(obj, spec.place_unless[0]) == spec.place_unless[1]
    if r is None and spec.place is not None and not unused:
        r = _place(obj, spec.place, limits, frame)
    return r


def check_command(cmd, limits: Limits) -> Refusal | None:
    """A :class:`autopilot.services.commands.Command`; unknown commands pass (they are UNSUPPORTED anyway)."""
    spec = COMMANDS.get(cmd.command)
    if spec is None:
        return None
    r = check_spec(spec, cmd, limits, cmd.frame if cmd.is_int else C.MAV_FRAME_GLOBAL)
    return None if r is None else Refusal(r.field, f"{spec.name}: {r.text}")


def check_mission_item(item, limits: Limits | None = None) -> tuple[int, str | None]:
    """``(MAV_MISSION_RESULT, reason)`` for the numbers of one item (the command itself is checked elsewhere)."""
    spec = MISSION_ITEMS.get(item.command)
    if spec is None:
        return C.MAV_MISSION_ACCEPTED, None
    r = check_spec(spec, item, limits or Limits(), item.frame)
    if r is None:
        return C.MAV_MISSION_ACCEPTED, None
    return MISSION_CODES.get(r.field, C.MAV_MISSION_ERROR), f"item {item.seq} {spec.name}: {r.text}"


def check_message(msg, limits: Limits, home_frame: bool = True) -> Refusal | None:
    """A message without a reply (offboard setpoints, sticks, RC override): the fields its mask does not ignore."""
    t = msg.get_type()
    table = MESSAGES.get(t)
    if table is None:
        return None
    mask = getattr(msg, "type_mask", 0)
    for attr, num, bit in table:
        if bit and mask & bit:
            continue
        why = num.problem(float(getattr(msg, attr)), limits)
        if why is not None:
            return Refusal(attr, f"{t}: {num.label} {why}")
    if t == "SET_POSITION_TARGET_GLOBAL_INT" and not mask & 7:
        pt = _GlobalTarget(msg.lat_int / 1e7, msg.lon_int / 1e7, float(msg.alt))
        r = _place(pt, Place(here=False), limits, msg.coordinate_frame)
        if r is not None:
            return Refusal(r.field, f"{t}: {r.text}")
    if t == "SET_POSITION_TARGET_LOCAL_NED" and not mask & 4 and -msg.z > limits.param("NAV_ALT_MAX"):
        return Refusal("z", f"{t}: position z {-msg.z:g} m up above NAV_ALT_MAX")
    return None


@dataclass(frozen=True, slots=True)
class _GlobalTarget:
    x: float
    y: float
    z: float


def limit_params() -> tuple[str, ...]:
    """The parameters this layer reads its limits from."""
    return ("NAV_ALT_MAX", "NAV_DIST_MAX", "NAV_SPD_LIM")
