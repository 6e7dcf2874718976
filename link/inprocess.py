"""The plant and the autopilot in one process, joined by in-memory links instead of UDP.

What is real: the plant model (:class:`plant.model.Helicopter`) inside the
plant's own lockstep state machine (:class:`plant.lockstep.HilServer`, the same
pipelined protocol and MAVLink bytes as over UDP), the autopilot's
:class:`autopilot.vehicle.Vehicle` and :class:`autopilot.services.router.GroundServices`
driven by the autopilot process's own per-sample code
(:meth:`autopilot.process.Autopilot.on_plant`, inherited, not copied), and a
:class:`gcs_tools.Vehicle` ground station whose pymavlink connection is a
queue of datagrams (:class:`MemoryConnection`).  What is missing: sockets,
select and a second process.  The options are parsed by the plant's and the
autopilot's own argument parsers, so the same options build the same world.

The simulation runs in a thread (:class:`InProcessSitl`).  With the script
lockstep (``--gcs-lockstep`` + ``Vehicle.lockstep()``) the thread only runs when
the script waits, and a flight gives the same truth, bit for bit, as the
same flight over ``minirotor sitl``.
"""
from __future__ import annotations

import collections
import threading
import time
from contextlib import contextmanager
from pathlib import Path

from link.hil_codec import HilCodec
from link.mavlink import mavutil, new_codec, parse_datagram

LINK_ID = "gcs1"


def build_plant(plant_argv: list[str]):
    """The plant's model and lockstep server, as ``minirotor plant ARGV`` builds them (plant/process.py)."""
    from plant import process as pp
    from plant.lockstep import HilServer
    from plant.model import Helicopter
    a = pp.build_parser("minirotor plant").parse_args(plant_argv)
    heli = Helicopter(sensors=a.sensors, seed=a.seed, home=a.home, wind=a.wind, rate_hz=a.rate)
    batch = a.batch if a.batch is not None else pp.default_batch(a.latency)
    return HilServer(heli, new_codec(1 + a.instance, 25), latency=a.latency, truth_rate_hz=a.truth_rate,
                     lockstep=True, batch=batch)


def build_flight_core(args, workdir: Path):
    """Edge + vehicle + ground services wired as ``autopilot.process.Autopilot`` wires them (the one place
    to merge).  Returns (edge, vehicle, services)."""
    from autopilot.services.router import GroundServices
    from autopilot.services.vehicle_edge import VehicleEdge
    edge = VehicleEdge.in_work_dir(workdir, rate_hz=args.rate)
    services = GroundServices(edge, system_id=1 + args.instance, work_dir=workdir, params=edge.vehicle.params)
    services.mission.subscribe(edge.set_mission)
    services.mission.subscribe_current(edge.set_mission_current)
    edge.set_mission(services.mission.items)
    return edge, edge.vehicle, services


class MemoryConnection(mavutil.mavfile):
    """A pymavlink connection whose datagrams are in-memory queues (the ground station's end)."""

    def __init__(self, source_system: int = 255, source_component: int = 190):
        self.to_gcs: collections.deque = collections.deque()
        self.to_vehicle: collections.deque = collections.deque()
        self.cond = threading.Condition()
        self.closed = False
        mavutil.mavfile.__init__(self, None, "memory", source_system=source_system,
                                 source_component=source_component, input=False)

    def recv(self, n=None):
        try:
            return self.to_gcs.popleft()
        except IndexError:
            return b""

    def write(self, buf) -> None:
        with self.cond:
            self.to_vehicle.append(bytes(buf))
            self.cond.notify_all()

    def deliver(self, frames: list[bytes]) -> None:
        """The vehicle's end: datagrams to the ground station, with one wake-up for all of them."""
        with self.cond:
            self.to_gcs.extend(frames)
            self.cond.notify_all()

    def select(self, timeout):
        with self.cond:
            return self.cond.wait_for(lambda: self.to_gcs or self.closed, timeout)

    def recv_msg(self):
        self.pre_message()
        s = self.recv()
        if len(s) and self.first_byte:
            self.auto_mavlink_version(s)
        m = self.mav.parse_char(s)
        if m is not None:
            self.post_message(m)
        return m

    def close(self):
        with self.cond:
            self.closed = True
            self.cond.notify_all()


class _MemoryPlantLink:
    """The autopilot's plant link in memory: each reply goes straight into the plant's lockstep server."""

    def __init__(self, server, system_id: int):
        self.server = server
        self.codec = new_codec(system_id, 1)
        self.wire = HilCodec(self.codec)      # the same frames as autopilot.io.plant_link.PlantLink
        self.last_t_us = -1
        self.restarted = None                 # an in-memory plant never starts over
        self.duplicates = self.rx_bad = 0
        self._pending: list[bytes] = []

    def reply(self, cmd) -> None:
        self._pending.append(self.wire.actuators(cmd))
        self.last_t_us = max(self.last_t_us, cmd.t_us)

    def flush(self) -> None:
        if self._pending:
            self.server.on_datagram(b"".join(self._pending))
            self._pending.clear()


class _MemoryGcsLink:
    """A ground-station link of the autopilot whose frames go to a :class:`MemoryConnection`."""

    stream = False

    def __init__(self, conn: MemoryConnection):
        self.link_id = LINK_ID
        self.conn = conn
        self.outbox: list[bytes] = []

    def send(self, data: bytes, addr=None, now_wall: float = 0.0) -> None:
        self.outbox.append(data)

    def send_all(self, frames: list[bytes], now_wall: float = 0.0) -> None:
        self.outbox += frames

    def flush(self) -> None:
        if self.outbox:
            self.conn.deliver(self.outbox)
            self.outbox.clear()


def _autopilot_class():
    from autopilot.process import Autopilot

    class InProcessAutopilot(Autopilot):
        """The autopilot process's per-sample code over in-memory links (no sockets, no selector)."""

        def __init__(self, args, workdir: Path, server, conn: MemoryConnection):
            from autopilot.io.plant_link import HeldSamples
            from autopilot.process import next_log_path
            from autopilot.services.tlog import TlogWriter
            self.args = args
            self.system_id = 1 + args.instance
            self.workdir = workdir
            self.workdir.mkdir(parents=True, exist_ok=True)
            self.transports = []
            self.plant = _MemoryPlantLink(server, self.system_id)
            self.edge, self.vehicle, self.services = build_flight_core(args, workdir)
            if args.gcs_lockstep:
                self.services.hold.until_us = 0
            self.held = HeldSamples()
            self.links = {}
            self._add_link(_MemoryGcsLink(conn))
            self.tlog = TlogWriter(next_log_path(self.workdir / "logs"))
            self.log_codec = new_codec(self.system_id, 1)
            self.running = True
            self.exit_code = 0
            self.t_us = 0
            self.plant_alive = True
            self.gcs_heard_wall = None
            self._gcs_hb_us = None
            self._wall_heartbeat = 0.0
            self._first_sample_wall = None
            self._first_sample_us = 0

        def on_gcs_datagram(self, data: bytes, now_wall: float) -> None:
            """What :meth:`Autopilot.on_gcs` does with one datagram, minus the socket."""
            from autopilot.process import wall_us, wall_us_epoch
            for m in parse_datagram(self.log_codec, data)[0]:
                self.tlog.write(wall_us_epoch(), m.get_msgbuf())
            self.send(self.services.receive(LINK_ID, data, self.t_us, None, stream=False,
                                            transfer_us=wall_us(now_wall)), now_wall)
            hb = self.services.gcs_last_heartbeat_us()
            if hb != self._gcs_hb_us:
                self._gcs_hb_us, self.gcs_heard_wall = hb, now_wall
            if self.vehicle.has_events():
                self.flush_vehicle_events(now_wall)
            if self.services.hold.active or self.held.queue:
                self.on_plant([], now_wall)

        def housekeeping(self, now_wall: float) -> None:
            self.check_gcs(now_wall)
            if self.services.hold.holding(self.next_sample_us()) and now_wall - self._wall_heartbeat >= 1.0:
                self._wall_heartbeat = now_wall         # held: keep the ground station's link alive, as the process does
                self.send(self.services.held_heartbeat(), now_wall)

        def close(self) -> None:
            self.vehicle.params.save()
            self.tlog.close()

    return InProcessAutopilot


class InProcessSitl:
    """One simulated vehicle in this process: plant + autopilot in a thread, a ground station on memory.

    ``argv`` takes ``minirotor sitl`` options (``--seed``, ``--sensors``,
    ``--wind``, ``--home``, ``--rate``, ``--gcs-lockstep``, ``--exit-after``).
    """

    HOUSEKEEPING_S = 0.05

    def __init__(self, argv: list[str], workdir: str | Path):
        from autopilot.process import build_parser as ap_parser
        from link.sitl import build_parser as sitl_parser
        a = sitl_parser("minirotor sitl").parse_args(argv)
        self.workdir = Path(workdir)
        plant_argv = ["--seed", str(a.seed), "--sensors", a.sensors, "--wind", a.wind, "--home", a.home,
                      "--rate", str(a.rate), "--instance", str(a.instance)]
        ap_argv = ["--rate", str(a.rate), "--instance", str(a.instance)] + (["--gcs-lockstep"] if a.gcs_lockstep else []) \
            + (["--exit-after", str(a.exit_after)] if a.exit_after is not None else [])
        self.server = build_plant(plant_argv)
        self.conn = MemoryConnection()
        self.autopilot = _autopilot_class()(ap_parser("minirotor autopilot").parse_args(ap_argv), self.workdir,
                                            self.server, self.conn)
        self.error: BaseException | None = None
        self.traceback: str | None = None
        self.events: list[str] = []
        self._thread = threading.Thread(target=self._run, name="inprocess-sitl", daemon=True)

    def start(self) -> "InProcessSitl":
        self._thread.start()
        return self

    def alive(self) -> bool:
        return self._thread.is_alive()

    def stop(self, timeout_s: float = 10.0) -> None:
        self.autopilot.running = False
        with self.conn.cond:
            self.conn.cond.notify_all()
        if self._thread.is_alive():
            self._thread.join(timeout_s)
        self.autopilot.close()

    def _run(self) -> None:
        import traceback
        ap, server, conn = self.autopilot, self.server, self.conn
        last_house = 0.0
        try:
            while ap.running:
                now = time.monotonic()
                while conn.to_vehicle:
                    ap.on_gcs_datagram(conn.to_vehicle.popleft(), now)
                if now - last_house >= self.HOUSEKEEPING_S:
                    last_house = now
                    ap.housekeeping(now)
                ap.flush()          # first: the replies a ground-station datagram released may let the plant step
                if server.can_step():
                    buf = server.step()              # None while its datagram fills (plant.lockstep)
                    if buf is not None:
                        ap.on_plant([m for _, m in ap.plant.wire.parse(buf)[0]], now)
                    if server.events:
                        self.events += server.events
                        server.events.clear()
                    continue
                with conn.cond:                 # held by a script: wait for the ground station
                    conn.cond.wait_for(lambda: conn.to_vehicle or not ap.running, self.HOUSEKEEPING_S)
        except BaseException as exc:             # an autopilot or plant crash ends the run, with its traceback
            self.error, self.traceback = exc, traceback.format_exc()
        finally:
            ap.flush()
            conn.close()


@contextmanager
def inprocess_sitl(argv: list[str], workdir: str | Path, tlog: str | Path | None = None,
                   start_timeout_s: float = 30.0):
    """Like :func:`gcs_tools.testing.sitl`, in this process: yield a connected :class:`gcs_tools.Vehicle`."""
    from gcs_tools.errors import NoVehicle
    from gcs_tools.vehicle import Vehicle
    sim = InProcessSitl(argv, workdir)
    v = Vehicle.over(sim.conn, tlog=tlog)
    try:
        sim.start()
        try:
            v.wait_connected(start_timeout_s)
        except NoVehicle:
            raise NoVehicle(f"the in-process simulator did not start: {sim.traceback or 'no HEARTBEAT'}") from None
        v.processes = sim
        yield v
    finally:
        v.close()
        sim.stop()
