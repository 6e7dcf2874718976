"""The plant's fast paths against a recorded run of the plant as it was (tests/plant/reference_run.py).

Open loop, the sensors never feed back into the physics, so:

* the physics (truth, every state, crash flag) must be the recorded one bit for bit;
* GPS is the truth plus seeded noise through the same arithmetic: bit for bit too;
* the IMU may differ only by the order of its floating-point sums (the block
  filter applied as scalar sums instead of a numpy matrix product): a few ulp
  of the largest term, far below any sensor's resolution (HIL_SENSOR floats
  carry 24 bits, about 1e-7 relative).  The bound: 1e-12 relative to the value,
  plus 1e-12 absolute (values near zero are sums of terms of order 1).
"""
import json

import numpy as np
import pytest

from tests.plant.reference_run import CASES, DATA, run

REF = json.loads(DATA.read_text())


@pytest.mark.parametrize("sensors,rate,seed", CASES)
def test_same_run_as_recorded(sensors, rate, seed):
    ref = REF[f"{sensors} {rate:g} {seed}"]
    got = run(sensors, rate, seed)
    assert got["crashed"] == ref["crashed"]
    assert got["state"] == ref["state"]
    assert got["truth"] == ref["truth"]
    assert got["gps"] == ref["gps"]
    a, b = np.array(got["samples"]), np.array(ref["samples"])
    assert a.shape == b.shape
    assert np.array_equal(a[:, 0], b[:, 0]) and np.array_equal(a[:, -1], b[:, -1])     # times, field masks
    np.testing.assert_allclose(a[:, 1:-1], b[:, 1:-1], rtol=1e-12, atol=1e-12)


def test_same_seed_twice_is_identical():
    assert run("report", 120.0, 3) == run("report", 120.0, 3)


def test_the_step_compiles_nothing():
    """The compiled kernels are loaded when the plant is built; a run (ground, spin-up, hover) adds no
    signature to them (a new one would be a compile of seconds inside the 120 Hz path)."""
    from plant import actuation, sensors
    from plant.model import Helicopter
    Helicopter(sensors="report")
    kernels = (actuation.advance, sensors._sense)
    before = [len(k.signatures) for k in kernels]
    run("report", 120.0, 3)
    run("ideal", 200.0, 3)
    assert [len(k.signatures) for k in kernels] == before
