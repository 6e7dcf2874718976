"""Progress and result of one sensor calibration, as a ground station sees it.

The vehicle is told with MAV_CMD_PREFLIGHT_CALIBRATION (param1 = 1 gyro,
param2 = 1 magnetometer, param5 = 2 level) and says how it went in
STATUSTEXT (and, for the magnetometer, a final COMMAND_ACK after
IN_PROGRESS).  Progress is measured here from what the vehicle streams:
simulated time for the gyro's 2 s average, the heading actually turned for
the magnetometer (a 400 deg spin in the hover, a hand rotation of 360 deg on
the ground).
"""
from __future__ import annotations

import math

from link.units import wrap_pi

GYRO_S = 2.0                          # the vehicle averages the gyro this long (simulated)
MAG_SPIN_DEG = 400.0                  # the hover spin the vehicle flies for its magnetometer fit
MAG_GROUND_DEG = 360.0
# STATUSTEXT beginnings (lower case) that end a calibration: kind -> (success, failure)
RESULTS = {
    "gyro": (("gyro calibrated",), ("gyro calibration failed",)),
    "mag": (("mag calibration done",), ("mag calibration failed",)),
    "level": (("level:", "level calibrated", "level calibration done"), ("level calibration failed",)),
}
PARAMS = {"gyro": (1, 0, 0, 0, 0, 0, 0), "mag": (0, 1, 0, 0, 0, 0, 0), "level": (0, 0, 0, 0, 2, 0, 0)}


class CalibrationTracker:
    """One calibration at a time: ``idle`` -> ``running`` -> ``done`` | ``failed``."""

    def __init__(self):
        self.kind: str | None = None
        self.state = "idle"
        self.text = ""
        self.progress: float | None = None
        self._t0 = None
        self._yaw_prev = None
        self._turned_deg = 0.0
        self._in_air = False
        self._worded = False

    def start(self, kind: str, t_sim: float | None, yaw_rad: float | None, in_air: bool) -> None:
        self.kind, self.state, self.progress = kind, "running", 0.0
        self.text = "sent"
        self._t0, self._yaw_prev, self._turned_deg, self._in_air = t_sim, yaw_rad, 0.0, in_air
        self._worded = False

    def command_result(self, ok: bool, text: str | None) -> None:
        """The COMMAND_ACK (final for the magnetometer; the first for the others)."""
        if self.state != "running":
            return
        if not ok:
            self.state, self.text, self.progress = "failed", text or "refused", None
        elif self.kind == "mag" and text and "accepted" in text:
            self.state, self.progress = "done", 1.0

    def on_attitude(self, t_sim: float, yaw_rad: float) -> None:
        if self.state != "running":
            return
        if self.kind == "gyro" and self._t0 is not None:
            self.progress = min(1.0, max(0.0, (t_sim - self._t0) / GYRO_S))
        elif self.kind == "mag":
            if self._yaw_prev is not None:
                self._turned_deg += abs(math.degrees(float(wrap_pi(yaw_rad - self._yaw_prev))))
            self._yaw_prev = yaw_rad
            goal = MAG_SPIN_DEG if self._in_air else MAG_GROUND_DEG
            self.progress = min(1.0, self._turned_deg / goal)

    def on_statustext(self, text: str) -> None:
        # the result's words may come just after the final COMMAND_ACK: still taken then
        if self.kind is None or not (self.state == "running" or (self.state == "done" and not self._worded)):
            return
        low = text.lower()
        ok, bad = RESULTS[self.kind]
        if any(low.startswith(p) for p in ok + bad):
            self._worded = True
        if any(low.startswith(p) for p in ok):
            self.state, self.text, self.progress = "done", text, 1.0
        elif any(low.startswith(p) for p in bad):
            self.state, self.text = "failed", text
        elif self.state == "running" and (self.kind in low or low.startswith("calibration spin")):
            self.text = text                  # the vehicle's own progress words

    def as_dict(self) -> dict | None:
        if self.kind is None:
            return None
        return {"kind": self.kind, "state": self.state, "text": self.text,
                "progress": None if self.progress is None else round(self.progress, 3),
                "turned_deg": round(self._turned_deg, 1) if self.kind == "mag" else None}
