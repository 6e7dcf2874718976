"""The reader thread of :class:`gcs_tools.vehicle.Vehicle`: what it does with every frame that arrives.

It owns the receive side of the connection: it reads whole datagrams (or
stream chunks), counts every frame (``link_stats``), logs the known ones to
the tlog, applies them to the vehicle's state under one lock per read
(latest message per type, simulated time, STATUSTEXT chunks, named values,
truth, parameters, the callers' subscriptions), and sends the ground
station's HEARTBEAT (every 1 s wall or 0.5 s simulated).
"""
from __future__ import annotations

import time

from link.mavlink import mavlink

from ._common import _text, param_value
from .telemetry import NamedValue, StatusText, truth_from

_CHUNK_BYTES = 65536        # one recv: a whole UDP datagram, or what a TCP/serial link has buffered
_MAX_CHUNKS = 64            # datagrams read per wake-up before the heartbeat check runs again


class Reader:
    """The reader-thread half of :class:`gcs_tools.vehicle.Vehicle` (its state lives there)."""

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                msgs = self._receive()
            except Exception as e:  # a closed socket at shutdown, or a broken link
                if self._stop.is_set():
                    break
                self._reader_error = e
                self._stop.wait(0.05)         # a broken link: do not spin
                msgs = ()
            if msgs:
                self._handle_all(msgs)
            self._maybe_heartbeat()

    def _receive(self) -> list:
        """The messages of the datagrams (or stream chunks) waiting on the link, after up to 0.05 s wall.

        Waits with the connection's own ``select`` (a socket's select, or
        MemoryConnection's condition), reads with its ``recv`` (which keeps
        udpin's list of peers to answer) and parses whole chunks with
        ``parse_buffer``: one pass per datagram, not pymavlink's ``recv_match``
        loop and ``post_message`` bookkeeping per message, which nothing here reads.
        """
        conn = self._conn
        if not conn.select(0.05):
            return []
        out: list = []
        for _ in range(_MAX_CHUNKS):
            try:
                data = conn.recv(_CHUNK_BYTES)
            except Exception:
                if not out:
                    raise
                break                          # take what was read; the next read meets the error again
            if not data:
                break
            if conn.first_byte:
                conn.auto_mavlink_version(data)
            msgs = conn.mav.parse_buffer(data)
            if msgs:
                out.extend(msgs)
        return out

    def _maybe_heartbeat(self) -> None:
        now = time.monotonic()
        sim = self._sim_time_s
        due = now - self._last_hb_wall >= 1.0
        if sim is not None and (self._last_hb_sim is None or sim - self._last_hb_sim >= 0.5):
            due = True
        if not due:
            return
        self._last_hb_wall = now
        self._last_hb_sim = sim
        try:
            self.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                                        0, 0, mavlink.MAV_STATE_ACTIVE, 3))
        except OSError:
            pass  # udpin before the vehicle has spoken has nowhere to send yet

    def _handle_all(self, msgs) -> None:
        """Take the messages of one read: count and log every frame, then apply them under one lock."""
        known = []
        for msg in msgs:
            try:
                mtype = msg.get_type()
                if mtype == "BAD_DATA":
                    continue
                self.link_stats.feed((msg.get_srcSystem(), msg.get_srcComponent()), msg.get_seq())  # every frame
                if mtype.startswith("UNKNOWN"):
                    continue
                self._log(msg)
                known.append((mtype, msg))
            except Exception as e:  # never let one odd message kill the reader
                self._reader_error = e
        if not known:
            return
        with self._cond:
            taken = False
            for mtype, msg in known:
                try:
                    taken = self._apply(mtype, msg) or taken
                except Exception as e:
                    self._reader_error = e
            if taken:
                self._cond.notify_all()

    def _apply(self, mtype: str, msg) -> bool:
        """One message into the vehicle's state (the caller holds ``_cond``); False if it is not the vehicle's."""
        src, comp = msg.get_srcSystem(), msg.get_srcComponent()
        if self.target_system == 0:
            want = getattr(self, "_want_system", None)
            if (mtype == "HEARTBEAT" and comp == 1 and msg.type != mavlink.MAV_TYPE_GCS
                    and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID and (want is None or src == want)):
                self.target_system = src
            else:
                return False
        if src != self.target_system:
            return False
        if mtype == "HEARTBEAT" and comp != self.target_component:
            return False  # a camera's or gimbal's heartbeat says nothing about the flight mode
        t_ms = getattr(msg, "time_boot_ms", None)
        if t_ms is not None:
            t = t_ms / 1000.0
            if self._sim_time_s is None or t > self._sim_time_s or t < self._sim_time_s - 1.0:
                self._sim_time_s = t
        t_now = self._sim_time_s if self._sim_time_s is not None else 0.0
        self._latest[mtype] = msg
        self._counts[mtype] += 1
        self._rx_total += 1
        if mtype == "STATUSTEXT":
            text = self._statustext_chunk(msg)
            if text is not None:
                self._statustexts.append(StatusText(t_now, time.monotonic(), msg.severity, text))
        elif mtype == "NAMED_VALUE_FLOAT":
            name = _text(msg.name)
            self._named[name] = NamedValue(t_now, name, float(msg.value))
        elif mtype == "MISSION_ITEM_REACHED":
            self._reached.append(msg.seq)
        elif mtype == "SIM_STATE":
            self._truth = truth_from(msg, t_now)
        elif mtype == "PARAM_VALUE":
            self.params[_text(msg.param_id)] = param_value(msg)
        if comp == self.target_component:       # answers come from the autopilot, not a camera or gimbal
            for sub in self._subs:
                if mtype in sub.types:
                    sub.queue.append(msg)
        return True

    def _statustext_chunk(self, msg) -> str | None:
        """The whole text of a STATUSTEXT, reassembling MAVLink 2 chunks (``id`` != 0,
        ``chunk_seq`` from 0, the last chunk shorter than 50 bytes); None while incomplete."""
        raw = msg.text if isinstance(msg.text, bytes) else str(msg.text).encode("utf-8", "replace")
        text = _text(msg.text)
        cid = getattr(msg, "id", 0)
        if not cid:
            return text
        chunks = self._chunks
        parts = chunks.setdefault(cid, {})
        parts[getattr(msg, "chunk_seq", 0)] = text
        if len(raw.rstrip(b"\x00")) < 50:
            whole = "".join(parts[k] for k in sorted(parts))
            del chunks[cid]
            return whole
        if len(chunks) > 8:                          # drop abandoned partial texts
            chunks.pop(next(iter(chunks)))
        return None
