"""Pure helicopter dynamics: state derivative, RK4 step, ground contact, ISA (no I/O).

The state is a flat sequence of 19 floats; the derivative and the RK4 step are
compiled with numba (``njit``, cached on disk, no fastmath: the IEEE operations
in the written order, the same bits as CPython running the same source; one RK4
step costs a few microseconds in place of about 25 in CPython)::

    0-2   n, e, d          position, local NED about home, m (d = 0 is the ground)
    3-5   vn, ve, vd       velocity, NED, m/s
    6-9   qx, qy, qz, qw   attitude, scalar last; T_IB = A(q) maps NED -> FRD
                           (link.units), i.e. the Hamilton body->NED rotation
    10-12 p, q, r          body rates, FRD, rad/s
    13    a1               main-rotor tip-path-plane tilt aft, rad (+ = thrust tilted back, nose-up moment)
    14    b1               main-rotor tip-path-plane tilt right, rad (+ = right-roll moment)
    15    vi               main-rotor induced velocity, m/s (dynamic inflow, momentum theory)
    16    om               main-rotor speed, rad/s
    17    c1               flybar tilt aft relative to the shaft, rad (the Hiller paddles)
    18    d1               flybar tilt right relative to the shaft, rad

The held inputs over one step are a tuple ``u``::

    th0      collective blade pitch, rad
    a1_cmd   steady-state cyclic aft (= -K_CYC u_lon, before the head's phase), rad
    b1_cmd   steady-state cyclic right (= K_CYC u_lat), rad
    th_tr    tail blade pitch, rad
    q_eng    engine (motor) torque on the rotor shaft, N m
    wn, we, wd  air velocity (wind + turbulence), NED, m/s
    rho      air density, kg/m^3

Equations (after Gavrilets, Mettler & Feron 2001, "GMF", and Mettler, Tischler &
Kanade 2002, "MTK"; symbols of the seed report):

* cyclic phase: (a1c, b1c) are rotated by the head's cross-coupling angle chi
  (swash phasing and flap lag; steady off-axis rate = tan chi of the on-axis rate)
* flybar (Hiller paddles, MTK's stabiliser-bar equations, relative to the shaft):
  dc1/dt = -q + (a1c - c1)/tau_s,  dd1/dt = -p + (b1c - d1)/tau_s
* main rotor flapping, Bell + Hiller mixing (K_bell + K_hiller = 1):
  da1/dt = -q + (K_bell a1c + K_hiller c1 + da1/dmu u_a/(Omega R) - a1)/tau_f, and
  db1/dt = -p + (K_bell b1c + K_hiller d1 - da1/dmu v_a/(Omega R) - b1)/tau_f,
  da1/dmu = 2 K_mu (4/3 th0 - lambda_0); tau_f, tau_s scale with Omega_nom/Omega (Lock number).
  Steady rate per unit cyclic: K_CYC / (tau_f + K_hiller tau_s).
* thrust, blade element to the tip-loss radius B R (Prandtl, B = 1 - sqrt(2 C_T)/b):
  T = rho a b c Omega R^2 / 4 (2/3 B^3 Omega R th0 + B^2 (w_a - kappa g_e v_i)),
  kappa the induced-power factor, g_e = 1 - (R / 4 z)^2 the Cheeseman-Bennett ground
  effect at hub height z (g_e = 1 above 3 R)
* inflow, momentum with apparent mass m_a = 8/3 rho R^3 (Pitt-Peters uniform mode):
  m_a dv_i/dt = T - 2 rho A v_i sqrt(u_a^2 + v_a^2 + (w_a - v_i)^2)
* rotor forces X = -T a1, Y = T b1, Z = -T; moments L = (K_beta s^2 + T h) b1,
  M = (K_beta s^2 + T h) a1, N = -Q_eng (reaction of the motor), s = Omega/Omega_nom
* rotor torque Q = rho A R^3 sigma C_D0/8 Omega^2 (1 + 4.65 mu^2) + T (kappa g_e v_i - w_a)/Omega
  + the tail rotor's profile and induced torque through the gear
* tail: blade element + hover momentum closed form with the axial (sideslip and
  yaw-rate) velocity; force -T_tr along y at (-l_tr, 0, z_TR): N = l_tr T_tr, L = z_TR T_tr
* fuselage: X = -rho/2 S_x u_a V, Y = -rho/2 S_y v_a V, Z = -rho/2 S_z (w_a - v_i) V
* skids: four spring-damper points, tangential bristle friction limited to mu N.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from plant.params import (G_M_S2, ISA_LAPSE_K_M, ISA_P0_PA, ISA_T0_K, R_AIR, HeliParams)

N_STATE = 19
ISA_EXP = _ISA_EXP = G_M_S2 / (R_AIR * ISA_LAPSE_K_M)


def isa(alt_m: float) -> tuple[float, float, float]:
    """ISA troposphere at geometric altitude (AMSL, m) -> (T K, p Pa, rho kg/m^3)."""
    t = ISA_T0_K - ISA_LAPSE_K_M * alt_m
    p = ISA_P0_PA * (t / ISA_T0_K) ** _ISA_EXP
    return t, p, p / (R_AIR * t)


def isa_altitude(p_pa: float) -> float:
    """Inverse ISA: pressure (Pa) -> pressure altitude (m)."""
    return (ISA_T0_K / ISA_LAPSE_K_M) * (1.0 - (p_pa / ISA_P0_PA) ** (1.0 / _ISA_EXP))


def rot_body_to_ned(qx, qy, qz, qw):
    """Rows of R = T_IB^T (body -> NED) from the scalar-last quaternion, as a 9-tuple."""
    xx, yy, zz = qx * qx, qy * qy, qz * qz
    xy, xz, yz = qx * qy, qx * qz, qy * qz
    wx, wy, wz = qw * qx, qw * qy, qw * qz
    return (1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy),
            2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx),
            2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy))


_rot_body_to_ned = njit(cache=True)(rot_body_to_ned)     # the same, compiled (for the kernels)


def euler_from_quat(qx, qy, qz, qw):
    """Roll, pitch, yaw (3-2-1) of the body -> NED rotation."""
    roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    sp = 2.0 * (qw * qy - qz * qx)
    pitch = math.asin(1.0 if sp > 1.0 else (-1.0 if sp < -1.0 else sp))
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return roll, pitch, yaw


def quat_from_euler(roll, pitch, yaw):
    """Scalar-last quaternion of the 3-2-1 Euler angles (body -> NED)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


# the constant vector the kernels read (make_derivative builds it from the parameters, in this order)
_CONSTANTS = ("inv_m ixx iyy izz g R A kT kQ0 kB3 kB2 kappa ge_R4 ge_zmax ge_zmin ge_exp cchi schi k_bell k_hil "
              "taus0_om ma h kb inv_om_nom2 tau0_om om_floor kmu2 Rt At kTt kQt0 ngear lt zt sx sy sz i_rot "
              "q_fric kg cg kgt cgt mu_g aero").split()
_KG, _CG, _KGT, _MU_G = (_CONSTANTS.index(k) for k in ("kg", "cg", "kgt", "mu_g"))


def make_derivative(P: HeliParams) -> "Derivative":
    """Return ``f(s, u, anchors) -> ds/dt`` (19-tuple) for parameters ``P``.

    ``anchors`` is None (far from the ground: the skids are not evaluated) or a
    list of four (n, e) bristle anchors, None for a point not in contact.
    """
    R = P.MR_R_M
    A = math.pi * R * R
    sigma = P.MR_BLADES * P.MR_CHORD_M / (math.pi * R)
    B = P.MR_TIP_LOSS
    Rt = P.TR_R_M
    At = math.pi * Rt * Rt
    chi = P.HEAD_PHASE_RAD
    c = dict(
        inv_m=1.0 / P.MASS_KG, ixx=P.IXX, iyy=P.IYY, izz=P.IZZ, g=G_M_S2 if P.GRAVITY else 0.0, R=R, A=A,
        kT=P.MR_LIFT_SLOPE * P.MR_BLADES * P.MR_CHORD_M * R * R / 4.0,           # x rho x Omega
        kQ0=A * R ** 3 * sigma * P.MR_CD0 / 8.0,                                 # x rho x Omega^2
        kB3=2.0 / 3.0 * B ** 3, kB2=B * B, kappa=P.MR_KAPPA,
        ge_R4=R / 4.0, ge_zmax=3.0 * R, ge_zmin=0.6 * R,
        # the ground effect's square as a run-time exponent: the kernel then calls libm's pow as CPython's
        # ``** 2`` does (LLVM would fold a literal 2 into x * x, which differs in the last bit now and then)
        ge_exp=2.0,
        cchi=math.cos(chi), schi=math.sin(chi), k_bell=1.0 - P.K_HILLER, k_hil=P.K_HILLER,
        taus0_om=P.TAU_FLYBAR_S * P.MR_OMEGA_NOM, ma=8.0 / 3.0 * R ** 3, h=P.MR_H_M, kb=P.K_BETA,
        inv_om_nom2=1.0 / P.MR_OMEGA_NOM ** 2, tau0_om=P.TAU_FLAP_S * P.MR_OMEGA_NOM,
        om_floor=0.2 * P.MR_OMEGA_NOM, kmu2=2.0 * P.K_MU, Rt=Rt, At=At,
        kTt=P.TR_LIFT_SLOPE * P.TR_BLADES * P.TR_CHORD_M * Rt * Rt / 4.0,
        kQt0=At * Rt ** 3 * (P.TR_BLADES * P.TR_CHORD_M / (math.pi * Rt)) * P.MR_CD0 / 8.0,
        ngear=P.TR_GEAR, lt=P.TR_L_M, zt=P.Z_TR_M,
        sx=0.5 * P.FUS_SX_M2, sy=0.5 * P.FUS_SY_M2, sz=0.5 * P.FUS_SZ_M2, i_rot=P.MR_I_ROT,
        q_fric=P.MR_FRICTION_NM, kg=P.GROUND_K_N_M, cg=P.GROUND_C_NS_M, kgt=P.GROUND_KT_N_M,
        cgt=P.GROUND_CT_NS_M, mu_g=P.GROUND_MU, aero=1.0 if P.AERO else 0.0)
    assert list(c) == _CONSTANTS
    return Derivative(np.array([float(c[k]) for k in _CONSTANTS]),
                      np.array([[float(x) for x in pt] for pt in P.SKID_POINTS]))


class Derivative:
    """``f(s, u, anchors)``: the compiled :func:`_derivative` with the parameters' constants bound.

    The skids go to the kernel as one (4, 6) array, a row per point: its body position
    (m) and its bristle anchor (see :func:`_contacts`) as ``(in contact, n, e)``,
    the anchors filled in place.
    """

    def __init__(self, c: np.ndarray, pts: np.ndarray):
        self.c = c
        self.skids = np.zeros((4, 6))
        self.skids[:, :3] = pts
        self.ds = np.zeros(N_STATE)

    def skid_array(self, anchors) -> np.ndarray:
        a = self.skids
        if anchors is not None:
            for i in range(4):
                x = anchors[i]
                if x is None:
                    a[i, 3] = 0.0
                else:
                    a[i, 3] = 1.0
                    a[i, 4] = x[0]
                    a[i, 5] = x[1]
        return a

    def __call__(self, s, u, anchors) -> tuple:
        _derivative(np.array(s, dtype=float), tuple(float(x) for x in u), anchors is not None,
                    self.skid_array(anchors), self.c, self.ds)
        return tuple(self.ds.tolist())


@njit(cache=True)
def _derivative(s, u, ground, skids, c, ds):
    """Write ds/dt of the state ``s`` (array of 19) with inputs ``u`` into ``ds`` (the module docstring's equations).

    ``ground`` False: the skids are not evaluated (far from the ground).  ``skids`` rows are
    ``(x, y, z, in contact, anchor n, anchor e)`` (see :class:`Derivative`); ``c`` the constants
    named in ``_CONSTANTS``.  Compiled (numba, no fastmath: IEEE arithmetic in the written
    order, so the same bits as this function run by CPython).
    """
    (inv_m, ixx, iyy, izz, g, R, A, kT, kQ0, kB3, kB2, kappa, ge_R4, ge_zmax, ge_zmin, ge_exp, cchi, schi, k_bell,
     k_hil, taus0_om, ma, h, kb, inv_om_nom2, tau0_om, om_floor, kmu2, Rt, At, kTt, kQt0, ngear, lt, zt, sx, sy, sz,
     i_rot, q_fric, kg, cg, kgt, cgt, mu_g, aero) = c
    c23 = 2.0 / 3.0
    n, e, d, vn, ve, vd, qx, qy, qz, qw, p, q, r, a1, b1, vi, om, c1, d1 = s
    # T_IB^T = body -> NED rotation
    xx, yy, zz = qx * qx, qy * qy, qz * qz
    xy, xz, yz = qx * qy, qx * qz, qy * qz
    wx, wy, wz = qw * qx, qw * qy, qw * qz
    r00 = 1.0 - 2.0 * (yy + zz); r01 = 2.0 * (xy - wz); r02 = 2.0 * (xz + wy)
    r10 = 2.0 * (xy + wz); r11 = 1.0 - 2.0 * (xx + zz); r12 = 2.0 * (yz - wx)
    r20 = 2.0 * (xz - wy); r21 = 2.0 * (yz + wx); r22 = 1.0 - 2.0 * (xx + yy)
    if aero != 0.0:
        th0, a1c, b1c, thtr, qeng, wn, we, wd, rho = u
        an = vn - wn; ae = ve - we; ad = vd - wd
        ua = r00 * an + r10 * ae + r20 * ad          # body air-relative velocity
        va = r01 * an + r11 * ae + r21 * ad
        wa = r02 * an + r12 * ae + r22 * ad
        # ground effect (Cheeseman-Bennett) at the hub height above the ground
        zh = h * r22 - d
        if zh < ge_zmax:
            zh = zh if zh > ge_zmin else ge_zmin
            vk = kappa * (1.0 - (ge_R4 / zh) ** ge_exp) * vi
        else:
            vk = kappa * vi
        # main rotor thrust (tip loss) and dynamic inflow
        omR = om * R
        T = rho * kT * om * (kB3 * omR * th0 + kB2 * (wa - vk))
        wv = wa - vi
        uv2 = ua * ua + va * va
        vm = math.sqrt(uv2 + wv * wv) + 1e-3
        dvi = (T - 2.0 * rho * A * vm * vi) / (rho * ma)
        # flybar and main-rotor flapping (Bell-Hiller), cyclic rotated by the head's phase
        omg = om if om > om_floor else om_floor
        tau = tau0_om / omg
        taus = taus0_om / omg
        omRg = omg * R
        ac = cchi * a1c - schi * b1c
        bc = schi * a1c + cchi * b1c
        dc1 = -q + (ac - c1) / taus
        dd1 = -p + (bc - d1) / taus
        dadmu = kmu2 * (4.0 / 3.0 * th0 - vi / omRg)
        da1 = -q + (dadmu * ua / omRg + k_bell * ac + k_hil * c1 - a1) / tau
        db1 = -p + (-dadmu * va / omRg + k_bell * bc + k_hil * d1 - b1) / tau
        kbe = kb * om * om * inv_om_nom2 + T * h
        L = kbe * b1
        M = kbe * a1
        N = -qeng
        X = -T * a1
        Y = T * b1
        Z = -T
        # rotor torque and speed
        mu2 = uv2 / (omRg * omRg)
        qmr = rho * kQ0 * om * om * (1.0 + 4.65 * mu2) + T * (vk - wa) / omg
        # tail rotor: thrust to -y at (-lt, 0, zt); axial (climb) speed along -y
        omt = ngear * om
        vc = -(va - lt * r - zt * p)
        kk = rho * kTt * omt
        xb = c23 * Rt * omt * thtr - vc
        c2 = 2.0 * rho * At
        if xb >= 0.0:
            vit = (-kk + math.sqrt(kk * kk + 4.0 * c2 * kk * xb)) / (2.0 * c2)
            ttr = c2 * vit * vit
        else:
            vit = (-kk + math.sqrt(kk * kk - 4.0 * c2 * kk * xb)) / (2.0 * c2)
            ttr = -c2 * vit * vit
        # the tail's profile and induced power, carried by the main shaft through the gear
        qmr += (rho * kQt0 * omt * omt * omt + abs(ttr) * (vit if vit > 0.0 else -vit)) / omg
        dom = (qeng - qmr - q_fric * math.tanh(om * 0.2)) / i_rot
        Y -= ttr
        N += lt * ttr
        L += zt * ttr
        # fuselage drag (in the rotor wake)
        qd = rho * vm
        X -= sx * qd * ua
        Y -= sy * qd * va
        Z -= sz * qd * wv
    else:
        X = Y = Z = L = M = N = 0.0
        dvi = da1 = db1 = dom = dc1 = dd1 = 0.0
    if ground:
        for i in range(4):
            cx, cy, cz = skids[i, 0], skids[i, 1], skids[i, 2]
            zc = d + r20 * cx + r21 * cy + r22 * cz
            if zc <= 0.0:
                continue
            # point velocity: v + R (w x c)
            ox = q * cz - r * cy; oy = r * cx - p * cz; oz = p * cy - q * cx
            pvn = vn + r00 * ox + r01 * oy + r02 * oz
            pve = ve + r10 * ox + r11 * oy + r12 * oz
            pvd = vd + r20 * ox + r21 * oy + r22 * oz
            fn = kg * zc + cg * pvd
            if fn <= 0.0:
                continue
            pn = n + r00 * cx + r01 * cy + r02 * cz
            pe = e + r10 * cx + r11 * cy + r12 * cz
            if skids[i, 3] == 0.0:
                ftn = -cgt * pvn; fte = -cgt * pve
            else:
                ftn = -kgt * (pn - skids[i, 4]) - cgt * pvn
                fte = -kgt * (pe - skids[i, 5]) - cgt * pve
            ft = math.sqrt(ftn * ftn + fte * fte)
            lim = mu_g * fn
            if ft > lim:
                ftn *= lim / ft; fte *= lim / ft
            # NED force (ftn, fte, -fn) -> body
            fx = r00 * ftn + r10 * fte - r20 * fn
            fy = r01 * ftn + r11 * fte - r21 * fn
            fz = r02 * ftn + r12 * fte - r22 * fn
            X += fx; Y += fy; Z += fz
            L += cy * fz - cz * fy
            M += cz * fx - cx * fz
            N += cx * fy - cy * fx
    # translational, NED
    ds[0] = vn; ds[1] = ve; ds[2] = vd
    ds[3] = (r00 * X + r01 * Y + r02 * Z) * inv_m
    ds[4] = (r10 * X + r11 * Y + r12 * Z) * inv_m
    ds[5] = (r20 * X + r21 * Y + r22 * Z) * inv_m + g
    # quaternion: dq/dt = 1/2 q (x) (w, 0), Hamilton, scalar last
    ds[6] = 0.5 * (qw * p + qy * r - qz * q)
    ds[7] = 0.5 * (qw * q + qz * p - qx * r)
    ds[8] = 0.5 * (qw * r + qx * q - qy * p)
    ds[9] = -0.5 * (qx * p + qy * q + qz * r)
    # rotational, Euler's equations (principal axes)
    ds[10] = (L + (iyy - izz) * q * r) / ixx
    ds[11] = (M + (izz - ixx) * p * r) / iyy
    ds[12] = (N + (ixx - iyy) * p * q) / izz
    ds[13] = da1; ds[14] = db1; ds[15] = dvi; ds[16] = dom; ds[17] = dc1; ds[18] = dd1


@njit(cache=True)
def _rk4(s, u, ground, skids, c, h):
    """One classical Runge-Kutta step (tuple of 19 in, new array out); the quaternion (states 6-9) renormalised."""
    hh = 0.5 * h
    h6 = h / 6.0
    k0 = np.empty(N_STATE); k1 = np.empty(N_STATE); k2 = np.empty(N_STATE); k3 = np.empty(N_STATE)
    x = np.empty(N_STATE)
    s = np.array(s)             # a tuple in (the cheapest to hand over from CPython)
    _derivative(s, u, ground, skids, c, k0)
    for i in range(N_STATE):
        x[i] = s[i] + hh * k0[i]
    _derivative(x, u, ground, skids, c, k1)
    for i in range(N_STATE):
        x[i] = s[i] + hh * k1[i]
    _derivative(x, u, ground, skids, c, k2)
    for i in range(N_STATE):
        x[i] = s[i] + h * k2[i]
    _derivative(x, u, ground, skids, c, k3)
    for i in range(N_STATE):
        x[i] = s[i] + h6 * (k0[i] + 2.0 * (k1[i] + k2[i]) + k3[i])
    k = 1.0 / math.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9])
    x[6] *= k; x[7] *= k; x[8] *= k; x[9] *= k
    return x


# the output of :func:`_rk4_contact`: the new state, its body -> NED rotation, then per skid point
# (in contact, sink speed, pn, pe, dn, de, slide limit), then the worst sink speed, the contact count, and 1 if
# the same points are in contact as before and none of them can slide (the anchors stand as they are)
OUT_R = N_STATE
OUT_PT = OUT_R + 9
PT_W = 7
OUT_VMAX = OUT_PT + 4 * PT_W
OUT_SAME = OUT_VMAX + 2
OUT_N = OUT_VMAX + 3
_SURE = 1.0 - 1e-9          # dn^2 + de^2 below lim^2 by this: hypot(dn, de) < lim whatever its last bits
GROUND_ZONE_D = -0.6           # CG deeper than this (NED d, m): the skids are evaluated


@njit(cache=True)
def _contacts(x, skids, c, out):
    """The skids' contacts after a step, for the state ``x`` (array) into ``out`` (see ``OUT_*``).  A point in
    contact keeps its bristle anchor unless the spring force exceeds ``mu N``, when the anchor slides so that
    the force equals ``mu N`` (:meth:`plant.model.Helicopter._contacts_done` does the slide).  Out, but the
    slide: per point in contact ``(1, pvd, pn, pe, dn, de, lim)`` with ``(dn, de)`` the bristle's stretch from its
    anchor (``skids`` row: in contact, anchor n, e; a new contact anchors at ``(pn, pe)``), the slide limit
    ``lim = mu N / k_t``; the caller takes ``hypot(dn, de)`` (CPython's, to the bit) and slides.  Also the
    rotation of ``x`` (from ``OUT_R``), the worst sink speed, the count, and ``OUT_SAME``: 1 when the points
    in contact are those anchored in ``skids`` and each stretch is surely inside its limit (``dn^2 + de^2 <
    lim^2 (1 - 1e-9)``: then ``hypot(dn, de) < lim`` within any rounding; the caller keeps the anchors)."""
    n, e, d, vd, p, q, r = x[0], x[1], x[2], x[5], x[10], x[11], x[12]
    r0, r1, r2, r3, r4, r5, r6, r7, r8 = _rot_body_to_ned(x[6], x[7], x[8], x[9])
    out[OUT_R] = r0; out[OUT_R + 1] = r1; out[OUT_R + 2] = r2
    out[OUT_R + 3] = r3; out[OUT_R + 4] = r4; out[OUT_R + 5] = r5
    out[OUT_R + 6] = r6; out[OUT_R + 7] = r7; out[OUT_R + 8] = r8
    kg, cg, kgt, mu = c[_KG], c[_CG], c[_KGT], c[_MU_G]
    vmax = 0.0
    count = 0
    same = 1.0
    for i in range(skids.shape[0]):
        o = OUT_PT + PT_W * i
        cx, cy, cz = skids[i, 0], skids[i, 1], skids[i, 2]
        zc = d + r6 * cx + r7 * cy + r8 * cz
        if zc <= 0.0:
            out[o] = 0.0
            if skids[i, 3] != 0.0:
                same = 0.0
            continue
        count += 1
        ox = q * cz - r * cy; oy = r * cx - p * cz; oz = p * cy - q * cx
        pvd = vd + r6 * ox + r7 * oy + r8 * oz
        if pvd > vmax:
            vmax = pvd
        pn = n + r0 * cx + r1 * cy + r2 * cz
        pe = e + r3 * cx + r4 * cy + r5 * cz
        if skids[i, 3] != 0.0:
            an, ae = skids[i, 4], skids[i, 5]
        else:
            an, ae = pn, pe
            same = 0.0
        fn = kg * zc + cg * pvd
        if not fn > 0.0:
            fn = 0.0
        dn = pn - an
        de = pe - ae
        lim = mu * fn / kgt
        if not dn * dn + de * de < lim * lim * _SURE:
            same = 0.0
        out[o] = 1.0; out[o + 1] = pvd; out[o + 2] = pn; out[o + 3] = pe
        out[o + 4] = dn; out[o + 5] = de; out[o + 6] = lim
    out[OUT_VMAX] = vmax
    out[OUT_VMAX + 1] = count
    out[OUT_SAME] = same


@njit(cache=True)
def _rk4_contact(s, u, ground, skids, c, h, contacts, out):
    """:func:`_rk4` into ``out[:19]``, then the new state's rotation and, if ``contacts`` and the CG is below
    ``GROUND_ZONE_D``, its skid contacts (:func:`_contacts`); out of the zone the contact count is -1."""
    x = _rk4(s, u, ground, skids, c, h)
    for i in range(N_STATE):
        out[i] = x[i]
    if contacts and x[2] > GROUND_ZONE_D:
        _contacts(x, skids, c, out)
    else:
        _contacts(x, skids[:0], c, out)    # the rotation only (no points)
        out[OUT_VMAX + 1] = -1.0
    return out


def rk4_step(f: Derivative, s, u, anchors, h: float) -> list:
    """One classical Runge-Kutta step of length ``h`` with the inputs ``u`` and ground ``anchors`` held.

    ``s`` (19 Python floats) in, a new list out; the quaternion (states 6-9) is renormalised.
    """
    return _rk4(tuple(s), u, anchors is not None, f.skid_array(anchors), f.c, h).tolist()


