"""The plant's per-period kernel: servos, turbulence and the ESC governor, then the RK4 step and the skid
contacts (plant.dynamics), as one numba call from :meth:`plant.model.Helicopter.step`.

The arithmetic is CPython's, in the written order (no fastmath): every trajectory is bit for bit the
pure-Python model's (tests/plant/test_bit_identity.py).
"""
from __future__ import annotations

from numba import njit

from plant import dynamics as dyn

# the actuator state array (Helicopter._act) and the model's part of the kernels' output (after dyn.OUT_N)
A_SERVO, A_LINK, A_TURB, A_JITTER, A_OM_T, A_GOV_INT, A_Q_ENG, A_RING = 0, 4, 8, 11, 12, 13, 14, 15
A_N = 16
O_U, O_GOV_DRAWN = dyn.OUT_N, dyn.OUT_N + 9
O_N = dyn.OUT_N + 10


@njit(cache=True)
def actuate(c0, c1, c2, c3, thr, a, ring, k, zt, izt, zg, izg, rho, out):
    """One period's servos, wind and governor: the inputs ``u`` held over the period (plant.dynamics), written
    to ``out[O_U:O_U + 9]``; ``out[O_GOV_DRAWN]`` 1 if the governor's jitter took its noise ``zg[izg]``.

    ``c0 .. c3`` the commanded ch1, ch2, ch6, tail, ``thr`` the throttle (0 disarmed); ``a`` the state
    (``_A_*``, updated in place), ``ring`` the servos' transport delay (a row per sample), ``k`` the constants
    (:meth:`Helicopter._constants`), ``zt[izt:izt + 3]`` the turbulence's noise, ``rho`` the air density.
    The servos: travel, transport delay, dead band, rate limit, linkage slop; the turbulence: first-order
    Gauss-Markov; the ESC governor: droop, jitter, ramp, PI with the motor's torque and power limits.
    IEEE arithmetic in the written order (numba, no fastmath).
    """
    (trv, db, half_slop, thr_min, thr_nom, thr_top, om_nom, droop, ramp_dt, q_max, p_max, ki, kp, col_mid, col_half,
     k_cyc, tr_mid, tr_half, st0, st1, st2, st3, ph, kk0, kk1, kk2, ws0, ws1, ws2, jit_phi, jit_kick, dt, gust_on,
     u00, u01, u02, u10, u11, u12, u20, u21, u22) = k
    # servos: travel, transport delay, rate limit
    tg = (trv if c0 > trv else (-trv if c0 < -trv else c0),
          trv if c1 > trv else (-trv if c1 < -trv else c1),
          trv if c2 > trv else (-trv if c2 < -trv else c2),
          trv if c3 > trv else (-trv if c3 < -trv else c3))
    nd = ring.shape[0]
    if nd:
        j = int(a[A_RING])
        old = (ring[j, 0], ring[j, 1], ring[j, 2], ring[j, 3])
        for i in range(4):
            ring[j, i] = tg[i]
        a[A_RING] = (j + 1) % nd
        tg = old
    # digital servos: no move inside the dead band, rate limit; then the linkage slop
    sts = (st0, st1, st2, st3)
    for i in range(4):
        lim = sts[i]
        x = a[A_SERVO + i]
        dx = tg[i] - x
        if dx > db or dx < -db:
            x += lim if dx > lim else (-lim if dx < -lim else dx)
            a[A_SERVO + i] = x
        if a[A_LINK + i] > x + half_slop:
            a[A_LINK + i] = x + half_slop
        elif a[A_LINK + i] < x - half_slop:
            a[A_LINK + i] = x - half_slop
    # environment
    if gust_on != 0.0:
        a[A_TURB] = a[A_TURB] * ph + kk0 * zt[izt]
        a[A_TURB + 1] = a[A_TURB + 1] * ph + kk1 * zt[izt + 1]
        a[A_TURB + 2] = a[A_TURB + 2] * ph + kk2 * zt[izt + 2]
    wn, we, wd = ws0 + a[A_TURB], ws1 + a[A_TURB + 1], ws2 + a[A_TURB + 2]
    # ESC governor (discrete, once per sample)
    om = out[16]
    drawn = 0.0
    if thr < thr_min:
        a[A_OM_T] = 0.0
        a[A_GOV_INT] = 0.0
        q_eng = 0.0
    else:
        om_cmd = (1.2 if thr > thr_top else thr / thr_nom) * om_nom
        # droop under load and head-speed jitter (a Gauss-Markov wander of the set speed)
        jit = a[A_JITTER] * jit_phi + jit_kick * zg[izg]
        a[A_JITTER] = jit
        drawn = 1.0
        # the droop follows the governor's integral (the steady load), not its fast proportional part
        om_cmd = om_cmd * (1.0 + jit) - droop * a[A_GOV_INT]
        om_t = a[A_OM_T]
        if om_cmd > om_t:
            base = om_t if om_t > 0.0 else om   # re-engage at the current speed
            b = base + ramp_dt
            om_t = b if b < om_cmd else om_cmd
        else:
            om_t = om_cmd
        a[A_OM_T] = om_t
        err = om_t - om
        pm = p_max / (1.0 if 1.0 > om else om)
        qmax = pm if pm < q_max else q_max
        gi = a[A_GOV_INT] + ki * err * dt
        q_eng = kp * err + gi
        if q_eng > qmax:
            q_eng = qmax
        elif q_eng < 0.0:
            q_eng = 0.0
        else:
            a[A_GOV_INT] = gi
    a[A_Q_ENG] = q_eng
    l0, l1, l2 = a[A_LINK], a[A_LINK + 1], a[A_LINK + 2]
    u_col = u00 * l0 + u01 * l1 + u02 * l2            # unmix_fast
    u_lon = u10 * l0 + u11 * l1 + u12 * l2
    u_lat = u20 * l0 + u21 * l1 + u22 * l2
    u = (col_mid + col_half * u_col, -k_cyc * u_lon, k_cyc * u_lat, tr_mid + tr_half * a[A_LINK + 3], q_eng,
         wn, we, wd, rho)
    for i in range(9):
        out[O_U + i] = u[i]
    out[O_GOV_DRAWN] = drawn
    return u


ACTUATE, ACTUATE_RK4, RK4, CONTACTS = 0, 1, 2, 3       # what advance does


@njit(cache=True)
def advance(mode, c0, c1, c2, c3, thr, a, ring, k, zt, izt, zg, izg, rho, s, ground, skids, c, h, out):
    """The model's one kernel, into ``out`` (``s``, the state at the period's start as a tuple, first):
    ``ACTUATE`` :func:`actuate`; ``ACTUATE_RK4`` then an RK4 step with its contacts
    (plant.dynamics._rk4_contact, the skids if ``ground``); ``RK4`` that step alone, with the inputs
    ``actuate`` left in ``out``; ``CONTACTS`` the contacts of ``s`` alone (plant.dynamics._contacts)."""
    for i in range(19):
        out[i] = s[i]
    if mode == ACTUATE or mode == ACTUATE_RK4:
        u = actuate(c0, c1, c2, c3, thr, a, ring, k, zt, izt, zg, izg, rho, out)
    else:
        u = (out[O_U], out[O_U + 1], out[O_U + 2], out[O_U + 3], out[O_U + 4], out[O_U + 5], out[O_U + 6],
             out[O_U + 7], out[O_U + 8])
    if mode == ACTUATE_RK4 or mode == RK4:
        dyn._rk4_contact(s, u, ground, skids, c, h, ground, out)
    elif mode == CONTACTS:
        dyn._contacts(out, skids, c, out)
    return out
