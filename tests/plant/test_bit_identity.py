"""Every bit of the plant's world as recorded before its kernels were merged (tests/plant/reference_run.py).

The digests were taken from the code of 1fcd53a (before the servos, governor, contacts and sensors moved
into numba kernels): same seed and commands, same bits, in every output, the full state, the actuators'
state, the skid anchors and a crash; and the bytes a lockstep plant sends in a closed loop.  A change that
moves any bit fails here; rewrite the digests only with a change of the physics or a sensor model made on
purpose (say so in the commit), never for a speed change.
"""
import pytest

from tests.plant.reference_run import DIGEST_CASES, digest, lockstep_digest

RECORDED = {
    "report 120 7": "5c25b1f0e7ae0c40429f18e6990bb7520a46670387399773daff8bd8ba9fe042",
    "typical 120 8": "de9ef13e11964388cfb986cce89be38785573eb7fe96f9df2d2179e66889d554",
    "report 200 9": "cbb871f37ff4e0dcc799ecec7062c585a3f38b634688ea720497d3c62ee8134f",
    "ideal 120 10": "1525e35043ff79411c50b765b76c1a7732302d331b6a352aad5dc7a14d9bf0fc",
    "typical 50 11": "1b9d64b462497a6b778739bb4e0001cd82f14a167b3998a5a97e8d5edbfee343",
}
LOCKSTEP = "39e0e03db3efb9de478c03304ebdd7d808c6b60281189e653718295a183b6a74"


@pytest.mark.parametrize("sensors,rate,seed", DIGEST_CASES)
def test_every_bit_as_recorded(sensors, rate, seed):
    assert digest(sensors, rate, seed) == RECORDED[f"{sensors} {rate:g} {seed}"]


def test_lockstep_bytes_as_recorded():
    assert lockstep_digest() == LOCKSTEP
