"""RC_CHANNELS_OVERRIDE as stick input: the channel map, the override timeout, the RC failsafe.

Pure logic (no I/O, no clock): :class:`RcSticks` turns an override into the
same :class:`ManualControl` that MANUAL_CONTROL gives the vehicle, and its
:meth:`RcSticks.tick` says what to do as time passes.

Channel map (ArduPilot's RCMAP_* parameters, 1-based channels, PWM 1000-2000 us,
1500 centre):

===============  =======  =====================================================
RCMAP_ROLL       1        high = roll right          -> ManualControl.roll  -1..1
RCMAP_PITCH      2        low = pitch forward (ArduPilot's sense) -> pitch  -1..1
RCMAP_THROTTLE   3        high = up (collective)     -> throttle 0..1
RCMAP_YAW        4        high = yaw clockwise       -> yaw -1..1
===============  =======  =====================================================

A channel sent as 0 or UINT16_MAX is released: its stick centres (throttle
0.5: hold altitude / hover collective).  The override lapses RC_OVERRIDE_TIME
after the last message: the sticks centre then (ALTCTL holds altitude, POSCTL
the point), and after FS_RC_TIME more the RC failsafe acts (FS_RC_ACT: 1 RTL,
2 land, 0 keep holding) when the vehicle is armed, in the air, in a manual or
assisted mode (STABILIZED, ALTCTL, POSCTL).  A new override ends the failsafe
wait (not the RTL it started).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .vehicle_port import ManualControl, RcOverride

PWM_CENTRE, PWM_HALF = 1500.0, 500.0
STICK_MODES_NAMES = ("STABILIZED", "ALTCTL", "POSCTL")
DEFAULTS = {"RCMAP_ROLL": 1, "RCMAP_PITCH": 2, "RCMAP_THROTTLE": 3, "RCMAP_YAW": 4,
            "RC_OVERRIDE_TIME": 3.0, "FS_RC_TIME": 2.0, "FS_RC_ACT": 1}


def _clip(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


def _p(params, name):
    try:
        v = params[name]
    except (KeyError, TypeError):
        return DEFAULTS[name]
    return DEFAULTS[name] if v is None or not math.isfinite(v) else v


def sticks_from_override(rc: RcOverride, params) -> ManualControl:
    """The four sticks of an override by the RCMAP_* channel map; released channels centred."""
    def ch(name: str) -> int | None:
        i = int(_p(params, name)) - 1
        return rc.channels_us[i] if 0 <= i < len(rc.channels_us) else None

    def centred(us):
        return 0.0 if us is None else _clip((us - PWM_CENTRE) / PWM_HALF, -1.0, 1.0)

    thr = ch("RCMAP_THROTTLE")
    throttle = 0.5 if thr is None else _clip((thr - (PWM_CENTRE - PWM_HALF)) / (2 * PWM_HALF), 0.0, 1.0)
    return ManualControl(rc.t_us, pitch=-centred(ch("RCMAP_PITCH")), roll=centred(ch("RCMAP_ROLL")),
                         throttle=throttle, yaw=centred(ch("RCMAP_YAW")), buttons=0,
                         source_system=rc.source_system)


@dataclass
class Action:
    """What :meth:`RcSticks.tick` asks for: new sticks for the vehicle, a failsafe, a STATUSTEXT."""

    sticks: ManualControl | None = None
    failsafe: str | None = None          # "rtl" | "land" | None
    text: str | None = None


class RcSticks:
    """The override state of one vehicle (see the module docstring); ``params`` maps names to values."""

    def __init__(self, params):
        self.params = params
        self.last: ManualControl | None = None     # the live override's sticks
        self.last_us: int | None = None
        self.lapsed_us: int | None = None          # when the override lapsed (sticks centred)
        self.failsafe_done = False

    def on_override(self, rc: RcOverride) -> ManualControl:
        self.last = sticks_from_override(rc, self.params)
        self.last_us = rc.t_us
        self.lapsed_us = None
        self.failsafe_done = False
        return self.last

    @property
    def idle(self) -> bool:
        """Nothing for :meth:`tick` to do until the next override: none yet, or the last one's failsafe done."""
        return self.last_us is None or self.failsafe_done

    def tick(self, t_us: int, mode_name: str | None, armed: bool, in_air: bool) -> Action:
        """Call every services tick: the live sticks again (fresh time), or the lapse, or the failsafe."""
        if self.last_us is None:
            return Action()
        if self.lapsed_us is None:
            if t_us - self.last_us <= _p(self.params, "RC_OVERRIDE_TIME") * 1e6:
                s = self.last
                return Action(sticks=ManualControl(t_us, s.pitch, s.roll, s.throttle, s.yaw, s.buttons,
                                                   s.source_system))
            self.lapsed_us = t_us
            src = self.last.source_system if self.last is not None else 0
            return Action(sticks=ManualControl(t_us, 0.0, 0.0, 0.5, 0.0, 0, src),
                          text="RC override lapsed: sticks centred")
        if self.failsafe_done or t_us - self.lapsed_us < _p(self.params, "FS_RC_TIME") * 1e6:
            return Action()
        self.failsafe_done = True
        act = int(_p(self.params, "FS_RC_ACT"))
        if not (armed and in_air and mode_name in STICK_MODES_NAMES) or act == 0:
            return Action()
        kind = "land" if act == 2 else "rtl"
        return Action(failsafe=kind, text=f"RC failsafe: {'landing' if kind == 'land' else 'returning to launch'}")
