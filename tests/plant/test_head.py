"""The rotor head and the trim against a 600-size helicopter (docs/plant.md, "Plant figures and sources")."""
import dataclasses
import math

import numpy as np
import pytest

from plant import dynamics as dyn
from plant.model import Helicopter
from plant.params import TREX600


@pytest.fixture(scope="module")
def heli():
    h = Helicopter()
    h.reset_hover(50.0)
    return h


def _rates(h, u_lon, u_lat, seconds=0.35, dt=0.001):
    """Body rates (deg/s) after a cyclic step from trim, the servos bypassed (plate units, full = 1)."""
    P, tr = h.P, h.trim
    rho = dyn.isa(h.home[2] + 50.0)[2]
    u = (P.COL_MID_RAD + P.COL_HALF_RAD * tr["u_col"], -P.K_CYC * (tr["u_lon"] + u_lon),
         P.K_CYC * (tr["u_lat"] + u_lat), P.TR_MID_RAD + P.TR_HALF_RAD * tr["tail"], tr["q_eng"], 0.0, 0.0, 0.0, rho)
    s = list(h.s)
    out = []
    for _ in range(int(seconds / dt)):
        s = dyn.rk4_step(h.f, s, u, None, dt)
        out.append(s[10:13])
    return np.degrees(np.array(out))


@pytest.mark.parametrize("axis", ["roll", "pitch"])
def test_full_cyclic_rate_and_off_axis_response(heli, axis):
    """600 class: 200-400 deg/s at full cyclic ([APH] 4.6-5.9 rad/s); off-axis 20-40 %."""
    r = _rates(heli, 0.0, 1.0) if axis == "roll" else _rates(heli, 1.0, 0.0)
    on, off = (0, 1) if axis == "roll" else (1, 0)
    peak = np.abs(r[:, on]).max()
    assert 200.0 <= peak <= 400.0, peak
    k = int(np.argmax(np.abs(r[:, on])))
    assert 0.20 <= abs(r[k, off]) / peak <= 0.40, (r[k], peak)


def test_bell_then_hiller_response(heli):
    """The Bell path answers within the flap time constant; the Hiller paddles follow with their lag."""
    r = _rates(heli, 0.0, 0.1, seconds=0.3)
    p = r[:, 0]
    t63 = (np.argmax(p > 0.63 * p.max()) + 1) * 1e-3
    assert 0.03 < t63 < 0.15, t63
    no_hiller = Helicopter(params=dataclasses.replace(TREX600, K_HILLER=0.0))
    no_hiller.reset_hover(50.0)
    assert _rates(no_hiller, 0.0, 0.1, seconds=0.3)[:, 0].max() > 1.5 * p.max()   # the bar damps the rate


def test_hover_trim_figures(heli):
    """Collective 4-6 deg, lean 2-5 deg, shaft power 400-600 W at the drooped head speed."""
    tr = heli.trim
    P = heli.P
    coll = math.degrees(P.COL_MID_RAD + P.COL_HALF_RAD * tr["u_col"])
    assert 4.0 <= coll <= 6.0, coll
    assert 2.0 <= math.degrees(abs(tr["roll"])) <= 5.0, tr["roll"]
    power = tr["q_eng"] * tr["om"]
    assert 400.0 <= power <= 600.0, power


def test_ground_effect_and_tip_loss():
    h = Helicopter()
    tr = h.trim
    P = h.P
    rho = 1.2
    u = h._inputs(0.0, 0.0, 0.0, 0.0, tr["q_eng"], (0.0, 0.0, 0.0), rho)
    u = (P.COL_MID_RAD + P.COL_HALF_RAD * tr["u_col"],) + u[1:]

    def thrust_accel(d, params=P):
        f = dyn.make_derivative(params)
        s = (0, 0, d, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, tr["vi"], tr["om"], 0, 0)
        return -(f(s, u, None)[5] - 9.80665)
    high, low = thrust_accel(-20.0), thrust_accel(-0.3)       # hub 0.53 m above the ground: z/R = 0.8
    assert low > high * 1.02                                  # Cheeseman-Bennett: more thrust near the ground
    assert thrust_accel(-3.0) == high                         # none with the hub above 3 R
    no_tip_loss = dataclasses.replace(P, MR_TIP_LOSS=1.0)
    assert thrust_accel(-20.0, no_tip_loss) > high * 1.03     # tip loss costs 3-7 % of thrust at this pitch
