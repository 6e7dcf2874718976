"""Where each microsecond of a SITL sample goes: stage timers for the plant and the autopilot.

Two uses, both by :mod:`benchmarks.sitl`:

* ``floor(...)``: the compute floor.  The real plant (:class:`plant.lockstep.HilServer`
  around :class:`plant.model.Helicopter`) and the real autopilot (:class:`autopilot.vehicle.Vehicle`
  with :class:`autopilot.services.router.GroundServices` and two ground-station links)
  in one process, no sockets, the MAVLink bytes handed across in memory.  The
  vehicle flies: arms when armable, takes off to 30 ft, holds, so the 12 Hz
  loops do their flying work.
* ``python benchmarks/sitl_stages.py plant|autopilot OUT.json -- ARGS``: the real
  process (``plant.process.main`` / ``autopilot.process.main``) with the same
  stage timers patched in; on exit it writes the stage totals, the process's
  CPU time from its first sample on (its start-up, e.g. building the
  helicopter's IMU, is no per-sample cost: written apart) and its sample count
  to ``OUT.json``.

A stage timer reads ``time.thread_time`` (CPU time: a loaded machine's
preemptions do not count) before and after a function; the clock's own cost is
measured and taken off.  The timers' own cost (about 2.5 us a call on a 2-core
VM, where ``thread_time`` is a system call) is calibrated on a no-op and shown
as "timers", not charged to any stage.  What no timer covers (the select loop,
recv/sendto, bookkeeping) is the process's CPU time (``time.process_time``)
minus the timed stages and the timers: "I/O".
"""
from __future__ import annotations

import json
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != ROOT / "benchmarks"]   # benchmarks/plant.py
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

AP_STAGES = ("decode", "estimator", "INS", "control", "services+telemetry", "encode", "I/O")
PLANT_STAGES = ("decode", "physics+sensors", "encode", "I/O")
CODEC_STAGES = ("decode", "encode", "I/O")


class Stages:
    """CPU time per stage (this thread's, so a busy machine's preemptions do not count).

    Nested timers count once (the outer stage is charged the rest).  The cost of
    the clock reads themselves (measured at start) is taken off every timed call.
    """

    def __init__(self, clock=time.thread_time):
        self.total = defaultdict(float)
        self.calls = defaultdict(int)
        self._stack: list[list] = []
        self.clock = clock
        reads = []
        for _ in range(2000):
            t0 = clock()
            t1 = clock()
            reads.append(t1 - t0)
        reads.sort()
        self.overhead = reads[len(reads) // 2]      # one clock read, as seen between two reads
        self.wrapper_cost = self._calibrate()

    def _calibrate(self, n: int = 20000) -> float:
        """CPU seconds a timer adds around a call, outside what it charges to its stage (median of 5)."""
        probe = Stages.__new__(Stages)
        probe.total, probe.calls, probe._stack = defaultdict(float), defaultdict(int), []
        probe.clock, probe.overhead, probe.wrapper_cost = self.clock, self.overhead, 2 * self.overhead

        class Noop:
            def f(self):
                return None
        raw = Noop().f
        probe.wrap(Noop, "f", "noop")
        timed = Noop().f
        costs = []
        for _ in range(5):
            t0 = time.process_time()
            for _ in range(n):
                raw()
            t1 = time.process_time()
            for _ in range(n):
                timed()
            t2 = time.process_time()
            costs.append(max(0.0, (t2 - t1) - (t1 - t0) - probe.total["noop"]) / n)
            probe.total["noop"] = 0.0
        costs.sort()
        return costs[2]

    def wrap(self, owner, attr: str, stage: str) -> None:
        """Replace ``owner.attr`` (a function on a class or module) by a timed one."""
        fn = getattr(owner, attr)
        clock = self.clock
        stack, total, calls, ovh = self._stack, self.total, self.calls, self.overhead
        nested = getattr(self, "wrapper_cost", 2 * ovh)     # a nested timer's whole cost is not its parent's

        def timed(*a, **kw):
            frame = [clock(), 0.0]               # start, time spent in nested timers
            stack.append(frame)
            try:
                return fn(*a, **kw)
            finally:
                stack.pop()
                dt = clock() - frame[0] - ovh
                total[stage] += dt - frame[1]
                calls[stage] += 1
                if stack:
                    stack[-1][1] += dt + nested

        timed.__wrapped__ = fn
        setattr(owner, attr, timed)


def instrument_autopilot(st: Stages, pre: str = "", codec_class: bool = True) -> None:
    """Stage timers on the autopilot's classes (before any is built); stage names prefixed with ``pre``."""
    from autopilot import process, vehicle, vehicle_report
    from autopilot.control import controller
    from autopilot.estimation import estimator, inertial_nav
    from autopilot.guidance import Guidance
    from autopilot.services import router
    from link import mavlink
    hil_codec = _hil_codec()
    for mod in (process, router):
        if hasattr(mod, "parse_datagram"):
            st.wrap(mod, "parse_datagram", pre + "decode")
    if not codec_class:
        pass
    elif hil_codec is not None:
        st.wrap(hil_codec.HilCodec, "parse", pre + "decode")
        st.wrap(hil_codec.HilCodec, "actuators", pre + "encode")
        st.wrap(hil_codec.HilCodec, "pack", pre + "encode")
    else:                                    # before link/hil_codec.py: pymavlink on the plant link
        from autopilot.io import plant_link
        from link import hil
        st.wrap(plant_link, "parse_datagram", pre + "decode")
        st.wrap(hil, "decode_sensor", pre + "decode")
        st.wrap(hil, "decode_gps", pre + "decode")
        st.wrap(plant_link.PlantLink, "reply", pre + "encode")
    st.wrap(estimator.Estimator, "update", pre + "estimator")
    st.wrap(inertial_nav.InertialNav, "propagate", pre + "INS")
    st.wrap(inertial_nav.InertialNav, "correct", pre + "INS")
    st.wrap(inertial_nav.InertialNav, "reset", pre + "INS")
    st.wrap(controller.FlightController, "run_4hz", pre + "control")
    st.wrap(controller.FlightController, "run_12hz", pre + "control")
    st.wrap(Guidance, "update", pre + "control")
    st.wrap(vehicle.Vehicle, "on_sensor", pre + "control")        # the rest of the per-sample vehicle work
    st.wrap(vehicle.Vehicle, "on_gps", pre + "INS")
    try:
        from autopilot.services.vehicle_edge import VehicleEdge
        st.wrap(VehicleEdge, "snapshot", pre + "services+telemetry")
        if hasattr(VehicleEdge, "attitude_snapshot"):
            st.wrap(VehicleEdge, "attitude_snapshot", pre + "services+telemetry")
    except ImportError:                     # before the vehicle's edge (7ae2d25)
        st.wrap(vehicle_report.Reporting, "snapshot", pre + "services+telemetry")
    st.wrap(router.GroundServices, "tick", pre + "services+telemetry")
    st.wrap(router.GroundServices, "handle", pre + "services+telemetry")
    st.wrap(router.GroundServices, "encode", pre + "encode")
    if hasattr(router.GroundServices, "tick_streams"):      # the process's path (newer trees)
        st.wrap(router.GroundServices, "tick_streams", pre + "services+telemetry")
        st.wrap(router.GroundServices, "encode_streams", pre + "encode")
    if hasattr(process.Autopilot, "flush_vehicle_events"):
        st.wrap(process.Autopilot, "flush_vehicle_events", pre + "services+telemetry")
    del mavlink


def _hil_codec():
    try:
        from link import hil_codec
    except ImportError:
        return None
    return hil_codec


class _PymavlinkWire:
    """The autopilot end of the plant link as it was before link/hil_codec.py (for before/after runs)."""

    def __init__(self, codec):
        self.codec = codec

    def parse(self, data):
        from link import hil
        from link.mavlink import parse_datagram
        msgs, bad = parse_datagram(self.codec, data)
        conv = {"HIL_SENSOR": hil.decode_sensor, "HIL_GPS": hil.decode_gps}
        return [(m.get_type(), conv.get(m.get_type(), lambda x: x)(m)) for m in msgs], bad

    def actuators(self, cmd):
        from link import hil
        return hil.encode_actuators(cmd).pack(self.codec)


def instrument_plant(st: Stages, pre: str = "") -> None:
    from plant import lockstep, model
    st.wrap(lockstep.HilServer, "on_datagram", pre + "decode")
    st.wrap(lockstep.HilServer, "step", pre + "encode")
    st.wrap(model.Helicopter, "step", pre + "physics+sensors")


def per_sample_us(st: Stages, cpu_s: float, samples: int, stages, pre: str = "") -> dict:
    """Stage -> us per sample; "timers" = what the stage timers themselves cost (calls x the calibrated
    cost of one); I/O = the process's CPU time minus the timed stages and the timers."""
    out = {k: st.total.get(pre + k, 0.0) * 1e6 / samples for k in stages if k != "I/O"}
    calls = sum(v for k, v in st.calls.items() if k.startswith(pre))
    timers = calls * st.wrapper_cost * 1e6 / samples
    out["I/O"] = max(0.0, cpu_s * 1e6 / samples - sum(out.values()) - timers)
    out["timers"] = timers
    out["total"] = cpu_s * 1e6 / samples
    return out


# ---------------------------------------------------------------------------------------------- floor
def floor(sim_s: float = 60.0, seed: int = 1, stages: bool = True) -> dict:
    """Plant + Vehicle + services in one process, bytes across in memory.  Returns figures (see module doc)."""
    st = Stages()
    if stages:
        instrument_autopilot(st, "ap:", codec_class=False)
        instrument_plant(st, "plant:")
    from autopilot.services.router import GroundServices
    from autopilot.vehicle import Vehicle
    from link import hil
    from link.mavlink import new_codec
    from link.units import FT_M
    from plant.lockstep import HilServer
    from plant.model import Helicopter

    heli = Helicopter(sensors="report", seed=seed, wind=(3.0, 270.0, 1.0), rate_hz=hil.DEFAULT_RATE_HZ)
    server = HilServer(heli, new_codec(1, 25))
    with tempfile.TemporaryDirectory() as wd:
        try:
            from autopilot.services.vehicle_edge import VehicleEdge
            port = VehicleEdge.in_work_dir(wd, rate_hz=hil.DEFAULT_RATE_HZ)
            v = port.vehicle
        except ImportError:                 # before the vehicle's edge (7ae2d25): the vehicle is the port
            port = v = Vehicle(rate_hz=hil.DEFAULT_RATE_HZ, workdir=wd)
        svc = GroundServices(port, system_id=1, work_dir=wd, params=v.params)
        for link in ("gcs", "api"):
            svc.add_link(link)
        hc = _hil_codec()
        rx = hc.HilCodec(new_codec(1, 1)) if hc is not None else _PymavlinkWire(new_codec(1, 1))
        if stages:
            st.wrap(rx, "parse", "ap:decode")
            st.wrap(rx, "actuators", "ap:encode")
        tick_us = int(1e6 / 60)
        next_tick = 0
        pipeline: list[bytes] = []
        n = int(sim_s * hil.DEFAULT_RATE_HZ)
        flying = False
        cpu0, wall0 = time.process_time(), time.perf_counter()
        for _ in range(n):
            while not server.can_step():
                server.on_datagram(pipeline.pop(0))
            buf = server.step()
            for kind, m in rx.parse(buf)[0]:
                if kind == "HIL_SENSOR":
                    s = m
                    cmd = v.on_sensor(s, time.perf_counter)
                    pipeline.append(rx.actuators(cmd))
                    tick = v.report_due if hasattr(v, "report_due") else s.t_us >= next_tick
                    if tick and hasattr(svc, "idle"):
                        tick = not svc.idle(s.t_us)
                    if tick:                         # as autopilot.process does
                        next_tick = s.t_us + tick_us
                        if hasattr(svc, "tick_streams"):
                            snap, light = port.tick_snapshot(svc.streams, s.t_us)
                            out, streams = svc.tick_streams(s.t_us, snap, attitude_only=light)
                            svc.encode_streams(streams)
                        elif hasattr(port, "tick_snapshot"):
                            snap, light = port.tick_snapshot(svc.streams, s.t_us)
                            out = svc.tick(s.t_us, snap, attitude_only=light)
                        else:                        # an older tree
                            due = getattr(svc.streams, "next_due_us", lambda: 0)()
                            out = svc.tick(s.t_us, port.snapshot() if s.t_us >= due else None)
                        for o in out:
                            svc.encode(o)
                elif kind == "HIL_GPS":
                    v.on_gps(m)
                elif kind == "SIM_STATE":
                    v.on_truth(m)
            if not flying and v.prearm_failure() is None:
                flying = True
                port.arm(False)
                port.takeoff(port.snapshot().home_alt_amsl_m + 30 * FT_M)
            if v.has_events():
                if hasattr(port, "drain_events"):
                    port.drain_events(svc)
                else:
                    v.texts.clear(), v.current_changes.clear(), v.reached.clear(), v.completed.clear()
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
        cpu -= sum(st.calls.values()) * st.wrapper_cost if stages else 0.0     # the timers' own cost
        alt = v.alt_m
    samples = n
    ap = {k: st.total.get("ap:" + k, 0.0) * 1e6 / samples for k in AP_STAGES if k != "I/O"}
    pl = {k: st.total.get("plant:" + k, 0.0) * 1e6 / samples for k in PLANT_STAGES if k != "I/O"}
    return {"sim_s": sim_s, "samples": samples, "cpu_s": cpu, "wall_s": wall, "x_real_time": sim_s / wall,
            "x_cpu": sim_s / cpu, "autopilot_us": ap, "plant_us": pl, "flying": flying, "alt_m": alt,
            "trajectory": (heli.t_us, tuple(round(x, 12) for x in heli.s))}


# ---------------------------------------------------------------------------------------------- probe
def probe(which: str, out_path: str, argv: list[str]) -> int:
    """Run the real process with stage timers; write the totals to ``out_path`` on exit."""
    st = Stages()
    counter = {"samples": 0}
    if which == "autopilot":
        instrument_autopilot(st)
        from autopilot import process as proc
        from autopilot import vehicle
        on_sensor = vehicle.Vehicle.on_sensor

        def counted(self, *a, **kw):
            if not counter["samples"]:
                first["cpu0"] = time.process_time()
            counter["samples"] += 1
            return on_sensor(self, *a, **kw)
        vehicle.Vehicle.on_sensor = counted
        names = AP_STAGES
    else:
        instrument_plant(st)
        from plant import process as proc
        from plant import model
        step = model.Helicopter.step

        def counted(self, *a, **kw):
            if not counter["samples"]:
                first["cpu0"] = time.process_time()
            counter["samples"] += 1
            return step(self, *a, **kw)
        model.Helicopter.step = counted
        names = PLANT_STAGES
    cpu0 = time.process_time()
    first: dict = {}          # cpu0: the process's CPU time at its first sample

    try:
        return proc.main(argv)
    finally:
        end = time.process_time()
        start = first.get("cpu0", cpu0)        # from the first sample on: start-up is not a per-sample cost
        cpu = end - start
        n = max(1, counter["samples"])
        Path(out_path).write_text(json.dumps({"which": which, "samples": counter["samples"], "cpu_s": cpu,
                                              "startup_cpu_s": start - cpu0,
                                              "us": per_sample_us(st, cpu, n, names)}))


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] in ("plant", "autopilot"):
        rest = sys.argv[3:]
        if rest and rest[0] == "--":
            rest = rest[1:]
        sys.exit(probe(sys.argv[1], sys.argv[2], rest))
    r = floor(float(sys.argv[1]) if len(sys.argv) > 1 else 30.0)
    print(json.dumps(r, indent=1))
