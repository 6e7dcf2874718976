"""A minimal scripted autopilot for tests and benchmarks: ``python -m plant.responder``.

It announces itself to the plant with a HEARTBEAT, answers every new
HIL_SENSOR with one HIL_ACTUATOR_CONTROLS (time_usec echoed), answers a
repeated sample with the same reply, the replies to one datagram's samples in
one datagram, and hashes the frames of every new sample (its HIL_SENSOR and
what came with it, sequence numbers included: however the plant packs them in
datagrams, link/hil.py).  The script: disarmed for 0.5 s, then armed with the
throttle at nominal rpm, the hover-trim swash plate with the collective held
low until 6 s, and a tail damper fed from the (noisy) gyro, so the replies
depend on what the plant sent.  At the end it prints one line:
``samples N sha256 HEX datagrams D wall_s W`` (D: the datagrams that brought a new sample).
"""
from __future__ import annotations

import argparse
import hashlib
import socket
import sys
import time

from link import hil
from link.mavlink import mavlink, new_codec, parse_datagram


def script(t_us: int, gyro_z: float, trim) -> hil.ActuatorCommand:
    t = t_us / 1e6
    if t < 0.5:
        return hil.ActuatorCommand(t_us, (0.0, 0.0, 0.0), 0.0, 0.0, False)
    low = -0.5 if t < 6.0 else 0.0
    sw = tuple(x + low for x in trim.swash)
    return hil.ActuatorCommand(t_us, sw, trim.tail - 0.3 * gyro_z, trim.throttle, True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m plant.responder")
    ap.add_argument("--plant-port", type=int, required=True)
    ap.add_argument("--samples", type=int, default=1200, help="stop after this many distinct samples")
    ap.add_argument("--timeout", type=float, default=30.0, help="give up after this many wall seconds")
    ap.add_argument("--silent-after", type=int, default=0, help="stop answering after N samples for --silent-s")
    ap.add_argument("--silent-s", type=float, default=0.0)
    ap.add_argument("--rate", type=float, default=hil.DEFAULT_RATE_HZ)
    args = ap.parse_args(argv)
    from plant.model import Helicopter   # the trim only; the responder keeps no model state
    trim = Helicopter(rate_hz=args.rate).hover_trim()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.2)
    plant = ("127.0.0.1", args.plant_port)
    codec = new_codec(255, 1)
    hb = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_HELICOPTER, mavlink.MAV_AUTOPILOT_GENERIC,
                                           0, 0, mavlink.MAV_STATE_ACTIVE, 3).pack(codec)
    sock.sendto(hb, plant)
    digest = hashlib.sha256()
    answered: dict[int, bytes] = {}
    t0 = time.monotonic()
    last_hb = t0
    silenced = False
    datagrams = 0
    while len(answered) < args.samples:
        now = time.monotonic()
        if now - t0 > args.timeout:
            print(f"responder: timeout after {len(answered)} samples", file=sys.stderr)
            return 1
        if now - last_hb > 1.0:
            last_hb = now
            sock.sendto(hb, plant)
        try:
            data, _ = sock.recvfrom(65535)
        except socket.timeout:
            continue
        msgs, _bad = parse_datagram(codec, data)
        replies, fresh, any_new = [], False, False
        for m in msgs:
            if m.get_type() != "HIL_SENSOR":
                if fresh:
                    digest.update(m.get_msgbuf())     # what came with a new sample (GPS, truth)
                continue
            t_us = m.time_usec
            fresh = t_us not in answered
            if not fresh:
                replies.append(answered[t_us])
                continue
            if args.silent_after and len(answered) == args.silent_after and not silenced:
                silenced = True
                time.sleep(args.silent_s)
                sock.sendto(hb, plant)        # "restarted": announce again
                break
            if not any_new:
                any_new = True
                datagrams += 1
            digest.update(m.get_msgbuf())
            reply = hil.encode_actuators(script(t_us, m.zgyro, trim)).pack(codec)
            answered[t_us] = reply
            replies.append(reply)
        if replies:
            sock.sendto(b"".join(replies), plant)    # one datagram for the samples of one (link/hil.py)
    print(f"samples {len(answered)} sha256 {digest.hexdigest()} datagrams {datagrams} wall_s {time.monotonic() - t0:.3f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
