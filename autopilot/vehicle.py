"""The vehicle: sensor samples in, servo commands out, on the plant's clock.

On every HIL_SENSOR (:meth:`Vehicle.on_sensor`) the estimator runs; the
scheduler's rate table then hands out the 4 Hz position/velocity filter, the
12 Hz guidance + swash-plate/heading-lock run (report Fig. 13) and the
telemetry pacing (:attr:`Vehicle.report_due`).  GPS samples update the
navigation position (pymap3d, local NED at home).

Collaborators, each with its own state: :class:`~autopilot.guidance.Guidance`
(modes, missions), :class:`~autopilot.vehicle_calibration.Calibrations` (gyro,
magnetometer, level), :class:`~autopilot.vehicle_report.Reporter` (what the
telemetry reports), the :class:`~autopilot.control.controller.FlightController`
and the :class:`~autopilot.scheduler.Scheduler`.

The vehicle speaks the core's types (:mod:`autopilot.vehicle_types`); the
ground-station services reach it through :class:`autopilot.services.vehicle_edge.VehicleEdge`,
which converts MAVLink's numbers at that edge.  No socket, no wall clock:
``timer`` (passed in by the process) only measures compute time for the
scheduler's overrun counts.
"""
from __future__ import annotations

import math

from autopilot.estimation.inertial_nav import InsGains
from autopilot.control.controller import ControlOutput, FlightController, Setpoint, setpoint_finite
from autopilot.guidance import Guidance, NavInput
from autopilot.scheduler import Scheduler, rate_table
from autopilot.vehicle_attitude import Attitude
from autopilot.vehicle_calibration import Calibrations
from autopilot.vehicle_nav import Navigation
from autopilot.vehicle_report import Reporter
from autopilot.vehicle_types import (ACCEPTED, Calibration, Current, Disarm, FlightMode, NavItem, OffboardTarget,
                                     Outcome, Reached, Result, Severity, Sticks, Text)
from link import hil

MAX_TILT_ARM_RAD = math.radians(10.0)
ESTIMATOR_INVALID_US = 500_000
EST_INVALID_RECENT_US = 2_000_000   # pre-arm: no invalid estimator sample within this long
FAULT_REPEAT_US = 10_000_000        # a second fault in the 12 Hz path within this long: land
FAULT_TEXT_US = 1_000_000           # at most one fault STATUSTEXT per this long (the count goes on)
DENIED, TEMP_REJECTED = Outcome.DENIED, Outcome.TEMPORARILY_REJECTED
ActuatorCommand = hil.ActuatorCommand
isfinite = math.isfinite
_ZERO3 = (0.0, 0.0, 0.0)
_new = tuple.__new__


def _non_finite(*values) -> bool:
    """Any given value (None = not given) that is not a finite number: the core's own check behind the
    services' validation."""
    try:
        return any(v is not None and not math.isfinite(v) for v in values)
    except TypeError:
        return True


class Vehicle:
    """See the module docstring.  ``params``: the parameter store (``values()``, ``set(name, value, save=)``,
    ``save()``, ``subscribe(callback)``; the services' ParamStore)."""

    def __init__(self, params, rate_hz: float = hil.DEFAULT_RATE_HZ):
        self.rate_hz = rate_hz
        self.params = params
        self.p = self.params.values()
        self.params.subscribe(self._param_changed)
        self.scheduler = self._make_scheduler()
        self.controller = FlightController(self.p)
        self.guidance = Guidance()
        self.att = Attitude(self)
        self.calibration = Calibrations(self)  # the gyro bias is measured at start, standing still
        self.report = Reporter(self)
        self.faults = 0                               # exceptions / non-finite values caught in the 120 Hz path
        self._fault_us: int | None = None             # the last fault in the 12 Hz guidance path
        self._fault_text_us: int | None = None
        self.last_command = ActuatorCommand(0, _ZERO3, 0.0, 0.0, False)
        self.sensor: hil.SensorSample | None = None
        self.nav = Navigation(self)
        self.armed = False
        self.output: ControlOutput | None = None
        self.setpoint: Setpoint = Setpoint(armed=False)
        self.truth = None
        self.truth_t_us = 0                           # the sample the truth belongs to
        self.t_us = 0
        self.plant_alive = False
        self.texts: list[tuple[Severity, str]] = []   # for STATUSTEXT
        self.reached: list[int] = []
        self.current_changes: list[int] = []
        self.completed = self.calibration.done        # (Calibration, Outcome) of commands answered IN_PROGRESS
        self.gcs_lost_since: int | None = None
        self.report_due = False                       # the telemetry task was due at the last sample

    # ---- parameters, estimator ----------------------------------------------------------------

    def _make_scheduler(self) -> Scheduler:
        return Scheduler(rate_table(int(self.p["CTL_POS_HZ"]), int(self.p["CTL_ATT_HZ"]), int(self.rate_hz)),
                         base_rate_hz=int(self.rate_hz))

    def _param_changed(self, name: str, value: float) -> None:
        self.p = self.params.values()
        if name in ("CTL_POS_HZ", "CTL_ATT_HZ"):
            self._rates_changed()
        if name.startswith("INS_"):
            self.nav.ins.configure(InsGains.from_params(self.p))
        if name.startswith("EST_"):
            est_type = int(self.p["EST_TYPE"])
            self.att.switch(est_type, announce=est_type != self.att.est_type)

    def _rates_changed(self) -> None:
        """CTL_POS_HZ / CTL_ATT_HZ: a new rate table from the next sample on; the controller, guidance
        and the baro filter read the rates from the parameters at every run, so all change at once."""
        try:
            new = self._make_scheduler()
        except ValueError as exc:          # the store checks divisors of 120 Hz; another --rate may differ
            self.say(f"loop rates kept: {exc}", Severity.WARNING)
            return
        old = self.scheduler
        new.stats, new.stale, new.last_tick = old.stats, old.stale, old.last_tick    # the counts go on
        self.scheduler = new
        self.say(f"loop rates {int(self.p['CTL_POS_HZ'])} / {int(self.p['CTL_ATT_HZ'])} Hz")

    def say(self, text: str, severity: Severity = Severity.INFO) -> None:
        self.texts.append((severity, text))

    def _fault(self, where: str, exc: BaseException | str) -> None:
        """Count a fault caught in the 120 Hz path (SYS_STATUS errors_count3); a STATUSTEXT at most every
        FAULT_TEXT_US so a fault on every sample cannot flood the links."""
        self.faults += 1
        if self._fault_text_us is None or self.t_us - self._fault_text_us >= FAULT_TEXT_US \
                or self.t_us < self._fault_text_us:
            self._fault_text_us = self.t_us
            why = exc if isinstance(exc, str) else f"{type(exc).__name__}: {exc}"
            self.say(f"fault in {where}: {why} ({self.faults} so far)"[:200], Severity.CRITICAL)

    def has_events(self) -> bool:
        """Something for the ground stations: STATUSTEXT, mission progress, a finished command."""
        return bool(self.texts or self.reached or self.current_changes or self.completed)

    # ---- inputs from the plant -----------------------------------------------------------------

    def on_sensor(self, s: hil.SensorSample, timer=None) -> hil.ActuatorCommand:
        """One sample in, one command out.  No exception leaves: a fault in a task is counted and the
        task's last output stands (a fault in guidance drops to a safe hold, :meth:`_guide`)."""
        self.sensor, self.t_us = s, s.t_us
        try:
            self.nav.baro(s.pressure_alt_m)
            due = self.scheduler.due(s.t_us)
        except Exception as exc:
            self._fault("sample", exc)
            due = ()
        self.report_due = "streams" in due
        for name in due:
            t0 = timer() if timer else 0.0
            try:
                if name == "estimator":
                    self._estimate(s)
                elif name == "position_filter":
                    pos, vel = self.nav.pos_vel()
                    self.controller.run_4hz(s.t_us, pos, vel, self.setpoint, self.p)
                elif name == "control":
                    self._control(s.t_us)
                else:
                    continue                  # "streams": the process ticks the services (report_due)
            except Exception as exc:
                self._fault(name, exc)
            if timer:
                self.scheduler.record(name, (timer() - t0) * 1e6)
        return self.command(s.t_us)

    def command(self, t_us: int) -> hil.ActuatorCommand:
        """The servo command for the sample at ``t_us``: always finite (a non-finite output keeps the
        last good command and counts a fault)."""
        o = self.output
        if o is None:
            cmd = ActuatorCommand(t_us, _ZERO3, 0.0, 0.0, False)
        else:
            armed = self.armed
            sw, thr = o.swash, o.throttle if armed else 0.0
            cmd = _new(ActuatorCommand, (t_us, sw, o.tail, thr, armed))     # ActuatorCommand(...), no frame
            if not (len(sw) == 3 and isfinite(sw[0]) and isfinite(sw[1]) and isfinite(sw[2])
                    and isfinite(o.tail) and isfinite(thr)):
                self._fault("outputs", "non-finite servo command")
                last = self.last_command
                cmd = ActuatorCommand(t_us, last.swash, last.tail, last.throttle if armed else 0.0, armed)
        self.last_command = cmd
        return cmd

    def _estimate(self, s: hil.SensorSample) -> None:
        cal = self.calibration
        cal.step(s)
        g, o = s.gyro_b_rad_s, cal.gyro_ofs
        try:
            est = self.att.step(s.t_us, (g[0] - o[0], g[1] - o[1], g[2] - o[2]), s.accel_b_m_s2,
                                cal.mag_corrected(s.mag_b_gauss))
        except Exception as exc:              # an estimator bug: an invalid sample (the failsafe lands)
            self._fault("estimator", exc)
            est = None
        # the INS dead-reckons on this sample (an invalid attitude: the last good NED acceleration)
        self.nav.ins.propagate(s.t_us, s.accel_b_m_s2, est.quat if est is not None else None)

    def on_gps(self, g: hil.GpsSample) -> None:
        """A GPS sample; like :meth:`on_sensor`, no exception leaves (a fault is counted)."""
        try:
            self._on_gps(g)
        except Exception as exc:
            self._fault("GPS", exc)

    def _on_gps(self, g: hil.GpsSample) -> None:
        why = self.nav.on_gps(g)
        if why == "new origin":
            self.guidance.home = self.nav.origin
            self.att.set_place(*self.nav.origin)     # the declination and field of this place
        elif why:
            self._fault("GPS", why)
            return
        if g.fix_type >= 3:
            self.att.estimator.update_gps_velocity(g.t_us, g.vel_n_m_s)

    # the state of the collaborators that guidance, the reports and the tests read
    estimate = property(lambda self: self.att.estimate)
    est_invalid_since = property(lambda self: self.att.invalid_since)
    aligned = property(lambda self: self.att.aligned)
    origin = property(lambda self: self.nav.origin)
    gps = property(lambda self: self.nav.gps)
    gps_ne = property(lambda self: self.nav.gps_ne)
    alt_m = property(lambda self: self.nav.alt_m)
    baro_ref = property(lambda self: self.nav.baro_ref)

    def gps_ok(self) -> bool:
        return self.nav.gps_ok()

    def ins_ok(self) -> bool:
        return self.nav.ins_ok()

    def on_truth(self, msg) -> None:
        """The plant's SIM_STATE, sent with the sensor sample just taken (``t_us``)."""
        self.truth, self.truth_t_us = msg, self.t_us

    def on_plant_link(self, alive: bool) -> None:
        if alive and not self.plant_alive and self.armed and self.guidance.in_air and self.t_us > 0:
            self.say("plant link back: landing", Severity.WARNING)
            self.guidance.land(self._nav_input())
        elif not alive and self.plant_alive:
            self.say("plant link lost: holding last outputs", Severity.CRITICAL)
        self.plant_alive = alive

    def on_gcs_link(self, lost: bool) -> None:
        """The process's verdict on the ground stations' heartbeats (FS_GCS_*)."""
        if lost and self.gcs_lost_since is None:
            self.gcs_lost_since = self.t_us
            action = int(self.p["FS_GCS_ACT"])
            if self.armed and self.guidance.in_air and action:
                self.say("GCS lost: " + ("hover, then RTL" if action == 1 else "landing"), Severity.CRITICAL)
                x = self._nav_input()
                if action == 2:
                    self.guidance.land(x)
                elif self.guidance.mode not in (FlightMode.AUTO_RTL, FlightMode.AUTO_LAND):
                    self.guidance.set_mode(FlightMode.AUTO_LOITER, x)
        elif not lost and self.gcs_lost_since is not None:
            self.gcs_lost_since = None
            self.say("GCS link back")

    # ---- the 12 Hz run -------------------------------------------------------------------------

    def _nav_input(self) -> NavInput:
        yaw = self.estimate.euler_rad[2] if self.estimate is not None else 0.0
        return NavInput(t_us=self.t_us, armed=self.armed, spooled=bool(self.output and self.output.spooled),
                        pos_ne_m=self.nav.position_ne(), alt_m=self.nav.alt_m, climb_m_s=self.nav.climb(),
                        yaw_rad=yaw, params=self.p,
                        collective=self.output.telemetry.get("u_col", 0.0) if self.output else 0.0)

    def _control(self, t_us: int) -> None:
        self.nav.baro_run(1.0 / self.p["CTL_ATT_HZ"])
        if self.estimate is None:
            return
        x = self._nav_input()
        g = self.guidance
        self.setpoint = self._guide(x)
        for ev in g.events:
            if isinstance(ev, Text):
                self.say(ev.text, ev.severity)
            elif isinstance(ev, Reached):
                self.reached.append(ev.seq)
            elif isinstance(ev, Current):
                self.current_changes.append(ev.seq)
            elif isinstance(ev, Disarm):
                self.armed = False
                self.say("disarmed: " + ev.why)
        g.events.clear()
        self.output = self.controller.run_12hz(t_us, self.flown_attitude(), self.alt_m, self.setpoint, self.p)

    def _guide(self, x: NavInput) -> Setpoint:
        """Failsafes and the mode's setpoint.  A fault (an exception, a non-finite setpoint) drops to a safe
        hold: hover where the vehicle is; a second fault within FAULT_REPEAT_US, or one while landing, lands;
        if landing itself fails, a level descent at LAND_SPEED without guidance."""
        g = self.guidance
        try:
            self._failsafes(x)
            sp = g.update(x) if self.armed else Setpoint(armed=False)
            if setpoint_finite(sp):
                return sp
            fault = "non-finite setpoint"
        except Exception as exc:
            fault = f"{type(exc).__name__}: {exc}"
        repeated = self._fault_us is not None and 0 <= x.t_us - self._fault_us < FAULT_REPEAT_US
        self._fault_us = x.t_us
        landing = repeated or g.mode == FlightMode.AUTO_LAND
        self._fault(f"{g.mode.name}", fault + ("; landing" if landing else "; holding position"))
        if self.armed:
            try:
                g.safe_hold(x, land=landing)
                sp = g.update(x)
                if setpoint_finite(sp):
                    return sp
            except Exception as exc:
                self._fault("safe hold", exc)
        return (Setpoint.altitude_hold(0.0, 0.0, 0.0, -self.p["LAND_SPEED"]) if self.armed
                else Setpoint(armed=False))

    def _failsafes(self, x: NavInput) -> None:
        g = self.guidance
        if self.est_invalid_since is not None and x.t_us - self.est_invalid_since > ESTIMATOR_INVALID_US \
                and self.armed and g.in_air and g.mode != FlightMode.AUTO_LAND:
            self.say("estimator invalid: landing", Severity.CRITICAL)
            g.land(x)
        if self.gcs_lost_since is not None and self.armed and g.in_air and int(self.p["FS_GCS_ACT"]) == 1 \
                and g.mode == FlightMode.AUTO_LOITER and x.t_us - self.gcs_lost_since > self.p["FS_GCS_HOVER"] * 1e6:
            g.rtl(x)

    # ---- checks ----------------------------------------------------------------------------------

    def prearm_failure(self) -> str | None:
        """None when armable, else the reason (also the SYS_STATUS pre-arm bit)."""
        if not self.plant_alive and self.sensor is None:
            return "no plant link"
        cal = self.calibration
        if cal.gyro is not None:
            return "gyro calibration running"
        if cal.gyro_failed:
            return f"gyro calibration failed ({cal.gyro_failed}): calibrate again standing still"
        if self.estimate is None or not self.estimate.valid:
            return "estimator not valid"
        last = self.att.invalid_last_us
        if last is not None and self.t_us - last < EST_INVALID_RECENT_US:
            return f"estimator flagged invalid samples in the last {EST_INVALID_RECENT_US / 1e6:g} s"
        if not self.aligned:
            return "estimator aligning"
        if self.gps is None or self.gps.fix_type < 3:
            return "GPS no 3D fix"
        if not self.gps_ok():
            return "GPS lost"
        if self.origin is None or not all(math.isfinite(v) for v in self.origin):
            return "no home position"
        if self.baro_ref is None:
            return "baro not ready"
        roll, pitch, _ = self.flown_attitude().euler_rad
        if abs(roll) > MAX_TILT_ARM_RAD or abs(pitch) > MAX_TILT_ARM_RAD:
            return "tilted"
        return None

    # ---- requests (the services reach them through autopilot.services.vehicle_edge) -------------

    def flown_attitude(self):
        """The estimate with the level trim taken off (:meth:`Calibrations.flown`)."""
        return self.calibration.flown(self.estimate)

    def arm(self, force: bool) -> Result:
        if self.armed:
            return ACCEPTED
        why = None if force else self.prearm_failure()
        if why:
            return DENIED, f"arming denied: {why}"
        self.att.check_compass(self.p["EST_MAG_CHECK"])
        self.armed = True
        self.guidance.set_mode(self.guidance.mode if self.guidance.mode in (FlightMode.STABILIZED, FlightMode.ALTCTL)
                               else FlightMode.POSCTL, self._nav_input())
        self.say("armed")
        return ACCEPTED

    def disarm(self, force: bool) -> Result:
        if self.armed and self.guidance.in_air and not force:
            return DENIED, "disarm denied: in the air"
        self.armed = False
        self.say("disarmed")
        return ACCEPTED

    def _guided(self, why: str | None) -> Result:
        return ACCEPTED if why is None else (DENIED, why)

    def set_mode(self, mode: FlightMode) -> Result:
        return self._guided(self.guidance.set_mode(mode, self._nav_input()))

    def takeoff(self, alt_amsl_m: float | None) -> Result:
        if _non_finite(alt_amsl_m):
            return DENIED, "takeoff denied: non-finite altitude"
        alt_rel = None
        if alt_amsl_m is not None and self.origin is not None:
            alt_rel = alt_amsl_m - self.origin[2]
        return self._guided(self.guidance.takeoff(alt_rel, self._nav_input()))

    def land(self) -> Result:
        if not self.armed:
            return DENIED, "land denied: not armed"
        return self._guided(self.guidance.land(self._nav_input()))

    def rtl(self) -> Result:
        return self._guided(self.guidance.rtl(self._nav_input()))

    def mission_start(self, first: int, last: int | None) -> Result:
        return self._guided(self.guidance.mission_start(first, self._nav_input()))

    def reposition(self, lat_deg, lon_deg, alt_amsl_m, yaw_rad, speed_m_s, hold_mode) -> Result:
        if self.origin is None:
            return DENIED, "reposition denied: no home"
        if _non_finite(lat_deg, lon_deg, alt_amsl_m, yaw_rad, speed_m_s):
            return DENIED, "reposition denied: a non-finite value"
        ne = self.guidance.to_ne(lat_deg, lon_deg)
        alt = None if alt_amsl_m is None else alt_amsl_m - self.origin[2]
        return self._guided(self.guidance.reposition(ne, alt, yaw_rad, speed_m_s, self._nav_input()))

    def set_home(self, lat_deg, lon_deg, alt_amsl_m) -> Result:
        if self.origin is None:
            return TEMP_REJECTED, "set home: no GPS fix yet"
        if lat_deg is None:
            if self.gps is None:
                return TEMP_REJECTED, "set home: no GPS"
            lat_deg, lon_deg, alt_amsl_m = self.gps.lat_deg, self.gps.lon_deg, self.gps.alt_m
        if _non_finite(lat_deg, lon_deg, alt_amsl_m):
            return DENIED, "set home denied: a non-finite value"
        if self.armed:
            return DENIED, "set home denied while armed"
        self.nav.set_home(lat_deg, lon_deg, self.origin[2] if alt_amsl_m is None else alt_amsl_m)
        self.guidance.home = self.origin
        return ACCEPTED

    def change_speed(self, speed_m_s, ground) -> Result:
        if _non_finite(speed_m_s):
            return DENIED, "change speed denied: non-finite speed"
        self.guidance.cruise_m_s = speed_m_s if speed_m_s and speed_m_s > 0 else None
        return ACCEPTED

    def calibrate(self, kind: Calibration) -> Result:
        if kind == Calibration.BARO:
            if self.armed:
                return DENIED, "calibration denied: armed"
            self.nav.recalibrate_baro()
            self.say("baro calibration: collecting")
            return ACCEPTED
        return self.calibration.start(kind)

    def reboot(self, shutdown: bool) -> Result:
        if self.armed:
            return DENIED, "reboot denied: armed"
        return Outcome.ACCEPTED, "shutting down" if shutdown else "rebooting"   # the process exits (process.py)

    def sticks(self, sticks: Sticks) -> None:
        """Stick input from any link (MANUAL_CONTROL, RC override): STABILIZED, ALTCTL, POSCTL."""
        self.guidance.manual = sticks

    def offboard(self, target: OffboardTarget) -> None:
        """An offboard setpoint; the vehicle holds when they stop coming."""
        self.guidance.offboard = target

    def set_mission(self, items: tuple[NavItem, ...]) -> None:
        """A complete new mission (also in flight): keep flying from the same index where it exists."""
        self.guidance.set_mission(items, self.t_us)
        if items:
            self.current_changes.append(self.guidance.seq)

    def set_mission_current(self, seq: int) -> None:
        self.guidance.set_current(seq)
