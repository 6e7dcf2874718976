"""The vehicle's sensor calibrations: the gyro bias at start, the magnetometer's hard iron.

Gyro (PREFLIGHT_CALIBRATION param1 = 1, and at every start): the mean rate over
2 s standing still, subtracted before the estimator.

Magnetometer (PREFLIGHT_CALIBRATION param2 = 1):

The report's GUI "calibrates onboard sensors" on the ground.  Here a hard-iron
offset is fitted (:mod:`autopilot.estimation.mag_calibration`) from raw samples
taken while the vehicle turns: rotated by hand on the ground (up to 60 s), or,
hovering in AUTO.LOITER / POSCTL, in a 400 deg spin the helicopter flies
itself.  The offsets become MAG_OFS_X/Y/Z, saved atomically, and the estimator
is re-aligned.  A mixin of :class:`autopilot.vehicle.Vehicle`: it reads and
writes the vehicle's state.
"""
from __future__ import annotations

import dataclasses
import math

from autopilot import estimation
from autopilot.estimation.mag_calibration import MagCalResult, MagSampleBuffer
from autopilot.services import vehicle_port as vp
from link import hil
from link.mavlink import mavlink

MAG_OFS = ("MAG_OFS_X", "MAG_OFS_Y", "MAG_OFS_Z")
MAGCAL_GROUND_US = 60_000_000   # disarmed: the user rotates the vehicle for up to this long
MAGCAL_SPIN_US = 40_000_000     # hovering: the spin must be over by then
MAGCAL_FIT_EVERY_US = 2_000_000
GYROCAL_US = 2_000_000          # gyro bias: the mean over this long, standing still ...
GYROCAL_STILL_RAD_S = math.radians(2.0)   # ... with a scatter below this (a moving vehicle: no calibration)
LEVEL_MAX_RAD = math.radians(10.0)        # level calibration: a larger trim is a vehicle not standing level
DENIED = mavlink.MAV_RESULT_DENIED
TEMP_REJECTED = mavlink.MAV_RESULT_TEMPORARILY_REJECTED


class SensorCalibration:
    def _start_gyrocal(self, acked: bool = False) -> None:
        """Measure the gyro bias while the vehicle stands still (at every start, as ArduPilot's INS_GYR_CAL
        and the report's "all sensors were checked and calibrated" on the field, Sec. VI.F).  ``acked``:
        started by PREFLIGHT_CALIBRATION, whose final COMMAND_ACK goes out when it ends."""
        self._gyrocal = [0, [0.0] * 3, [0.0] * 3, None]      # n, sum, sum of squares, end time
        self._gyrocal_acked = acked
        self.gyrocal_failed: str | None = None              # why the last one failed (pre-arm refuses)

    def _gyrocal_command(self) -> vp.Result:
        """PREFLIGHT_CALIBRATION gyro: IN_PROGRESS now, the final COMMAND_ACK when the 2 s are over."""
        if self._gyrocal is not None and self._gyrocal_acked:     # a repeated command (lost ACK)
            return mavlink.MAV_RESULT_IN_PROGRESS, None
        self._start_gyrocal(acked=True)
        return mavlink.MAV_RESULT_IN_PROGRESS, f"gyro calibration: keep the vehicle still ({GYROCAL_US / 1e6:g} s)"

    def _gyrocal_end(self, failed: str | None) -> None:
        self._gyrocal, self.gyrocal_failed = None, failed
        if self._gyrocal_acked:
            self.completed.append((mavlink.MAV_CMD_PREFLIGHT_CALIBRATION,
                                   mavlink.MAV_RESULT_FAILED if failed else mavlink.MAV_RESULT_ACCEPTED))

    def _gyrocal_step(self, s: hil.SensorSample) -> None:
        c = self._gyrocal
        if self.armed:
            self._gyrocal_end("armed during the calibration")
            return
        if c[3] is None:
            c[3] = s.t_us + GYROCAL_US
        g = s.gyro_b_rad_s
        if not all(math.isfinite(v) for v in g):
            return
        c[0] += 1
        for i in range(3):
            c[1][i] += g[i]
            c[2][i] += g[i] * g[i]
        if s.t_us < c[3]:
            return
        n = c[0]
        if n == 0:
            self._gyrocal_end("no finite gyro sample")
            self.say("gyro calibration failed: no finite gyro sample", mavlink.MAV_SEVERITY_WARNING)
            return
        mean = [c[1][i] / n for i in range(3)]
        std = max(math.sqrt(max(0.0, c[2][i] / n - mean[i] ** 2)) for i in range(3))
        if std > GYROCAL_STILL_RAD_S:
            self._gyrocal_end("the vehicle moved")
            self.say(f"gyro calibration failed: the vehicle moved ({math.degrees(std):.2f} deg/s)",
                     mavlink.MAV_SEVERITY_WARNING)
            return
        self.gyro_ofs = tuple(mean)
        self._gyrocal_end(None)
        self.say("gyro calibrated: bias " + " ".join(f"{math.degrees(v):+.3f}" for v in mean) + " deg/s")

    def _level_calibrate(self) -> vp.Result:
        """PREFLIGHT_CALIBRATION level: the estimated roll and pitch standing level become AHRS_TRIM_X/Y
        (persisted), subtracted from the attitude the controller flies (:meth:`flown_attitude`)."""
        e = self.estimate
        if e is None or not e.valid or self.align_until_us != 0:
            return TEMP_REJECTED, "level calibration: the estimator is not aligned yet"
        roll, pitch, _ = e.euler_rad
        if abs(roll) > LEVEL_MAX_RAD or abs(pitch) > LEVEL_MAX_RAD:
            return mavlink.MAV_RESULT_FAILED, (f"level calibration failed: roll {math.degrees(roll):.1f} pitch "
                                               f"{math.degrees(pitch):.1f} deg, not standing level")
        self.params.set("AHRS_TRIM_X", roll, save=False)
        self.params.set("AHRS_TRIM_Y", pitch, save=False)
        self.params.save()                              # one atomic write of the store
        self.say(f"level calibration done: trim roll {math.degrees(roll):+.2f} pitch {math.degrees(pitch):+.2f} deg")
        return mavlink.MAV_RESULT_ACCEPTED, None

    def flown_attitude(self):
        """The estimate with the level trim (AHRS_TRIM_X/Y) taken off roll and pitch: what the controller
        flies, the pre-arm tilt check tests and telemetry reports."""
        e = self.estimate
        tx, ty = self.p.get("AHRS_TRIM_X", 0.0), self.p.get("AHRS_TRIM_Y", 0.0)
        if e is None or not (tx or ty):
            return e
        roll, pitch, yaw = e.euler_rad
        euler = (roll - tx, pitch - ty, yaw)
        q = estimation.euler_to_quat(euler)
        return dataclasses.replace(e, euler_rad=euler, quat=tuple(float(c) for c in q))

    def _mag_corrected(self, mag_b):
        """The raw field minus the hard-iron offsets (MAG_OFS_*): what the estimators see."""
        p = self.p
        ox, oy, oz = p.get("MAG_OFS_X", 0.0), p.get("MAG_OFS_Y", 0.0), p.get("MAG_OFS_Z", 0.0)
        if not (ox or oy or oz):
            return mag_b
        try:
            return (mag_b[0] - ox, mag_b[1] - oy, mag_b[2] - oz)
        except (TypeError, IndexError):
            return mag_b                     # the estimator rejects it

    def _field_gauss(self) -> float | None:
        """The WMM field magnitude at home (gauss), None before the first fix."""
        return math.sqrt(sum(c * c for c in self.mag_ref)) * 1e-5 if self.origin is not None else None

    def _magcal_start(self) -> vp.Result:
        if self.magcal is not None:                   # a repeated command (lost ACK): keep going
            return mavlink.MAV_RESULT_IN_PROGRESS, None
        if self.sensor is None:
            return TEMP_REJECTED, "mag calibration: no sensor data yet"
        if self.armed:
            why = self.guidance.start_mag_spin(self.t_us)
            if why is not None:
                return DENIED, "mag calibration: disarm and rotate the vehicle, or hover in AUTO.LOITER/POSCTL"
            self.magcal_spin, self.magcal_until_us = True, self.t_us + MAGCAL_SPIN_US
            text = "mag calibration: spinning in the hover"
        else:
            self.magcal_spin, self.magcal_until_us = False, self.t_us + MAGCAL_GROUND_US
            text = f"mag calibration: rotate the vehicle through 360 deg ({MAGCAL_GROUND_US // 1_000_000} s)"
        self.magcal = MagSampleBuffer()
        self._magcal_fit_us = self.t_us + MAGCAL_FIT_EVERY_US
        self.magcal_result = None
        return mavlink.MAV_RESULT_IN_PROGRESS, text

    def _magcal_step(self, s: hil.SensorSample) -> None:
        """One raw sample into the calibration; fit when the spin is over (hover) or every 2 s (ground)."""
        g = self.guidance
        if self.magcal_spin:
            if g.mag_spin == "turning":
                self.magcal.add(s.t_us, s.mag_b_gauss)
                if s.t_us < self.magcal_until_us:
                    return
                g.mag_spin = "aborted"
            if g.mag_spin == "done":
                self._magcal_end(self.magcal.fit(self._field_gauss()))
            else:
                self._magcal_end(None, "the hover ended before the spin did")
            return
        if self.armed:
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
        self.completed.append((mavlink.MAV_CMD_PREFLIGHT_CALIBRATION,
                               mavlink.MAV_RESULT_ACCEPTED if ok else mavlink.MAV_RESULT_FAILED))
        if not ok:
            why = why or (r.reason if r is not None else "no result")
            self.say(f"mag calibration failed: {why}; rotate the vehicle through 360 deg, or calibrate "
                     "in a hover (the helicopter spins itself)", mavlink.MAV_SEVERITY_WARNING)
            return
        for name, v in zip(MAG_OFS, r.offset):
            self.params.set(name, max(-1.0, min(1.0, v)), save=False)
        self.params.save()                              # one atomic write of the store
        self._magcal_realign()
        ox, oy, oz = r.offset
        self.say(f"mag calibration done: offset {ox:+.3f} {oy:+.3f} {oz:+.3f} G ({r.method}, "
                 f"yaw span {math.degrees(r.coverage.yaw_span_rad):.0f} deg, residual {r.rms_residual:.4f} G)")

    def _magcal_realign(self) -> None:
        """New offsets: on the ground the alignment starts again; in flight the estimator restarts from the
        current tilt with the heading of the corrected field (jolt-free, no 3 s tilt/compass)."""
        e, s = self.estimate, self.sensor
        if not (self.armed and self.guidance.in_air) or e is None or not e.valid or s is None \
                or self.align_until_us != 0:
            self._start_alignment()
            return
        T_IB = estimation.quat_to_dcm(e.quat)              # NED -> body
        m = self._mag_corrected(s.mag_b_gauss)
        m_n = T_IB.T @ m
        ref = self.mag_ref
        err = math.remainder(math.atan2(m_n[1], m_n[0]) - math.atan2(ref[1], ref[0]), math.tau)  # estimated - true
        roll, pitch, yaw = e.euler_rad
        q = estimation.euler_to_quat((roll, pitch, yaw - err))
        new = self._make_estimator(self.est_type)
        new.reset(tuple(float(c) for c in q), e.gyro_bias_b_rad_s)
        self.estimator = new

