"""A fixed open-loop run of the plant, recorded once as the reference for its fast paths.

    python tests/plant/reference_run.py      # rewrite tests/plant/data/reference_run.json

The run: on the ground (rotor stopped, then spun up armed, skids in contact),
then a trimmed hover with swept cyclic, collective and tail, in wind and
turbulence, for the ``report`` and ``typical`` sensor profiles at 120 and 200 Hz.
Every 40th sample's HIL_SENSOR values and truth, every GPS sample and the final
state are kept.  tests/plant/test_reference.py flies the same run with the
code of the day and compares.  Rewrite the file only when the physics or a
sensor model changes on purpose (say so in the commit), never to make a speed
change pass.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(__file__).resolve().parent / "data" / "reference_run.json"
CASES = [("report", 120.0, 7), ("typical", 120.0, 8), ("report", 200.0, 9), ("ideal", 120.0, 10)]
EVERY = 40


def _cmd(h, k: int, trim, armed: bool):
    from link.hil import ActuatorCommand
    w = 2.0 * math.pi * k / h.rate_hz
    sw = (trim.swash[0] + 0.04 * math.sin(1.3 * w), trim.swash[1] + 0.05 * math.sin(0.7 * w + 1.0),
          trim.swash[2] + 0.03 * math.cos(2.1 * w))
    return ActuatorCommand(h.t_us, sw, trim.tail + 0.05 * math.sin(0.9 * w), trim.throttle, armed)


def run(sensors: str, rate_hz: float, seed: int) -> dict:
    """The run's record (plain lists of floats and ints)."""
    from link.hil import INITIAL_COMMAND
    from plant.model import Helicopter
    h = Helicopter(sensors=sensors, seed=seed, wind=(3.0, 270.0, 1.0), rate_hz=rate_hz)
    trim = h.hover_trim()
    rec: dict = {"samples": [], "truth": [], "gps": []}

    def keep(k, out):
        sample, gps, truth = out
        if gps is not None:
            rec["gps"].append([gps.t_us, gps.fix_type, gps.lat_deg, gps.lon_deg, gps.alt_m, gps.eph_m, gps.epv_m,
                               *gps.vel_n_m_s, gps.satellites])
        if k % EVERY == 0:
            rec["samples"].append([sample.t_us, *sample.accel_b_m_s2, *sample.gyro_b_rad_s, *sample.mag_b_gauss,
                                   sample.abs_pressure_hpa, sample.diff_pressure_hpa, sample.pressure_alt_m,
                                   sample.temperature_c, sample.fields_updated])
            rec["truth"].append([*truth.quat, *truth.euler_rad, *truth.accel_b_m_s2, *truth.gyro_b_rad_s,
                                 truth.lat_deg, truth.lon_deg, truth.alt_m, *truth.vel_n_m_s])

    n = int(rate_hz)
    for k in range(n // 2):                                   # on the ground, rotor stopped
        keep(k, h.step(INITIAL_COMMAND))
    for k in range(n // 2, 3 * n):                             # armed: spin-up on the skids
        keep(k, h.step(_cmd(h, k, trim, True)))
    h.reset_hover(20.0)
    for k in range(3 * n, 9 * n):                              # hover, swept inputs
        keep(k, h.step(_cmd(h, k, trim, True)))
    rec["state"] = list(h.state)
    rec["crashed"] = h.crashed
    return rec


def main() -> int:
    sys.path.insert(0, str(ROOT))
    DATA.parent.mkdir(exist_ok=True)
    out = {f"{s} {r:g} {seed}": run(s, r, seed) for s, r, seed in CASES}
    DATA.write_text(json.dumps(out, separators=(",", ":")))
    print(f"wrote {DATA} ({DATA.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())


DIGEST_CASES = CASES + [("typical", 50.0, 11)]     # 50 Hz: two RK4 steps a sample


def digest(sensors: str, rate_hz: float, seed: int) -> str:
    """sha256 of every sample of :func:`run`'s flight (all its outputs, the full state and the actuators'
    state, as Python reprs: every bit), then of a crash (a hover 4 m up, the motor cut) and after it."""
    import hashlib
    from link.hil import INITIAL_COMMAND
    from plant.model import Helicopter
    h = Helicopter(sensors=sensors, seed=seed, wind=(3.0, 270.0, 1.0), rate_hz=rate_hz)
    trim = h.hover_trim()
    sha = hashlib.sha256()

    def keep(out):
        sha.update(repr((out, h.s, [float(x) for x in h.servo], [float(x) for x in h.linkage], float(h.q_eng),
                         float(h.gov_int), float(h.om_target), h.psi, h.anchors, h.on_ground, h.crashed)).encode())

    n = int(rate_hz)
    for k in range(n // 2):
        keep(h.step(INITIAL_COMMAND))
    for k in range(n // 2, 3 * n):
        keep(h.step(_cmd(h, k, trim, True)))
    h.reset_hover(20.0)
    for k in range(3 * n, 9 * n):
        keep(h.step(_cmd(h, k, trim, True)))
    h.reset_hover(4.0)
    for k in range(3 * n):
        keep(h.step(INITIAL_COMMAND))
    keep(h.crash_reason)
    return sha.hexdigest()


def lockstep_digest(seconds: float = 12.0) -> str:
    """sha256 of the bytes a lockstep plant (plant.lockstep.HilServer, report sensors, wind 3,270,1, seed 1,
    the default latency and batch) sends to plant.responder's script (closed loop on the gyro: the replies
    depend on every sensor bit), for ``seconds`` of simulated time."""
    import hashlib
    from link import hil
    from link.hil_codec import HIL_SENSOR, HilCodec
    from link.mavlink import new_codec
    from plant.lockstep import HilServer
    from plant.model import Helicopter
    from plant.process import default_batch
    from plant.responder import script
    h = Helicopter(sensors="report", seed=1, wind=(3.0, 270.0, 1.0))
    server = HilServer(h, new_codec(1, 25), latency=hil.DEFAULT_LATENCY_SAMPLES,
                       batch=default_batch(hil.DEFAULT_LATENCY_SAMPLES))
    ap = HilCodec(new_codec(1, 1))
    trim = Helicopter().hover_trim()
    sha = hashlib.sha256()
    inbox: list = []
    for _ in range(int(seconds * h.rate_hz)):
        while not server.can_step():
            server.on_datagram(inbox.pop(0))
        buf = server.step()
        if buf is not None:
            sha.update(buf)
            msgs, _ = ap.parse(buf)
            inbox.append(b"".join(ap.actuators(script(m.t_us, m.gyro_b_rad_s[2], trim))
                                  for kind, m in msgs if kind == HIL_SENSOR))
    return sha.hexdigest()
