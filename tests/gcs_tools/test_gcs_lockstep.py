"""The script lockstep: a scripted flight flown twice gives identical truth, also under CPU load."""
import hashlib
import subprocess
import sys
from types import SimpleNamespace

from autopilot.io.plant_link import HeldSamples
from autopilot.services.base import Peer
from autopilot.services.hold import SimHold
from gcs_tools.testing import end_processes, sitl
from link.mavlink import mavlink


def _flight(load: bool):
    """Pre-arm, arm, take off, 3 s of climb; return the SIM_STATE sequence's hash and the barrier times."""
    burners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(1)] if load else []
    truth, times = hashlib.sha256(), []
    try:
        with sitl(speedup=0, seed=4, sensors="report", extra_args=["--gcs-lockstep"], start_timeout_s=120) as v:
            v.lockstep(0.1)
            v.set_message_interval(mavlink.MAVLINK_MSG_ID_SIM_STATE, 30)
            v.wait_armable(60)
            times.append(v.lockstep_time_s)
            v.arm()
            v.takeoff(4.0)
            times.append(v.lockstep_time_s)
            times.append(v.wait_sim_s(3.0))
            with v._cond:
                n_truth = v.message_counts.get("SIM_STATE", 0)
            truth.update(repr((v.truth, v.altitude_rel_m, v.attitude, n_truth)).encode())
            held = v.sim_time_s
            v.wait_for_update(0.5)                 # half a wall second held: no simulated time passes
            assert v.sim_time_s == held
    finally:
        end_processes(burners)
    return truth.hexdigest(), times


def test_scripted_flight_twice_is_identical_even_under_load():
    a = _flight(load=False)
    b = _flight(load=True)
    assert a == b
    t_armable, t_before, t_after = a[1]
    assert abs(t_after - t_before - 3.0) < 1e-9 and t_before > t_armable > 0   # exactly 3 s, at defined times


def test_hold_admits_samples_up_to_its_time_then_acks_once():
    h = SimHold(held=True)
    assert not h.admits(8333) and h.holding(8333)
    peer = Peer("gcs", 255, 190)
    assert h.command(100.0, peer) == mavlink.MAV_RESULT_IN_PROGRESS
    assert h.admits(100_000) and not h.admits(108_333)
    assert h.due(91_667, 100_000) == []            # sample 12 (100 000 us) still to come
    (dest, ack), = h.due(100_000, 108_333)
    assert dest == peer and ack.result == mavlink.MAV_RESULT_ACCEPTED and ack.result_param2 == 100
    assert h.due(100_000, 108_333) == []           # once
    assert h.command(float(2**31 - 1), peer) == mavlink.MAV_RESULT_ACCEPTED and h.admits(10**12)


def test_held_samples_keep_order_and_drop_the_plants_resends():
    def sensor(t):
        return SimpleNamespace(get_type=lambda: "HIL_SENSOR", time_usec=t)
    gps = SimpleNamespace(get_type=lambda: "HIL_GPS")
    q = HeldSamples()
    admit = lambda t: t <= 2                       # noqa: E731
    out = q.gate([sensor(1), gps, sensor(2), sensor(3), gps, sensor(4)], admit)
    assert [m.get_type() for m in out] == ["HIL_SENSOR", "HIL_GPS", "HIL_SENSOR"]
    assert q.gate([sensor(3), gps, sensor(4)], admit) == []       # re-sent while held: dropped
    out = q.gate([], lambda t: True)
    assert [getattr(m, "time_usec", "gps") for m in out] == [3, "gps", 4]


def test_the_final_ack_leaves_when_the_hold_is_reached_not_at_the_next_housekeeping():
    """A hold reached just after a ground-station flush: its ACK used to wait in the outbox for the selector's
    50 ms timeout (time was held, so nothing else happened), about one step in three."""
    from autopilot import process
    from autopilot.services.base import Outgoing

    class Link:
        def __init__(self):
            self.outbox, self.sent = [], []

        def send(self, data, addr, now_wall):
            self.outbox.append(data)

        def flush(self):
            self.sent += self.outbox
            self.outbox = []
    hold = SimHold(held=True)
    hold.command(100.0, Peer("gcs", 255, 190))
    ack = mavlink.MAVLink_command_ack_message(0, 0)
    ap = object.__new__(process.Autopilot)
    ap.args = SimpleNamespace(rate=120.0, exit_after=None)
    ap.held, ap.t_us, ap.links = HeldSamples(), 100_000, {0: Link()}
    ap.services = SimpleNamespace(hold=hold, hold_due=lambda t, nxt: [Outgoing(0, ack)] if hold.due(t, nxt) else [],
                                  encode=lambda o: b"ack")
    ap.tlog = SimpleNamespace(write_all=lambda t, frames: None)
    ap.plant = SimpleNamespace(flush=lambda: None, reply=None)
    ap.vehicle = ap.edge = None
    ap._gcs_now = False
    now = 1000.0
    ap._gcs_flushed = now - process.GCS_FLUSH_S / 10      # flushed a moment ago: telemetry would wait
    ap.on_plant([], now)                                   # the last sample before the hold was processed
    ap.flush(now)
    assert ap.links[0].sent == [b"ack"]
