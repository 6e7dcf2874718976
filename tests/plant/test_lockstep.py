"""The lockstep server without sockets: latency semantics, duplicates, bad data (two in-memory codecs)."""
import pytest

from link import hil, swashplate
from link.mavlink import mavlink, new_codec, parse_datagram
from plant.lockstep import HilServer
from plant.model import Helicopter


def controller(m):
    """A toy autopilot whose reply depends on the sample (so the latency rule matters)."""
    t = m.time_usec / 1e6
    sw = swashplate.mix(-0.3, 0.2 * m.ygyro, -0.1 * m.xgyro)
    return hil.ActuatorCommand(m.time_usec, sw, -0.2 * m.zgyro, 0.8 if t > 0.1 else 0.0, t > 0.05)


@pytest.mark.parametrize("latency", [1, 2, 5])
def test_reply_to_sample_k_acts_from_sample_k_plus_latency(latency):
    srv = HilServer(Helicopter(sensors="typical", seed=4), new_codec(1, 25), latency=latency)
    ap = new_codec(255, 1)
    sent = {}
    pending = []
    for _ in range(300):
        assert srv.can_step()
        for m in parse_datagram(ap, srv.step())[0]:
            if m.get_type() == "HIL_SENSOR":
                cmd = controller(m)
                k = srv.k_of(m.time_usec)
                sent[k] = (m.time_usec, m.xacc, m.zgyro)
                pending.append((k, hil.encode_actuators(cmd).pack(ap), cmd))
        # the autopilot answers as late as the pipeline allows
        while pending and not srv.can_step():
            srv.on_datagram(pending.pop(0)[1])
    # the same run, by hand: step n (t_n -> t_n+1) uses the reply to sample n - latency
    h = Helicopter(sensors="typical", seed=4)
    plant_codec, ap2 = new_codec(1, 25), new_codec(255, 1)
    cmds = {}
    for n in range(300):
        k = n - latency
        s, _, _ = h.step(cmds[k] if k >= 1 else hil.INITIAL_COMMAND)
        m = parse_datagram(ap2, hil.encode_sensor(s).pack(plant_codec))[0][0]     # through the wire (float32)
        assert sent[n + 1] == (m.time_usec, m.xacc, m.zgyro)
        wire = parse_datagram(plant_codec, hil.encode_actuators(controller(m)).pack(ap2))[0][0]
        cmds[n + 1] = hil.decode_actuators(wire)                                    # float32 on the wire, too


def test_waits_for_the_needed_reply_and_lists_the_samples_in_flight():
    srv = HilServer(Helicopter(), new_codec(1, 25), latency=2)
    for _ in range(3):
        assert srv.can_step()
        srv.step()
    assert not srv.can_step() and srv.needed() == 1
    assert len(srv.unanswered()) == 3
    ap = new_codec(255, 1)
    t1 = hil.sample_time_us(1, 120)
    reply = hil.encode_actuators(hil.ActuatorCommand(t1, (0, 0, 0), 0, 0, False)).pack(ap)
    srv.on_datagram(reply)
    srv.on_datagram(reply)                                            # a repeated reply
    assert srv.can_step() and len(srv.unanswered()) == 2
    srv.step()
    srv.on_datagram(reply)                                            # late duplicate
    assert srv.count.duplicates == 2 and srv.count.replies == 1
    future = hil.encode_actuators(hil.ActuatorCommand(hil.sample_time_us(99, 120), (0, 0, 0), 0, 0, False))
    srv.on_datagram(future.pack(ap))
    odd = hil.encode_actuators(hil.ActuatorCommand(12345, (0, 0, 0), 0, 0, False))
    srv.on_datagram(odd.pack(ap))                                     # not a sample time
    assert srv.count.stale == 2
    assert srv.on_datagram(b"\x00\x01\x02garbage") is None
    assert srv.on_datagram(reply[:-3]) is None                        # truncated
    assert srv.count.malformed == 2
    hb = mavlink.MAVLink_heartbeat_message(2, 0, 0, 0, 0, 3).pack(ap)
    assert srv.on_datagram(hb) == "heartbeat"
    assert srv.on_datagram(mavlink.MAVLink_param_request_list_message(1, 1).pack(ap)) is None
    assert srv.count.unexpected == 1


def test_crash_is_reported_once_in_band():
    h = Helicopter()
    h.reset_hover(6.0)
    srv = HilServer(h, new_codec(1, 25), lockstep=False)
    ap = new_codec(255, 1)
    texts = []
    for _ in range(400):
        for m in parse_datagram(ap, srv.step())[0]:
            if m.get_type() == "STATUSTEXT":
                texts.append(m.text)
    assert len(texts) == 1 and "CRASH" in texts[0]
    assert len(srv.events) == 1 and h.crashed


def _replies(ap, buf):
    """The toy autopilot's answer to one datagram: one datagram with a reply per sample."""
    msgs = parse_datagram(ap, buf)[0]
    return msgs, b"".join(hil.encode_actuators(controller(m)).pack(ap) for m in msgs if m.get_type() == "HIL_SENSOR")


@pytest.mark.parametrize("answer", ["as late as the pipeline allows", "at once"])
def test_packing_samples_in_datagrams_changes_the_sends_not_the_run(answer):
    runs = {}
    for batch in (1, 2, 3, 5):                        # latency 4: up to latency + 1 samples a datagram
        srv = HilServer(Helicopter(sensors="typical", seed=4), new_codec(1, 25), latency=4, batch=batch)
        ap = new_codec(255, 1)
        frames, sizes, inbox = [], [], []
        for _ in range(300):
            assert srv.can_step()                      # never waits on a sample it has not sent
            buf = srv.step()
            if buf is not None:
                msgs, reply = _replies(ap, buf)
                frames += [m.get_msgbuf() for m in msgs]
                sizes.append([srv.k_of(m.time_usec) for m in msgs if m.get_type() == "HIL_SENSOR"])
                inbox.append(reply)
            while inbox and (answer == "at once" or not srv.can_step()):
                srv.on_datagram(inbox.pop(0))
        assert sizes == [list(range(j * batch + 1, (j + 1) * batch + 1)) for j in range(300 // batch)]
        runs[batch] = (srv.heli.t_us, tuple(srv.heli.s), frames)
    assert runs[2] == runs[1] and runs[3] == runs[1] and runs[5] == runs[1]    # bit for bit, frame for frame


def test_a_batch_is_re_sent_as_it_was_sent_and_a_part_filled_one_on_flush():
    srv = HilServer(Helicopter(), new_codec(1, 25), latency=4, batch=2)
    sent = [srv.step() for _ in range(5)]
    assert sent[0] is None and sent[2] is None and sent[4] is None
    assert srv.unanswered() == [sent[1], sent[3]]      # sample 5 is not sent yet
    ap = new_codec(255, 1)
    msgs, reply = _replies(ap, sent[1])
    first = parse_datagram(new_codec(255, 1), reply)[0][0].pack(ap)      # the reply to sample 1 only
    srv.on_datagram(first)
    assert srv.unanswered() == [sent[1], sent[3]]      # sample 2 of the first datagram is still unanswered
    srv.on_datagram(reply)
    assert srv.unanswered() == [sent[3]] and srv.count.duplicates == 1
    last = srv.flush()
    assert [m.get_type() for m in parse_datagram(new_codec(255, 1), last)[0]] == ["HIL_SENSOR"]
    assert srv.unanswered() == [sent[3], last] and srv.flush() is None


@pytest.mark.parametrize("batch", [0, 6])
def test_a_batch_the_pipeline_cannot_fill_is_refused(batch):
    with pytest.raises(ValueError):
        HilServer(Helicopter(), new_codec(1, 25), latency=4, batch=batch)
