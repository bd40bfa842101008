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

The models step in the native core (``armweight._core``, ``cpp/src/sim.cpp``), inside the
native closed loop of :mod:`armweight.sim.loop`; what is random (the sway, the aimed end point,
the reaction time, the movement's duration) is drawn here from the seeded generators, in the
order the loop consumes it.
"""

from dataclasses import dataclass

import numpy as np

from armweight import _core
from armweight.errors import ArmweightError
from armweight.models.sagittal import STANDARD_GRAVITY

__all__ = ["MotorParameters", "PointingUser", "RelaxedUser"]


class RelaxedUser(_core.RelaxedUser):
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
        try:
            super().__init__(float(sway_Nm), float(sway_bandwidth_hz))
        except ValueError as error:
            raise ArmweightError(str(error)) from None
        self.sway_Nm = float(sway_Nm)
        self.sway_bandwidth_hz = float(sway_bandwidth_hz)
        self._seed = seed
        self._rng = np.random.default_rng([seed, 5])

    def reset(self) -> None:
        """Restart the sway process at zero, with its seeded noise."""
        super().reset()
        self._rng = np.random.default_rng([self._seed, 5])

    def draws(self, n: int):
        """The standard normal draws of the next ``n`` periods (None when there is no sway)."""
        return self._rng.standard_normal(n) if self.sway_Nm != 0.0 else None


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


def _native_motor(motor) -> "_core.MotorParameters":
    native = _core.MotorParameters()
    for name in ("feedback_delay_s", "stiffness_Nm_rad", "damping_Nms_rad", "integral_Nm_rad_s",
                 "intrinsic_stiffness_Nm_rad", "intrinsic_damping_Nms_rad", "adaptation_rate",
                 "initial_load_belief", "max_flexor_Nm", "max_extensor_Nm", "cocontraction",
                 "cocontraction_gain", "activation_s"):  # fmt: skip
        setattr(native, name, float(getattr(motor, name)))
    return native


class PointingUser(_core.PointingUser):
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
        gravity = participant.mass_kg * STANDARD_GRAVITY * participant.com_m
        inertia = motor.inertia_belief * (
            participant.inertia_com_kgm2 + participant.mass_kg * participant.com_m**2
        )
        try:
            super().__init__(_native_motor(motor), gravity, inertia, float(theta_start))
        except ValueError as error:
            raise ArmweightError(str(error)) from None
        self.participant = participant
        self.motor = motor
        self._rng = np.random.default_rng([seed, 2])

    def set_target(self, t: float, target: float) -> None:
        """The LED of ``target`` [rad] turns on at time ``t`` [s].

        Draws the aimed end point, the reaction time and the movement's planned duration (in
        this order, from the user's seeded generator).
        """
        m = self.motor
        aimed = float(target) + m.endpoint_sd_rad * self._rng.standard_normal()
        start = t + max(0.08, self._rng.normal(*m.reaction_s))
        duration = max(0.3, self._rng.normal(*m.duration_s))
        try:
            super().set_target(aimed, float(start), float(duration))
        except ValueError as error:
            raise ArmweightError(str(error)) from None

    @property
    def history(self) -> list:
        """One dict per movement started: ``t`` [s], ``target`` [rad], ``duration`` [s] and
        ``load`` (``ĝ`` at its start)."""
        return [{"t": t, "target": target, "duration": duration, "load": load}
                for t, target, duration, load in self.movements]  # fmt: skip

    def draws(self, n: int):
        """None: the user draws nothing per period (its draws are made at each target)."""
        return None
