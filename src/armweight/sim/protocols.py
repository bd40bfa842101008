"""V's protocols on the simulated device, written as recordings in the format of docs/formats.md.

- :func:`simulate_calibration`: V section 2.1, "Identification protocol": the robot,
  position-controlled, holds 20 poses equally spread over [−85.94°, 39.53°] for 5 s each,
  moving slowly (minimum jerk, 2 s) between them, with the user relaxed.
- :func:`simulate_block`: V section 2.3.1: 30 pointing movements of 60° around the horizontal
  (15 up, 15 down) between T_bot = −30° and T_up = +30°, starting from T_mid = 0°; each LED is
  lit 1 s and the user holds about 2 s before the next; then 5 s static holds at each target.
  The law under test drives the robot; EMG is written beside the recording at 2 kHz.
- :func:`simulate_robot_excitation`: the robot alone on a multi-sine trajectory, to identify
  its own dynamics (V(14)).

Every recording's sidecar carries the ground truth under ``truth``, computed from the plant's
exact statics in closed form (:func:`ground_truth`), never by the estimators under test; no
identification reads it. Its ``mujoco_warnings`` counts MuJoCo's warnings over the run, by
``mjtWarning`` name (``{}``: none).
"""

from dataclasses import asdict, replace

import numpy as np
import pandas as pd

from armweight import _core
from armweight.errors import ArmweightError, check_seed
from armweight.io.protocol import Protocol
from armweight.io.recording import Recording, RecordingMeta, validate_recording
from armweight.models.robot import RobotCompensation
from armweight.models.sagittal import STANDARD_GRAVITY
from armweight.sim.able import AblePlant, AbleRobot
from armweight.sim.emg import synthesize_emg
from armweight.sim.human import PointingUser, RelaxedUser, sample_motor
from armweight.sim.loop import ClosedLoop
from armweight.sim.synthetic import V_CALIBRATION_RANGE_RAD, minimum_jerk

__all__ = [
    "TRIAL_S",
    "V_TARGETS_RAD",
    "PositionLaw",
    "excitation_trajectory",
    "ground_truth",
    "nominal_compensation",
    "simulate_block",
    "simulate_calibration",
    "simulate_robot_excitation",
    "v7_projection",
]

#: V section 2.3.1: the three LED targets, robot angle from the horizontal [rad].
V_TARGETS_RAD = {"T_bot": float(np.deg2rad(-30.0)), "T_mid": 0.0, "T_up": float(np.deg2rad(30.0))}

#: V section 2.3.1: the LED lit 1 s, then about 2 s of hold: one trial every 3 s.
TRIAL_S = 3.0


def nominal_compensation(robot: AbleRobot) -> RobotCompensation:
    """V(14) from the robot's nominal (design) parameters, before any identification.

    Parameters
    ----------
    robot : AbleRobot
        The device whose design values (link mass and centre of mass, inertias, friction) are
        taken as they are.

    Returns
    -------
    RobotCompensation
    """
    g = STANDARD_GRAVITY
    return RobotCompensation(
        inertia_kgm2=robot.link_inertia_kgm2 + robot.rotor_inertia_kgm2
        + robot.link_mass_kg * robot.link_com_m**2,
        gravity_cos_Nm=robot.link_mass_kg * g * robot.link_com_m,
        gravity_sin_Nm=-robot.link_mass_kg * g * robot.link_com_normal_m,
        coulomb_Nm=robot.coulomb_Nm,
        viscous_Nms_rad=robot.viscous_Nms_rad,
    )  # fmt: skip


class PositionLaw(_core.PositionLaw):
    """The device's position mode: PID on the angle over the robot-dynamics compensation.

    ``τ = τ_comp(q, q̇) + k_p (q_ref − q) + k_d (q̇_ref − q̇) + k_i ∫ (q_ref − q) dt``, V(14) for
    ``τ_comp``. :meth:`hold` sets a fixed target; :meth:`follow` a reference trajectory, one
    sample per control period, after which the last sample is held. It steps in the native
    core (``cpp/src/sim.cpp``), inside the native loop.

    Parameters
    ----------
    compensation : RobotCompensation
        V(14) of the robot, added to the PID torque.
    kp : float, optional
        Proportional gain [N·m/rad].
    kd : float, optional
        Derivative gain on the velocity error [N·m·s/rad].
    ki : float, optional
        Integral gain [N·m/(rad·s)]; the integral is clipped to ±0.05 rad·s.
    """

    def __init__(self, compensation: RobotCompensation, *, kp=300.0, kd=6.0, ki=600.0):
        try:
            super().__init__(compensation.native(), float(kp), float(kd), float(ki))
        except ValueError as error:
            raise ArmweightError(str(error)) from None
        self.compensation = compensation
        self.kp, self.kd, self.ki = kp, kd, ki

    def follow(self, q_ref, dq_ref) -> None:
        """Track ``q_ref`` [rad] and ``dq_ref`` [rad/s], one sample per period."""
        q_ref = np.ascontiguousarray(q_ref, dtype=float).reshape(-1)
        dq_ref = np.ascontiguousarray(dq_ref, dtype=float).reshape(-1)
        try:
            super().follow(q_ref, dq_ref)
        except ValueError as error:
            raise ArmweightError(str(error)) from None


def v7_projection(q, F, *, g=STANDARD_GRAVITY) -> tuple:
    """The V(7) curve closest to a force curve, in closed form.

    V(7), ``F = m_eq g cos(q + φ_h) / cos φ_h = a cos q + b sin q`` with ``a = m_eq g`` and
    ``b = −m_eq g tan φ_h``, is linear in ``(a, b)``, and ``(m_eq, φ_h) ↔ (a, b)`` is one to one
    for ``|φ_h| < π/2``: the least-squares V(7) curve is the orthogonal projection of ``F`` on
    ``cos q`` and ``sin q`` (2 × 2 normal equations), with no iterative fit.

    Parameters
    ----------
    q : array_like
        Robot angles [rad], at least two distinct ones.
    F : array_like
        Force at those angles [N].
    g : float, optional
        Gravity [m/s²].

    Returns
    -------
    tuple
        ``(m_eq_kg, phi_rad, mae_N)``: the parameters and the mean absolute deviation of the
        curve from ``F``.
    """
    q, F = np.asarray(q, dtype=float), np.asarray(F, dtype=float)
    basis = np.stack([np.cos(q), np.sin(q)], axis=1)
    (a, b) = np.linalg.solve(basis.T @ basis, basis.T @ F)
    return float(a / g), float(np.arctan2(-b, a)), float(np.mean(np.abs(basis @ (a, b) - F)))


def ground_truth(participant, robot: AbleRobot, *, q_range=V_CALIBRATION_RANGE_RAD) -> dict:
    """What identification should find, from the plant's exact statics in closed form.

    The relaxed user's static force (:meth:`~armweight.sim.participant.Participant.static_force`:
    the arm's weight, the passive elbow torque, the slider and tool) is known exactly at every
    angle; its V(7) projection (:func:`v7_projection`) over ``q_range`` is what a perfect V(10)
    fit of noise-free holds spread over that range finds. The weight alone (no passive torque,
    slider or tool) and the geometric misalignment φ_h(q) of V(4) are given beside it, so that
    what the identification absorbs besides the arm's weight is visible.

    Parameters
    ----------
    participant : Participant
        The virtual user (:func:`armweight.sim.participant.sample_participant`).
    robot : AbleRobot
        The device (rail offset, slider and tool masses).
    q_range : tuple of float, optional
        Lowest and highest robot angle of the projection [rad] (V's calibration range).

    Returns
    -------
    dict
        ``participant`` (all its attributes); ``m_eq_kg``, ``phi_rad`` and ``model_mae_N``: the
        V(7) projection of the exact relaxed force over ``q_range`` (200 angles); ``weight_only``
        (``m_eq_kg``, ``phi_rad``: the projection of the arm's gravity force alone);
        ``phi_h_range_rad`` (least and greatest geometric φ_h over ``q_range``);
        ``phi_h_poly_rad`` (quadratic least-squares polynomial of φ_h(q), low order first);
        ``force_curve`` (``q_rad``, ``F_N``: 50 points of the exact force).
    """
    q = np.linspace(*q_range, 200)
    F = participant.static_force(
        q,
        rail_offset_m=robot.rail_offset_m,
        tool_mass_kg=robot.tool_mass_kg,
        slider_mass_kg=robot.slider_mass_kg,
    )
    m_eq, phi, mae = v7_projection(q, F)
    geometry = participant.geometry(q, rail_offset_m=robot.rail_offset_m)
    # The arm's weight alone: its torque about the human elbow over the cuff's lever, V(6)-V(7).
    weight = (
        participant.mass_kg * STANDARD_GRAVITY * participant.com_m * np.cos(geometry.theta_h)
        / geometry.lever_m
    )  # fmt: skip
    m_eq_weight, phi_weight, _ = v7_projection(q, weight)
    coarse = np.linspace(*q_range, 50)
    return {
        "participant": participant.to_dict(),
        "m_eq_kg": m_eq,
        "phi_rad": phi,
        "model_mae_N": mae,
        "weight_only": {"m_eq_kg": m_eq_weight, "phi_rad": phi_weight},
        "phi_h_range_rad": [float(geometry.phi_h.min()), float(geometry.phi_h.max())],
        "phi_h_poly_rad": np.polynomial.polynomial.polyfit(q, geometry.phi_h, 2).tolist(),
        "force_curve": {
            "q_rad": coarse.tolist(),
            "F_N": np.interp(coarse, q, F).tolist(),
        },
    }


def _lever_arm(participant, robot):
    """l of V(8): robot axis to the slider at q = 0, as an experimenter would measure it."""
    return float(participant.geometry(0.0, rail_offset_m=robot.rail_offset_m).s)


def _recording(log, *, columns, meta, required=("t", "q", "F")) -> Recording:
    frame = log.to_pandas()
    data = validate_recording(
        frame[[c for c in columns if c in frame]], name="simulation", required=required
    )
    return Recording(data=data, meta=meta)


def _move(loop, law, start, end, duration, **labels):
    """Drive the position law along a minimum-jerk path from ``start`` to ``end``."""
    n = max(1, round(duration * loop.rate_hz))
    s = np.arange(1, n + 1) / n
    law.follow(
        start + (end - start) * minimum_jerk(s), (end - start) * 30 * s**2 * (1 - s) ** 2 / duration
    )
    loop.run(n / loop.rate_hz, **labels)


def simulate_calibration(
    participant,
    robot: AbleRobot | None = None,
    *,
    n_poses=20,
    q_range=V_CALIBRATION_RANGE_RAD,
    hold_s=5.0,
    move_s=2.0,
    rate_hz=1000.0,
    delay_samples=1,
    timestep=2.5e-4,
    seed=0,
) -> Recording:
    """V's identification protocol on the simulated device, with the user relaxed.

    Parameters
    ----------
    participant : Participant
    robot : AbleRobot, optional
        The device (default: :class:`AbleRobot` defaults).
    n_poses : int, optional
        Held poses, equally spread over ``q_range`` (V: 20 over [−85.94°, 39.53°]).
    q_range : tuple, optional
        Lowest and highest pose [rad].
    hold_s, move_s : float, optional
        Hold duration (V: 5 s) and minimum-jerk move duration [s].
    rate_hz : float, optional
        Control and logging rate [Hz].
    delay_samples : int, optional
        Loop delay [periods].
    timestep : float, optional
        MuJoCo's time step [s] (the control period must be a multiple of it).
    seed : int, optional
        Seed of the sensor noise.

    Returns
    -------
    Recording
        Columns ``t, q, dq, F, tau_motor, pose``; sidecar with ``l_m`` and ``truth``.
    """
    if n_poses < 4:
        raise ArmweightError("a calibration needs at least 4 poses (V: 20)")
    robot = robot or AbleRobot()
    plant = AblePlant(robot, participant, timestep=timestep)
    law = PositionLaw(nominal_compensation(robot))
    loop = ClosedLoop(plant, law, RelaxedUser(seed=seed), rate_hz=rate_hz,
                      delay_samples=delay_samples, seed=seed)  # fmt: skip
    poses = np.linspace(q_range[0], q_range[1], int(n_poses))
    law.hold(float(poses[0]))
    loop.start(float(poses[0]))
    for k, pose in enumerate(poses):
        if k:
            _move(loop, law, float(poses[k - 1]), float(pose), move_s, pose=-1)
        law.hold(float(pose))
        loop.run(hold_s, pose=k)
    meta = RecordingMeta(
        sample_rate_hz=rate_hz,
        l_m=_lever_arm(participant, robot),
        subject=f"virtual-{participant.seed}",
        device="armweight.sim ABLE-like elbow (MuJoCo)",
        notes="calibration: V section 2.1, robot position-controlled, user relaxed",
        protocol=Protocol("calibration"),
        extra={"truth": ground_truth(participant, robot), "mujoco_warnings": loop.mujoco_warnings},
    )
    return _recording(loop.result(), columns=("t", "q", "dq", "F", "tau_motor", "pose"), meta=meta)


def simulate_block(
    participant,
    law,
    robot: AbleRobot | None = None,
    *,
    law_name,
    n_movements=30,
    trial_s=TRIAL_S,
    static_hold_s=5.0,
    rate_hz=1000.0,
    delay_samples=1,
    load_belief=1.0,
    motor=None,
    timestep=2.5e-4,
    seed=0,
):
    """A block of V's pointing task under a law, then the static holds at the three targets.

    Parameters
    ----------
    participant : Participant
    law : object
        ``step(q=, dq=, F=, dt=) -> tau``, e.g. from :func:`armweight.control.make_law`. Every
        condition of a comparison, transparent included, should be built the same way (the
        same identified robot model and limits), so that only the law differs.
    robot : AbleRobot, optional
        The device (default: :class:`AbleRobot` defaults).
    law_name : str
        Written in the ``law`` column and the sidecar.
    n_movements : int, optional
        Pointing movements (V: 30, alternately up and down).
    trial_s : float, optional
        LED onset to the next LED onset [s] (V: LED 1 s, then about 2 s of hold).
    static_hold_s : float, optional
        Hold at each target at the end of the block [s] (V: 5 s).
    rate_hz, delay_samples : optional
        Control loop.
    load_belief : float, optional
        The user's initial belief of how much of their arm's weight they carry (1: they have
        just come from transparent mode or from outside the robot); ignored when ``motor`` is
        given (its ``initial_load_belief``).
    motor : MotorParameters, optional
        The user's motor behaviour; default: the participant's own,
        :func:`~armweight.sim.human.sample_motor` of its seed. A previous block's end state
        carries over with :func:`~armweight.sim.human.after_pause`.
    timestep : float, optional
        MuJoCo's time step [s] (the control period must be a multiple of it).
    seed : int, optional
        Seed of the user's variability and of the sensor noise.

    Returns
    -------
    recording : Recording
        Columns ``t, q, dq, F, F_target, tau_motor, law, target, movement, pose, law_mode,
        saturated``: ``F_target`` the law's target force F̂ [N], ``target`` the lit LED's angle
        [rad], ``movement`` the index of the movement (−1
        outside), ``pose`` the static hold's index (0: T_up, 1: T_bot, 2: T_mid; −1 outside),
        ``law_mode`` the law's mode (0 normal, 1 holding, 2 fallback) and ``saturated`` 1 where
        the torque was clipped.
    emg : Recording
        ``t`` and ``emg_brachioradialis, emg_biceps, emg_triceps_long, emg_triceps_lateral``
        [V] at 2 kHz.
    """
    if not callable(getattr(law, "step", None)):
        raise ArmweightError(
            "simulate_block needs a law with step(q=, dq=, F=, dt=): build one with "
            "armweight.control.make_law(name, params=, robot=, ...)"
        )
    robot = robot or AbleRobot()
    plant = AblePlant(robot, participant, timestep=timestep)
    rate = rate_hz
    targets = V_TARGETS_RAD

    def theta_of(q_target):
        return float(participant.geometry(q_target, rail_offset_m=robot.rail_offset_m).theta_h)

    if motor is None:
        motor = replace(sample_motor(participant.seed), initial_load_belief=float(load_belief))
    user = PointingUser(participant, theta_of(targets["T_mid"]), motor=motor, seed=seed)
    loop = ClosedLoop(plant, law, user, rate_hz=rate, delay_samples=delay_samples, seed=seed)
    loop.start(targets["T_mid"])
    loop.run(1.0, target=targets["T_mid"])
    # The first LED brings the arm from T_mid to T_bot; then 30 movements of 60°.
    sequence = [("T_bot", -1)] + [
        ("T_up" if k % 2 == 0 else "T_bot", k) for k in range(int(n_movements))
    ]
    for name, index in sequence:
        user.set_target(plant.time, theta_of(targets[name]))
        loop.run(trial_s, target=targets[name], movement=index)
    for pose, name in enumerate(("T_up", "T_bot", "T_mid")):
        user.set_target(plant.time, theta_of(targets[name]))
        loop.run(1.5, target=targets[name])
        loop.run(static_hold_s, target=targets[name], pose=pose)
    log = loop.result()
    log.labels["law"] = np.full(log.columns["t"].size, law_name)
    lever = _lever_arm(participant, robot)
    truth = ground_truth(participant, robot)
    primaries = [h for h in user.history if not h["correction"]]
    truth["load_belief_per_movement"] = [h["load"] for h in primaries]
    truth["adaptation_per_movement"] = [[h["fast"], h["slow"]] for h in primaries]
    truth["corrections"] = sum(h["correction"] for h in user.history)
    # Per primary movement (the first LED's, the block's, the static holds'): its corrections.
    per_movement = []
    for h in user.history:
        if h["correction"]:
            per_movement[-1] += 1
        else:
            per_movement.append(0)
    truth["corrections_per_movement"] = per_movement
    truth["adaptation_end"] = list(user.adaptation_state)
    # JSON has no infinity: a threshold of inf (never correct) is written as null.
    truth["motor"] = {
        k: None if isinstance(v, float) and not np.isfinite(v) else v
        for k, v in asdict(motor).items()
    }
    extra = {"truth": truth, "mujoco_warnings": loop.mujoco_warnings}
    offset = float(getattr(getattr(law, "support", None), "offset_N", 0.0) or 0.0)
    if offset:
        # The law read F − offset (an untared sensor, identify --offset): the log's F is the
        # raw reading, and readers of the log subtract this to get the user's force.
        extra["sensor_offset_N"] = offset
    meta = RecordingMeta(
        sample_rate_hz=rate,
        l_m=lever,
        subject=f"virtual-{participant.seed}",
        device="armweight.sim ABLE-like elbow (MuJoCo)",
        notes=f"block: V section 2.3.1, {n_movements} pointing movements, law {law_name}",
        protocol=Protocol("block", law=law_name),
        extra=extra,
    )
    columns = ("t", "q", "dq", "F", "F_target", "tau_motor", "law", "target", "movement",
               "pose", "law_mode", "saturated")  # fmt: skip
    recording = _recording(log, columns=columns, meta=meta)
    t_emg, channels = synthesize_emg(
        log.columns["t"], log.columns["flexor_drive"], log.columns["extensor_drive"], seed=seed
    )
    emg = Recording(
        data=validate_recording(pd.DataFrame({"t": t_emg, **channels}), required=("t",)),
        meta=RecordingMeta(sample_rate_hz=2000.0, subject=meta.subject, device=meta.device,
                           notes="surface EMG synthesised from the motor model's drives"),
    )  # fmt: skip
    return recording, emg


#: V(14)'s excitation: five sines of these periods [s] (weights ∝ 1/√(period ratio)).
EXCITATION_PERIODS_S = (10.0, 6.3, 3.1, 1.7, 1.1)


def excitation_trajectory(q_range_rad, t, *, rng, periods_s=EXCITATION_PERIODS_S,
                          margin_rad=0.1, ramp_s=2.0):  # fmt: skip
    """The robot-alone excitation of V(14): a sum of sines, centred in the range.

    Random phases (one uniform draw per sine from ``rng``); scaled so that the trajectory stays
    ``margin_rad`` inside the range; ramped in over ``ramp_s`` from rest at the centre. Used by
    :func:`simulate_robot_excitation` and by the session protocol ``v-excitation``.

    Parameters
    ----------
    q_range_rad : tuple of float
        The joint's range (lower, upper) [rad].
    t : array_like, shape (n,)
        Sample times from 0 [s].
    rng : numpy.random.Generator
    periods_s : sequence of float, optional
    margin_rad : float, optional
    ramp_s : float, optional

    Returns
    -------
    q_ref, dq_ref : numpy.ndarray, shape (n,)
        [rad], [rad/s] (the numerical derivative; zeros for a single sample).
    """
    t = np.asarray(t, dtype=float)
    lo, hi = q_range_rad
    centre, half = (lo + hi) / 2, (hi - lo) / 2 - margin_rad
    if not half > 0:
        raise ArmweightError("the excitation's margin leaves no room in the robot's range")
    periods = np.asarray(periods_s, dtype=float)
    weights = 1.0 / np.sqrt(periods[0] / periods)
    phases = rng.uniform(0, 2 * np.pi, periods.size)
    omega = 2 * np.pi / periods
    raw = (weights[:, None] * np.sin(omega[:, None] * t + phases[:, None])).sum(0)
    scale = half / np.abs(raw).max()
    ramp = np.clip(t / ramp_s, 0, 1)  # start from rest at the centre
    q_ref = centre + scale * ramp * raw
    dq_ref = np.gradient(q_ref, t) if t.size > 1 else np.zeros(t.size)
    return q_ref, dq_ref


def simulate_robot_excitation(
    robot: AbleRobot | None = None,
    *,
    duration_s=60.0,
    rate_hz=1000.0,
    delay_samples=1,
    timestep=2.5e-4,
    seed=0,
) -> Recording:
    """The robot alone on an exciting trajectory, to identify V(14).

    The trajectory is a sum of five sines (periods 10, 6.3, 3.1, 1.7 and 1.1 s) with random
    phases, centred in the range and scaled to stay 0.1 rad inside it, tracked by the position
    mode: it excites gravity (wide range), friction (many velocity reversals) and inertia.

    Parameters
    ----------
    robot : AbleRobot, optional
        The device (default: :class:`AbleRobot` defaults).
    duration_s : float, optional
        Length of the run [s], at least 10.
    rate_hz : float, optional
        Control and logging rate [Hz], at least 100.
    delay_samples : int, optional
        Loop delay [periods].
    timestep : float, optional
        MuJoCo's time step [s] (the control period must be a multiple of it).
    seed : int, optional
        Seed of the phases and of the sensor noise.

    Returns
    -------
    Recording
        Columns ``t, q, dq, tau_motor``.
    """
    robot = robot or AbleRobot()
    if not duration_s >= 10.0 or not rate_hz >= 100.0:
        raise ArmweightError("a robot excitation lasts at least 10 s at 100 Hz or more")
    check_seed(seed)
    rng = np.random.default_rng([seed, 4])
    plant = AblePlant(robot, None, timestep=timestep)
    law = PositionLaw(nominal_compensation(robot))
    loop = ClosedLoop(plant, law, RelaxedUser(sway_Nm=0.0), rate_hz=rate_hz,
                      delay_samples=delay_samples, seed=seed)  # fmt: skip
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    q_ref, dq_ref = excitation_trajectory(robot.q_range_rad, t, rng=rng)
    law.hold(float(q_ref[0]))
    loop.start(float(q_ref[0]))
    law.follow(q_ref, dq_ref)
    loop.run(duration_s)
    meta = RecordingMeta(
        sample_rate_hz=rate_hz,
        device="armweight.sim ABLE-like elbow (MuJoCo), no user",
        notes="robot excitation: multi-sine in position mode, for V(14)",
        protocol=Protocol("robot-excitation"),
        extra={"truth": {"robot": _robot_dict(robot)}, "mujoco_warnings": loop.mujoco_warnings},
    )
    return _recording(
        loop.result(),
        columns=("t", "q", "dq", "tau_motor"),
        meta=meta,
        required=("t", "q", "tau_motor"),
    )


def _robot_dict(robot: AbleRobot) -> dict:
    return asdict(robot)
