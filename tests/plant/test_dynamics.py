"""Pure dynamics: frames, trim, conservation laws, integration accuracy, signs, ground, crashes."""
import ast
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.spatial.transform import Rotation

from link import swashplate
from link.hil import INITIAL_COMMAND, ActuatorCommand
from plant import dynamics as dyn
from plant.model import Helicopter, unmix_fast
from plant.params import TREX600

ROOT = Path(__file__).resolve().parents[2]


def cmd_from(h, col=0.0, lon=0.0, lat=0.0, tail=0.0, thr=None, armed=True):
    tr = h.trim
    sw = swashplate.mix(tr["u_col"] + col, tr["u_lon"] + lon, tr["u_lat"] + lat)
    return ActuatorCommand(0, sw, tr["tail"] + tail, TREX600.THR_NOM if thr is None else thr, armed)


def euler(h):
    return dyn.euler_from_quat(*h.s[6:10])


# ---------------------------------------------------------------- purity, frames, geometry

@pytest.mark.parametrize("rel", ["plant/dynamics/__init__.py", "plant/model.py", "plant/sensors.py",
                                 "plant/params.py", "plant/lockstep.py"])
def test_math_modules_do_no_io(rel):
    banned = {"socket", "select", "asyncio", "selectors", "time", "pymavlink", "signal", "subprocess"}
    tree = ast.parse((ROOT / rel).read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module.split(".")[0])
    assert not names & banned, names & banned


@settings(max_examples=50, deadline=None)
@given(st.floats(-3.1, 3.1), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1))
def test_rotation_matches_T_IB_convention(roll, pitch, yaw):
    q = dyn.quat_from_euler(roll, pitch, yaw)
    R = np.array(dyn.rot_body_to_ned(*q)).reshape(3, 3)
    T_IB = Rotation.from_quat(q).as_matrix().T            # interfaces.md 5
    np.testing.assert_allclose(R, T_IB.T, atol=1e-12)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(dyn.euler_from_quat(*q), (roll, pitch, yaw), atol=1e-9)
    ref = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()
    assert abs(abs(np.dot(ref, q)) - 1.0) < 1e-12


@settings(max_examples=50, deadline=None)
@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1))
def test_swash_round_trip_through_link_swashplate(c, lon, lat):
    servos = swashplate.mix(c, lon, lat)
    np.testing.assert_allclose(unmix_fast(*servos), (c, lon, lat), atol=1e-12)
    np.testing.assert_allclose(unmix_fast(*servos), swashplate.unmix(*servos), atol=1e-12)


def test_isa():
    t, p, rho = dyn.isa(0.0)
    assert (t, p) == (288.15, 101325.0) and rho == pytest.approx(1.225, abs=1e-3)
    t, p, rho = dyn.isa(1000.0)
    assert p == pytest.approx(89874.6, rel=1e-4) and dyn.isa_altitude(p) == pytest.approx(1000.0, abs=1e-6)


# ---------------------------------------------------------------- conservation with aerodynamics off

def _free_body(gravity):
    P = dataclasses.replace(TREX600, AERO=False, GRAVITY=gravity)
    return Helicopter(params=P, rate_hz=200)


def test_free_fall_at_g_and_accelerometer_reads_zero():
    h = _free_body(True)
    h.s[2] = -500.0
    h._update_contacts(first=True)
    for _ in range(200):
        sample, _, truth = h.step(INITIAL_COMMAND)
    assert h.s[5] == pytest.approx(9.80665 * 1.0, rel=1e-9)
    assert h.s[2] == pytest.approx(-500.0 + 0.5 * 9.80665, rel=1e-9)
    np.testing.assert_allclose(sample.accel_b_m_s2, (0, 0, 0), atol=1e-9)


def test_energy_and_angular_momentum_conserved_without_aero():
    h = _free_body(True)
    P = h.P
    I = np.diag([P.IXX, P.IYY, P.IZZ])
    h.s[2] = -1000.0
    h.s[3:6] = [3.0, -2.0, -20.0]
    h.s[10:13] = [2.0, 0.3, -1.5]          # tumbling near the intermediate axis
    h._update_contacts(first=True)

    def invariants():
        s = h.s
        R = np.array(dyn.rot_body_to_ned(*s[6:10])).reshape(3, 3)
        w = np.array(s[10:13])
        e = 0.5 * P.MASS_KG * np.dot(s[3:6], s[3:6]) + 0.5 * w @ I @ w + P.MASS_KG * 9.80665 * (-s[2])
        return e, R @ (I @ w), np.array(s[3:5])

    e0, H0, vh0 = invariants()
    for _ in range(2000):                  # 10 s
        h.step(INITIAL_COMMAND)
    e1, H1, vh1 = invariants()
    assert abs(e1 - e0) < 1e-6 * (abs(e0) + 1.0)
    np.testing.assert_allclose(H1, H0, rtol=0, atol=1e-7 * np.linalg.norm(H0))
    np.testing.assert_allclose(vh1, vh0, atol=1e-9)   # horizontal momentum
    assert abs(math.fsum(x * x for x in h.s[6:10]) - 1.0) < 1e-12


# ---------------------------------------------------------------- trim, step size, signs

def test_hover_trim_holds():
    h = Helicopter(params=dataclasses.replace(TREX600, GOV_JITTER=0.0))   # the head-speed jitter is a disturbance
    h.reset_hover(9.144)
    c = h.hover_trim()
    assert c.armed and c.throttle == TREX600.THR_NOM
    assert all(-1 <= x <= 1 for x in (*c.swash, c.tail))
    for _ in range(240):                    # 2 s
        h.step(c)
    s = h.s
    assert max(abs(x) for x in s[10:13]) < 1e-3
    assert max(abs(x) for x in s[3:6]) < 5e-3
    assert s[2] == pytest.approx(-9.144, abs=5e-3)
    assert h.rotor_rpm == pytest.approx(h.trim["om"] * 30 / math.pi, abs=1.0)
    assert 1740 < h.rotor_rpm < 1790                          # the governor droops 1-3 % under the hover load
    assert not h.on_ground and not h.crashed


def _manoeuvre(rate, refine):
    h = Helicopter(rate_hz=rate)
    h.reset_hover(20.0)
    h.n_sub *= refine
    out = []
    for k in range(int(2.6 * rate)):
        t = (k + 1) / rate
        lon = 0.3 if 0.2 < t < 0.5 else (-0.3 if 0.5 < t < 0.8 else 0.0)
        lat = 0.3 if 1.0 < t < 1.3 else (-0.3 if 1.3 < t < 1.6 else 0.0)
        col = 0.15 if 1.8 < t < 2.4 else 0.0
        tail = 0.3 if 2.0 < t < 2.5 else 0.0
        h.step(cmd_from(h, col, lon, lat, tail))
        out.append(list(h.s))
    return np.array(out)


@pytest.mark.parametrize("rate", [120, 200])
def test_fixed_step_error_under_one_percent_of_fine_reference(rate):
    a, ref = _manoeuvre(rate, 1), _manoeuvre(rate, 16)
    pos_span = np.max(np.linalg.norm(ref[:, 0:3] - ref[0, 0:3], axis=1))
    pos_err = np.max(np.linalg.norm(a[:, 0:3] - ref[:, 0:3], axis=1))
    w_err = np.max(np.abs(a[:, 10:13] - ref[:, 10:13]))
    assert pos_span > 1.0 and np.max(np.abs(ref[:, 10:13])) > 3.0      # a real manoeuvre
    assert pos_err / pos_span < 0.01
    assert w_err / np.max(np.abs(ref[:, 10:13])) < 0.01


@pytest.mark.parametrize("axis,idx,sign", [("lon", 11, -1), ("lat", 10, +1), ("tail", 12, +1), ("col", 5, -1)])
def test_control_signs(axis, idx, sign):
    """u_lon + = nose down, u_lat + = roll right, tail + = nose right, collective up = climb."""
    h = Helicopter()
    h.reset_hover(30.0)
    kw = {axis: 0.05}
    for _ in range(24):                    # 0.2 s
        h.step(cmd_from(h, **kw))
    assert sign * h.s[idx] > 0.05
    if axis == "lon":
        assert h.s[3] * math.cos(math.radians(h.home[3])) + h.s[4] * math.sin(math.radians(h.home[3])) > 0


# ---------------------------------------------------------------- servos, governor

def test_servo_rate_limit_and_delay():
    h = Helicopter(rate_hz=120)
    nd = round(TREX600.SERVO_DELAY_S * 120)
    seen = []
    for _ in range(30):
        h.step(ActuatorCommand(0, (1.0, 1.0, 1.0), 5.0, 0.0, False))
        seen.append(list(h.servo))
    step = TREX600.SERVO_RATE_S / 120
    assert seen[nd - 1] == [0.0] * 4 if nd else True
    assert seen[nd][0] == pytest.approx(step)
    assert seen[nd][3] == pytest.approx(TREX600.SERVO_TAIL_RATE_S / 120)   # the faster tail servo
    assert seen[-1] == [1.0, 1.0, 1.0, 1.0]          # travel limit on the tail


def test_servo_dead_band_and_slop():
    h = Helicopter(rate_hz=120)
    db, slop = TREX600.SERVO_DEADBAND, TREX600.SERVO_SLOP
    off = ActuatorCommand(0, (0.0, 0.0, 0.0), 0.0, 0.0, False)
    for x in (0.5 * db, 0.9 * db):                   # inside the dead band: the servo does not move
        for _ in range(5):
            h.step(ActuatorCommand(0, (x, 0.0, 0.0), 0.0, 0.0, False))
        assert h.servo[0] == 0.0 and h.linkage[0] == 0.0
    for _ in range(5):
        h.step(ActuatorCommand(0, (0.05, 0.0, 0.0), 0.0, 0.0, False))
    assert h.servo[0] == pytest.approx(0.05)
    assert h.linkage[0] == pytest.approx(0.05 - 0.5 * slop)      # the linkage trails by half the slop
    for _ in range(5):
        h.step(ActuatorCommand(0, (0.05 - 0.8 * slop, 0.0, 0.0), 0.0, 0.0, False))
    assert h.servo[0] == pytest.approx(0.05 - 0.8 * slop)
    assert h.linkage[0] == pytest.approx(0.05 - 0.5 * slop)      # reversing inside the slop moves nothing
    h.step(off)


def test_spool_up_takes_seconds_and_the_heli_stays_put():
    h = Helicopter()
    yaw0 = euler(h)[2]
    rpm = []
    for _ in range(8 * 120):
        h.step(cmd_from(h, col=-0.5))
        rpm.append(h.rotor_rpm)
    t90 = next(i for i, r in enumerate(rpm) if r > 0.9 * 1800) / 120
    assert 3.0 < t90 < 8.0
    droop = TREX600.GOV_DROOP_RAD_S_NM * h.gov_int * 30 / math.pi          # rpm lost to the governor's droop
    assert 5 < droop < 40 and rpm[-1] == pytest.approx(1800 - droop, abs=5)
    assert h.on_ground and not h.crashed
    assert abs(math.degrees(euler(h)[2] - yaw0)) < 3.0
    assert math.hypot(h.s[0], h.s[1]) < 0.05
    # disarmed: the motor stops
    for _ in range(5 * 120):
        h.step(cmd_from(h, col=-0.5, armed=False))
    assert h.q_eng == 0.0 and h.rotor_rpm < 1800 * 0.8


# ---------------------------------------------------------------- ground contact and crashes

def test_sits_on_ground_without_sinking():
    h = Helicopter()
    d0 = h.s[2]
    for _ in range(10 * 120):
        h.step(INITIAL_COMMAND)
    assert h.on_ground and not h.crashed
    assert abs(h.s[2] - d0) < 1e-3 and math.hypot(h.s[0], h.s[1]) < 1e-3
    assert h.s[2] == pytest.approx(-0.2, abs=0.01)        # skids 0.2 m below the CG, 4 mm deflection
    assert h.t_us == 10_000_000


def _attitude_hold(h, col):
    tr = h.trim
    r, p, _ = euler(h)
    s = h.s
    return cmd_from(h, col=col, lat=-1.5 * (r - tr["roll"]) - 0.3 * s[10],
                    lon=1.5 * (p - tr["pitch"]) + 0.3 * s[11], tail=-0.5 * s[12])


def test_spin_up_lift_off_and_land_without_bounce():
    h = Helicopter()
    for _ in range(6 * 120):
        h.step(cmd_from(h, col=-0.5))
    for _ in range(3 * 120):
        h.step(_attitude_hold(h, 0.08))
    assert not h.on_ground and -h.s[2] > 2.0
    for _ in range(20 * 120):
        h.step(_attitude_hold(h, -0.04))
        if h.on_ground:
            break
    assert h.on_ground and not h.crashed
    up = 0.0
    for _ in range(2 * 120):
        h.step(_attitude_hold(h, -0.4))
        up = max(up, -h.s[5])
        assert h.on_ground
    assert up < 0.05                                       # no bounce
    assert h.s[2] == pytest.approx(-0.196, abs=0.003)      # no sinking


def test_hard_impact_is_a_crash():
    h = Helicopter()
    h.reset_hover(5.0)
    for _ in range(3 * 120):
        h.step(cmd_from(h, thr=0.0, armed=False))
        if h.crashed:
            break
    assert h.crashed and "impact" in h.crash_reason
    sample, _, truth = h.step(INITIAL_COMMAND)                 # still produces samples, at rest
    assert truth.vel_n_m_s == (0.0, 0.0, 0.0)


def test_tipping_over_is_a_crash():
    h = Helicopter()
    for _ in range(6 * 120):
        h.step(cmd_from(h, col=-0.5))
    for _ in range(3 * 120):
        h.step(cmd_from(h, col=0.0, lat=1.0))
        if h.crashed:
            break
    assert h.crashed and ("tipped" in h.crash_reason or "rotor" in h.crash_reason)


def test_same_seed_same_trajectory_in_process():
    def run(seed):
        h = Helicopter(sensors="typical", seed=seed, wind=(4.0, 200.0, 1.5))
        h.reset_hover(10.0)
        c = h.hover_trim()
        return [h.step(c) for _ in range(120)]
    a, b, c = run(5), run(5), run(6)
    assert a == b and a != c
