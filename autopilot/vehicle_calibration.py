"""The vehicle's sensor calibrations: the gyro bias at start, the magnetometer's hard iron, the level trim.

Gyro (at every start, and PREFLIGHT_CALIBRATION param1 = 1): the mean rate over
2 s standing still, subtracted before the estimator.  A command answers
IN_PROGRESS, then its final result (:attr:`Calibrations.done`).

Magnetometer (PREFLIGHT_CALIBRATION param2 = 1): the report's GUI "calibrates
onboard sensors" on the ground.  Here a hard-iron offset is fitted
(:mod:`autopilot.estimation.mag_calibration`) from raw samples taken while the
vehicle turns: rotated by hand on the ground (up to 60 s), or, hovering in
AUTO.LOITER / POSCTL, in a 400 deg spin the helicopter flies itself.  The
offsets become MAG_OFS_X/Y/Z, saved atomically, and the estimator is re-aligned.

Level (PREFLIGHT_CALIBRATION param5 = 2): the estimated roll and pitch standing
level become AHRS_TRIM_X/Y (persisted), taken off the attitude the controller
flies (:meth:`Calibrations.flown`).

A collaborator of :class:`autopilot.vehicle.Vehicle`: its own state here; it reads
the vehicle (time, armed, estimate, guidance) and asks it to re-align.
"""
from __future__ import annotations

import dataclasses
import math

from autopilot import estimation
from autopilot.estimation.mag_calibration import MagCalResult, MagSampleBuffer
from autopilot.vehicle_types import Calibration, Outcome, Result, Severity, Spin
from link.units import wrap_pi

MAG_OFS = ("MAG_OFS_X", "MAG_OFS_Y", "MAG_OFS_Z")
MAGCAL_GROUND_US = 60_000_000   # disarmed: the user rotates the vehicle for up to this long
MAGCAL_SPIN_US = 40_000_000     # hovering: the spin must be over by then
MAGCAL_FIT_EVERY_US = 2_000_000
GYROCAL_US = 2_000_000          # gyro bias: the mean over this long, standing still ...
GYROCAL_STILL_RAD_S = math.radians(2.0)   # ... with a scatter below this (a moving vehicle: no calibration)
LEVEL_MAX_RAD = math.radians(10.0)        # level calibration: a larger trim is a vehicle not standing level


@dataclasses.dataclass
class _GyroRun:
    """Sums over the gyro samples of one calibration."""
    end_us: int | None = None
    n: int = 0
    s: list = dataclasses.field(default_factory=lambda: [0.0] * 3)
    ss: list = dataclasses.field(default_factory=lambda: [0.0] * 3)
    commanded: bool = False          # started by a command: its final result goes to ``done``


class Calibrations:
    """Gyro, magnetometer and level calibration of one vehicle.  See the module docstring."""

    def __init__(self, vehicle):
        self.v = vehicle
        self.gyro_ofs = (0.0, 0.0, 0.0)        # subtracted from the gyro
        self.gyro: _GyroRun | None = None      # running
        self.gyro_failed: str | None = None    # why the last gyro calibration failed (pre-arm refuses)
        self.magcal: MagSampleBuffer | None = None
        self.magcal_spin = False               # collected during the hover spin (else on the ground)
        self.magcal_until_us: int | None = None
        self._magcal_fit_us = 0
        self.magcal_result: MagCalResult | None = None
        self.done: list[tuple[Calibration, Outcome]] = []   # final results of commands answered IN_PROGRESS
        self.start_gyro()

    # ---- requests ----------------------------------------------------------------------------

    def start(self, kind: Calibration) -> Result:
        if kind == Calibration.MAG:
            return self._magcal_start()
        if self.v.armed:
            return Outcome.DENIED, "calibration denied: armed"
        if kind == Calibration.GYRO:
            if self.gyro is not None and self.gyro.commanded:       # a repeated command (lost ACK)
                return Outcome.IN_PROGRESS, None
            self.start_gyro(commanded=True)
            return Outcome.IN_PROGRESS, f"gyro calibration: keep the vehicle still ({GYROCAL_US / 1e6:g} s)"
        if kind == Calibration.LEVEL:
            return self._level()
        return Outcome.UNSUPPORTED, f"{kind.value} calibration not supported"

    def start_gyro(self, commanded: bool = False) -> None:
        """Measure the gyro bias while the vehicle stands still (at every start, as ArduPilot's INS_GYR_CAL
        and the report's "all sensors were checked and calibrated" on the field, Sec. VI.F)."""
        self.gyro, self.gyro_failed = _GyroRun(commanded=commanded), None

    # ---- every estimator sample --------------------------------------------------------------

    def step(self, s) -> None:
        if self.magcal is not None:
            self._magcal_step(s)
        if self.gyro is not None:
            self._gyro_step(s)

    def mag_corrected(self, mag_b):
        """The raw field minus the hard-iron offsets (MAG_OFS_*): what the estimators see."""
        p = self.v.p
        ox, oy, oz = p.get("MAG_OFS_X", 0.0), p.get("MAG_OFS_Y", 0.0), p.get("MAG_OFS_Z", 0.0)
        if not (ox or oy or oz):
            return mag_b
        try:
            return (mag_b[0] - ox, mag_b[1] - oy, mag_b[2] - oz)
        except (TypeError, IndexError):
            return mag_b                     # the estimator rejects it

    def flown(self, e):
        """The estimate ``e`` with the level trim (AHRS_TRIM_X/Y) taken off roll and pitch: what the
        controller flies, the pre-arm tilt check tests and telemetry reports."""
        p = self.v.p
        tx, ty = p.get("AHRS_TRIM_X", 0.0), p.get("AHRS_TRIM_Y", 0.0)
        if e is None or not (tx or ty):
            return e
        roll, pitch, yaw = e.euler_rad
        euler = (roll - tx, pitch - ty, yaw)
        q = estimation.euler_to_quat(euler)
        return e._replace(euler_rad=euler, quat=tuple(float(c) for c in q))

    # ---- gyro --------------------------------------------------------------------------------

    def _gyro_end(self, failed: str | None) -> None:
        run, self.gyro, self.gyro_failed = self.gyro, None, failed
        if failed:
            self.v.say(f"gyro calibration failed: {failed}", Severity.WARNING)
        if run.commanded:
            self.done.append((Calibration.GYRO, Outcome.FAILED if failed else Outcome.ACCEPTED))

    def _gyro_step(self, s) -> None:
        c = self.gyro
        if self.v.armed:
            self._gyro_end("armed during the calibration")
            return
        if c.end_us is None:
            c.end_us = s.t_us + GYROCAL_US
        g = s.gyro_b_rad_s
        if not all(math.isfinite(v) for v in g):
            return
        c.n += 1
        for i in range(3):
            c.s[i] += g[i]
            c.ss[i] += g[i] * g[i]
        if s.t_us < c.end_us:
            return
        mean = [c.s[i] / c.n for i in range(3)]
        std = max(math.sqrt(max(0.0, c.ss[i] / c.n - mean[i] ** 2)) for i in range(3))
        if std > GYROCAL_STILL_RAD_S:
            self._gyro_end(f"the vehicle moved ({math.degrees(std):.2f} deg/s)")
            return
        self.gyro_ofs = tuple(mean)
        self._gyro_end(None)
        self.v.say("gyro calibrated: bias " + " ".join(f"{math.degrees(v):+.3f}" for v in mean) + " deg/s")

    # ---- level -------------------------------------------------------------------------------

    def _level(self) -> Result:
        e = self.v.estimate
        if e is None or not e.valid or not self.v.aligned:
            return Outcome.TEMPORARILY_REJECTED, "level calibration: the estimator is not aligned yet"
        roll, pitch, _ = e.euler_rad
        if abs(roll) > LEVEL_MAX_RAD or abs(pitch) > LEVEL_MAX_RAD:
            return Outcome.FAILED, (f"level calibration failed: roll {math.degrees(roll):.1f} pitch "
                                    f"{math.degrees(pitch):.1f} deg, not standing level")
        params = self.v.params
        params.set("AHRS_TRIM_X", roll, save=False)
        params.set("AHRS_TRIM_Y", pitch, save=False)
        params.save()                                   # one atomic write of the store
        self.v.say(f"level calibration done: trim roll {math.degrees(roll):+.2f} pitch {math.degrees(pitch):+.2f} deg")
        return Outcome.ACCEPTED, None

    # ---- magnetometer ------------------------------------------------------------------------

    def _field_gauss(self) -> float | None:
        """The WMM field magnitude at home (gauss), None before the first fix."""
        v = self.v
        return math.sqrt(sum(c * c for c in v.att.mag_ref)) * 1e-5 if v.origin is not None else None

    def _magcal_start(self) -> Result:
        v = self.v
        if self.magcal is not None:                   # a repeated command (lost ACK): keep going
            return Outcome.IN_PROGRESS, None
        if v.sensor is None:
            return Outcome.TEMPORARILY_REJECTED, "mag calibration: no sensor data yet"
        if v.armed:
            why = v.guidance.start_mag_spin(v.t_us)
            if why is not None:
                return Outcome.DENIED, "mag calibration: disarm and rotate the vehicle, or hover in AUTO.LOITER/POSCTL"
            self.magcal_spin, self.magcal_until_us = True, v.t_us + MAGCAL_SPIN_US
            text = "mag calibration: spinning in the hover"
        else:
            self.magcal_spin, self.magcal_until_us = False, v.t_us + MAGCAL_GROUND_US
            text = f"mag calibration: rotate the vehicle through 360 deg ({MAGCAL_GROUND_US // 1_000_000} s)"
        self.magcal = MagSampleBuffer()
        self._magcal_fit_us = v.t_us + MAGCAL_FIT_EVERY_US
        self.magcal_result = None
        return Outcome.IN_PROGRESS, text

    def _magcal_step(self, s) -> None:
        """One raw sample into the calibration; fit when the spin is over (hover) or every 2 s (ground)."""
        g = self.v.guidance
        if self.magcal_spin:
            if g.mag_spin == Spin.TURNING:
                self.magcal.add(s.t_us, s.mag_b_gauss)
                if s.t_us < self.magcal_until_us:
                    return
                g.mag_spin = Spin.ABORTED
            if g.mag_spin == Spin.DONE:
                self._magcal_end(self.magcal.fit(self._field_gauss()))
            else:
                self._magcal_end(None, "the hover ended before the spin did")
            return
        if self.v.armed:
            self._magcal_end(None, "armed during the calibration")
            return
        self.magcal.add(s.t_us, s.mag_b_gauss)
        timeout = s.t_us >= self.magcal_until_us
        if s.t_us >= self._magcal_fit_us or timeout:
            self._magcal_fit_us = s.t_us + MAGCAL_FIT_EVERY_US
            r = self.magcal.fit(self._field_gauss())
            if r.ok or timeout:
                self._magcal_end(r)

    def _magcal_end(self, r: MagCalResult | None, why: str | None = None) -> None:
        self.magcal, self.magcal_result = None, r
        ok = r is not None and r.ok
        self.done.append((Calibration.MAG, Outcome.ACCEPTED if ok else Outcome.FAILED))
        if not ok:
            why = why or (r.reason if r is not None else "no result")
            self.v.say(f"mag calibration failed: {why}; rotate the vehicle through 360 deg, or calibrate "
                       "in a hover (the helicopter spins itself)", Severity.WARNING)
            return
        params = self.v.params
        for name, val in zip(MAG_OFS, r.offset):
            params.set(name, max(-1.0, min(1.0, val)), save=False)
        params.save()                                   # one atomic write of the store
        self._magcal_realign()
        ox, oy, oz = r.offset
        self.v.say(f"mag calibration done: offset {ox:+.3f} {oy:+.3f} {oz:+.3f} G ({r.method}, "
                   f"yaw span {math.degrees(r.coverage.yaw_span_rad):.0f} deg, residual {r.rms_residual:.4f} G)")

    def _magcal_realign(self) -> None:
        """New offsets: on the ground the alignment starts again; in flight the estimator restarts from the
        current tilt with the heading of the corrected field (jolt-free, no 3 s tilt/compass)."""
        v = self.v
        e, s = v.estimate, v.sensor
        if not (v.armed and v.guidance.in_air) or e is None or not e.valid or s is None or not v.aligned:
            v.att.start_alignment()
            return
        T_IB = estimation.quat_to_dcm(e.quat)              # NED -> body
        m_n = T_IB.T @ self.mag_corrected(s.mag_b_gauss)
        ref = v.att.mag_ref
        err = float(wrap_pi(math.atan2(m_n[1], m_n[0]) - math.atan2(ref[1], ref[0])))   # estimated - true
        roll, pitch, yaw = e.euler_rad
        q = estimation.euler_to_quat((roll, pitch, yaw - err))
        v.att.restart(tuple(float(c) for c in q), e.gyro_bias_b_rad_s)

