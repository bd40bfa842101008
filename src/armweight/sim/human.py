"""Human motor models of the virtual user's elbow: relaxed, posture, pointing.

Every model has ``reset()`` and ``step(t=, theta=, dtheta=, dt=) -> (torque, flexor_drive,
extensor_drive)``: the net muscle torque [N·m, flexion positive] and the neural drives of the
flexor and extensor groups in [0, 1], from which :mod:`armweight.sim.emg` synthesises EMG.
Passive elbow stiffness and damping are in the plant, not here.

:class:`RelaxedUser` produces no muscle torque (calibration). :class:`PointingUser` holds
postures and makes point-to-point movements between targets:

- **plan**: after each target change (the LED of V's protocol), a reaction time, then a
  minimum-jerk trajectory to the new target of duration ``D`` (about 0.6 s, varying from trial
  to trial);
- **feedforward** from an internal model: ``τ_ff = Î θ̈_plan + ĝ · m g x_g cos θ_plan``, where
  ``ĝ`` is the fraction of its own arm's weight the user expects to carry. It adapts after every
  movement towards what the feedback had to add during the preceding hold: in transparent mode
  it converges to 1, under full weight support to about 0. This is why weight support changes
  behaviour for physical reasons (V section 3.3): moving up needs less flexor drive once
  ``ĝ → 0``, and moving down needs extensor drive, since gravity no longer accelerates the arm;
- **feedback**, delayed by ``feedback_delay_s`` (a long-latency reflex loop), proportional,
  derivative and integral on the error to the plan, plus the muscles' intrinsic stiffness and
  damping, which act without delay;
- **muscles**: the desired torque is split into a flexor and an extensor torque, both raised
  by the same co-contraction torque (a baseline that grows with effort, so that it cancels in
  the net torque); each passes a first-order activation dynamic (``activation_s``). The drives
  are these commands over each group's maximum torque.
"""

from collections import deque
from dataclasses import dataclass

import numpy as np

from armweight.models.sagittal import STANDARD_GRAVITY

__all__ = ["MotorParameters", "PointingUser", "RelaxedUser"]


class RelaxedUser:
    """A relaxed user (the calibration's assumption, V section 2.1), who is never quite still.

    A relaxed arm still carries a little involuntary activity (postural sway, breathing,
    small corrections): modelled as a zero-mean torque, white noise through a first-order
    low-pass of ``sway_bandwidth_hz``, of standard deviation ``sway_Nm``. It averages out over
    a hold but correlates the force from sample to sample, as in real calibrations.

    Parameters
    ----------
    sway_Nm : float, optional
        Standard deviation of the involuntary torque [N·m]; 0 for a perfectly passive arm.
    sway_bandwidth_hz : float, optional
        Its bandwidth [Hz].
    seed : int, optional
        Seed of ``numpy.random.default_rng``.
    """

    def __init__(self, *, sway_Nm=0.08, sway_bandwidth_hz=1.5, seed=0):
        self.sway_Nm = float(sway_Nm)
        self.sway_bandwidth_hz = float(sway_bandwidth_hz)
        self._seed = seed
        self.reset()

    def reset(self) -> None:
        """Restart the sway process at zero."""
        self._rng = np.random.default_rng([self._seed, 5])
        self._sway = 0.0
        self._noise = np.empty(0)
        self._index = 0
        self._gain = None

    def step(self, *, t, theta, dtheta, dt):
        """The involuntary torque; no voluntary drive."""
        if self.sway_Nm == 0.0:
            return 0.0, 0.0, 0.0
        if self._gain is None:
            a = np.exp(-2.0 * np.pi * self.sway_bandwidth_hz * dt)
            self._gain = (a, self.sway_Nm * np.sqrt(1.0 - a * a))
        if self._index >= self._noise.size:
            self._noise = self._rng.standard_normal(4096)
            self._index = 0
        a, b = self._gain
        self._sway = a * self._sway + b * self._noise[self._index]
        self._index += 1
        return self._sway, 0.0, 0.0


@dataclass(frozen=True)
class MotorParameters:
    """Parameters of :class:`PointingUser` (SI units, rad).

    Defaults are plausible for a healthy adult elbow: reaction time and movement duration as
    in V's pointing task (LED 1 s, movements around 0.6 s, V Table 5), feedback gains of a
    posture-holding elbow, maximum torques of about 60 / 40 N·m (flexors / extensors).

    Attributes
    ----------
    reaction_s : tuple
        Mean and standard deviation of the reaction time from a target's LED to the start of
        the movement [s] (at least 0.08 s).
    duration_s : tuple
        Mean and standard deviation of a movement's planned duration ``D`` [s] (at least 0.3 s).
    endpoint_sd_rad : float
        Standard deviation of the aimed end point about the target [rad].
    feedback_delay_s : float
        Delay of the feedback loop (a long-latency reflex) [s].
    stiffness_Nm_rad, damping_Nms_rad : float
        Proportional [N·m/rad] and derivative [N·m·s/rad] feedback gains on the error to the
        plan.
    integral_Nm_rad_s : float
        Integral feedback gain, integrating during holds only [N·m/(rad·s)].
    intrinsic_stiffness_Nm_rad, intrinsic_damping_Nms_rad : float
        The muscles' own stiffness [N·m/rad] and damping [N·m·s/rad] about the plan, acting
        without the delay.
    adaptation_rate : float
        Fraction of the gap between the load fraction a hold showed and ``ĝ`` that ``ĝ``
        closes at the next movement, in [0, 1].
    initial_load_belief : float
        ``ĝ`` at the start: the fraction of its arm's weight the user expects to carry (1: no
        support).
    inertia_belief : float
        Scale of the internal model's arm inertia about the elbow ``Î`` (1: the true one).
    max_flexor_Nm, max_extensor_Nm : float
        Largest torques of the flexor and extensor groups [N·m], the drives' full scale.
    cocontraction : float
        Baseline co-contraction torque added to both groups, as a fraction of
        ``max_extensor_Nm``.
    cocontraction_gain : float
        Growth of the co-contraction with effort: its increase, as a fraction of
        ``max_extensor_Nm``, per unit of ``|desired torque| / max_flexor_Nm``.
    activation_s : float
        Time constant of the first-order activation dynamics [s].
    """

    reaction_s: tuple = (0.22, 0.03)
    duration_s: tuple = (0.60, 0.05)
    endpoint_sd_rad: float = 0.02
    feedback_delay_s: float = 0.03
    stiffness_Nm_rad: float = 6.0
    damping_Nms_rad: float = 0.4
    integral_Nm_rad_s: float = 8.0
    intrinsic_stiffness_Nm_rad: float = 5.0
    intrinsic_damping_Nms_rad: float = 0.5
    adaptation_rate: float = 0.35
    initial_load_belief: float = 1.0
    inertia_belief: float = 1.0
    max_flexor_Nm: float = 60.0
    max_extensor_Nm: float = 40.0
    cocontraction: float = 0.02
    cocontraction_gain: float = 0.15
    activation_s: float = 0.035


class PointingUser:
    """A user who holds postures and points at targets when told to.

    Parameters
    ----------
    participant : Participant
        Whose arm (mass, centre of mass, inertia) the internal model knows.
    theta_start : float
        Initial posture [rad].
    motor : MotorParameters, optional
    seed : int, optional
        Seed of the trial-to-trial variability.

    Notes
    -----
    The protocol moves the target with :meth:`set_target` (an LED turning on); the user starts
    moving after a reaction time. :attr:`load_belief` is ``ĝ``; :attr:`history` records one
    entry per movement (start time, target, planned duration, ``ĝ`` at its start).
    """

    def __init__(self, participant, theta_start, *, motor=MotorParameters(), seed=0):
        self.participant = participant
        self.motor = motor
        self._rng = np.random.default_rng([seed, 2])
        self._theta_start = float(theta_start)
        self._gravity = participant.mass_kg * STANDARD_GRAVITY * participant.com_m
        self._inertia = motor.inertia_belief * (
            participant.inertia_com_kgm2 + participant.mass_kg * participant.com_m**2
        )
        self.reset()

    def reset(self) -> None:
        """Back to rest at the initial posture, with the initial load belief."""
        self.load_belief = self.motor.initial_load_belief
        self._from = self._to = self._theta_start
        self._move_start = -np.inf
        self._duration = 1.0
        self._pending_target = None
        self._pending_time = np.inf
        self._integral = 0.0
        # At rest in the initial posture, holding the weight the user believes they carry.
        hold = self.load_belief * self._gravity * np.cos(self._theta_start)
        co = self.motor.cocontraction * self.motor.max_extensor_Nm
        self._flexor, self._extensor = max(hold, 0.0) + co, max(-hold, 0.0) + co
        self._activation_gain = None
        self._hold_effort = []
        self._delay = deque()
        self.history = []

    def set_target(self, t: float, target: float) -> None:
        """The LED of ``target`` [rad] turns on at time ``t``."""
        m = self.motor
        self._pending_target = float(target) + m.endpoint_sd_rad * self._rng.standard_normal()
        self._pending_time = t + max(0.08, self._rng.normal(*m.reaction_s))

    def _plan(self, t):
        if t < self._move_start:
            return self._from, 0.0, 0.0
        tau = (t - self._move_start) / self._duration
        if tau >= 1.0:
            return self._to, 0.0, 0.0
        amp, d = self._to - self._from, self._duration
        pos = self._from + amp * tau**3 * (10 - 15 * tau + 6 * tau**2)
        vel = amp / d * 30 * tau**2 * (1 - tau) ** 2
        acc = amp / d**2 * 60 * tau * (1 - 3 * tau + 2 * tau**2)
        return pos, vel, acc

    def _start_movement(self, t, theta):
        m = self.motor
        # Adapt the load belief to what the feedback added during the hold just ended.
        if self._hold_effort:
            mean_effort = float(np.mean(self._hold_effort))
            expected = self._gravity * np.cos(self._to)
            if abs(expected) > 0.2 * self._gravity:
                observed = self.load_belief + mean_effort / expected
                old = self.load_belief
                self.load_belief += m.adaptation_rate * (observed - self.load_belief)
                self.load_belief = float(np.clip(self.load_belief, -0.5, 1.5))
                # What the internal model now predicts, the integral no longer has to hold.
                self._integral -= (self.load_belief - old) * expected / m.integral_Nm_rad_s
        self._hold_effort = []
        self._from, self._to = theta, self._pending_target
        self._move_start = t
        self._duration = max(0.3, self._rng.normal(*m.duration_s))
        self.history.append(
            {"t": t, "target": self._to, "duration": self._duration, "load": self.load_belief}
        )
        self._pending_target, self._pending_time = None, np.inf

    def step(self, *, t, theta, dtheta, dt):
        """Muscle torque and neural drives for this control period."""
        m = self.motor
        if self._pending_target is not None and t >= self._pending_time:
            self._start_movement(t, theta)
        if self._activation_gain is None:
            self._activation_gain = 1.0 - np.exp(-dt / m.activation_s)
        pos, vel, acc = self._plan(t)
        self._delay.append((theta, dtheta, pos, vel))
        lag = round(m.feedback_delay_s / dt)
        if len(self._delay) > lag + 1:
            self._delay.popleft()
        seen_theta, seen_dtheta, seen_pos, seen_vel = self._delay[0]
        error = seen_pos - seen_theta
        holding = t >= self._move_start + self._duration
        if holding:
            self._integral += error * dt
        feedback = (
            m.stiffness_Nm_rad * error
            + m.damping_Nms_rad * (seen_vel - seen_dtheta)
            + m.integral_Nm_rad_s * self._integral
        )
        feedforward = self._inertia * acc + self.load_belief * self._gravity * np.cos(pos)
        if holding:
            self._hold_effort.append(feedback)
        desired = feedforward + feedback
        # Both groups add the same co-contraction torque, so it cancels in the net torque.
        co = (m.cocontraction + m.cocontraction_gain * abs(desired) / m.max_flexor_Nm) * (
            m.max_extensor_Nm
        )
        flexor_cmd = min(max(desired, 0.0) + co, m.max_flexor_Nm)
        extensor_cmd = min(max(-desired, 0.0) + co, m.max_extensor_Nm)
        gain = self._activation_gain
        self._flexor += gain * (flexor_cmd - self._flexor)
        self._extensor += gain * (extensor_cmd - self._extensor)
        # The muscles' own viscoelasticity acts without the reflex delay.
        intrinsic = m.intrinsic_stiffness_Nm_rad * (pos - theta) + m.intrinsic_damping_Nms_rad * (
            vel - dtheta
        )
        torque = self._flexor - self._extensor + intrinsic
        return torque, flexor_cmd / m.max_flexor_Nm, extensor_cmd / m.max_extensor_Nm
