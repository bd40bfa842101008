"""Weight-support control laws of V section 2.2, with the safety every law carries.

All laws share one structure, V(17):

    τ = k_p (F̂ − F) + k_i ∫ (F̂ − F) dt + τ_comp(q, q̇) + τ_FF,τ + τ_FF,q

- ``F̂(q) = α m_eq g cos(q + φ_h(q)) / cos φ_h(q)``: the target force, V(7) scaled by the support
  level α of V(12) (``F̂ ≡ 0``: the transparent mode);
- the PI acts on the force error in newtons and gives N·m, as in the authors' ABLE program
  (k_p = 0.1–0.5, a weak k_i = 0.001–0.01). V(13) writes it on the torque error
  ``τ̂_i − τ_i = l (F̂ − F)``; the two differ by the constant lever arm l;
- ``τ_comp`` is V(14) without its inertial term, as V does (the numerically differentiated
  acceleration is too noisy);
- BC (V(13)) has no feedforward; FFTF adds ``τ_FF,τ = l (K_FF,τ F̂ + F_FF,τ0)`` (V(15), the line
  of the tracking error against the theoretical force, V Fig. 3a); FFCM adds
  ``τ_FF,q = l (K_FF,q q + F_FF,q0)`` as well (V(16), the line against q, V Fig. 3b).

Safety, inside ``step``: the integral stops growing while the output saturates (anti-windup);
the output is limited in magnitude and in rate; a NaN or infinite input, a force beyond the
sensor's range, a jump of the angle no joint can make in one period, or a force reading frozen
for ``stuck_samples`` periods holds the last safe torque for ``hold_samples`` periods, then
switches to the fallback mode (``"zero"``: no torque; ``"transparent"``: the robot's own
compensation only, so that it neither drops nor pushes), kept until :meth:`reset`. ``mode``
(``"normal"``, ``"holding"``, ``"fallback"``) and ``reason`` say what happened. ``step`` does
no allocation, no I/O and no logging: Python floats and ``math`` only.
"""

import math
from dataclasses import dataclass

from armweight.errors import ArmweightError
from armweight.models.robot import RobotCompensation
from armweight.models.sagittal import STANDARD_GRAVITY

__all__ = ["Feedforward", "ForceLaw", "SupportModel"]

_MODES = {"normal": 0, "holding": 1, "fallback": 2}
# How much of the fault count one good sample removes: faults more frequent than about one in
# eleven periods, sustained, lead to the fallback.
_FAULT_LEAK = 0.1


@dataclass(frozen=True)
class SupportModel:
    """The identified weight model a law tracks, V(7) and V(12).

    Attributes
    ----------
    m_eq_kg : float
        Equivalent mass [kg].
    phi_poly_rad : tuple
        φ_h(q) polynomial coefficients [rad, rad/rad, ...]; ``(0.0,)`` without JM.
    lever_m : float
        l of V(8): robot axis to slider [m].
    g : float
        Gravity [m/s²].
    """

    m_eq_kg: float
    phi_poly_rad: tuple = (0.0,)
    lever_m: float = 0.18
    g: float = STANDARD_GRAVITY

    def force(self, q: float) -> float:
        """V(7) at one angle [N] (scalar, allocation-free)."""
        phi = 0.0
        for c in reversed(self.phi_poly_rad):
            phi = phi * q + c
        return self.m_eq_kg * self.g * (math.cos(q) - math.tan(phi) * math.sin(q))


@dataclass(frozen=True)
class Feedforward:
    """Learned feedforward terms, in force units (the torque is ``l`` times them).

    Attributes
    ----------
    fftf_slope, fftf_intercept_N : float
        V(15): ``l (fftf_slope · F̂ + fftf_intercept_N)``.
    ffcm_slope_N_rad, ffcm_intercept_N : float
        V(16): ``l (ffcm_slope_N_rad · q + ffcm_intercept_N)``.
    """

    fftf_slope: float = 0.0
    fftf_intercept_N: float = 0.0
    ffcm_slope_N_rad: float = 0.0
    ffcm_intercept_N: float = 0.0


def _check_finite(what, obj):
    for name, value in vars(obj).items():
        values = value if isinstance(value, tuple) else (value,)
        if not all(isinstance(v, int | float) and math.isfinite(v) for v in values):
            raise ArmweightError(f"{what}: {name} = {value!r} is not a finite number")


class ForceLaw:
    """V(17) with the weight model, the feedforward terms and the safety of the module notes.

    Parameters
    ----------
    robot : RobotCompensation
        V(14) (its inertia is not used).
    support : SupportModel, optional
        The weight model; None for the transparent mode (F̂ ≡ 0).
    feedforward : Feedforward, optional
        Learned terms; None for BC.
    alpha : float, optional
        Support level of V(12), in [0, 1].
    lever_m : float, optional
        l [m] for the feedforward torques; default the support model's.
    kp : float, optional
        Proportional gain [N·m/N].
    ki : float, optional
        Integral gain [N·m/(N·s)].
    torque_limit : float, optional
        Largest output [N·m].
    rate_limit : float, optional
        Largest output change [N·m/s].
    force_range : float, optional
        Largest plausible force reading [N].
    max_speed : float, optional
        Largest plausible joint speed [rad/s]: a larger jump of q in one period is a fault.
    stuck_samples : int, optional
        Identical force readings in a row that mean a frozen sensor (0 disables).
    hold_samples : int, optional
        Periods the last safe torque is held after a fault before the fallback.
    fallback : {"zero", "transparent"}, optional
        Mode after a sustained fault.
    name : str, optional
        Label of the law (``transparent``, ``bc``, ``fftf``, ``ffcm``).
    """

    def __init__(
        self,
        robot: RobotCompensation,
        support: SupportModel | None = None,
        feedforward: Feedforward | None = None,
        *,
        alpha=1.0,
        lever_m=None,
        kp=0.3,
        ki=0.005,
        torque_limit=20.0,
        rate_limit=2000.0,
        force_range=130.0,
        max_speed=20.0,
        stuck_samples=250,
        hold_samples=50,
        fallback="zero",
        name="law",
    ):
        if not (math.isfinite(alpha) and 0.0 <= alpha <= 1.0):
            raise ArmweightError(f"alpha must be in [0, 1] (1 = full weight support), got {alpha}")
        if min(torque_limit, rate_limit, force_range, max_speed) <= 0 or kp < 0 or ki < 0:
            raise ArmweightError("gains must be ≥ 0 and limits > 0")
        if fallback not in ("zero", "transparent"):
            raise ArmweightError(f"fallback must be 'zero' or 'transparent', got {fallback!r}")
        if feedforward is not None and support is None:
            raise ArmweightError("feedforward terms need a weight model (PARAMS.json)")
        _check_finite("robot compensation", robot)
        if not robot.coulomb_velocity_rad_s > 0:
            raise ArmweightError("coulomb_velocity_rad_s must be > 0 (the smooth Coulomb scale)")
        if support is not None:
            _check_finite("weight model", support)
            if not support.m_eq_kg > 0 or not support.lever_m > 0:
                raise ArmweightError("the weight model needs m_eq_kg > 0 and lever_m > 0")
        if feedforward is not None:
            _check_finite("feedforward terms", feedforward)
        self.robot, self.support, self.feedforward = robot, support, feedforward
        self.alpha = float(alpha)
        if lever_m is None:
            lever_m = support.lever_m if support is not None else 0.0
        self.lever_m = float(lever_m)
        self.kp, self.ki = float(kp), float(ki)
        self.torque_limit, self.rate_limit = float(torque_limit), float(rate_limit)
        self.force_range, self.max_speed = float(force_range), float(max_speed)
        self.stuck_samples, self.hold_samples = int(stuck_samples), int(hold_samples)
        self.fallback, self.name = fallback, name
        self.reset()

    def reset(self) -> None:
        """Clear the integral, the fault state, the rate limiter and the input history."""
        self.integral = 0.0
        self.last_torque = 0.0
        self.mode = "normal"
        self.reason = ""
        self.saturated = False
        self.last_target = math.nan
        self._faulty = 0.0
        self._q_prev = math.nan
        self._F_prev = math.nan
        self._same = 0

    @property
    def mode_code(self) -> int:
        """``mode`` as 0 (normal), 1 (holding) or 2 (fallback), for logs."""
        return _MODES[self.mode]

    def target_force(self, q: float) -> float:
        """F̂(q) = α V(7) [N]; 0 in transparent mode."""
        if self.support is None:
            return 0.0
        return self.alpha * self.support.force(q)

    def _limit(self, torque: float, dt: float) -> float:
        limited = min(max(torque, -self.torque_limit), self.torque_limit)
        step = self.rate_limit * dt
        limited = min(max(limited, self.last_torque - step), self.last_torque + step)
        self.saturated = limited != torque
        self.last_torque = limited
        return limited

    def _fault(self, why: str, q: float, dq: float, dt: float) -> float:
        self._faulty += 1.0
        self.saturated = False
        if self._faulty <= self.hold_samples:
            self.mode, self.reason = "holding", why
            return self.last_torque
        self.mode, self.reason = "fallback", why
        return self._fallback_torque(q, dq, dt)

    def _fallback_torque(self, q: float, dq: float, dt: float) -> float:
        if self.fallback == "zero" or not (math.isfinite(q) and math.isfinite(dq)):
            return self._limit(0.0, dt)
        return self._limit(self.robot.torque(q, 0.0), dt)

    def step(self, q, dq, F, dt) -> float:
        """One control period: the motor torque [N·m] from the measured q [rad], q̇ [rad/s]
        and F [N], with the period dt [s]."""
        if self.mode == "fallback":
            return self._fallback_torque(q, dq, dt)
        q_ok = math.isfinite(q)
        jump = abs(q - self._q_prev) if (q_ok and self._q_prev == self._q_prev) else 0.0
        if q_ok:
            self._q_prev = q  # the reference for the next jump test, whatever else failed
        if not (q_ok and math.isfinite(dq) and math.isfinite(F)):
            return self._fault("non-finite input", q, dq, dt)
        if abs(F) >= self.force_range:  # a saturated sensor reads exactly its range
            return self._fault("force at or beyond the sensor range", q, dq, dt)
        if jump > self.max_speed * dt:
            return self._fault("angle jump beyond the joint's speed", q, dq, dt)
        self._same = self._same + 1 if self._F_prev == F else 0
        self._F_prev = F
        if self.stuck_samples and self._same >= self.stuck_samples:
            return self._fault("force reading frozen", q, dq, dt)

        F_hat = self.target_force(q)
        error = F_hat - F
        torque = self.robot.torque(q, dq) + self.kp * error
        ff = self.feedforward
        if ff is not None:
            torque += self.lever_m * (
                ff.fftf_slope * F_hat
                + ff.fftf_intercept_N
                + ff.ffcm_slope_N_rad * q
                + ff.ffcm_intercept_N
            )
        increment = error * dt
        wanted = torque + self.ki * (self.integral + increment)
        if not math.isfinite(wanted):
            return self._fault("non-finite output", q, dq, dt)
        # Faults leak away slowly: an intermittent fault (every other sample, say) still
        # accumulates towards the fallback, a rare glitch does not.
        self._faulty = max(0.0, self._faulty - _FAULT_LEAK)
        self.mode, self.reason = "normal", ""
        self.last_target = F_hat
        output = self._limit(wanted, dt)
        # Anti-windup: keep the increment only if the output could follow it, or if it pulls
        # the output back from the limit (magnitude or rate) it is pressed against.
        if output == wanted or (wanted - output) * increment < 0:
            self.integral += increment
        return output
