"""T-Rex 600 class helicopter and sensor parameters (data only, SI units).

Sources
-------
[GMF]  V. Gavrilets, B. Mettler, E. Feron, "Nonlinear model for a small-size
       acrobatic helicopter", AIAA GNC 2001-4333, Table 1 (X-Cell 60: 8.2 kg,
       R = 0.775 m, 1600 rpm, K_beta = 54 N m/rad, tau_e = 0.1 s with the
       Bell-Hiller bar folded in, K_mu = 0.2, A_lon = B_lat = 4.2 rad/rad,
       a = 5.5 /rad, C_D0 = 0.024, fuselage S_x,y,z = 0.1/0.22/0.15 m^2).
       These X-Cell figures are quoted from the paper as recalled; they were
       not re-checked against the original table when this module was written.
[APH]  ArduPilot libraries/SITL/SIM_Helicopter.cpp: a servo transport-delay
       buffer (``_time_delay``, 50 ms for its conventional heli), first-order
       tip-path-plane dynamics ``b1s_dot = -p - b1s/tf + ...`` with tf = 0.068 s
       (its 4.5 kg, 1500 rpm lumped head), tail thrust
       ~ (rpm/nominal)^2, engine reaction torque on yaw, a rotor run-up model.
[MTK]  B. Mettler, M. B. Tischler, T. Kanade, "System identification modeling of a
       small-scale unmanned rotorcraft for flight control design", J. AHS 47(1),
       2002: the hybrid flybar model (stabiliser-bar and TPP first-order equations,
       Bell and Hiller inputs, cross-coupling terms A_b, B_a).
[LEI]  J. G. Leishman, Principles of Helicopter Aerodynamics, 2nd ed., 2006: tip
       loss (Prandtl), induced-power factor kappa 1.15, ground effect (Cheeseman
       and Bennett 1955, T/T_oge = 1 / (1 - (R/4z)^2)).
[SK]   R. E. Sheldahl, P. C. Klimas, "Aerodynamic characteristics of seven symmetrical
       airfoil sections...", Sandia SAND80-2114, 1981: NACA 0012 C_d0 about 0.011 at
       Re 3.6e5.
[FUT]  Futaba digital servo datasheets of 2008 (S9252, S9251): speed at 4.8 V.
[REP]  The seed report, Sec. V: T-Rex 600 CF, 600 mm blades, 120-degree CCPM,
       mechanical Bell-Hiller stabiliser bar; symbols K_lon, K_lat, K_beta,
       K_lambda, z_TR.

Scaling X-Cell -> T-Rex 600 (about 3.2 kg, 1.35 m disc, 1800 rpm): mass
ratio 0.39, length ratio 0.87; inertias scale with m l^2 (x 0.30), hub
stiffness with m g l (x 0.34), the flapping time constant with 1/Omega
(x 0.89).  Values marked "est." are engineering estimates for the class
(manufacturer's data: 600 mm blades, tail ratio about 4.5).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

G_M_S2 = 9.80665


@dataclass(frozen=True)
class HeliParams:
    """Rigid body, rotors, engine, servos and skids.  Frame FRD about the CG."""
    # --- rigid body -------------------------------------------------------
    MASS_KG: float = 3.2              # [REP] class figure with autopilot
    IXX: float = 0.053                # kg m^2, [GMF] 0.18 x 0.30
    IYY: float = 0.100                # kg m^2, [GMF] 0.34 x 0.30
    IZZ: float = 0.083                # kg m^2, [GMF] 0.28 x 0.30
    # --- main rotor (turns clockwise seen from above, +z FRD) -------------
    MR_R_M: float = 0.675             # 1.35 m disc (600 mm blades + hub)
    MR_CHORD_M: float = 0.055         # est., 600 mm blades
    MR_BLADES: int = 2
    MR_LIFT_SLOPE: float = 5.5        # /rad [GMF]
    MR_CD0: float = 0.013             # [SK] NACA 0012 smooth: 0.011 at Re 3.5e5 (0.75 R: 0.055 m x
                                      # 95 m/s / 1.5e-5), +20 % for a hobby blade's finish and grips
                                      # (est.); [GMF]'s 0.024 made profile power 84 % of hover power
    MR_TIP_LOSS: float = 0.976        # Prandtl B = 1 - sqrt(2 C_T)/b at C_T = 1.1e-3 [LEI]
    MR_KAPPA: float = 1.15            # induced-power factor (non-uniform inflow) [LEI]
    MR_H_M: float = 0.23              # hub above the CG (est.; [GMF] 0.235)
    MR_OMEGA_NOM: float = 1800.0 * 2.0 * math.pi / 60.0   # rad/s
    MR_I_ROT: float = 0.06            # rotor + drive inertia about the shaft, kg m^2 (est.)
    K_BETA: float = 18.0              # hub torsional stiffness N m/rad ([GMF] 54 x 0.34)
    # --- rotor head: Bell-Hiller flybar ([MTK] structure, time constants at MR_OMEGA_NOM) ---
    TAU_FLAP_S: float = 0.028         # main-rotor flap time constant 16/(gamma Omega): Lock number
                                      # gamma = rho a c R^4 / I_b = 3.0 with 145 g blades (I_b 0.025 kg m^2)
    TAU_FLYBAR_S: float = 0.045       # flybar (paddle) time constant, est.: sets the full-cyclic rate
                                      # 240 deg/s ([APH] 4.6-5.9 rad/s; 600-class 200-400 deg/s)
    K_HILLER: float = 0.5             # main-blade cyclic per rad of flybar tilt (Hiller); Bell = 1 - this
    K_CYC: float = 0.21               # rad of steady cyclic (flybar / TPP tilt) per unit u_lon, u_lat:
                                      # 12 deg at full plate tilt (est., 600-class +-10-12 deg)
    HEAD_PHASE_RAD: float = math.radians(16.0)  # cross-coupling: steady off-axis rate = tan 16 deg
                                      # = 29 % of the on-axis ([MTK] A_b, B_a; [APH] off-axis terms)
    K_MU: float = 0.2                 # flap-back (speed stability) scaling [GMF]
    COL_MID_RAD: float = math.radians(2.0)    # blade pitch at u_col = 0
    COL_HALF_RAD: float = math.radians(8.0)   # blade pitch per unit u_col (-6..+10 deg)
    # --- tail rotor (thrust to the left pushes the nose right) ------------
    TR_R_M: float = 0.13              # est. (95 mm tail blades)
    TR_CHORD_M: float = 0.025         # est.
    TR_BLADES: int = 2
    TR_LIFT_SLOPE: float = 5.0        # /rad [GMF]
    TR_GEAR: float = 4.5              # tail / main rotor speed (est.)
    TR_L_M: float = 0.80              # tail rotor behind the CG (est.)
    Z_TR_M: float = -0.12             # tail rotor hub along body z (above CG is negative) [REP z_TR]
    TR_MID_RAD: float = math.radians(8.0)    # at tail = 0
    TR_HALF_RAD: float = math.radians(20.0)  # per unit tail (+1 = more thrust = nose right)
    # --- fuselage ----------------------------------------------------------
    FUS_SX_M2: float = 0.05           # flat-plate areas ([GMF] 0.1/0.22/0.15 scaled, est.)
    FUS_SY_M2: float = 0.12
    FUS_SZ_M2: float = 0.10
    # --- engine / ESC governor (electric, throttle channel 0..1) ----------
    THR_MIN: float = 0.1              # below: motor off
    THR_NOM: float = 0.8              # throttle giving MR_OMEGA_NOM (governor target is linear)
    GOV_RAMP_RAD_S2: float = 300.0 * 2.0 * math.pi / 60.0  # soft start, 300 rpm/s: 6 s to 1800 rpm [APH]
    GOV_KP: float = 0.6               # N m per rad/s
    GOV_KI: float = 4.0               # N m per rad
    MOTOR_P_MAX_W: float = 2500.0     # est. 12S 600 class
    MOTOR_Q_MAX_NM: float = 12.0
    MR_FRICTION_NM: float = 0.05   # bearings and gears
    BUS_V: float = 44.4               # 12S pack: motor current = shaft power / BUS_V (magnetometer)
    GOV_DROOP_RAD_S_NM: float = 1.8   # governor droop: set speed falls 1.8 rad/s per N m of load
                                      # (2 % at hover torque: a 2008 ESC governor, est.)
    GOV_JITTER: float = 0.001         # head-speed jitter, fraction of the set speed (Gauss-Markov, est.)
    GOV_JITTER_TAU_S: float = 1.0
    # --- servos: 2008 digital servos ([FUT] Futaba S9252 cyclic, S9251 tail, as recalled) ---
    SERVO_DELAY_S: float = 0.008      # transport delay, rounded to whole samples (see docs/plant.md)
    SERVO_RATE_S: float = 16.7        # cyclic/collective, travel units per second: 0.06 s / 60 deg at
                                      # 4.8 V is 1000 deg/s, loaded about 750 deg/s; +-1 = +-45 deg
    SERVO_TAIL_RATE_S: float = 22.2   # tail, 0.045 s / 60 deg loaded (+-1 = +-45 deg)
    SERVO_DEADBAND: float = 0.004     # 2 us of the +-500 us pulse range: no move below this error
    SERVO_SLOP: float = 0.006         # gear and ball-link backlash, travel units (about 0.27 deg)
    SERVO_TRAVEL: float = 1.0
    # --- skids: four contact points (x, y, z) body, m --------------------
    SKID_POINTS: tuple = ((0.17, -0.12, 0.20), (0.17, 0.12, 0.20),   # CG centred: sits level
                          (-0.17, -0.12, 0.20), (-0.17, 0.12, 0.20))
    GROUND_K_N_M: float = 2000.0      # per point: 4 mm static deflection
    GROUND_C_NS_M: float = 80.0       # per point: about critical in heave
    GROUND_KT_N_M: float = 2000.0     # tangential bristle stiffness
    GROUND_CT_NS_M: float = 40.0
    GROUND_MU: float = 0.8           # skids on grass
    CRASH_V_M_S: float = 2.5          # touchdown speed of a point that counts as a crash
    CRASH_TILT_RAD: float = math.radians(60.0)
    AERO: bool = True                 # False: rigid body + gravity only (tests)
    GRAVITY: bool = True


TREX600 = HeliParams()


@dataclass(frozen=True)
class SensorProfile:
    """Sensor hardware per profile; every number's source is in docs/plant.md (Sensors)."""
    name: str
    # accelerometer / gyro: white floor as a noise density, anti-alias low-pass (order 0 = none)
    imu_lpf_order: int = 0
    imu_lpf_hz: float = 0.0
    accel_nd_m_s2_rthz: float = 0.0
    accel_bias_m_s2: float = 0.0       # per axis, 1 sigma, drawn from the seed
    gyro_nd_rad_s_rthz: float = 0.0
    gyro_bias_rad_s: float = 0.0       # per axis, 1 sigma, drawn from the seed
    gyro_bias_rw_rad_s_rts: float = 0.0    # bias random walk, rad/s per sqrt(s)
    gyro_g_sens_rad_s_per_m_s2: float = 0.0
    # rotor vibration at the sensor at nominal rotor speed (scales with (Omega/Omega_nom)^2)
    vib_1rev_m_s2: float = 0.0         # x, y: main-rotor imbalance
    vib_2rev_m_s2: float = 0.0         # z (30 % in x, y): two-blade thrust ripple
    vib_tail_m_s2: float = 0.0         # y (40 % in z): tail rotor
    vib_gyro_rad_s: float = 0.0        # per harmonic (1/rev roll and pitch, tail yaw)
    # magnetometer
    mag_noise_frac: float = 0.0        # of the field magnitude
    mag_hard_iron_gauss: tuple = (0.0, 0.0, 0.0)
    mag_soft_iron: tuple = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)   # symmetric S - I: xx, yy, zz, xy, xz, yz
    mag_motor_gauss_per_a: tuple = (0.0, 0.0, 0.0)   # field from the motor current (load)
    # barometer
    baro_noise_m: float = 0.0
    baro_drift_m: float = 0.0          # Gauss-Markov sigma
    baro_drift_tau_s: float = 300.0
    baro_wash_k: float = 0.0           # static error -k 1/2 rho v_i^2 (the rotor's downwash on the port)
    baro_wash_gust: float = 0.0        # fluctuation of the wash term, fraction (Gauss-Markov, 0.2 s)
    baro_dyn_k: float = 0.0            # static error -k 1/2 rho V_air^2 (position error of the port)
    baro_ground_k: float = 0.0         # +k (T/A) (R/4z)^2: ground-effect overpressure under the disc
    diff_noise_hpa: float = 0.0
    temp_noise_c: float = 0.0
    # GPS
    gps_pos_sigma_m: float = 0.0       # Gauss-Markov per horizontal axis
    gps_pos_tau_s: float = 60.0
    gps_alt_sigma_m: float = 0.0
    gps_vel_noise_m_s: float = 0.0
    gps_jump_interval_s: float = 0.0   # mean time between position jumps (0 = none)
    gps_jump_m: float = 0.0            # jump size, 1 sigma per horizontal axis
    gps_latency_s: float = 0.0
    gps_ttff_s: float = 0.0            # no fix before this time
    gps_satellites: int = 12
    gps_rate_hz: float = 5.0

    @property
    def hardware(self) -> bool:
        """False for ``ideal``: the inertial sensors return the truth untouched."""
        return bool(self.accel_nd_m_s2_rthz or self.gyro_nd_rad_s_rthz or self.imu_lpf_order
                    or self.vib_1rev_m_s2 or self.vib_2rev_m_s2 or self.vib_tail_m_s2
                    or self.vib_gyro_rad_s or self.gyro_g_sens_rad_s_per_m_s2)


_DEG = math.pi / 180.0
_UG = 1e-6 * G_M_S2

SENSOR_PROFILES = {
    "ideal": SensorProfile("ideal"),
    # a current hobby autopilot, well mounted (ICM-20602-class IMU, MS5611 baro, u-blox M8 GPS)
    "typical": SensorProfile(
        "typical",
        imu_lpf_order=2, imu_lpf_hz=100.0,
        accel_nd_m_s2_rthz=100 * _UG, accel_bias_m_s2=0.05,
        gyro_nd_rad_s_rthz=0.004 * _DEG, gyro_bias_rad_s=0.003,
        gyro_bias_rw_rad_s_rts=2e-5, gyro_g_sens_rad_s_per_m_s2=0.1 * _DEG / G_M_S2,
        vib_1rev_m_s2=0.4, vib_2rev_m_s2=0.8, vib_tail_m_s2=0.5, vib_gyro_rad_s=0.01,
        # hard iron of 29 % of the 0.49 G field before PREFLIGHT_CALIBRATION (mag); soft iron 1-3 %
        mag_noise_frac=0.005, mag_hard_iron_gauss=(0.09, -0.07, 0.08),
        mag_soft_iron=(0.03, -0.02, 0.01, 0.01, 0.0, 0.005), mag_motor_gauss_per_a=(0.0005, -0.0003, 0.0008),
        baro_noise_m=0.15, baro_drift_m=0.5, baro_wash_k=0.2, baro_wash_gust=0.2, baro_dyn_k=0.2,
        baro_ground_k=0.3, diff_noise_hpa=0.005, temp_noise_c=0.05,
        gps_pos_sigma_m=0.8, gps_pos_tau_s=120.0, gps_alt_sigma_m=1.5, gps_vel_noise_m_s=0.05,
        gps_jump_interval_s=600.0, gps_jump_m=0.5,
        gps_latency_s=0.2, gps_ttff_s=1.0, gps_satellites=14, gps_rate_hz=5.0),
    # The report's levels (interfaces.md 11: accel 0.30 g, mag 2 %, gyro 0.25 deg/s noise + 0.25 deg/s
    # bias) on 2008-class parts: ADXL330 accelerometer and ADXRS-class gyro, both behind RC poles at 50 Hz, hard-mounted
    # on the frame, so the 0.30 g is mostly rotor vibration over the ADXL330 floor; an HMC-class compass
    # calibrated on the ground (no hard iron) that feels the motor current; an MPX-class baro in the
    # downwash; a 2008 single-frequency GPS (u-blox 5 / SiRF III class: 2.5 m CEP, wandering over minutes).
    "report": SensorProfile(
        "report",
        imu_lpf_order=1, imu_lpf_hz=50.0,
        accel_nd_m_s2_rthz=280 * _UG, accel_bias_m_s2=0.05,
        gyro_nd_rad_s_rthz=0.041 * _DEG, gyro_bias_rad_s=0.25 * _DEG,
        gyro_bias_rw_rad_s_rts=0.005 * _DEG, gyro_g_sens_rad_s_per_m_s2=0.2 * _DEG / G_M_S2,
        vib_1rev_m_s2=5.0, vib_2rev_m_s2=11.5, vib_tail_m_s2=15.0, vib_gyro_rad_s=0.3 * _DEG,
        mag_noise_frac=0.02, mag_soft_iron=(0.02, -0.015, 0.01, 0.01, 0.005, 0.0),
        mag_motor_gauss_per_a=(0.0005, -0.00035, 0.0006),        # 0.0009 G/A: 1.8 % of |B| at hover
        baro_noise_m=0.3, baro_drift_m=0.25, baro_wash_k=0.5, baro_wash_gust=0.3, baro_dyn_k=0.3,
        baro_ground_k=1.0, diff_noise_hpa=0.005, temp_noise_c=0.05,
        gps_pos_sigma_m=2.1, gps_pos_tau_s=180.0, gps_alt_sigma_m=4.0, gps_vel_noise_m_s=0.1,
        gps_jump_interval_s=180.0, gps_jump_m=1.0,
        gps_latency_s=0.2, gps_ttff_s=1.0, gps_satellites=8, gps_rate_hz=4.0),
}

# Environment
ISA_T0_K = 288.15
ISA_P0_PA = 101325.0
ISA_LAPSE_K_M = 0.0065
R_AIR = 287.053
TURB_LENGTH_M = 30.0                  # Dryden low-altitude length scale near 10 m height (MIL-F-8785C: L = h/(0.177+0.000823h)^1.2, clamped)
TURB_V_REF_MIN_M_S = 2.0              # correlation time = L / max(V, this)
