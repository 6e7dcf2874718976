"""Scripts that act at a defined simulated time: the ground-station side of the script lockstep.

``v.lockstep(step_s=0.1)`` makes the vehicle hold simulated time whenever the
script is not waiting (autopilot/services/hold.py has the protocol).  From
then on every wait of :class:`gcs_tools.Vehicle` advances simulated time
itself, in steps of ``step_s``: "run until T, hold, look at the telemetry,
decide".  A command is therefore always handled at a barrier time that
depends only on telemetry, never on how fast the machine is, and the same
script on the same seed flies the same trajectory, bit for bit, at any load.

The vehicle's clock here is the barrier time (``v.lockstep_time_s``): every
telemetry message up to it has arrived when a wait returns.
"""
from __future__ import annotations

import time

from link.mavlink import mavlink

from .errors import NoVehicle, Timeout

MAV_CMD_SIM_RUN_UNTIL = mavlink.MAV_CMD_USER_1
RELEASE_MS = 2**31 - 1
CHUNK_MS = 1000            # longest single run: bounds the telemetry burst the reader must take at once
ANSWER_S = 1.0             # wall seconds for the immediate IN_PROGRESS before a re-send
RETRIES = 5


class ScriptLockstep:
    """The barrier clock of one :class:`gcs_tools.Vehicle`."""

    def __init__(self, vehicle, step_s: float = 0.1, wall_s_per_sim_s: float = 2.0):
        if step_s <= 0:
            raise ValueError("lockstep step_s must be > 0")
        self.v = vehicle
        self.step_ms = max(1, int(round(step_s * 1000)))
        self.wall_s_per_sim_s = wall_s_per_sim_s
        self.t_ms = self.run_until(0)          # held now: at 0 before the first sample, else where it is

    @property
    def time_s(self) -> float:
        return self.t_ms / 1000.0

    def run_until(self, target_ms: int) -> int:
        """Let simulated time run to ``target_ms`` and hold; return the held time (ms since boot)."""
        v = self.v
        wall_bound = 30.0 + self.wall_s_per_sim_s * max(0, target_ms - getattr(self, "t_ms", 0)) / 1000.0

        def ours(ack):
            return ack.command == MAV_CMD_SIM_RUN_UNTIL
        with v._subscribe("COMMAND_ACK") as sub:
            for _ in range(RETRIES):
                v.send(self._message(target_ms))
                ack = v._next(sub, ANSWER_S, ours)
                if ack is None:
                    continue                     # lost or slow: the command is idempotent, send it again
                deadline = time.monotonic() + wall_bound
                while ack is not None and not (ack.result == mavlink.MAV_RESULT_ACCEPTED
                                               and ack.result_param2 >= target_ms - 50):
                    if ack.result not in (mavlink.MAV_RESULT_IN_PROGRESS, mavlink.MAV_RESULT_ACCEPTED):
                        raise Timeout(f"the vehicle refused to run until {target_ms} ms (result {ack.result}); "
                                      "is it an autopilot with the script lockstep?")
                    ack = self._next_alive(sub, deadline, ours)
                if ack is None:
                    raise Timeout(f"simulated time did not reach {target_ms / 1000:.3f} s within {wall_bound:.0f} s "
                                  "wall", statustext=v._recent_text())
                self.t_ms = int(ack.result_param2)
                return self.t_ms
        raise Timeout(f"no answer to run-until {target_ms} ms after {RETRIES} attempts")

    def _next_alive(self, sub, deadline: float, match):
        """The next matching message before ``deadline``; :class:`NoVehicle` as soon as the simulator is gone."""
        sim = getattr(self.v, "processes", None)
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            m = self.v._next(sub, min(left, 0.5), match)
            if m is not None:
                return m
            if sim is not None and not sim.alive():
                raise NoVehicle("the simulator stopped while the script waited for simulated time")

    def _message(self, target_ms: int):
        v = self.v
        return mavlink.MAVLink_command_int_message(v.target_system, v.target_component, 0, MAV_CMD_SIM_RUN_UNTIL,
                                                   0, 0, 0, 0, 0, 0, int(target_ms), 0, 0)

    def release(self) -> None:
        """Let the simulation run freely again (no answer awaited)."""
        try:
            self.v.send(self._message(RELEASE_MS))
        except OSError:
            pass

    def advance(self, duration_s: float) -> float:
        """Run exactly ``duration_s`` of simulated time (in chunks); return the held time in seconds."""
        end = self.t_ms + int(round(duration_s * 1000))
        while self.t_ms < end - 1:
            self.run_until(min(end, self.t_ms + CHUNK_MS))
        return self.time_s

    def wait_until(self, predicate, timeout_sim_s: float, timeout_wall_s: float | None, what: str | None,
                   raise_on_timeout: bool):
        """``Vehicle.wait_until`` in simulated-time steps: the predicate is asked at every barrier."""
        end = self.t_ms + int(round(timeout_sim_s * 1000))
        if timeout_wall_s is None:
            timeout_wall_s = 60.0 + self.wall_s_per_sim_s * timeout_sim_s
        wall0 = time.monotonic()
        while True:
            value = predicate(self.v)
            if value:
                return value
            wall_el = time.monotonic() - wall0
            if self.t_ms >= end or wall_el >= timeout_wall_s:
                if not raise_on_timeout:
                    return value
                label = what or getattr(predicate, "__name__", "condition")
                raise Timeout(f"timed out waiting for {label} after {timeout_sim_s:g} s simulated "
                              f"(lockstep, at t={self.time_s:.2f} s; {wall_el:.1f} s wall)",
                              statustext=self.v.last_statustext)
            self.run_until(min(end, self.t_ms + self.step_ms))
