"""Flight modes in PX4's custom_mode layout, and the mode messages QGroundControl reads names from.

``custom_mode = main_mode << 16 | sub_mode << 24`` (PX4 ``px4_custom_mode.h``),
because MAVSDK decodes every non-ArduPilot vehicle that way (interfaces.md 4).
HEARTBEAT carries it with ``MAV_MODE_FLAG_CUSTOM_MODE_ENABLED`` in base_mode.

ArduCopter numbers are understood too (:func:`from_arducopter`): a
custom_mode below 65536 can never be PX4's layout (main mode << 16), so
SET_MODE with custom_mode 3 is ArduCopter's AUTO.  In DO_SET_MODE both put a
small number in param2; :func:`from_do_set_mode` tells them apart by the
unused params 4-7: pymavlink's ``set_mode_apm`` (MAVProxy, DroneKit) and
Mission Planner send 0 there, MAVSDK and QGroundControl send NaN ("unset",
as MAVLink says) or a sub mode in param3 (docs/mavlink.md, "Flight modes").
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from enum import IntEnum

from link.mavlink import mavlink

from .fast_pack import fast

MAIN_MANUAL, MAIN_ALTCTL, MAIN_POSCTL, MAIN_AUTO, MAIN_ACRO, MAIN_OFFBOARD, MAIN_STABILIZED = 1, 2, 3, 4, 5, 6, 7
SUB_AUTO_TAKEOFF, SUB_AUTO_LOITER, SUB_AUTO_MISSION, SUB_AUTO_RTL, SUB_AUTO_LAND = 2, 3, 4, 5, 6


def encode(main: int, sub: int = 0) -> int:
    """PX4 custom_mode from main and sub mode."""
    return (main & 0xFF) << 16 | (sub & 0xFF) << 24


def split(custom_mode: int) -> tuple[int, int]:
    """``(main, sub)`` of a PX4 custom_mode."""
    return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF


class Mode(IntEnum):
    """The modes minirotor flies; the value is the custom_mode on the wire."""

    STABILIZED = encode(MAIN_STABILIZED)
    ALTCTL = encode(MAIN_ALTCTL)
    POSCTL = encode(MAIN_POSCTL)
    AUTO_TAKEOFF = encode(MAIN_AUTO, SUB_AUTO_TAKEOFF)
    AUTO_LOITER = encode(MAIN_AUTO, SUB_AUTO_LOITER)
    AUTO_MISSION = encode(MAIN_AUTO, SUB_AUTO_MISSION)
    AUTO_RTL = encode(MAIN_AUTO, SUB_AUTO_RTL)
    AUTO_LAND = encode(MAIN_AUTO, SUB_AUTO_LAND)
    OFFBOARD = encode(MAIN_OFFBOARD)


@dataclass(frozen=True, slots=True)
class ModeInfo:
    mode: Mode
    name: str                 # what QGroundControl shows (PX4's names)
    standard_mode: int        # MAV_STANDARD_MODE
    properties: int = 0       # MAV_MODE_PROPERTY bits


MODE_TABLE: tuple[ModeInfo, ...] = (
    ModeInfo(Mode.STABILIZED, "Stabilized", mavlink.MAV_STANDARD_MODE_NON_STANDARD),
    ModeInfo(Mode.ALTCTL, "Altitude", mavlink.MAV_STANDARD_MODE_ALTITUDE_HOLD),
    ModeInfo(Mode.POSCTL, "Position", mavlink.MAV_STANDARD_MODE_POSITION_HOLD),
    ModeInfo(Mode.AUTO_TAKEOFF, "Takeoff", mavlink.MAV_STANDARD_MODE_TAKEOFF),
    ModeInfo(Mode.AUTO_LOITER, "Hold", mavlink.MAV_STANDARD_MODE_NON_STANDARD),
    ModeInfo(Mode.AUTO_MISSION, "Mission", mavlink.MAV_STANDARD_MODE_MISSION),
    ModeInfo(Mode.AUTO_RTL, "Return", mavlink.MAV_STANDARD_MODE_SAFE_RECOVERY),
    ModeInfo(Mode.AUTO_LAND, "Land", mavlink.MAV_STANDARD_MODE_LAND),
    ModeInfo(Mode.OFFBOARD, "Offboard", mavlink.MAV_STANDARD_MODE_NON_STANDARD,
             mavlink.MAV_MODE_PROPERTY_ADVANCED),
)
# ArduCopter mode numbers (ArduCopter/mode.h) -> the nearest minirotor mode.  GUIDED is where a
# GCS takeoff, DO_REPOSITION or position target flies: AUTO.LOITER (a position target then
# switches to OFFBOARD, :class:`autopilot.services.misc.MiscService`).  LOITER and POSHOLD hold a
# point that the sticks move: POSCTL.
ARDUCOPTER: dict[int, tuple[str, Mode]] = {0: ("STABILIZE", Mode.STABILIZED), 2: ("ALT_HOLD", Mode.ALTCTL),
                   3: ("AUTO", Mode.AUTO_MISSION), 4: ("GUIDED", Mode.AUTO_LOITER),
                   5: ("LOITER", Mode.POSCTL), 6: ("RTL", Mode.AUTO_RTL), 9: ("LAND", Mode.AUTO_LAND),
                   16: ("POSHOLD", Mode.POSCTL)}
GUIDED = 4
# the modes a vehicle set to GUIDED passes through (arming on the ground gives POSCTL, a takeoff
# AUTO.TAKEOFF, a position target OFFBOARD); leaving them ends GUIDED
GUIDED_FAMILY = frozenset({Mode.AUTO_LOITER, Mode.AUTO_TAKEOFF, Mode.OFFBOARD, Mode.POSCTL})
ARDUCOPTER_NAMES = {1: "ACRO", 7: "CIRCLE", 11: "DRIFT", 13: "SPORT", 14: "FLIP", 15: "AUTOTUNE", 17: "BRAKE",
                    18: "THROW", 19: "AVOID_ADSB", 20: "GUIDED_NOGPS", 21: "SMART_RTL", 22: "FLOWHOLD",
                    23: "FOLLOW", 24: "ZIGZAG", 25: "SYSTEMID", 26: "AUTOROTATE", 27: "AUTO_RTL", 28: "TURTLE"}
INFO: dict[Mode, ModeInfo] = {m.mode: m for m in MODE_TABLE}
BY_STANDARD: dict[int, Mode] = {m.standard_mode: m.mode for m in MODE_TABLE
                                if m.standard_mode != mavlink.MAV_STANDARD_MODE_NON_STANDARD}


@functools.lru_cache(maxsize=256)     # every telemetry tick asks (router, misc); a few values ever occur
def decode(custom_mode: int) -> Mode | None:
    """The :class:`Mode` a PX4 custom_mode means, or None.

    Sub modes count only under AUTO (PX4 ignores them elsewhere); AUTO with
    sub mode 0 is taken as AUTO.LOITER (hold).
    """
    main, sub = split(int(custom_mode))
    if main == MAIN_AUTO:
        if sub == 0:
            sub = SUB_AUTO_LOITER
        cm = encode(main, sub)
    else:
        cm = encode(main)
    try:
        return Mode(cm)
    except ValueError:
        return None


PX4_LAYOUT_MIN = 1 << 16            # the smallest custom_mode PX4's layout can produce


def from_arducopter(number: int) -> Mode | None:
    """The :class:`Mode` nearest to ArduCopter's mode ``number``, or None (not mapped)."""
    entry = ARDUCOPTER.get(int(number))
    return None if entry is None else entry[1]


def arducopter_name(number: int) -> str:
    entry = ARDUCOPTER.get(int(number))
    if entry is not None:
        return entry[0]
    name = ARDUCOPTER_NAMES.get(int(number))
    return f"ArduCopter mode {int(number)}" + (f" ({name})" if name else "")


def decode_any(custom_mode: int) -> Mode | None:
    """SET_MODE custom_mode: PX4 layout at or above 65536, an ArduCopter number below it."""
    custom_mode = int(custom_mode)
    if custom_mode < PX4_LAYOUT_MIN:
        return from_arducopter(custom_mode)
    return decode(custom_mode)


def do_set_mode_is_arducopter(param2: float, param3: float, rest: tuple[float, ...]) -> bool:
    """Whether a DO_SET_MODE carries an ArduCopter number in param2 (see the module docstring).

    PX4 senders put a sub mode in param3 or NaN in the unused params 4-7;
    pymavlink's ``set_mode_apm`` and Mission Planner send param3 = 0 and 0.0 in all of 4-7.
    A param2 of 65536 or more is a whole PX4 custom_mode.
    """
    if math.isnan(param2) or param2 >= PX4_LAYOUT_MIN:
        return False
    if math.isnan(param3) or param3 != 0:
        return False
    return bool(rest) and all(not math.isnan(p) and p == 0.0 for p in rest)


def from_do_set_mode(param1: float, param2: float, param3: float,
                     rest: tuple[float, ...] = ()) -> tuple[Mode | None, bool]:
    """MAV_CMD_DO_SET_MODE: param1 base_mode (CUSTOM_MODE_ENABLED), param2 main, param3 sub.

    ``rest`` = params 4-7.  Returns ``(mode or None, read as ArduCopter)``.
    """
    if any(math.isnan(p) for p in (param1, param2)):
        return None, False
    if not int(param1) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return None, False
    if do_set_mode_is_arducopter(param2, param3, rest):
        return from_arducopter(int(param2)), True
    if param2 >= PX4_LAYOUT_MIN:
        return decode(int(param2)), False
    sub = 0 if math.isnan(param3) else int(param3)
    return decode(encode(int(param2), sub)), False


def available_modes_msgs(index: int = 0) -> list:
    """AVAILABLE_MODES: all of them (``index`` 0) or the one with 1-based ``index``; [] if out of range."""
    n = len(MODE_TABLE)
    chosen = range(1, n + 1) if index == 0 else ([index] if 1 <= index <= n else [])
    out = []
    for i in chosen:
        m = MODE_TABLE[i - 1]
        out.append(mavlink.MAVLink_available_modes_message(n, i, m.standard_mode, int(m.mode), m.properties,
                                                           m.name.encode()))
    return out


_CURRENT_MODE = fast(mavlink.MAVLink_current_mode_message)      # streamed at 1 Hz


def current_mode_msg(mode: int, intended: int | None = None):
    """CURRENT_MODE for the active custom_mode (and the one asked for, if it differs)."""
    m = decode(mode)
    std = INFO[m].standard_mode if m is not None else mavlink.MAV_STANDARD_MODE_NON_STANDARD
    return _CURRENT_MODE(std, int(mode), int(mode if intended is None else intended))


def available_modes_monitor_msg(seq: int = 0):
    """AVAILABLE_MODES_MONITOR: ``seq`` changes only when the mode set changes (never, here)."""
    return mavlink.MAVLink_available_modes_monitor_message(seq)
