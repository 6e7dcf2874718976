"""link.geo.LocalGeodetic against pymap3d (the reference): both directions, anywhere near the field."""
import math
import random

import pymap3d
import pytest

from link.geo import DEFAULT_HOME, LocalGeodetic


@pytest.mark.parametrize("origin", [DEFAULT_HOME[:3], (-33.9, 151.2, 50.0), (64.1, -21.9, 10.0)])
def test_to_geodetic_and_back_agree_with_pymap3d_within_a_millimetre(origin):
    lg = LocalGeodetic(*origin)
    rng = random.Random(5)
    m_per_deg = 111_320.0
    for _ in range(120):
        n, e, d = rng.uniform(-3000, 3000), rng.uniform(-3000, 3000), rng.uniform(-500, 50)
        lat, lon, alt = lg.to_geodetic(n, e, d)
        rlat, rlon, ralt = (float(v) for v in pymap3d.ned2geodetic(n, e, d, *origin))
        assert abs(lat - rlat) * m_per_deg < 1e-3                                  # metres on the ground
        assert abs(lon - rlon) * m_per_deg * math.cos(math.radians(rlat)) < 1e-3
        assert abs(alt - ralt) < 1e-3
        back = lg.to_ned(rlat, rlon, ralt)
        assert max(abs(a - b) for a, b in zip(back, (n, e, d))) < 1e-3


def test_results_depend_on_the_input_only():
    a, b = LocalGeodetic(*DEFAULT_HOME[:3]), LocalGeodetic(*DEFAULT_HOME[:3])
    pts = [(random.Random(i).uniform(-900, 900), random.Random(i + 1).uniform(-900, 900), -9.0) for i in range(50)]
    first = [a.to_geodetic(*p) for p in pts]
    assert [b.to_geodetic(*p) for p in reversed(pts)] == list(reversed(first))
    assert a.to_geodetic(0.0, 0.0, 0.0) == pytest.approx(DEFAULT_HOME[:3], abs=1e-9)     # pymap3d round trip
