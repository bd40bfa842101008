"""Transparent mode: a PI on the normal interaction force towards zero, V section 2.2.

``τ = τ_comp(q, q̇) + k_p (0 − F) + k_i ∫ (0 − F) dt``, the "transparent" control mode of V
(minimise F) over the compensation of the robot's dynamics V(14) without its inertial term.
The gains act on the force error in newtons and give a torque in N·m, as in the authors' ABLE
program (k_p = 0.1–0.5, a weak k_i = 0.001–0.01 on the integral of the error).

Safety, inside the law: the integral stops growing while the output saturates (anti-windup);
the output is limited in magnitude and in rate; a NaN or infinite input, or a force beyond the
sensor's range, holds the last safe torque for ``hold_samples`` periods and then switches to the
fallback mode (zero torque), which is kept until :meth:`reset`. ``mode`` and ``reason`` tell
what happened.
"""

import math

from armweight.control.robot import RobotCompensation
from armweight.errors import ArmweightError

__all__ = ["TransparentLaw"]


class TransparentLaw:
    """Force-feedback transparency with robot-dynamics compensation and built-in safety.

    Parameters
    ----------
    robot : RobotCompensation
        V(14) parameters (its inertia is not used: V omits it in control).
    kp : float, optional
        Proportional gain [N·m/N].
    ki : float, optional
        Integral gain [N·m/(N·s)].
    torque_limit : float, optional
        Largest output torque [N·m].
    rate_limit : float, optional
        Largest output change per second [N·m/s].
    force_range : float, optional
        Largest plausible force reading [N]; beyond it the reading is treated as a fault.
    hold_samples : int, optional
        Periods the last safe torque is held after a fault before the fallback.

    Examples
    --------
    >>> law = TransparentLaw(RobotCompensation(gravity_cos_Nm=1.8))
    >>> round(law.step(q=0.0, dq=0.0, F=0.0, dt=1e-3), 3)
    1.8
    """

    def __init__(
        self,
        robot: RobotCompensation,
        *,
        kp=0.3,
        ki=0.005,
        torque_limit=20.0,
        rate_limit=2000.0,
        force_range=130.0,
        hold_samples=50,
    ):
        if min(torque_limit, rate_limit, force_range) <= 0 or kp < 0 or ki < 0:
            raise ArmweightError("gains must be ≥ 0 and limits > 0")
        self.robot = robot
        self.kp, self.ki = float(kp), float(ki)
        self.torque_limit, self.rate_limit = float(torque_limit), float(rate_limit)
        self.force_range = float(force_range)
        self.hold_samples = int(hold_samples)
        self.reset()

    def reset(self) -> None:
        """Clear the integral, the fault state and the rate limiter."""
        self.integral = 0.0
        self.last_torque = 0.0
        self.mode = "normal"
        self.reason = ""
        self._faulty = 0

    def _fault(self, why: str) -> float:
        self._faulty += 1
        if self._faulty > self.hold_samples:
            self.mode, self.reason = "fallback", why
            self.last_torque = 0.0
        else:
            self.mode, self.reason = "holding", why
        return self.last_torque

    def step(self, *, q, dq, F, dt) -> float:
        """One control period: the motor torque [N·m] from the measured q [rad], q̇, F [N]."""
        if self.mode == "fallback":
            return 0.0
        if not (math.isfinite(q) and math.isfinite(dq) and math.isfinite(F)):
            return self._fault("non-finite input")
        if abs(F) > self.force_range:
            return self._fault(f"force {F:.0f} N beyond the sensor range")
        self._faulty = 0
        self.mode, self.reason = "normal", ""
        error = -F
        base = self.robot.torque(q, dq) + self.kp * error
        candidate = base + self.ki * (self.integral + error * dt)
        if abs(candidate) < self.torque_limit or candidate * error < 0:
            self.integral += error * dt  # anti-windup: no growth into saturation
        torque = base + self.ki * self.integral
        torque = min(max(torque, -self.torque_limit), self.torque_limit)
        step = self.rate_limit * dt
        torque = min(max(torque, self.last_torque - step), self.last_torque + step)
        self.last_torque = torque
        return torque
