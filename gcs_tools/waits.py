"""The vehicle states a script waits for, in simulated time (a mixin of :class:`gcs_tools.Vehicle`).

Each is :meth:`Vehicle.wait_until` with a predicate over the telemetry view.
"""
from __future__ import annotations

from link.mavlink import mavlink

from . import modes as _modes


class Waits:
    """wait_armable, wait_altitude, wait_mode, wait_disarmed, wait_landed, wait_item_reached."""

    def wait_armable(self, timeout_sim_s: float = 60.0, timeout_wall_s: float | None = None) -> None:
        """Wait for the pre-arm bit (MAV_SYS_STATUS_PREARM_CHECK) in SYS_STATUS health.

        Raises :class:`Timeout` with the vehicle's last STATUSTEXT (usually its pre-arm complaint).
        """
        self.wait_until(lambda v: v.prearm_ok, timeout_sim_s, timeout_wall_s, what="pre-arm checks to pass")

    def wait_altitude(self, alt_rel_m: float, tol_m: float = 0.5, timeout_sim_s: float = 60.0,
                      timeout_wall_s: float | None = None) -> float:
        """Wait until the altitude above home is within ``tol_m`` of ``alt_rel_m``; return it."""
        def near(v):
            a = v.altitude_rel_m
            return a if a is not None and abs(a - alt_rel_m) <= tol_m else None
        return self.wait_until(near, timeout_sim_s, timeout_wall_s, what=f"altitude {alt_rel_m:g} m +- {tol_m:g}")

    def wait_mode(self, name: str, timeout_sim_s: float = 10.0, timeout_wall_s: float | None = None) -> None:
        want = _modes.mode_by_name(name).name
        self.wait_until(lambda v: v.mode == want, timeout_sim_s, timeout_wall_s, what=f"mode {want}")

    def wait_disarmed(self, timeout_sim_s: float = 120.0, timeout_wall_s: float | None = None) -> None:
        self.wait_until(lambda v: v.armed is False, timeout_sim_s, timeout_wall_s, what="disarmed")

    def wait_landed(self, timeout_sim_s: float = 120.0, timeout_wall_s: float | None = None) -> None:
        """Wait for EXTENDED_SYS_STATE landed_state ON_GROUND (or a disarm when it is not streamed)."""
        def landed(v):
            ls = v.landed_state
            return ls == mavlink.MAV_LANDED_STATE_ON_GROUND if ls is not None else v.armed is False
        self.wait_until(landed, timeout_sim_s, timeout_wall_s, what="landed")

    def wait_item_reached(self, seq: int, timeout_sim_s: float = 120.0, timeout_wall_s: float | None = None) -> None:
        """Wait for MISSION_ITEM_REACHED for item ``seq`` (since the vehicle connected)."""
        self.wait_until(lambda v: seq in v.mission_reached_all, timeout_sim_s, timeout_wall_s,
                        what=f"mission item {seq} reached")
