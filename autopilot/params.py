"""The autopilot's one parameter table: every gain, limit, rate and estimator choice.

Each entry is defined once, here, with its unit, range, default, the report's
value and where the report gives it; the ground-station parameter service,
the persisted store and ``docs/parameters.md`` (``python -m autopilot.params``)
are all derived from this table.  Names follow MAVLink's 16-character limit in
GROUP_NAME form.  The table's order fixes the 0-based PARAM_VALUE indexes: append,
never reorder.

Control gains are retuned to fly the plant (the report's gains belong to its
airframe and its feet-based units); ``report`` keeps the report's figure as
printed, in the report's units, for comparison.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.estimation.types import EST_TYPE
from link.units import FT_M


@dataclass(frozen=True, slots=True)
class ParamDef:
    name: str                 # <= 16 characters, GROUP_NAME
    default: float
    min: float
    max: float
    units: str                # SI ("m", "rad", "s", "1/s", ...) or "" for dimensionless
    description: str
    report: str = ""          # the report's value as printed, with its units ("125 ft"), or ""
    ref: str = ""             # where: "App. MAG", "eq. (49)", "Sec. IV.C"
    integer: bool = False     # enum / count / flag: MAV_PARAM_TYPE_INT32 on the wire (bytewise, interfaces.md 4)
    divides: int = 0          # > 0: the value must divide this (a loop rate: a divisor of the sensor rate)

    def __post_init__(self):
        if not (0 < len(self.name) <= 16):
            raise ValueError(f"parameter name {self.name!r} must have 1-16 characters")
        if not (self.min <= self.default <= self.max):
            raise ValueError(f"{self.name}: default {self.default} outside [{self.min}, {self.max}]")

    @property
    def type_name(self) -> str:
        """The wire type: ``INT32`` for integer parameters, else ``REAL32``."""
        return "INT32" if self.integer else "REAL32"

    def check(self, value: float) -> str | None:
        """None if ``value`` is acceptable, else the reason (for the STATUSTEXT)."""
        if not math.isfinite(value):
            return f"{self.name}: {value} is not a finite number"
        if value < self.min or value > self.max:
            return f"{self.name}: {value:g} outside [{self.min:g}, {self.max:g}] {self.units}".rstrip()
        if self.integer and value != int(value):
            return f"{self.name}: {value:g} is not an integer"
        if self.divides and (value <= 0 or self.divides % int(value) or value != int(value)):
            return f"{self.name}: {value:g} does not divide {self.divides}"
        return None


_FT = FT_M          # metres per foot, for the report's figures below
_SENSOR_HZ = 120   # link.hil.DEFAULT_RATE_HZ: the loop rates must divide it

# Estimator names, the values of EST_TYPE (the one enum: autopilot.estimation.types.EST_TYPE).
EST_TYPES = tuple(t.name for t in EST_TYPE)
TILT_COMPASS, TRIAD, Q_METHOD, QUEST, QUEST_PSEUDO, GYRO_TILT_COMPASS, MEKF = (int(t) for t in EST_TYPE)


def _servo(ch: int) -> tuple[ParamDef, ...]:
    return (
        ParamDef(f"SERVO{ch}_TRIM", 0.0, -0.5, 0.5, "", f"channel {ch} servo trim (added after reversing)",
                 "servo parameters (GUI)", "Sec. VI.E"),
        ParamDef(f"SERVO{ch}_MIN", -1.0, -1.0, 0.0, "", f"channel {ch} servo lower travel limit",
                 "servo parameters (GUI)", "Sec. VI.E"),
        ParamDef(f"SERVO{ch}_MAX", 1.0, 0.0, 1.0, "", f"channel {ch} servo upper travel limit",
                 "servo parameters (GUI)", "Sec. VI.E"),
        ParamDef(f"SERVO{ch}_REV", 0, 0, 1, "", f"channel {ch} servo reversed (1) or normal (0)",
                 "servo parameters (GUI)", "Sec. VI.E", integer=True),
    )


PARAMS: tuple[ParamDef, ...] = (
    # ---- estimator (report Secs. III-IV)
    ParamDef("EST_TYPE", GYRO_TILT_COMPASS, 0, 6, "",
             "attitude estimator: " + ", ".join(f"{int(t)} {t.name}" for t in EST_TYPE)
             + " (beyond the report); switchable in flight",
             "gyro-compensated tilt sensor and compass", "Sec. VI.D", integer=True),
    ParamDef("EST_ALPHA", 0.004, 0.0, 1.0, "",
             "gyro-compensated tilt/compass measurement weight per 120 Hz sample (0.004: tau 2 s; the report's "
             "0.02 at 100 Hz, tau 0.5 s, lets accelerations tilt the estimate and the plant diverges)",
             "0.02", "eqs. (42), (47) (E8, E11, E13)"),
    ParamDef("EST_W_GRAV", 0.01, 0.0, 10.0, "", "QUEST weight of the gravity observation", "0.01", "eq. (28b)"),
    ParamDef("EST_W_MAG", 0.07, 0.0, 10.0, "", "QUEST weight of the magnetic observation", "0.07", "eq. (28b)"),
    ParamDef("EST_W_PSEUDO", 1.97, 0.0, 10.0, "", "QUEST weight of the gyro pseudo-vector", "1.97",
             "eq. (28b), (37)-(39) (E6)"),
    ParamDef("EST_GYRO_TAU", 0.0, 0.0, 1.0, "s",
             "gyro first-order prefilter time constant (0 = off; its lag destabilises the rate damping)",
             "0.075 s", "Sec. IV.C"),
    ParamDef("EST_ACC_TAU", 0.0, 0.0, 2.0, "s", "accelerometer prefilter time constant (0 = off)", "", ""),
    ParamDef("EST_MAG_TAU", 0.0, 0.0, 2.0, "s", "magnetometer prefilter time constant (0 = off)", "", ""),
    # ---- loop rates (divisors of the 120 Hz sensor rate; a change applies from the next sample, everywhere)
    ParamDef("CTL_POS_HZ", 4, 1, 60, "Hz", "position/velocity filter rate (a divisor of 120)", "4 Hz", "Sec. VI.A",
             integer=True, divides=_SENSOR_HZ),
    ParamDef("CTL_ATT_HZ", 12, 1, 120, "Hz", "swash plate and heading lock rate (a divisor of 120)", "12 Hz",
             "Sec. VI.B-C", integer=True, divides=_SENSOR_HZ),
    # ---- position/velocity filter, 4 Hz (Fig. 15, appendix)
    ParamDef("POS_MAG_MAX", 125 * _FT, 1.0, 200.0, "m", "MAG distance limit (direction kept)", "125 ft",
             "App. MAG"),
    ParamDef("POS_DEADBAND", 1 * _FT, 0.0, 5.0, "m", "MAG distance dead band", "1.0 ft", "App. MAG"),
    ParamDef("POS_INT_SCALE", 60 * _FT, 0.1, 200.0, "m", "integrand limit S_F = scale/Dist beyond it",
             "60 ft", "App. MAG, Eqn. 3-4"),
    ParamDef("POS_V_MAX", 27 * _FT, 0.5, 30.0, "m/s", "filtered velocity magnitude limit", "27 ft/s", "App. MAG"),
    ParamDef("POS_FORGET", 0.98, 0.0, 1.0, "", "forgetting factor F_F per filter step", "not given",
             "App. Eqn. 3-4 (A1)"),
    ParamDef("POS_INT_MAX", 3.0, 0.0, 100.0, "m s", "position integral magnitude limit", "3.0 (ft s)",
             "App. Int_err (A4)"),
    ParamDef("POS_VEL_FILT", 0.5, 0.05, 1.0, "", "weight of the new difference in the velocity filter",
             "0.5", "App. Eqn. 1-2 (A2)"),
    ParamDef("POS_KP", 0.14, 0.0, 1.0, "rad/m", "desired tilt per metre of position error", "0.00017 \"deg\"",
             "eqs. (49)-(50) (A5, A8)"),
    ParamDef("POS_KD", 0.25, 0.0, 2.0, "rad/(m/s)", "desired tilt per m/s of velocity", "0.00033 \"deg\"",
             "eqs. (49)-(50) (A5, A8)"),
    ParamDef("POS_KI", 0.04, 0.0, 1.0, "rad/(m s)", "desired tilt per m s of position integral",
             "0.0006 \"deg\"", "Sec. VI.B (A8)"),
    ParamDef("ROLL_TRIM", 0.078, -0.3, 0.3, "rad", "K_phiSS: steady roll against the tail-rotor side force",
             "K_phiSS (no value)", "eq. (49)"),
    ParamDef("ATT_TILT_MAX", 0.35, 0.05, 0.8, "rad", "limit of the desired roll and pitch", "", ""),
    # ---- inner attitude loops, 12 Hz (Fig. 16)
    ParamDef("ATT_KP", 1.5, 0.0, 5.0, "1/rad", "cyclic per rad of roll/pitch error", "not given", "Fig. 16"),
    ParamDef("ATT_KD", 0.08, 0.0, 2.0, "s/rad", "cyclic per rad/s of roll/pitch rate", "not given", "Fig. 16"),
    ParamDef("ATT_KI", 0.0, 0.0, 5.0, "1/(rad s)", "cyclic per rad s of roll/pitch error integral", "", ""),
    ParamDef("ATT_INT_MAX", 0.1, 0.0, 0.5, "", "cyclic authority of the attitude integrators", "", ""),
    ParamDef("ATT_LAT_BIAS", 0.065, -0.5, 0.5, "", "lateral cyclic bias (trim)", "\"plus a bias\"", "Sec. VI.B"),
    ParamDef("ATT_LON_BIAS", -0.019, -0.5, 0.5, "", "longitudinal cyclic bias (trim)", "\"plus a bias\"",
             "Sec. VI.B"),
    ParamDef("ATT_CYC_MAX", 0.6, 0.05, 1.0, "", "cyclic limit before the CCPM mixer", "", ""),
    # ---- altitude -> collective, 12 Hz (Fig. 16)
    ParamDef("ALT_KP", 0.08, 0.0, 2.0, "1/m", "collective per metre of altitude error", "not given", "Fig. 16"),
    ParamDef("ALT_KI", 0.05, 0.0, 1.0, "1/(m s)", "collective per m s of altitude integral", "not given",
             "Fig. 16"),
    ParamDef("ALT_KD", 0.05, 0.0, 2.0, "s/m", "collective per m/s of climb-rate error", "not given", "Fig. 16"),
    ParamDef("ALT_ERR_MAX", 30 * _FT, 0.5, 50.0, "m", "altitude error limit", "30 ft", "App. Alt_error (A4)"),
    ParamDef("ALT_INT_MAX", 75 * _FT, 0.0, 200.0, "m s", "altitude integral limit", "75 (ft s)",
             "App. Int_Alt (A4)"),
    ParamDef("ALT_RATE_TAU", 0.5, 0.05, 5.0, "s", "baro climb-rate observer time constant", "", ""),
    ParamDef("COL_HOVER", 0.254, -1.0, 1.0, "", "collective feed-forward at hover (plate units)", "", ""),
    ParamDef("COL_MIN", -1.0, -1.0, 1.0, "", "collective lower limit in flight", "", ""),
    ParamDef("COL_MAX", 1.0, -1.0, 1.0, "", "collective upper limit", "", ""),
    ParamDef("COL_GROUND", -0.5, -1.0, 1.0, "", "collective on the ground and while spooling up", "", ""),
    # ---- heading lock, 12 Hz (Fig. 17)
    ParamDef("HDG_KP", 0.6, 0.0, 5.0, "1/rad", "tail per rad of heading error", "not given", "Fig. 17"),
    ParamDef("HDG_KI", 0.2, 0.0, 2.0, "1/(rad s)", "tail per rad s of heading integral", "not given", "Fig. 17"),
    ParamDef("HDG_KD", 0.1, 0.0, 2.0, "s/rad", "tail per rad/s of yaw rate", "not given", "Fig. 17"),
    ParamDef("HDG_ERR_MAX", 1.57, 0.1, 3.1416, "rad", "heading error limit Yaw_error_MAX", "1.57",
             "App. Psi_error (A4)"),
    ParamDef("HDG_INT_MAX", 0.125, 0.0, 0.5, "", "tail authority of the heading integrator", "", ""),
    ParamDef("TAIL_MAX", 0.25, 0.01, 1.0, "", "Opt_tail_MAX, limit of the tail correction", "0.125",
             "App. Opt_Tail (A3)"),
    ParamDef("TAIL_SWITCH", 1.75 * 0.25, 0.0, 2.0, "", "Tail Switch: larger jumps are glitches and held (1.75 TAIL_MAX)",
             "1.75*0.125", "App. Tail Switch"),
    ParamDef("TAIL_SW_HOLD", 2, 0, 12, "", "Tail Switch: most samples held in a row (0 = filter off)", "",
             "", integer=True),
    ParamDef("TAIL_TRIM", -0.099, -1.0, 1.0, "", "tail servo trim carrying the main-rotor torque", "", ""),
    ParamDef("TAIL_COL_FF", 0.2, -2.0, 2.0, "", "tail feed-forward per unit collective above COL_HOVER (torque)",
             "", ""),
    # ---- throttle / rotor speed
    ParamDef("THR_GOV", 0.8, 0.0, 1.0, "", "rotor-speed governor setpoint on the throttle channel", "", ""),
    ParamDef("THR_IDLE", 0.0, 0.0, 1.0, "", "throttle at the start of the spool-up ramp", "", ""),
    ParamDef("THR_SPOOL_S", 8.0, 0.0, 60.0, "s", "spool-up ramp time before lift-off", "", ""),
    # ---- navigation and missions
    ParamDef("MIS_TAKEOFF_ALT", 30 * _FT, 0.5, 120.0, "m", "takeoff altitude above home", "30 ft", "Sec. VI.F"),
    ParamDef("MIS_TKO_SPEED", 1.0, 0.1, 5.0, "m/s", "takeoff climb speed", "", ""),
    ParamDef("LAND_SPEED", 0.5, 0.1, 3.0, "m/s", "landing descent speed", "", ""),
    ParamDef("RTL_ALT", 30 * _FT, 2.0, 120.0, "m", "return-to-launch altitude above home", "30 ft", "Sec. VI.F"),
    ParamDef("RTL_LAND_DELAY", 5.0, 0.0, 300.0, "s", "hover over home before landing on RTL", "", ""),
    ParamDef("NAV_ACC_RAD", 1.5, 0.2, 50.0, "m", "waypoint acceptance radius", "20 ft circle (diameter)",
             "Sec. VI.F"),
    ParamDef("NAV_SPEED_MAX", 2.0, 0.2, 8.2296, "m/s",
             "approach speed: the MAG distance limit becomes NAV_SPEED_MAX*POS_KD/POS_KP", "", ""),
    # ---- failsafes
    ParamDef("FS_PLANT_TO", 1.0, 0.05, 10.0, "s",
             "plant link lost after this long without HIL_SENSOR, wall time (simulated time stands still then): "
             "outputs held, HEARTBEATs on the wall clock; a plant that comes back lands", "", ""),
    ParamDef("FS_GPS_TO", 1.5, 0.2, 30.0, "s",
             "GPS lost after this long without a 3D fix (then hold attitude and altitude, land; pre-arm fails)",
             "", ""),
    ParamDef("FS_GCS_TO", 5.0, 0.5, 120.0, "s", "ground-station heartbeat lost after", "", ""),
    ParamDef("FS_GCS_HOVER", 10.0, 0.0, 600.0, "s", "GCS lost: hover this long, then RTL", "", ""),
    ParamDef("FS_GCS_ACT", 1, 0, 2, "", "GCS lost: 0 ignore, 1 hover then RTL, 2 land", "", "", integer=True),
    # ---- servo calibration (the report GUI's "servo parameters"), channels 1, 2, 4, 6
    *_servo(1), *_servo(2), *_servo(4), *_servo(6),
    # ---- telemetry of the report's "selected variables" (NAMED_VALUE_FLOAT)
    ParamDef("TLM_NVF_SEL", 1, 0, 2, "", "NAMED_VALUE_FLOAT set: 0 none, 1 report's selected variables, "
             "2 all control components", "selected variables (GUI)", "Sec. VI.E", integer=True),
    ParamDef("TLM_NVF_HZ", 4, 0, 12, "Hz", "NAMED_VALUE_FLOAT rate per variable (0 = off)", "", "",
             integer=True),
    # ---- inertial navigation (beyond the report: accel dead reckoning corrected by the delayed GPS)
    ParamDef("INS_ENABLE", 1, 0, 1, "", "position loop input: 0 raw GPS (the report), 1 inertial navigation",
             "", "", integer=True),
    ParamDef("INS_TC_POS", 10.0, 0.2, 30.0, "s", "INS position time constant (k1, k2, k3 = 3/tc, 3/tc^2, 1/tc^3)",
             "", ""),
    ParamDef("INS_TC_VEL", 0.8, 0.0, 10.0, "s", "INS GPS-velocity time constant (0 = position only)", "", ""),
    ParamDef("INS_GPS_DELAY", 0.2, 0.0, 0.5, "s", "GPS latency: fixes are compared with the INS state this old",
             "", ""),
    ParamDef("INS_GLITCH_M", 10.0, 1.0, 100.0, "m", "INS reset to the GPS beyond this position residual", "", ""),
    ParamDef("INS_ACC_TAU", 0.0, 0.0, 5.0, "s", "INS body-frame accelerometer low-pass before the rotation (0 = off)",
             "", ""),
    # ---- magnetometer hard iron (PREFLIGHT_CALIBRATION param2 = 1), subtracted before the estimator
    ParamDef("MAG_OFS_X", 0.0, -1.0, 1.0, "G", "magnetometer hard-iron offset, body x (subtracted from the raw field)",
             "", "GUI: calibrate onboard sensors"),
    ParamDef("MAG_OFS_Y", 0.0, -1.0, 1.0, "G", "magnetometer hard-iron offset, body y (subtracted from the raw field)",
             "", "GUI: calibrate onboard sensors"),
    ParamDef("MAG_OFS_Z", 0.0, -1.0, 1.0, "G", "magnetometer hard-iron offset, body z (subtracted from the raw field)",
             "", "GUI: calibrate onboard sensors"),
    # ---- limits on what a ground station may command (autopilot.services.validate refuses beyond them)
    ParamDef("NAV_ALT_MAX", 120.0, 2.0, 1000.0, "m",
             "altitude ceiling above home for commanded targets (takeoff, reposition, mission items, offboard)",
             "", ""),
    ParamDef("NAV_DIST_MAX", 1000.0, 10.0, 100000.0, "m",
             "largest horizontal distance from home of a commanded target; also bounds radii", "", ""),
    ParamDef("NAV_SPD_LIM", 27 * _FT, 0.2, 30.0, "m/s",
             "fastest speed a ground station may command (DO_REPOSITION, DO_CHANGE_SPEED, offboard velocity)",
             "27 ft/s (POS_V_MAX)", "App. MAG"),
    # ---- board level trim (PREFLIGHT_CALIBRATION param5 = 2), taken off the attitude the controller flies
    ParamDef("AHRS_TRIM_X", 0.0, -0.1745, 0.1745, "rad", "level trim, roll: the estimated roll standing level",
             "", ""),
    ParamDef("AHRS_TRIM_Y", 0.0, -0.1745, 0.1745, "rad", "level trim, pitch: the estimated pitch standing level",
             "", ""),
    # ---- stick input from RC_CHANNELS_OVERRIDE (ArduPilot's RCMAP_* and RC_OVERRIDE_TIME; 1000-2000 us)
    ParamDef("RCMAP_ROLL", 1, 1, 18, "", "RC_CHANNELS_OVERRIDE channel of the roll stick (high = right)", "", "",
             integer=True),
    ParamDef("RCMAP_PITCH", 2, 1, 18, "", "RC_CHANNELS_OVERRIDE channel of the pitch stick (low = forward, "
             "ArduPilot's sense)", "", "", integer=True),
    ParamDef("RCMAP_THROTTLE", 3, 1, 18, "", "RC_CHANNELS_OVERRIDE channel of the throttle / collective stick "
             "(high = up)", "", "", integer=True),
    ParamDef("RCMAP_YAW", 4, 1, 18, "", "RC_CHANNELS_OVERRIDE channel of the yaw stick (high = clockwise)", "", "",
             integer=True),
    ParamDef("RC_OVERRIDE_TIME", 3.0, 0.1, 120.0, "s", "an override lapses this long after the last "
             "RC_CHANNELS_OVERRIDE; the sticks then centre", "", ""),
    ParamDef("FS_RC_TIME", 2.0, 0.0, 120.0, "s", "sticks centred this long after an override lapsed: RC failsafe "
             "(manual and assisted modes, in the air)", "", ""),
    ParamDef("FS_RC_ACT", 1, 0, 2, "", "RC failsafe: 0 keep holding, 1 RTL, 2 land", "", "", integer=True),
    # ---- estimator additions (appended: the PARAM_VALUE indices of the others stay)
    ParamDef("EST_MAG_LEARN", 1, 0, 1, "",
             "MEKF: learn the magnetometer's body-frame field offset (uncalibrated hard iron, motor current) in "
             "flight as three states, the field vector against the WMM (docs/estimators.md); 0 = direction only",
             "", "", integer=True),
    ParamDef("EST_MAG_CHECK", 0.05, 0.0, 1.0, "",
             "compass check at arming: a field strength off the WMM's by more than this fraction is an uncalibrated "
             "compass (hard iron), and the vehicle flies the MEKF with body-field states (EST_TYPE 6, EST_MAG_LEARN) "
             "instead of EST_TYPE until the next arming; 0 = off", "", ""),
)

BY_NAME: dict[str, ParamDef] = {p.name: p for p in PARAMS}


def defaults() -> dict[str, float]:
    return {p.name: p.default for p in PARAMS}


def check(name: str, value: float) -> str | None:
    """None if ``name = value`` is acceptable, else the reason (unknown name included)."""
    p = BY_NAME.get(name)
    if p is None:
        return f"{name}: no such parameter"
    return p.check(value)


def markdown_table() -> str:
    """The parameter documentation, generated from the table (docs/parameters.md)."""
    rows = ["| index | name | type | default | range | units | report | ref | description |",
            "|---|---|---|---|---|---|---|---|---|"]
    for i, p in enumerate(PARAMS):
        rows.append(f"| {i} | `{p.name}` | {p.type_name} | {p.default:g} | {p.min:g} .. {p.max:g} | {p.units} | "
                    f"{p.report} | {p.ref} | {p.description} |")
    return "\n".join(rows) + "\n"


if __name__ == "__main__":
    print(markdown_table(), end="")
