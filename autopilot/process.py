"""``minirotor autopilot`` / ``python -m autopilot``: the autopilot process.

The I/O edge around :class:`autopilot.vehicle.Vehicle` (flight logic, reached
through :class:`autopilot.services.vehicle_edge.VehicleEdge`) and
:class:`autopilot.services.router.GroundServices` (ground-station protocols):
one loop over the plant socket and every ground-station socket (the plant's
samples read first, a selector for the rest: :meth:`Autopilot._loop`).

Time: the flight logic runs on the plant's sensor time only.  The wall clock
is read here, at the edge, for what cannot be simulated: noticing a dead
plant, keeping HEARTBEATs going while it is dead, pacing the status line.
"""
from __future__ import annotations

import argparse
import selectors
import signal
import sys
import time
from pathlib import Path
from time import perf_counter

from autopilot.io.plant_link import HeldSamples, PlantLink
from autopilot.io.transports import PortInUse, open_transport
from autopilot.services import signing, telemetry
from autopilot.services.base import Outgoing
from autopilot.services.tlog import TlogWriter
from link import hil
from link.hil import GpsSample, SensorSample
from link.mavlink import new_codec, parse_datagram
from link.sitl import REBOOT_EXIT_CODE, add_common_options, add_link_options, ports

PLANT_RESTARTED_EXIT = 3       # exit status when the plant restarted under the autopilot
HOUSEKEEPING_S = 0.05
GCS_FLUSH_S = 0.002            # wall seconds between ground-station flushes while samples stream in
GCS_WALL_MIN_S = 3.0           # a GCS also has to be silent this long in wall time to count as lost


def build_parser(prog: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description="minirotor autopilot: estimators, 4/12 Hz control, "
                                "flight modes, missions and parameters, flying a plant over MAVLink HIL")
    add_common_options(p)
    add_link_options(p)
    p.add_argument("--status", action="store_true", help="print a STATUS line every wall second (minirotor sitl reads it)")
    p.add_argument("--allow-unsigned", action="store_true", help="accept unsigned MAVLink even when a signing key is set")
    p.add_argument("--signing-key", default=None, help="file with a 32-byte MAVLink 2 signing key (hex or raw)")
    p.add_argument("--inherit-fd", action="append", default=[], metavar="LINK=FD",
                   help="use this inherited, bound socket for a default link (gcs, api, tcp): minirotor sitl keeps "
                        "them open across a reboot")
    add_lockstep_option(p)
    return p


class Autopilot:
    """The selector loop.  Owns sockets; delegates every decision to the vehicle and the services."""

    def __init__(self, args):
        from autopilot.services.router import GroundServices
        from autopilot.services.vehicle_edge import VehicleEdge

        self.args = args
        self.system_id = 1 + args.instance
        p = ports(args.instance)
        self.workdir = Path(args.workdir or f"sitl-work/instance{args.instance}")
        self.workdir.mkdir(parents=True, exist_ok=True)
        plant_port = args.plant_port if args.plant_port is not None else p["plant"]

        urls: list[tuple[str, str, int | None]] = []
        if not args.no_default_links:
            urls += [("gcs", f"udpout:127.0.0.1:{p['gcs_remote']}", p["gcs_local"]),
                     ("api", f"udpout:127.0.0.1:{p['api_remote']}", p["api_local"])]
        tcp = p["tcp"] if args.tcp is None else args.tcp
        if tcp:
            urls.append(("tcp", f"tcpin:127.0.0.1:{tcp}", None))
        urls += [(f"gcs{i + 1}", url, None) for i, url in enumerate(args.gcs)]
        self.transports = []
        self.plant = PlantLink(("127.0.0.1", plant_port), self.system_id)
        try:
            inherited = parse_inherited(args.inherit_fd)
            for link_id, url, local in urls:
                self.transports.append(open_transport(url, link_id, local, inherited.get(link_id)))
        except Exception:
            self.close_sockets()
            raise

        self.edge = VehicleEdge.in_work_dir(self.workdir, rate_hz=args.rate)
        self.vehicle = self.edge.vehicle
        self.services = GroundServices(self.edge, system_id=self.system_id, work_dir=self.workdir,
                                       params=self.vehicle.params, allow_unsigned=args.allow_unsigned,
                                       signing_timestamp=signing.timestamp_from_unix(time.time()))
        if args.signing_key:
            self.services.enable_signing(read_key(args.signing_key), allow_unsigned=args.allow_unsigned)
        if getattr(args, "gcs_lockstep", False):
            self.services.hold.until_us = 0          # held before the first sample until a script lets it run
        self.held = HeldSamples()
        self.services.mission.subscribe(self.edge.set_mission)
        self.services.mission.subscribe_current(self.edge.set_mission_current)
        self.edge.set_mission(self.services.mission.items)
        self.links = {}
        self.tlog = TlogWriter(next_log_path(self.workdir / "logs"))
        self.log_codec = new_codec(self.system_id, 1)     # splits received datagrams into frames for the log
        self.sel = selectors.DefaultSelector()
        self.sel.register(self.plant.sock, selectors.EVENT_READ, None)
        for t in self.transports:
            for s in t.sockets:
                self.sel.register(s, selectors.EVENT_READ, t)
            for link in t.links():
                self._add_link(link)
        self.running = True
        self.exit_code = 0        # REBOOT_EXIT_CODE after PREFLIGHT_REBOOT_SHUTDOWN param1 = 1
        self.t_us = 0
        self.plant_alive = False
        self.gcs_heard_wall: float | None = None
        self._gcs_hb_us: int | None = None
        self._status_wall = time.monotonic()
        self._status_sim = 0
        self._wall_heartbeat = 0.0
        self._gcs_flushed = 0.0           # wall time of the last ground-station flush
        self._gcs_now = False             # flush the ground stations' frames at once: one spoke, or one waits
        self._first_sample_wall: float | None = None
        self._first_sample_us = 0

    def _add_link(self, link) -> None:
        self.links[link.link_id] = link
        self.services.add_link(link.link_id, allow_setup_signing=link.stream)

    # ---- sending -------------------------------------------------------------------------------

    def send(self, outgoing, now_wall: float, streams: dict | None = None) -> None:
        """Queue frames on their links; :meth:`flush` sends them after this loop iteration.  ``streams``: a
        tick's streams (GroundServices.tick_streams), queued after ``outgoing``."""
        logged, frames = set(), []
        links, encode = self.links, self.services.encode
        for o in outgoing:
            link = links.get(o.link_id)
            if link is not None:
                link.send(encode(o), o.addr, now_wall)
                msg = o.msg
                if id(msg) not in logged:        # one record per message, however many links it went to
                    logged.add(id(msg))
                    frames.append(msg.get_msgbuf())
        if streams:
            streams = {link_id: msgs for link_id, msgs in streams.items() if link_id in links}
            for link_id, data in self.services.encode_streams(streams).items():
                links[link_id].send_all(data, now_wall)
            for msgs in streams.values():
                for msg in msgs:
                    if id(msg) not in logged:
                        logged.add(id(msg))
                        frames.append(msg.get_msgbuf())
        if frames:
            self.tlog.write_all(wall_us_epoch(), frames)      # one record time for what this call sends

    def flush(self, now_wall: float | None = None) -> None:
        """Send what is queued: the plant's replies at once; the ground stations' frames at most every
        GCS_FLUSH_S of wall time (``now_wall`` given), so at a high speed-up a datagram carries many ticks
        of telemetry instead of one, and always when a ground station spoke (its replies go at once) or a
        script's hold was reached (nothing else will happen until the script has its final ACK)."""
        self.plant.flush()
        if now_wall is not None and not self._gcs_now and now_wall - self._gcs_flushed < GCS_FLUSH_S:
            return
        self._gcs_flushed, self._gcs_now = (now_wall if now_wall is not None else time.monotonic()), False
        for link in self.links.values():
            if link.outbox:
                link.flush()

    def flush_vehicle_events(self, now_wall: float) -> None:
        self.send(self.edge.drain_events(self.services), now_wall)

    # ---- receiving -----------------------------------------------------------------------------

    def next_sample_us(self) -> int:
        return hil.sample_time_us(int(round(self.t_us * self.args.rate / 1e6)) + 1, self.args.rate)

    def on_plant(self, msgs, now_wall: float) -> None:
        hold = self.services.hold
        if hold.active or self.held.queue:
            msgs = self.held.gate(msgs, hold.admits)     # the script lockstep keeps later samples back
        vehicle, reply, services = self.vehicle, self.plant.reply, self.services
        exit_after = self.args.exit_after
        for m in msgs:                  # PlantLink.receive: hil samples (the HIL_* frames) or pymavlink messages
            kind = type(m)
            if kind is SensorSample:
                t_us = self.t_us = m.t_us
                if self._first_sample_wall is None:
                    self._first_sample_wall, self._first_sample_us = now_wall, t_us
                reply(vehicle.on_sensor(m, perf_counter))
                if vehicle.report_due and not services.idle(t_us):    # the telemetry task (at most 60 Hz)
                    # a snapshot only when a stream is due (building it costs more than the tick)
                    snap, light = self.edge.tick_snapshot(services.streams, t_us)
                    out, streams = services.tick_streams(t_us, snap, wall_us(now_wall), light)
                    self.send(out, now_wall, streams)
                if vehicle.has_events():
                    self.flush_vehicle_events(now_wall)
                if exit_after is not None and t_us >= exit_after * 1e6:
                    self.running = False
            elif kind is GpsSample:
                vehicle.on_gps(m)
            elif m.get_type() == "SIM_STATE":
                vehicle.on_truth(m)
        if hold.active:
            reached = self.services.hold_due(self.t_us, self.next_sample_us())
            if reached:
                self.send(reached, now_wall)
                self._gcs_now = True        # held from here: the telemetry and the ACK go now, not at housekeeping

    def on_gcs(self, transport, sock, now_wall: float) -> None:
        received = transport.readable(sock, now_wall)
        if received:
            self.services.snapshot = self.edge.snapshot()     # REQUEST_MESSAGE answers with the state now
        for link, data, addr in received:
            for m in parse_datagram(self.log_codec, data, stream=link.stream)[0]:
                self.tlog.write(wall_us_epoch(), m.get_msgbuf())
            self.send(self.services.receive(link.link_id, data, self.t_us, addr, stream=link.stream,
                                            transfer_us=wall_us(now_wall)), now_wall)
        if self.services.commands.reboot_request is not None:     # the ACK is queued: flushed before the exit
            self.running = False
            self.exit_code = REBOOT_EXIT_CODE if self.services.commands.reboot_request == "reboot" else 0
            print(f"autopilot: {self.services.commands.reboot_request} requested", flush=True)
        hb = self.services.gcs_last_heartbeat_us()
        if hb != self._gcs_hb_us:          # only a ground station's HEARTBEAT proves it is alive
            self._gcs_hb_us, self.gcs_heard_wall = hb, now_wall
        if self.vehicle.has_events():
            self.flush_vehicle_events(now_wall)
        # TCP: register new clients, forget closed ones
        for s in getattr(transport, "accepted", ()):
            self.sel.register(s, selectors.EVENT_READ, transport)
            self._add_link(transport.clients[s])
        for s, link_id in getattr(transport, "closed", ()):
            try:
                self.sel.unregister(s)
            except (KeyError, ValueError):
                pass
            self.links.pop(link_id, None)
            self.services.remove_link(link_id)
        if hasattr(transport, "accepted"):
            transport.accepted.clear()
            transport.closed.clear()
        if self.services.hold.active or self.held.queue:
            self.on_plant([], now_wall)               # a script moved its hold: run the samples it admits

    # ---- the loop ------------------------------------------------------------------------------

    def plant_restarted(self, now_wall: float) -> None:
        """A new plant on the port (its clock went back): the estimator, INS, alignment, calibrations,
        scheduler and failsafes all hang on the old clock, so stop with a clear message and status 3
        rather than fly a new helicopter with them (``minirotor sitl`` then stops the plant too)."""
        old, new = self.plant.restarted
        text = (f"plant restarted (its clock went back from {old / 1e6:.3f} s to {new / 1e6:.3f} s): "
                "the autopilot stops; start it again")
        self.send(self.services.statustext(text, 2), now_wall)      # MAV_SEVERITY_CRITICAL
        self.flush()
        print(f"autopilot: {text}", file=sys.stderr, flush=True)
        self.exit_code, self.running = PLANT_RESTARTED_EXIT, False

    def housekeeping(self, now_wall: float) -> None:
        self.plant.announce(now_wall)
        held = self.services.hold.holding(self.next_sample_us())     # a script holds time: not a dead plant
        alive = held or (self.plant.last_rx_wall is not None
                         and now_wall - self.plant.last_rx_wall < self.vehicle.p["FS_PLANT_TO"])
        if alive != self.plant_alive:
            self.plant_alive = alive
            self.vehicle.on_plant_link(alive)
            self.flush_vehicle_events(now_wall)
        if held and now_wall - self._wall_heartbeat >= 1.0:
            self._wall_heartbeat = now_wall
            self.send(self.services.held_heartbeat(), now_wall)
        elif not alive and now_wall - self._wall_heartbeat >= 1.0:
            # simulated time stands still: keep the ground stations' link alive on the wall clock
            self._wall_heartbeat = now_wall
            snap = self.edge.snapshot()
            self.send([Outgoing(link_id, build(snap)) for link_id in self.links
                       for build in (telemetry.heartbeat, telemetry.sys_status)], now_wall)
        self.check_gcs(now_wall)
        if self.args.status and now_wall - self._status_wall >= 1.0:
            speedup = (self.t_us - self._status_sim) / 1e6 / (now_wall - self._status_wall)
            self._status_wall, self._status_sim = now_wall, self.t_us
            print("STATUS " + self.vehicle.report.status_line() + f" | x{speedup:.1f} real time", flush=True)

    def check_gcs(self, now_wall: float) -> None:
        """GCS heartbeat loss: FS_GCS_TO of simulated time and at least GCS_WALL_MIN_S of wall time."""
        last = self.services.gcs_last_heartbeat_us()
        if last is None or self.gcs_heard_wall is None:
            return
        timeout = int(self.vehicle.p["FS_GCS_TO"] * 1e6)
        lost = self.services.gcs_lost(self.t_us, timeout) and now_wall - self.gcs_heard_wall > GCS_WALL_MIN_S
        if lost != (self.vehicle.gcs_lost_since is not None):
            self.vehicle.on_gcs_link(lost)
            self.flush_vehicle_events(now_wall)

    def run(self) -> int:
        try:
            return self._loop()
        finally:
            wall = time.monotonic() - (self._first_sample_wall or time.monotonic())
            sim = (self.t_us - self._first_sample_us) / 1e6
            sched = self.vehicle.scheduler.summary()
            slips = sum(t["slips"] for t in sched.values())
            overruns = sum(t["overruns"] for t in sched.values())
            print(f"autopilot: {sim:.1f} simulated s in {wall:.1f} wall s = x{sim / max(wall, 1e-9):.1f} real time; "
                  f"scheduler slips {slips}, overruns {overruns}; plant duplicates {self.plant.duplicates}, "
                  f"bad datagrams {self.plant.rx_bad}", flush=True)

    def _loop(self) -> int:
        """Samples first: while the plant's datagrams stream in (at a high speed-up the next one is
        usually waiting when a reply leaves), read them one at a time without a select (the next read
        usually finds the one the plant sent meanwhile, so few reads come back empty); the selector,
        which also hears the ground stations, runs when the plant socket is dry, and at least every
        GCS_FLUSH_S."""
        last_house = last_select = 0.0
        select, plant = self.sel.select, self.plant
        while self.running:
            now = time.monotonic()
            if now - last_select < GCS_FLUSH_S:
                msgs = plant.receive(now, 1)
                if msgs or plant.restarted:
                    self.on_plant(msgs, now)
                    if plant.restarted:
                        self.plant_restarted(now)
                        break
                    self.flush(now)
                    continue
            events = select(HOUSEKEEPING_S)
            now = last_select = time.monotonic()
            for key, _ in events:
                if key.data is None:
                    self.on_plant(self.plant.receive(now), now)
                    if self.plant.restarted:
                        self.plant_restarted(now)
                        break
                else:
                    self._gcs_now = True
                    self.on_gcs(key.data, key.fileobj, now)
            self.flush(now if events else None)
            now = time.monotonic()
            if now - last_house >= HOUSEKEEPING_S:
                last_house = now
                self.housekeeping(now)
                self.flush()
        self.flush()
        return self.exit_code

    def close_sockets(self) -> None:
        for t in self.transports:
            t.close()
        self.plant.close()

    def close(self) -> None:
        self.vehicle.params.save()
        self.tlog.close()
        self.close_sockets()


def add_lockstep_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--gcs-lockstep", action="store_true",
                   help="hold simulated time from the start until a ground-station script lets it run "
                        "(MAV_CMD_USER_1 = run until; gcs_tools: Vehicle.lockstep(); docs/gcs_tools.md)")


def wall_us(now_wall: float) -> int:
    """Mission-transfer timeouts run on the wall clock: a ground station answers in wall time at any speed-up."""
    return int(now_wall * 1e6)


def wall_us_epoch() -> int:
    """tlog record times: wall-clock microseconds since the epoch, as QGroundControl and MAVProxy write them."""
    return time.time_ns() // 1000


def next_log_path(logs: Path) -> Path:
    """``logs/NNNN.tlog``, one per run, numbered on from the last (no dates: nothing here needs the calendar)."""
    logs.mkdir(parents=True, exist_ok=True)
    numbers = [int(p.stem) for p in logs.glob("[0-9][0-9][0-9][0-9].tlog")]
    return logs / f"{max(numbers, default=0) + 1:04d}.tlog"


def parse_inherited(items) -> dict[str, int]:
    """``["gcs=5", "tcp=7"]`` -> ``{"gcs": 5, "tcp": 7}``."""
    out = {}
    for item in items:
        name, _, fd = item.partition("=")
        try:
            out[name] = int(fd)
        except ValueError:
            raise ValueError(f"--inherit-fd {item!r}: want LINK=FD") from None
    return out


def read_key(path: str) -> bytes:
    """A 32-byte signing key from a file: 64 hex characters or 32 raw bytes."""
    raw = Path(path).read_bytes().strip()
    try:
        key = bytes.fromhex(raw.decode())
    except (UnicodeDecodeError, ValueError):
        key = raw
    if len(key) != 32:
        raise ValueError(f"signing key {path}: want 32 bytes (64 hex characters), got {len(key)}")
    return key


def main(argv=None, prog="minirotor autopilot") -> int:
    args = build_parser(prog).parse_args(argv)
    try:
        ap = Autopilot(args)
    except (PortInUse, ValueError) as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 2

    def stop(*_):
        ap.running = False

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    print(f"autopilot: system id {ap.system_id}, plant at udp 127.0.0.1:{ap.plant.plant_addr[1]}, "
          f"work dir {ap.workdir}", flush=True)
    try:
        return ap.run()
    finally:
        ap.close()
