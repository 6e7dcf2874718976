"""The vehicle: sensor samples in, servo commands out, on the plant's clock.

On every HIL_SENSOR (:meth:`Vehicle.on_sensor`) the estimator runs; the
scheduler's rate table then hands out the 4 Hz position/velocity filter and the
12 Hz guidance + swash-plate/heading-lock run (report Fig. 13).  GPS samples
update the navigation position (pymap3d, local NED at home).  The ground-station
services talk to the vehicle only through :class:`autopilot.services.vehicle_port.VehiclePort`,
which this class implements, and read it through :meth:`snapshot`.

No socket, no wall clock: ``timer`` (passed in by the process) only measures
compute time for the scheduler's overrun counts.
"""
from __future__ import annotations

import math
from pathlib import Path

from autopilot import estimation
from autopilot.estimation.inertial_nav import InertialNav, InsGains
from autopilot.control.controller import ControlOutput, FlightController, Setpoint
from autopilot.guidance import Guidance, NavInput
from autopilot.scheduler import Scheduler, rate_table
from autopilot.services import vehicle_port as vp
from autopilot.services.modes import Mode
from autopilot.services.params import ParamStore
from autopilot.vehicle_calibration import SensorCalibration
from autopilot.vehicle_report import GPS_LOST_US, Reporting
from link import geo, hil
from link.mavlink import mavlink

MAX_TILT_ARM_RAD = math.radians(10.0)
ALIGN_US = 3_000_000            # initial alignment: a fast gyro-compensated tilt/compass, then EST_TYPE
ALIGN_ALPHA = 0.05              # per 120 Hz sample: tau ~0.17 s, so the first noisy sample is forgotten
BARO_CLIMB_TAU_S = 0.5
ESTIMATOR_INVALID_US = 500_000
BARO_REF_SAMPLES = 60
ACCEPTED = vp.ACCEPTED
DENIED = mavlink.MAV_RESULT_DENIED
TEMP_REJECTED = mavlink.MAV_RESULT_TEMPORARILY_REJECTED


def estimator_gains(est_type: int, p) -> dict:
    """Estimator constructor arguments from the parameter table (EST_*).

    The static solvers keep the report's 0.125 s accel/mag prefilters (Sec. III,
    Figs. 3-6); EST_ACC_TAU / EST_MAG_TAU apply to the gyro-aided filters, which
    the report ran with the gyro prefilter only (Sec. IV.C).
    """
    E = estimation.EST_TYPE
    est_type = E(est_type)
    if est_type == E.GYRO_TILT_COMPASS:
        return dict(alpha=p["EST_ALPHA"], gyro_tau_s=p["EST_GYRO_TAU"], accel_tau_s=p["EST_ACC_TAU"],
                    mag_tau_s=p["EST_MAG_TAU"])
    if est_type == E.QUEST_PSEUDO:
        w = p["EST_W_PSEUDO"]
        return dict(weights=(p["EST_W_GRAV"], p["EST_W_MAG"]), pseudo_weights=(w / 2.0, w / 2.0),
                    gyro_tau_s=p["EST_GYRO_TAU"], accel_tau_s=p["EST_ACC_TAU"], mag_tau_s=p["EST_MAG_TAU"])
    if est_type == E.MEKF:
        return {}
    return dict(gyro_tau_s=p["EST_GYRO_TAU"])


class Vehicle(SensorCalibration, Reporting):
    """See the module docstring.  ``params`` is the parameter store (persisted in ``workdir``)."""

    def __init__(self, rate_hz: float = hil.DEFAULT_RATE_HZ, workdir: str | Path | None = None,
                 params: ParamStore | None = None):
        self.rate_hz = rate_hz
        self.params = params if params is not None else (
            ParamStore.in_work_dir(workdir) if workdir is not None else ParamStore())
        self.p = self.params.values()
        self.params.subscribe(self._param_changed)
        self.scheduler = Scheduler(rate_table(int(self.p["CTL_POS_HZ"]), int(self.p["CTL_ATT_HZ"]), int(rate_hz)),
                                   base_rate_hz=int(rate_hz))
        self.controller = FlightController(self.p)
        self.guidance = Guidance()
        self.est_type = int(self.p["EST_TYPE"])
        self.declination = 0.0
        self.mag_ref = (1.0, 0.0, 0.0)
        self.estimate: estimation.AttitudeEstimate | None = None
        self.align_until_us: int | None = None
        self.gyro_ofs = (0.0, 0.0, 0.0)        # measured at start (standing still), subtracted from the gyro
        self._start_gyrocal()
        self._start_alignment()
        self.est_invalid_since: int | None = None
        self.sensor: hil.SensorSample | None = None
        self.gps: hil.GpsSample | None = None
        self.gps_ne: tuple[float, float] | None = None
        self.gps_d: float = 0.0
        self.ins = InertialNav(InsGains.from_params(self.p))    # horizontal NED position/velocity (INS_*)
        self._ins_origin: tuple[float, float, float] | None = None
        self.origin: tuple[float, float, float] | None = None   # lat, lon, alt AMSL of the NED origin (home)
        self.baro_ref: float | None = None
        self._baro_acc: list[float] = []
        self._baro_sum, self._baro_n = 0.0, 0
        self.alt_m = 0.0
        self.climb_m_s = 0.0              # GPS, up +
        self.baro_climb_m_s = 0.0         # barometric, up +
        self.armed = False
        self.output: ControlOutput | None = None
        self.setpoint: Setpoint = Setpoint(armed=False)
        self.truth = None
        self.t_us = 0
        self.plant_alive = False
        self.texts: list[tuple[int, str]] = []        # (severity, text) for STATUSTEXT
        self.reached: list[int] = []
        self.current_changes: list[int] = []
        self.completed: list[tuple[int, int]] = []   # (command, MAV_RESULT) of IN_PROGRESS commands
        self.gcs_lost_since: int | None = None
        self.magcal = None                            # magnetometer calibration: a MagSampleBuffer while running
        self.magcal_spin = False                      # ... collected during the hover spin (else on the ground)
        self.magcal_until_us: int | None = None
        self._magcal_fit_us = 0
        self.magcal_result = None                     # the last MagCalResult

    # ---- parameters, estimator ----------------------------------------------------------------

    def _start_alignment(self) -> None:
        """Align with a fast tilt/compass before the configured estimator takes over (PX4: "attitude not converged")."""
        self.estimator = estimation.make_estimator(
            estimation.EST_TYPE.GYRO_TILT_COMPASS, rate_hz=self.rate_hz, mag_ref_ned=self.mag_ref,
            declination_rad=self.declination, alpha=ALIGN_ALPHA, gyro_tau_s=0.0)
        self.align_until_us = None       # set from the first sample's time

    def _make_estimator(self, est_type: int):
        return estimation.make_estimator(est_type, rate_hz=self.rate_hz, mag_ref_ned=self.mag_ref,
                                         declination_rad=self.declination, **estimator_gains(est_type, self.p))

    def _param_changed(self, name: str, value: float) -> None:
        self.p = self.params.values()
        if name.startswith("INS_"):
            self.ins.configure(InsGains.from_params(self.p))
        if name.startswith("EST_"):
            est_type = int(self.p["EST_TYPE"])
            self._switch_estimator(est_type, announce=est_type != self.est_type)

    def _switch_estimator(self, est_type: int, announce: bool = True) -> None:
        """Jolt-free switch: the new estimator starts from the current attitude and bias."""
        if self.align_until_us != 0:      # still aligning: the new type takes over when that is done
            self.est_type = est_type
            return
        new = self._make_estimator(est_type)
        if self.estimate is not None and self.estimate.valid:
            new.reset(self.estimate.quat, self.estimate.gyro_bias_b_rad_s)
        if announce:
            self.say(f"estimator {estimation.EST_TYPE(est_type).name}")
        self.estimator, self.est_type = new, est_type

    def say(self, text: str, severity: int = mavlink.MAV_SEVERITY_INFO) -> None:
        self.texts.append((severity, text))

    def has_events(self) -> bool:
        """Something for the ground stations: STATUSTEXT, mission progress, a finished command."""
        return bool(self.texts or self.reached or self.current_changes or self.completed)

    # ---- inputs from the plant -----------------------------------------------------------------

    def on_sensor(self, s: hil.SensorSample, timer=None) -> hil.ActuatorCommand:
        self.sensor, self.t_us = s, s.t_us
        self._baro(s)
        for name in self.scheduler.due(s.t_us):
            t0 = timer() if timer else 0.0
            if name == "estimator":
                self._estimate(s)
            elif name == "position_filter":
                pos, vel = self._nav_pos_vel()
                self.controller.run_4hz(s.t_us, pos, vel, self.setpoint, self.p)
            elif name == "control":
                self._control(s.t_us)
            if timer:
                self.scheduler.record(name, (timer() - t0) * 1e6)
        return self.command(s.t_us)

    def command(self, t_us: int) -> hil.ActuatorCommand:
        if self.output is None:
            return hil.ActuatorCommand(t_us, (0.0, 0.0, 0.0), 0.0, 0.0, False)
        o = self.output
        return hil.ActuatorCommand(t_us, o.swash, o.tail, o.throttle if self.armed else 0.0, self.armed)

    def _baro(self, s: hil.SensorSample) -> None:
        alt = s.pressure_alt_m
        if self.baro_ref is None:
            self._baro_acc.append(alt)
            if len(self._baro_acc) >= BARO_REF_SAMPLES:
                self.baro_ref = sum(self._baro_acc) / len(self._baro_acc)
                self._baro_acc = []
            return
        self._baro_sum += alt - self.baro_ref
        self._baro_n += 1

    def _estimate(self, s: hil.SensorSample) -> None:
        if self.align_until_us is None:
            self.align_until_us = s.t_us + ALIGN_US
        elif self.align_until_us and s.t_us >= self.align_until_us and self.estimate is not None:
            self.align_until_us = 0
            self._switch_estimator(self.est_type, announce=False)
        if self.magcal is not None:
            self._magcal_step(s)
        if self._gyrocal is not None:
            self._gyrocal_step(s)
        g, o = s.gyro_b_rad_s, self.gyro_ofs
        est = self.estimator.update(s.t_us, (g[0] - o[0], g[1] - o[1], g[2] - o[2]), s.accel_b_m_s2,
                                    self._mag_corrected(s.mag_b_gauss))
        if est.valid:
            self.estimate = est
            self.est_invalid_since = None
        elif self.est_invalid_since is None:
            self.est_invalid_since = s.t_us
        # the INS dead-reckons on this sample (an invalid attitude: the last good NED acceleration)
        self.ins.propagate(s.t_us, s.accel_b_m_s2, est.quat if est.valid else None)

    def on_gps(self, g: hil.GpsSample) -> None:
        self.gps = g
        if g.fix_type < 3:
            return
        if self.origin is None:
            self.origin = (g.lat_deg, g.lon_deg, g.alt_m)
            self.guidance.home = self.origin
            self.declination = geo.declination_rad(g.lat_deg, g.lon_deg, g.alt_m)
            f = geo.magnetic_field_ned_nt(g.lat_deg, g.lon_deg, g.alt_m)
            self.mag_ref = tuple(float(v) for v in f)
            self._start_alignment()           # again, with the declination and field of this place
        n, e, d = self._local_geo().to_ned(g.lat_deg, g.lon_deg, g.alt_m)
        self.gps_ne, self.gps_d = (n, e), d
        if self._ins_origin != self.origin:           # a new NED origin (first fix, set home): start again
            self._ins_origin = self.origin
            self.ins.reset(g.t_us, (n, e), g.vel_n_m_s[:2])
        else:
            self.ins.correct(g.t_us, (n, e), g.vel_n_m_s[:2])
        self.estimator.update_gps_velocity(g.t_us, g.vel_n_m_s)
        self.climb_m_s = -g.vel_n_m_s[2]

    def on_truth(self, msg) -> None:
        self.truth = msg

    def on_plant_link(self, alive: bool) -> None:
        if alive and not self.plant_alive and self.armed and self.guidance.in_air and self.t_us > 0:
            self.say("plant link back: landing", mavlink.MAV_SEVERITY_WARNING)
            self.guidance.land(self._nav_input())
        elif not alive and self.plant_alive:
            self.say("plant link lost: holding last outputs", mavlink.MAV_SEVERITY_CRITICAL)
        self.plant_alive = alive

    def plant_restarted(self) -> None:
        self.say("plant restarted: disarming", mavlink.MAV_SEVERITY_WARNING)
        self.armed = False
        self.scheduler = Scheduler(rate_table(int(self.p["CTL_POS_HZ"]), int(self.p["CTL_ATT_HZ"]),
                                              int(self.rate_hz)), base_rate_hz=int(self.rate_hz))
        self.controller.reset()
        self.baro_ref, self._baro_acc = None, []

    def on_gcs_link(self, lost: bool) -> None:
        """The process's verdict on the ground stations' heartbeats (FS_GCS_*)."""
        if lost and self.gcs_lost_since is None:
            self.gcs_lost_since = self.t_us
            action = int(self.p["FS_GCS_ACT"])
            if self.armed and self.guidance.in_air and action:
                self.say("GCS lost: " + ("hover, then RTL" if action == 1 else "landing"), mavlink.MAV_SEVERITY_CRITICAL)
                x = self._nav_input()
                if action == 2:
                    self.guidance.land(x)
                elif self.guidance.mode not in (Mode.AUTO_RTL, Mode.AUTO_LAND):
                    self.guidance.set_mode(Mode.AUTO_LOITER, x)
        elif not lost and self.gcs_lost_since is not None:
            self.gcs_lost_since = None
            self.say("GCS link back")

    # ---- the 12 Hz run -------------------------------------------------------------------------

    def _ins_ok(self) -> bool:
        return bool(self.p.get("INS_ENABLE", 1)) and self.ins.valid_at(self.t_us)

    def _nav_pos_vel(self):
        """(pos NED, vel NED) for the position loop: the INS horizontally (INS_ENABLE), else the raw GPS;
        down from the GPS.  (None, None) before the first fix."""
        if self.gps_ne is None:
            return None, None
        vel = self.gps.vel_n_m_s if self.gps is not None else None
        if self._ins_ok():
            (n, e), (vn, ve) = self.ins.pos_ne, self.ins.vel_ne
            return (n, e, self.gps_d), (vn, ve, vel[2] if vel is not None else 0.0)
        return (self.gps_ne[0], self.gps_ne[1], self.gps_d), vel

    def _nav_input(self) -> NavInput:
        yaw = self.estimate.euler_rad[2] if self.estimate is not None else 0.0
        gps_ok = self.gps is not None and self.gps.fix_type >= 3 and self.t_us - self.gps.t_us < GPS_LOST_US
        pos = (self.ins.pos_ne if self._ins_ok() else self.gps_ne) if gps_ok else None
        return NavInput(t_us=self.t_us, armed=self.armed, spooled=bool(self.output and self.output.spooled),
                        pos_ne_m=pos, alt_m=self.alt_m,
                        climb_m_s=self.climb_m_s if gps_ok else self.baro_climb_m_s,
                        yaw_rad=yaw, params=self.p,
                        collective=self.output.telemetry.get("u_col", 0.0) if self.output else 0.0)

    def _control(self, t_us: int) -> None:
        if self._baro_n:
            # the mean of the samples since the last run: the 12 Hz loop's anti-alias filter
            alt = self._baro_sum / self._baro_n
            self._baro_sum, self._baro_n = 0.0, 0
            # the barometric climb rate (the report's variometer), low-passed over BARO_CLIMB_TAU_S
            dt = 1.0 / self.p["CTL_ATT_HZ"]
            k = dt / (BARO_CLIMB_TAU_S + dt)
            self.baro_climb_m_s += k * ((alt - self.alt_m) / dt - self.baro_climb_m_s)
            self.alt_m = alt
        if self.estimate is None:
            return
        x = self._nav_input()
        self._failsafes(x)
        g = self.guidance
        self.setpoint = g.update(x) if self.armed else Setpoint(armed=False)
        for ev in g.events:
            if ev.kind == "text":
                self.say(ev.text, ev.severity)
            elif ev.kind == "reached":
                self.reached.append(ev.value)
            elif ev.kind == "current":
                self.current_changes.append(ev.value)
            elif ev.kind == "disarm":
                self.armed = False
                self.say("disarmed: " + ev.text)
        g.events.clear()
        self.output = self.controller.run_12hz(t_us, self.estimate, self.alt_m, self.setpoint, self.p)

    def _failsafes(self, x: NavInput) -> None:
        g = self.guidance
        if self.est_invalid_since is not None and x.t_us - self.est_invalid_since > ESTIMATOR_INVALID_US \
                and self.armed and g.in_air and g.mode != Mode.AUTO_LAND:
            self.say("estimator invalid: landing", mavlink.MAV_SEVERITY_CRITICAL)
            g.land(x)
        if self.gcs_lost_since is not None and self.armed and g.in_air and int(self.p["FS_GCS_ACT"]) == 1 \
                and g.mode == Mode.AUTO_LOITER and x.t_us - self.gcs_lost_since > self.p["FS_GCS_HOVER"] * 1e6:
            g.rtl(x)

    # ---- checks ----------------------------------------------------------------------------------

    def prearm_failure(self) -> str | None:
        """None when armable, else the reason (also the SYS_STATUS pre-arm bit)."""
        if not self.plant_alive and self.sensor is None:
            return "no plant link"
        if self.estimate is None or not self.estimate.valid:
            return "estimator not valid"
        if self.align_until_us != 0:
            return "estimator aligning"
        if self.gps is None or self.gps.fix_type < 3 or self.origin is None:
            return "GPS no 3D fix"
        if self.baro_ref is None:
            return "baro not ready"
        roll, pitch, _ = self.estimate.euler_rad
        if abs(roll) > MAX_TILT_ARM_RAD or abs(pitch) > MAX_TILT_ARM_RAD:
            return "tilted"
        return None

    # ---- VehiclePort -----------------------------------------------------------------------------

    def arm(self, force: bool) -> vp.Result:
        if self.armed:
            return ACCEPTED
        why = None if force else self.prearm_failure()
        if why:
            return DENIED, f"arming denied: {why}"
        self.armed = True
        self.guidance.set_mode(self.guidance.mode if self.guidance.mode in (Mode.STABILIZED, Mode.ALTCTL)
                               else Mode.POSCTL, self._nav_input())
        self.say("armed")
        return ACCEPTED

    def disarm(self, force: bool) -> vp.Result:
        if self.armed and self.guidance.in_air and not force:
            return DENIED, "disarm denied: in the air"
        self.armed = False
        self.say("disarmed")
        return ACCEPTED

    def _guided(self, why: str | None) -> vp.Result:
        return ACCEPTED if why is None else (DENIED, why)

    def set_mode(self, custom_mode: int) -> vp.Result:
        try:
            mode = Mode(custom_mode)
        except ValueError:
            return DENIED, "unknown mode"
        return self._guided(self.guidance.set_mode(mode, self._nav_input()))

    def takeoff(self, alt_amsl_m: float | None) -> vp.Result:
        alt_rel = None
        if alt_amsl_m is not None and self.origin is not None:
            alt_rel = alt_amsl_m - self.origin[2]
        return self._guided(self.guidance.takeoff(alt_rel, self._nav_input()))

    def land(self) -> vp.Result:
        if not self.armed:
            return DENIED, "land denied: not armed"
        return self._guided(self.guidance.land(self._nav_input()))

    def rtl(self) -> vp.Result:
        return self._guided(self.guidance.rtl(self._nav_input()))

    def mission_start(self, first: int, last: int | None) -> vp.Result:
        return self._guided(self.guidance.mission_start(first, self._nav_input()))

    def reposition(self, lat_deg, lon_deg, alt_amsl_m, yaw_rad, speed_m_s, hold_mode) -> vp.Result:
        if self.origin is None:
            return DENIED, "reposition denied: no home"
        ne = self.guidance.to_ne(lat_deg, lon_deg)
        alt = None if alt_amsl_m is None else alt_amsl_m - self.origin[2]
        return self._guided(self.guidance.reposition(ne, alt, yaw_rad, speed_m_s, self._nav_input()))

    def set_home(self, lat_deg, lon_deg, alt_amsl_m) -> vp.Result:
        if self.origin is None:
            return TEMP_REJECTED, "set home: no GPS fix yet"
        if lat_deg is None:
            if self.gps is None:
                return TEMP_REJECTED, "set home: no GPS"
            lat_deg, lon_deg, alt_amsl_m = self.gps.lat_deg, self.gps.lon_deg, self.gps.alt_m
        if self.armed:
            return DENIED, "set home denied while armed"
        alt = self.origin[2] if alt_amsl_m is None else alt_amsl_m
        self.origin = (lat_deg, lon_deg, alt)
        self.guidance.home = self.origin
        if self.gps is not None:
            self.on_gps(self.gps)
        return ACCEPTED

    def change_speed(self, speed_m_s, ground) -> vp.Result:
        self.guidance.cruise_m_s = speed_m_s if speed_m_s and speed_m_s > 0 else None
        return ACCEPTED

    def calibrate(self, kind) -> vp.Result:
        if kind == vp.Calibration.MAG:
            return self._magcal_start()
        if self.armed:
            return DENIED, "calibration denied: armed"
        if kind == vp.Calibration.BARO:
            self.baro_ref, self._baro_acc = None, []
            self.say("baro calibration: collecting")
            return ACCEPTED
        if kind == vp.Calibration.GYRO:
            self._gyrocal = None
            self._start_gyrocal()
            return ACCEPTED
        if kind == vp.Calibration.LEVEL:
            if self.estimate is None:
                return TEMP_REJECTED, "level calibration: no estimate yet"
            roll, pitch, _ = self.estimate.euler_rad
            self.say(f"level: roll {math.degrees(roll):.2f} pitch {math.degrees(pitch):.2f} deg")
            return ACCEPTED
        return mavlink.MAV_RESULT_UNSUPPORTED, f"{kind.value} calibration not supported"

    def reboot(self, shutdown: bool) -> vp.Result:
        if self.armed:
            return DENIED, "reboot denied: armed"
        return mavlink.MAV_RESULT_UNSUPPORTED, "reboot not supported in SITL"

    def manual_control(self, mc) -> None:
        self.guidance.manual = mc

    def rc_override(self, rc) -> None:
        """RC_CHANNELS_OVERRIDE is decoded by the services and ignored: MANUAL_CONTROL is this vehicle's
        stick input (STABILIZED, ALTCTL, POSCTL)."""

    def position_target(self, target) -> None:
        self.guidance.offboard = target

    def set_mission(self, items) -> None:
        """A complete new mission (also in flight): keep flying from the same index where it exists."""
        self.guidance.set_mission(items, self.t_us)
        if items:
            self.current_changes.append(self.guidance.seq)

    def set_mission_current(self, seq: int) -> None:
        self.guidance.set_current(seq)
