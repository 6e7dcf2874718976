"""A synchronous MAVLink ground station for one minirotor vehicle, usable from pytest.

Design
------
One background reader thread (:mod:`gcs_tools.reader`) owns the receive side of the pymavlink
connection.  It keeps the latest copy of every message from the vehicle,
feeds request/response subscriptions, writes the tlog when recording, and
sends the ground station's HEARTBEAT (every 1 s wall or every 0.5 s of
*simulated* time, whichever comes first, so that a vehicle running at 100x
never sees the ground station as lost).  Every public call is synchronous:
it sends, then waits on a condition variable for the answer with a bounded
wall-clock timeout and a bounded number of retries.  Nothing sleeps.

Simulated time
--------------
The vehicle's clock is the plant's (interfaces.md section 3): the
``time_boot_ms`` it puts in ATTITUDE, GLOBAL_POSITION_INT, SYSTEM_TIME, ... is
simulated time.  :attr:`Vehicle.sim_time_s` is the latest of those, and
:meth:`Vehicle.wait_until` measures its timeout in it, with a wall-clock bound
on top so a stalled vehicle cannot hang a test.

Failures are exceptions from :mod:`gcs_tools.errors` that name the MAVLink
result (``MAV_RESULT_DENIED``, ``MAV_MISSION_INVALID_PARAM5_X``) and carry the
vehicle's last STATUSTEXT.
"""
from __future__ import annotations

import collections
import struct
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterable

from link.mavlink import mavlink, mavutil

from .errors import GcsError, NoVehicle, Timeout
from .linkstats import LinkCounter
from ._common import GCS_SYSTEM_ID, _op
from .operations import Operations
from .reader import Reader
from .waits import Waits
from .telemetry import Attitude, LocalPosition, NamedValue, Position, StatusText, TelemetryView, Truth

DEFAULT_URL = "udpin:127.0.0.1:14550"
GCS_COMPONENT_ID = mavlink.MAV_COMP_ID_MISSIONPLANNER


class _Subscription:
    """Messages of some types, queued by the reader thread for one waiting caller."""

    def __init__(self, types: Iterable[str], maxlen: int | None = None):
        self.types = frozenset(types)
        self.queue: collections.deque = collections.deque(maxlen=maxlen)


class Vehicle(Reader, Operations, TelemetryView, Waits):
    """One vehicle (system ``target_system``, component 1) over one pymavlink connection.

    Build it with :meth:`connect`.  Use it as a context manager, or call
    :meth:`close`; either stops the reader thread and closes the socket.
    """

    # ---- lifetime ----------------------------------------------------------------------
    def __init__(self, conn, target_system: int, target_component: int = 1):
        self._conn = conn
        self.target_system = target_system
        self.target_component = target_component
        self._cond = threading.Condition(threading.RLock())
        self._send_lock = threading.Lock()
        self._subs: list[_Subscription] = []
        self._latest: dict[str, object] = {}
        self._counts: collections.Counter = collections.Counter()
        self._rx_total = 0
        self.link_stats = LinkCounter()     # frames received and lost on this link, all types, all senders
        self._sim_time_s: float | None = None
        self._statustexts: collections.deque = collections.deque(maxlen=200)
        self._named: dict[str, NamedValue] = {}
        self._chunks: dict[int, dict[int, str]] = {}
        self._reached: list[int] = []
        self._truth: Truth | None = None
        self._tlog = None
        self._tlog_lock = threading.Lock()
        self._stop = threading.Event()
        self._last_hb_wall = -1e9
        self._last_hb_sim: float | None = None
        self._reader_error: BaseException | None = None
        self.params: dict[str, float] = {}
        self._lockstep = None           # gcs_tools.lockstep.ScriptLockstep once lockstep() is called
        self._thread = threading.Thread(target=self._run, name=f"gcs-reader-{target_system}", daemon=True)

    @classmethod
    def open(cls, url: str = DEFAULT_URL, *, target_system: int | None = None,
             source_system: int = GCS_SYSTEM_ID, source_component: int = GCS_COMPONENT_ID,
             tlog: str | Path | None = None) -> "Vehicle":
        """Open ``url`` and start the reader thread, without waiting for the vehicle.

        Use :meth:`wait_connected` next.  This lets a caller bind a ``udpin``
        port before it starts the process that will send to it.
        """
        try:
            if url.startswith("tcp:"):
                conn = mavutil.mavlink_connection(url, source_system=source_system, source_component=source_component,
                                                  autoreconnect=False, retries=0)
            else:
                conn = mavutil.mavlink_connection(url, source_system=source_system, source_component=source_component)
        except (OSError, ValueError, TypeError) as e:
            raise NoVehicle(f"cannot open {url}: {getattr(e, 'strerror', None) or e}") from None
        except Exception as e:  # pymavlink raises bare Exceptions for bad URLs
            raise NoVehicle(f"cannot open {url}: {e}") from None
        return cls.over(conn, url=url, target_system=target_system, tlog=tlog)

    @classmethod
    def over(cls, conn, *, url: str = "memory", target_system: int | None = None,
             tlog: str | Path | None = None) -> "Vehicle":
        """A ground station on an open pymavlink connection (e.g. link.inprocess.MemoryConnection)."""
        try:
            conn.mav.robust_parsing = True
        except AttributeError:
            pass
        v = cls(conn, target_system or 0)
        v._want_system, v.url = target_system, url
        if tlog is not None:
            v.record(tlog)
        v._thread.start()
        return v

    @classmethod
    def connect(cls, url: str = DEFAULT_URL, timeout_s: float = 10.0, *, target_system: int | None = None,
                source_system: int = GCS_SYSTEM_ID, source_component: int = GCS_COMPONENT_ID,
                tlog: str | Path | None = None) -> "Vehicle":
        """Open ``url`` (pymavlink style) and wait for a HEARTBEAT from an autopilot component 1.

        Parameters
        ----------
        url : str
            ``udpin:127.0.0.1:14550`` (listen where the vehicle sends; default),
            ``udpout:HOST:PORT``, ``tcp:HOST:PORT``, a serial device, ...
        timeout_s : float
            Wall-clock bound on the wait for the first HEARTBEAT.
        target_system : int, optional
            Only accept this system id (default: the first vehicle heard).
        tlog : path, optional
            Start recording every message to this tlog right away.

        Raises
        ------
        NoVehicle
            The URL cannot be opened, or no HEARTBEAT within ``timeout_s``.
        """
        v = cls.open(url, target_system=target_system, source_system=source_system,
                     source_component=source_component, tlog=tlog)
        try:
            v.wait_connected(timeout_s)
        except BaseException:
            v.close()
            raise
        return v

    def wait_connected(self, timeout_s: float) -> None:
        """Wait (wall) for the first HEARTBEAT from an autopilot component 1; raise :class:`NoVehicle`."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while self.target_system == 0 or "HEARTBEAT" not in self._latest:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise NoVehicle(f"no vehicle on {getattr(self, 'url', '?')}: no HEARTBEAT from an autopilot "
                                    f"within {timeout_s:g} s")
                self._cond.wait(min(left, 0.2))

    @property
    def connected(self) -> bool:
        with self._cond:
            return self.target_system != 0 and "HEARTBEAT" in self._latest

    def close(self) -> None:
        """Stop the reader thread (bounded join), stop recording, close the connection."""
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)
        self.stop_recording()
        if self._lockstep is not None:          # after the tlog closed: the record ends at the last hold
            self._lockstep.release()
        try:
            self._conn.close()
        except Exception:
            pass

    def __enter__(self) -> "Vehicle":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---- sending and waiting -----------------------------------------------------------
    def send(self, msg) -> None:
        """Send one pymavlink message (packed with this ground station's ids) and log it."""
        with self._send_lock:
            self._conn.mav.send(msg)
        self._log(msg)

    @contextmanager
    def _subscribe(self, *types: str, maxlen: int | None = None):
        sub = _Subscription(types, maxlen)
        with self._cond:
            self._subs.append(sub)
        try:
            yield sub
        finally:
            with self._cond:
                self._subs.remove(sub)

    def listen(self, *types: str, maxlen: int = 10000):
        """Queue every later message of ``types`` (oldest dropped past ``maxlen``); take them with :meth:`drain`."""
        return self._subscribe(*types, maxlen=maxlen)

    def drain(self, sub: _Subscription) -> list:
        """Every message queued for a :meth:`listen` subscription since the last drain, oldest first."""
        with self._cond:
            out = list(sub.queue)
            sub.queue.clear()
        return out

    def _next(self, sub: _Subscription, timeout_s: float, match: Callable | None = None):
        """Next queued message of ``sub`` satisfying ``match`` within ``timeout_s`` wall, or None."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                while sub.queue:
                    m = sub.queue.popleft()
                    if match is None or match(m):
                        return m
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._cond.wait(left)

    def _failure_text(self, since_wall: float, grace_s: float = 0.25) -> str | None:
        """The vehicle's STATUSTEXT explaining a failure.

        One sent after ``since_wall`` (the failing request), waiting up to
        ``grace_s`` for it to arrive; else the last one sent since the current
        operation began; else None, so that an old, unrelated message is never blamed.
        """
        deadline = time.monotonic() + grace_s
        with self._cond:
            while True:
                recent = [s for s in self._statustexts if s.wall_s >= since_wall]
                if recent:
                    return recent[-1].text
                left = deadline - time.monotonic()
                if left <= 0:
                    return self._recent_text()
                self._cond.wait(left)

    def _recent_text(self) -> str | None:
        """The last STATUSTEXT received since the current API operation began (5 s outside one)."""
        t0 = getattr(_op, "t0", None)
        if t0 is None:
            t0 = time.monotonic() - 5.0
        with self._cond:
            if self._statustexts and self._statustexts[-1].wall_s >= t0:
                return self._statustexts[-1].text
        return None

    # ---- simulated time and waits ------------------------------------------------------
    @property
    def sim_time_s(self) -> float | None:
        """The vehicle's simulated time since boot (s), from its latest ``time_boot_ms``."""
        return self._sim_time_s

    def wait_until(self, predicate: Callable[["Vehicle"], object], timeout_sim_s: float,
                   timeout_wall_s: float | None = None, *, what: str | None = None, raise_on_timeout: bool = True):
        """Wait until ``predicate(self)`` is truthy; return its value.

        Re-evaluated on every message from the vehicle.  Times out after
        ``timeout_sim_s`` seconds of the vehicle's *simulated* time, or after
        ``timeout_wall_s`` of wall time (default ``2 * timeout_sim_s + 10``),
        whichever comes first: raises :class:`Timeout` (or returns the falsy
        value with ``raise_on_timeout=False``).

        Example: ``v.wait_until(lambda v: (v.altitude_rel_m or 0) > 9, timeout_sim_s=60)``.
        """
        if self._lockstep is not None:
            return self._lockstep.wait_until(predicate, timeout_sim_s, timeout_wall_s, what, raise_on_timeout)
        if timeout_wall_s is None:
            timeout_wall_s = 2.0 * timeout_sim_s + 10.0
        wall0 = time.monotonic()
        sim0 = self._sim_time_s
        seen = -1
        while True:
            value = predicate(self)
            if value:
                return value
            with self._cond:
                sim = self._sim_time_s
                if sim is not None and sim0 is None:
                    sim0 = sim
                sim_el = (sim - sim0) if (sim is not None and sim0 is not None) else 0.0
                wall_el = time.monotonic() - wall0
                if sim_el < -1.0:       # the vehicle rebooted: restart the simulated clock
                    sim0, sim_el = sim, 0.0
                if sim_el >= timeout_sim_s or wall_el >= timeout_wall_s:
                    if not raise_on_timeout:
                        return value
                    label = what or getattr(predicate, "__name__", "condition")
                    last = self._statustexts[-1].text if self._statustexts else None
                    raise Timeout(f"timed out waiting for {label} after {sim_el:.1f} s simulated "
                                  f"({wall_el:.1f} s wall; limits {timeout_sim_s:g} s / {timeout_wall_s:g} s)",
                                  statustext=last)
                if self._rx_total == seen:
                    self._cond.wait(min(0.1, timeout_wall_s - wall_el))
                seen = self._rx_total

    def wait_sim_s(self, duration_s: float, timeout_wall_s: float | None = None) -> float:
        """Let ``duration_s`` seconds of simulated time pass (bounded in wall time); return the sim time."""
        if self._lockstep is not None:
            return self._lockstep.advance(duration_s)
        if self._sim_time_s is None:     # no time-stamped message yet: the clock starts with the first
            self.wait_until(lambda v: v.sim_time_s is not None, 1.0, timeout_wall_s or 10.0,
                            what="the vehicle's first time-stamped message")
        t0 = self._sim_time_s
        self.wait_until(lambda v: v.sim_time_s is not None and v.sim_time_s - t0 >= duration_s,
                        duration_s + 1.0, timeout_wall_s, what=f"{duration_s:g} s of simulated time")
        return self._sim_time_s

    def wait_for_update(self, timeout_s: float) -> bool:
        """Block until any new message arrives (or ``timeout_s`` wall); True if one did."""
        with self._cond:
            n = self._rx_total
            return self._cond.wait_for(lambda: self._rx_total != n, timeout=timeout_s)

    def lockstep(self, step_s: float = 0.1) -> "Vehicle":
        """Hold simulated time while the script decides; every wait then runs it in ``step_s`` steps
        (gcs_tools.lockstep), so a flight repeats bit for bit.  Returns self."""
        from .lockstep import ScriptLockstep
        self._lockstep = ScriptLockstep(self, step_s)
        return self

    @property
    def lockstep_time_s(self) -> float | None:
        return None if self._lockstep is None else self._lockstep.time_s   # the held time under lockstep()

    # ---- recording ---------------------------------------------------------------------
    def record(self, path: str | Path) -> None:
        """Record every message received and sent, from now on, to a tlog at ``path``.

        The tlog is pymavlink's: each frame preceded by a big-endian 64-bit
        wall-clock timestamp in microseconds (readable by ``mavlogdump.py``).
        """
        f = open(path, "wb")
        with self._tlog_lock:
            old, self._tlog = self._tlog, f
        if old is not None:
            old.close()

    def stop_recording(self) -> None:
        with self._tlog_lock:
            f, self._tlog = self._tlog, None
        if f is not None:
            f.close()

    @property
    def recording(self) -> bool:
        return self._tlog is not None

    def _log(self, msg) -> None:
        if self._tlog is None:
            return
        buf = msg.get_msgbuf()
        if not buf:
            return
        with self._tlog_lock:
            if self._tlog is not None:
                self._tlog.write(struct.pack(">Q", int(time.time() * 1e6)) + bytes(buf))

__all__ = ["Vehicle", "Attitude", "Position", "LocalPosition", "Truth", "NamedValue", "StatusText",
           "DEFAULT_URL", "GcsError"]
