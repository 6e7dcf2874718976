"""A plant restarted under a flying autopilot (issue 9 item 6): the real processes, the plant killed by
PID and a new one started on the same port.  The autopilot notices at the new plant's first sample (its
clock went back), says so to the ground station and on stderr, and exits with status 3; it never hangs
in a silent lockstep deadlock."""
import time

from gcs_tools.testing import restart_plant, sitl

PLANT_RESTARTED_EXIT = 3


def _wait(cond, wall_s: float, v) -> bool:
    deadline = time.monotonic() + wall_s
    while time.monotonic() < deadline:
        if cond():
            return True
        v.wait_for_update(0.05)
    return cond()


def test_a_restarted_plant_stops_the_autopilot_with_a_clear_message():
    with sitl(speedup=0, seed=5, launcher="split") as v:
        v.wait_armable(timeout_sim_s=30, timeout_wall_s=30)
        v.arm()
        v.takeoff(5.0)
        v.wait_until(lambda v: (v.altitude_rel_m or 0) > 1.0, timeout_sim_s=40, timeout_wall_s=60)
        autopilot, log = restart_plant(v)
        run = v.processes
        assert _wait(lambda: "plant: listening" in log.read_text(errors="replace"), 30, v), log.read_text()
        # bounded, not timed (benchmarks/plant_restart.py measures how soon): no silent deadlock
        assert _wait(lambda: autopilot.poll() is not None, 20, v), "the autopilot hung after the plant restart"
        assert autopilot.returncode == PLANT_RESTARTED_EXIT
        _wait(lambda: any("plant restarted" in s.text for s in v.statustexts), 5, v)
        assert any("plant restarted" in s.text for s in v.statustexts)
        ap_log = (run.workdir / "autopilot.log").read_text(errors="replace")
        assert "autopilot: plant restarted (its clock went back from" in ap_log


def test_the_plant_link_tells_a_restart_from_a_re_sent_sample():
    """A sample from before the cached replies is a new plant; a re-sent one gets its cached reply."""
    import select
    import socket

    from autopilot.io.plant_link import PlantLink
    from link import hil
    from link.mavlink import new_codec

    plant = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    plant.bind(("127.0.0.1", 0))
    plant.settimeout(2.0)
    link = PlantLink(plant.getsockname(), 1)
    codec = new_codec(1, 25)

    def sample(k):
        s = hil.SensorSample(hil.sample_time_us(k, 120), (0.0, 0.0, -9.8), (0.0, 0.0, 0.0), (0.2, 0.0, 0.4),
                             1013.0, 0.0, 0.0, 15.0, 0)
        return hil.encode_sensor(s).pack(codec)

    def receive():
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline:
            msgs = link.receive(time.monotonic())
            if msgs or link.restarted or link.duplicates:
                return msgs
            select.select([link.sock], [], [], 0.05)
        return []
    try:
        for k in range(1, 41):
            plant.sendto(sample(k), link.sock.getsockname())
            (m,) = receive()
            link.reply(hil.ActuatorCommand(m.time_usec, (0.0, 0.0, 0.0), 0.0, 0.0, False))
            link.flush()
            plant.recv(4096)
        plant.sendto(sample(40), link.sock.getsockname())        # re-sent: the cached reply, nothing new
        assert receive() == [] and link.duplicates == 1 and link.restarted is None
        assert plant.recv(4096)
        plant.sendto(sample(1), link.sock.getsockname())         # a new plant's first sample
        assert receive() == []
        assert link.restarted == (hil.sample_time_us(40, 120), hil.sample_time_us(1, 120))
    finally:
        link.close()
        plant.close()


def test_the_plant_link_hears_only_the_plant():
    """The autopilot's HIL socket is connected to the plant's address: a sample from anyone else is never
    read (it cannot steer the lockstep), the plant's own is."""
    import select
    import socket

    from autopilot.io.plant_link import PlantLink
    from link import hil
    from link.mavlink import new_codec

    plant, stranger = (socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2))
    for s in (plant, stranger):
        s.bind(("127.0.0.1", 0))
    link = PlantLink(plant.getsockname(), 1)
    codec = new_codec(1, 25)
    s1 = hil.SensorSample(hil.sample_time_us(1, 120), (0.0, 0.0, -9.8), (0.0, 0.0, 0.0), (0.2, 0.0, 0.4),
                          1013.0, 0.0, 0.0, 15.0, 0)
    try:
        stranger.sendto(hil.encode_sensor(s1).pack(codec), link.sock.getsockname())
        select.select([link.sock], [], [], 0.3)
        assert link.receive(time.monotonic()) == [] and link.rx_bad == 0
        plant.sendto(hil.encode_sensor(s1).pack(codec), link.sock.getsockname())
        select.select([link.sock], [], [], 2.0)
        (m,) = link.receive(time.monotonic())
        assert m.t_us == s1.t_us
    finally:
        for s in (link, plant, stranger):
            s.close()
