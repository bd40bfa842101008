"""J's protocols on the multi-DoF plant: the 27-pose calibration and the 5-pose efficacy study.

**Poses.** J gives its five efficacy poses in anatomical axis angles (degrees):
axis 1 horizontal shoulder abduction/adduction, axis 2 shoulder elevation, axis 3 internal/
external rotation, axis 4 elbow flexion, axis 5 pronation/supination (J Fig. 2). They are
mapped to the shipped robot's joints by :func:`anatomical_to_joints`:
elevation 90° is the horizontal arm (the robot's zero). J's Additional file 2 with the exact
convention and the 27 sensitivity poses is not available to us, and axis 3 (rotation) admits
two readings (:data:`POSE_READINGS`), which the study runs side by side:

- ``"vertical-90"``, ``q = (a1, a2 − 90°, a3 − 90°, a4, a5)``: rotation 90° holds the flexed
  forearm vertical when the upper arm is horizontal; smaller angles turn it towards the
  midline. P1's hand is raised to the head, as J's "mouth and head reaching", but P2's and
  P4's hands are 13–16 cm below the shoulder although J puts both "at shoulder level";
- ``"neutral-0"``, ``q = (a1, a2 − 90°, −a3, a4, a5)``: rotation 0 is the anatomical neutral,
  internal rotation positive. P2's and P4's hands are within 10 cm of shoulder height (P4's
  on the lateral side, although J calls it medial), but P1's hand is at shoulder height in
  front of the shoulder, not at the head.

:func:`pose_reading_table` measures each efficacy pose under each reading against J's words.

The 27 poses (:data:`J_SENSITIVITY_POSES_DEG`) are a 3 × 3 × 3 grid over the functional range
with J's P1 and P2 placed at J's indices 14 and 20: 27 distinct poses, but 10 distinct gravity
loadings, since axis 1 is a rotation about the vertical.

**Conditions.** The robot is position-controlled (the *passive* condition and calibrations,
user relaxed), transparent (*active*: it carries only itself), or adds a weight-support
torque τ_comp(q) (a method's :meth:`armweight.arm.ArmWeightModel.torque`). Its own gravity is
compensated from the URDF (the controller's model). In the active and support conditions the
user holds the pose with a PI posture controller on its own joints; the residual human
holding torque is the mean of its output once settled.
"""

from pathlib import Path

import numpy as np
import pandas as pd

from armweight import _core
from armweight.arm.robot import SEGMENTS, ArmRobot
from armweight.errors import ArmweightError
from armweight.executor import report_progress
from armweight.io.protocol import HUMAN_TORQUE_COLUMNS, SHOULDER_TORQUE_COLUMNS, Protocol
from armweight.io.recording import Recording, RecordingMeta, validate_recording
from armweight.sim.armin import ArmPlant, WrenchSensor
from armweight.sim.loop import mujoco_warnings, run_native
from armweight.sim.synthetic import minimum_jerk

__all__ = [
    "DEFAULT_POSE_READING",
    "HUMAN_TORQUE_COLUMNS",
    "J_EFFICACY_POSES_DEG",
    "J_P1_SENSITIVITY_POSE",
    "J_P2_SENSITIVITY_POSE",
    "J_SENSITIVITY_POSES_DEG",
    "POSE_READINGS",
    "anatomical_to_joints",
    "anatomical_torques",
    "check_pose_reading",
    "efficacy_emg",
    "has_anatomical_joints",
    "pose_reading_table",
    "simulate_arm_calibration",
    "simulate_efficacy",
]

# J Fig. 2: P1 mouth and head reaching, P2 ipsilateral reaching at shoulder level, P3
# contralateral reaching, P4 medial reaching at shoulder level, P5 ipsilateral reaching at
# abdomen level; axes (1, 2, 3, 4, 5) in degrees.
J_EFFICACY_POSES_DEG = {
    "P1": (-45.0, 90.0, 90.0, 100.0, 0.0),
    "P2": (-45.0, 70.0, 5.0, 60.0, 0.0),
    "P3": (10.0, 70.0, 30.0, 40.0, 60.0),
    "P4": (-15.0, 65.0, 15.0, 50.0, 0.0),
    "P5": (-50.0, 55.0, 30.0, 40.0, 0.0),
}


def _sensitivity_poses():
    grid = [
        (a1, a2, a3, a4, 0.0)
        for a1 in (-45.0, -15.0, 15.0)
        for a2 in (50.0, 70.0, 90.0)
        for a3, a4 in ((30.0, 40.0), (60.0, 70.0), (90.0, 100.0))
    ]
    # J: "P1 and P2 are the chosen estimation poses (14, 20) of the sensitivity analysis". P1
    # is in the grid already (its 9th pose): it trades places with the 14th, so that the 27
    # poses stay distinct; P2 is not, and takes the 20th's place.
    p1 = grid.index(J_EFFICACY_POSES_DEG["P1"])
    grid[p1], grid[J_P1_SENSITIVITY_POSE - 1] = grid[J_P1_SENSITIVITY_POSE - 1], grid[p1]
    grid[J_P2_SENSITIVITY_POSE - 1] = J_EFFICACY_POSES_DEG["P2"]
    return tuple(grid)


#: J's numbers (from 1) of its estimation poses P1 and P2 among the 27 sensitivity poses.
J_P1_SENSITIVITY_POSE, J_P2_SENSITIVITY_POSE = 14, 20

#: The 27 calibration poses (anatomical degrees), in J's order: J numbers them from 1, so pose
#: ``k`` is ``J_SENSITIVITY_POSES_DEG[k - 1]``; poses 14 and 20 are J's P1 and P2. All 27 are
#: distinct, but axis 1 (horizontal abduction) turns the arm about the vertical: poses that
#: differ only there load the cuffs alike, and the 27 give 10 distinct gravity loadings
#: (:func:`armweight.arm.gravity_loadings`).
J_SENSITIVITY_POSES_DEG = _sensitivity_poses()


#: The two readings of J's axis 3 (internal/external rotation) on the shipped robot: per
#: reading, its rule in words and ``(offset, sign)`` with ``q3 = sign · (a3 − offset)`` [deg].
POSE_READINGS = {
    "vertical-90": ("q3 = a3 − 90°: rotation 90° holds the flexed forearm vertical", (90.0, 1.0)),
    "neutral-0": ("q3 = −a3: rotation 0 is the anatomical neutral, internal positive", (0.0, -1.0)),
}

#: The reading a study, a simulation and the CLI use unless told otherwise.
DEFAULT_POSE_READING = "vertical-90"


def check_pose_reading(reading) -> str:
    """``reading`` if it is one of :data:`POSE_READINGS`, else a one-line error naming them.

    Parameters
    ----------
    reading : str
        A reading of J's axis 3 (``"vertical-90"`` or ``"neutral-0"``).

    Returns
    -------
    str

    Raises
    ------
    ArmweightError
        Not a known reading.
    """
    if reading not in POSE_READINGS:
        raise ArmweightError(
            f"pose reading must be one of {sorted(POSE_READINGS)} (axis 3 of J's poses), got "
            f"{reading!r}"
        )
    return reading


def anatomical_to_joints(angles_deg, *, reading=DEFAULT_POSE_READING) -> np.ndarray:
    """J's anatomical axis angles [deg] → the shipped robot's joint angles [rad].

    Parameters
    ----------
    angles_deg : array_like, shape (5,)
        J's axes 1–5 [deg]: horizontal shoulder abduction/adduction, shoulder elevation,
        internal/external rotation, elbow flexion, pronation/supination (J Fig. 2).
    reading : {"vertical-90", "neutral-0"}, optional
        How axis 3 maps to the robot's rotation joint (:data:`POSE_READINGS`).

    Returns
    -------
    numpy.ndarray, shape (5,)
        ``q = (a1, a2 − 90°, q3, a4, a5)`` in radians, in the URDF's joint order, with ``q3 =
        a3 − 90°`` (``vertical-90``) or ``−a3`` (``neutral-0``).

    Examples
    --------
    >>> np.rad2deg(anatomical_to_joints(J_EFFICACY_POSES_DEG["P1"])).round(1).tolist()
    [-45.0, 0.0, 0.0, 100.0, 0.0]
    >>> q = anatomical_to_joints(J_EFFICACY_POSES_DEG["P1"], reading="neutral-0")
    >>> np.rad2deg(q).round(1).tolist()
    [-45.0, 0.0, -90.0, 100.0, 0.0]
    """
    a = np.asarray(angles_deg, dtype=float)
    if a.shape != (5,):
        raise ArmweightError("a J pose has five axis angles (degrees)")
    offset, sign = POSE_READINGS[check_pose_reading(reading)][1]
    return np.deg2rad([a[0], a[1] - 90.0, sign * (a[2] - offset), a[3], a[4]])


# J Fig. 2's words for each efficacy pose, as the hand's place relative to the shoulder: the
# height band [m] (None: no height named) and the side ("lateral": the arm's own side,
# "medial": towards or across the body's midline). The bands are our reading of the words:
# "shoulder level" within 0.10 m of the shoulder's height; "mouth and head" at least 0.15 m
# above it (the mouth of an adult sits about 0.2 m above the acromion); "abdomen level" at
# least 0.15 m below it.
_J_POSE_WORDS = {
    "P1": ("mouth and head reaching", (0.15, None), None),
    "P2": ("ipsilateral reaching at shoulder level", (-0.10, 0.10), "lateral"),
    "P3": ("contralateral reaching", (None, None), "medial"),
    "P4": ("medial reaching at shoulder level", (-0.10, 0.10), "medial"),
    "P5": ("ipsilateral reaching at abdomen level", (None, -0.15), "lateral"),
}


def pose_reading_table(robot=None, *, forearm_m=None) -> pd.DataFrame:
    """Where each of J's efficacy poses puts the hand under each pose reading, against J's words.

    Parameters
    ----------
    robot : ArmRobot, optional
        Default the shipped ARMin-like robot (the readings are defined for it).
    forearm_m : float, optional
        Elbow to hand centre along the forearm [m]; default de Leva's (1996) male forearm plus
        half the hand, scaled to the mean stature of J's efficacy sample (about 0.33 m).

    Returns
    -------
    pandas.DataFrame
        One row per reading and pose: ``reading``, ``pose``, ``j_words`` (J Fig. 2),
        ``hand_forward_m``, ``hand_medial_m``, ``hand_up_m`` (the hand relative to the shoulder
        centre: forward, towards the midline of a right arm, up), ``miss_m`` (how far the hand
        is outside the height band the words name, or on the wrong side; 0 inside) and
        ``matches`` (``miss_m == 0``). The bands are stated in the module.
    """
    from armweight.models.anthropometry import DE_LEVA_STATURE_M, segment_table
    from armweight.sim.arm_participant import J_EFFICACY

    robot = _robot(robot)
    if forearm_m is None:
        scale = J_EFFICACY.height_m[0] / DE_LEVA_STATURE_M["male"]
        forearm = segment_table("forearm", "male").mean_length_m
        hand = segment_table("hand", "male").mean_length_m
        forearm_m = (forearm + hand / 2) * scale
    shoulder = robot.placement(np.zeros(robot.nq), "ua_segment")[1]
    rows = []
    for reading in POSE_READINGS:
        for pose, angles in J_EFFICACY_POSES_DEG.items():
            R, elbow = robot.placement(anatomical_to_joints(angles, reading=reading), "fa_segment")
            forward, medial, up = elbow + R[:, 0] * forearm_m - shoulder
            words, (low, high), side = _J_POSE_WORDS[pose]
            miss = max(0.0 if low is None else low - up, 0.0 if high is None else up - high, 0.0)
            if side is not None and (medial > 0) != (side == "medial"):
                miss = max(miss, abs(medial))
            rows.append({"reading": reading, "pose": pose, "j_words": words,
                         "hand_forward_m": forward, "hand_medial_m": medial, "hand_up_m": up,
                         "miss_m": miss, "matches": bool(miss == 0.0)})  # fmt: skip
    table = pd.DataFrame(rows)
    # To the millimetre: the hand's size, and the words' bands, are far coarser.
    metres = ["hand_forward_m", "hand_medial_m", "hand_up_m", "miss_m"]
    table[metres] = table[metres].astype(float).round(3) + 0.0  # + 0.0: no "-0.0"
    return table


def anatomical_torques(R_upper_arm, shoulder_local, elbow, pronation) -> np.ndarray:
    """Human joint torques in anatomical components (:data:`HUMAN_TORQUE_COLUMNS`) [N·m].

    The shoulder is treated as the serial chain of the anatomical axes at the current pose —
    the vertical (horizontal adduction, positive towards the body's midline for a right arm),
    the elevation axis ``a × z`` (positive lifts the arm) and the arm's long axis ``a``
    (internal rotation positive) — so each component is the projection of the shoulder torque
    on its axis (``Jᵀ τ``, as a robot's joint torques are). The components are not orthogonal
    when the arm is not horizontal: use the shoulder torque's magnitude, not the norm of its
    components, for a size.

    Parameters
    ----------
    R_upper_arm : array_like, shape (3, 3) or (n, 3, 3)
        Upper-arm orientation(s) in the base frame.
    shoulder_local : array_like, shape (3,) or (n, 3)
        Shoulder torque in the upper-arm frame [N·m].
    elbow, pronation : float or array_like, shape (n,)
        Elbow flexion and pronation torques [N·m].

    Returns
    -------
    numpy.ndarray, shape (5,) or (n, 5)
    """
    R = np.asarray(R_upper_arm, dtype=float)
    single = R.ndim == 2
    R = R.reshape(-1, 3, 3)
    a = R[:, :, 0]
    z = np.broadcast_to([0.0, 0.0, 1.0], a.shape)
    elevation = np.cross(a, z)
    norm = np.linalg.norm(elevation, axis=1)
    # Near the vertical the elevation axis is undefined: the arm's own y axis stands in.
    vertical = norm < 1e-6
    safe = np.where(vertical, 1.0, norm)[:, None]
    elevation = np.where(vertical[:, None], R[:, :, 1], elevation / safe)
    world = np.einsum("nij,nj->ni", R, np.asarray(shoulder_local, dtype=float).reshape(-1, 3))
    components = np.column_stack(
        [world[:, 2], np.einsum("ni,ni->n", world, elevation), -np.einsum("ni,ni->n", world, a)]
    )
    out = np.column_stack([components, np.ravel(elbow), np.ravel(pronation)])
    return out[0] if single else out


#: The user's posture control per human joint (shoulder x, y, z, elbow, pronation): PID gains.
_HUMAN_KP = (40.0, 40.0, 40.0, 20.0, 4.0)
_HUMAN_KD = (2.0, 2.0, 2.0, 0.8, 0.15)
_HUMAN_KI = (120.0, 120.0, 120.0, 60.0, 10.0)
#: The relaxed arm's involuntary tone per human joint, relative to the participant's tone_Nm.
_TONE_SHARE = (1.0, 1.0, 1.0, 0.5, 0.2)


class _Human:
    """The user's posture control: relaxed (tone only) or holding a target posture.

    The model steps in the native loop (``cpp/src/sim.cpp``, ``PostureUser``): an
    Ornstein–Uhlenbeck tone (0.5 s time constant) and, when holding, a PID on the posture. This
    is its face: the tone's draws come from ``rng``, five per period.
    """

    def __init__(self, tone_scale, rng):
        gains = (np.array(_HUMAN_KP), np.array(_HUMAN_KD), np.array(_HUMAN_KI))
        self.native = _core.PostureUser(*gains, np.asarray(tone_scale, dtype=float))
        self.rng = rng

    @property
    def holding(self) -> bool:
        return self.native.holding

    def relax(self):
        self.native.relax()

    def hold(self, quat, hinges):
        self.native.hold(np.ascontiguousarray(quat, dtype=float),
                         np.ascontiguousarray(hinges, dtype=float))  # fmt: skip


class _Session:
    """Robot controller, user and logging around one :class:`ArmPlant`, in the native loop."""

    def __init__(self, robot, participant, *, strap_pose, rate_hz, seed, sensor=None, kp=None,
                 cuff=None, drive=None):  # fmt: skip
        self.robot = robot
        self.plant = ArmPlant(robot, participant, strap_pose=strap_pose, cuff=cuff, drive=drive)
        steps = round(1.0 / (rate_hz * self.plant.timestep))
        if steps < 1 or abs(steps * self.plant.timestep * rate_hz - 1) > 1e-9:
            raise ArmweightError(f"rate {rate_hz} Hz is not a divisor of the simulation rate")
        self.steps, self.dt = steps, 1.0 / rate_hz
        limits = np.asarray(robot.model.effortLimit, dtype=float)
        self.kp = np.asarray(kp, dtype=float) if kp is not None else 10.0 * limits
        self.kd, self.ki = 0.05 * self.kp, 4.0 * self.kp
        self.limits = limits
        plant = self.plant
        qpos, dof, actuators, ball, human_dof, hinges, sensors, upper_arm = plant.native_addresses()
        ints = [np.asarray(a, dtype=np.int64) for a in (qpos, dof, actuators)]
        try:
            self._plant = _core.ArmPlant(
                plant.model, plant.data, *ints, limits, ball,
                np.asarray(human_dof, dtype=np.int64), np.asarray(hinges, dtype=np.int64),
                np.asarray(sensors, dtype=np.int64), upper_arm,
            )  # fmt: skip
            self._controller = _core.ArmController(
                str(robot.urdf), tuple(float(g) for g in robot.gravity), self.kp, self.kd, self.ki
            )
            # Each cuff's F/T sensor: six channels of the loop's sensor chain, in SEGMENTS order.
            channels = (sensor or WrenchSensor()).channels() * len(SEGMENTS)
            self._loop = _core.Loop(self._plant, self.dt, steps, 0, 0.0, 0.0, channels)
        except ValueError as error:
            raise ArmweightError(str(error)) from None
        self.human = _Human(participant.tone_Nm * np.array(_TONE_SHARE),
                            np.random.default_rng([seed, 77]))  # fmt: skip
        # The sensors' tare residuals, then per stretch their noise (drift, noise per channel).
        self._sensor_rng = np.random.default_rng([seed, 5])
        tare = self._sensor_rng.standard_normal(self._plant.forces)
        self._loop.start(self._controller, self.human.native, tare)
        self._layout = self._loop.layout
        self.target = np.asarray(strap_pose, dtype=float)
        self._support = None
        self.chunks = []  # (log array, labels) per logged stretch

    @property
    def target(self) -> np.ndarray:
        """The position mode's target [rad] (a copy)."""
        return np.array(self._controller.target)

    @target.setter
    def target(self, q) -> None:
        self._controller.target = np.ascontiguousarray(q, dtype=float)

    @property
    def support(self):
        """None (position mode) or the condition's torque: a native arm model's ``torque``
        (run in the native loop), ``"zero"`` (transparent) or any callable ``q -> τ``."""
        return self._support

    @support.setter
    def support(self, support) -> None:
        self._support = support
        self._controller.set_support(_native_support(support))

    @property
    def blend(self) -> float:
        """How far the hand-over from position control to the support has gone, in [0, 1]."""
        return self._controller.blend

    @blend.setter
    def blend(self, value) -> None:
        self._controller.blend = float(value)

    def clear_integral(self) -> None:
        """Reset the position mode's integral."""
        self._controller.clear_integral()

    def run(self, duration, *, path=None, blend_s=0.0, log=True, labels=()):
        n = max(1, round(duration / self.dt))
        if path is not None:  # every period's target at once: path maps s (n,) to (n, nq)
            s = np.minimum(1.0, np.arange(1, n + 1) / n)
            self._controller.follow(np.ascontiguousarray(path(s), dtype=float))
        self._controller.hand_over(float(blend_s))
        draws = self.human.rng.standard_normal((n, 5))
        sensor_draws = self._sensor_rng.standard_normal((n, 2 * self._plant.forces))
        table = np.empty((n, self._loop.columns)) if log else None
        run_native(self._loop, self._controller, self.human.native, n, sensor_draws, draws,
                   None, table)  # fmt: skip
        if log:
            self.chunks.append((table, tuple(labels)))
        # The study's progress bar counts simulated seconds (a no-op outside an executor).
        report_progress(n * self.dt)

    @property
    def mujoco_warnings(self) -> dict:
        """MuJoCo's warnings so far: mjtWarning name → count (non-zero only)."""
        return mujoco_warnings(self._loop)

    def rows(self) -> int:
        """Rows logged so far."""
        return sum(len(table) for table, _ in self.chunks)

    def move(self, start, end, duration, **kwargs):
        start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
        self.support = None
        self.run(duration, path=lambda s: start + (end - start) * minimum_jerk(s)[:, None],
                 **kwargs)  # fmt: skip

    def frame(self, label_names) -> pd.DataFrame:
        robot = self.robot
        table = np.concatenate([table for table, _ in self.chunks])
        layout = self._layout

        def section(name):
            offset, size = layout[name]
            return table[:, offset : offset + size]

        # A row: what the controller measured at a period's start, what it and the user applied
        # over the period; t from the first logged period.
        t = section("t")[:, 0]
        columns = {"t": t - t[0]}
        q, tau, wrenches = section("q"), section("tau_motor"), section("force")
        rotations = section("record").reshape(-1, 3, 3)
        human = section("human_torque")
        for j, name in enumerate(robot.joint_names):
            columns[f"q_{name}"] = q[:, j]
        for j, name in enumerate(robot.joint_names):
            columns[f"tau_motor_{name}"] = tau[:, j]
        for index, segment in enumerate(SEGMENTS):
            measured = wrenches[:, 6 * index : 6 * index + 6]
            frame = robot.cuffs[segment]
            for axis, values in zip(("fx", "fy", "fz", "tx", "ty", "tz"), measured.T,
                                    strict=True):  # fmt: skip
                columns[f"{frame}_{axis}"] = values
        anatomical = anatomical_torques(rotations, human[:, :3], human[:, 3], human[:, 4])
        for j, name in enumerate(HUMAN_TORQUE_COLUMNS):
            columns[name] = anatomical[:, j]
        shoulder = np.einsum("nij,nj->ni", rotations, human[:, :3])
        for j, name in enumerate(SHOULDER_TORQUE_COLUMNS):
            columns[name] = shoulder[:, j]
        for j, name in enumerate(label_names):
            columns[name] = np.concatenate(
                [_label(labels[j], len(chunk)) for chunk, labels in self.chunks]
            ).tolist()
        return pd.DataFrame(columns)


def _label(value, n):
    """A stretch's label as ``n`` values: a constant, or one value per row already."""
    if np.ndim(value) == 1:
        return np.asarray(value, dtype=object)
    return np.full(n, value, dtype=object)


def _native_support(support):
    """What the native loop runs for a support: its native arm model when it has one."""
    if support is None or isinstance(support, str):
        return support
    owner = getattr(support, "__self__", None)
    native = getattr(owner, "native", None)
    if isinstance(native, _core.ArmModel):
        return native
    return support


def _robot(robot):
    return robot if isinstance(robot, ArmRobot) else ArmRobot()


def _truth(participant) -> dict:
    return {"participant": participant.to_dict()}


def simulate_arm_calibration(participant, robot=None, *, poses=J_SENSITIVITY_POSES_DEG,
                             hold_s=6.0, move_s=4.0, settle_s=1.0, rate_hz=1000.0,
                             sensor=None, cuff=None, drive=None, labels=None,
                             reading=DEFAULT_POSE_READING, seed=0) -> Recording:  # fmt: skip
    """J's calibration on the plant: the relaxed arm held by the position-controlled robot.

    Parameters
    ----------
    participant : ArmParticipant
    robot : ArmRobot, optional
        Default the shipped ARMin-like robot.
    poses : sequence, optional
        Anatomical axis angles per pose [deg] (default J's 27 sensitivity poses) on a robot with
        the shipped one's joints (:func:`has_anatomical_joints`: its cuffs may differ), else
        an array of robot joint angles [rad] with shape (n, nq).
    hold_s : float, optional
        Recorded hold per pose (J: 6 s).
    move_s, settle_s : float, optional
        Minimum-jerk move between poses (J: 10 s) and the unlabelled rest before each hold [s].
    rate_hz : float, optional
        Control and sampling rate [Hz] (J's real-time system: 1800 Hz).
    sensor : WrenchSensor, optional
    cuff, drive : optional
        :class:`~armweight.sim.armin.CuffCompliance` and
        :class:`~armweight.sim.armin.ExoskeletonDrive` of the plant.
    labels : sequence of int, optional
        The ``pose`` label of each hold, distinct and ≥ 0: default 1, 2, … n, J's numbers when
        ``poses`` are J's 27 (pass J's numbers when simulating some of them).
    reading : {"vertical-90", "neutral-0"}, optional
        How J's axis 3 maps to the shipped robot (:data:`POSE_READINGS`); the sidecar keeps
        it as ``pose_reading``.
    seed : int, optional
        Seed of the user's tone and the sensor noise.

    Returns
    -------
    Recording
        ``t``, ``q_<joint>``, ``<cuff>_fx..tz`` (by the user on the robot, cuff frame),
        ``tau_motor_<joint>``, the human torques, and ``pose`` (the hold's label, −1 between
        holds).
    """
    robot = _robot(robot)
    targets = _pose_array(poses, robot, reading)
    labels = _hold_labels(labels, len(targets))
    session = _Session(robot, participant, strap_pose=targets[0], rate_hz=rate_hz, seed=seed,
                       sensor=sensor, cuff=cuff, drive=drive)  # fmt: skip
    session.human.relax()
    session.run(settle_s, log=False)
    for k, target in enumerate(targets):
        if k:
            session.move(targets[k - 1], target, move_s, labels=(-1,))
        session.target = target
        session.run(settle_s, labels=(-1,))
        session.run(hold_s, labels=(labels[k],))
    frame = session.frame(("pose",))
    meta = RecordingMeta(
        sample_rate_hz=rate_hz,
        subject=f"virtual-{participant.seed}",
        device=f"armweight.sim {robot.model.name} with a human arm (MuJoCo)",
        notes="J calibration: robot position-controlled, user relaxed",
        protocol=Protocol("arm-calibration"),
        extra={
            "truth": _truth(participant),
            "poses_rad": targets.tolist(),
            "pose_reading": reading,
            "mujoco_warnings": session.mujoco_warnings,
        },
    )
    data = validate_recording(frame, name="simulation", required=("t",))
    return Recording(data=data, meta=meta)


def _hold_labels(labels, n) -> list:
    """The holds' ``pose`` labels: 1 to n (J numbers poses from 1) unless given."""
    if labels is None:
        return list(range(1, n + 1))
    labels = [int(k) for k in labels]
    if len(labels) != n or len(set(labels)) != n or min(labels) < 0:
        raise ArmweightError(f"labels must be {n} distinct integers ≥ 0, one per pose")
    return labels


def has_anatomical_joints(robot) -> bool:
    """Whether J's anatomical pose angles apply to ``robot``: the shipped ARMin-like robot's
    joints (names, types, placements), whatever its cuffs and inertias.

    Parameters
    ----------
    robot : ArmRobot

    Returns
    -------
    bool
    """
    from armweight.arm.robot import default_device

    if Path(robot.urdf).resolve() == default_device()[0].resolve():
        return True
    shipped = ArmRobot()
    if robot.joint_names != shipped.joint_names:
        return False
    a, b = robot.model, shipped.model
    return all(
        a.joints[i].shortname() == b.joints[i].shortname()
        and np.allclose(a.jointPlacements[i].homogeneous, b.jointPlacements[i].homogeneous)
        for i in range(1, a.njoints)
    )


def _pose_array(poses, robot, reading):
    """Poses as robot joint angles: J's anatomical degrees on the shipped robot's joints, else
    radians."""
    check_pose_reading(reading)
    poses = np.asarray(poses, dtype=float)
    if poses.ndim != 2 or poses.shape[1] != robot.nq or poses.shape[0] < 1:
        raise ArmweightError(f"poses must have shape (n, {robot.nq})")
    if has_anatomical_joints(robot):
        return np.array([anatomical_to_joints(p, reading=reading) for p in poses])
    return poses


def simulate_efficacy(participant, methods, robot=None, *, poses=None, hold_s=15.0, move_s=4.0,
                      rest_s=2.0, blend_s=1.0, rate_hz=1000.0, sensor=None, cuff=None,
                      drive=None, reading=DEFAULT_POSE_READING, seed=0):  # fmt: skip
    """J's efficacy protocol: per pose, passive, active and each method, the user holding.

    Per pose (in random order, seeded), the robot brings the relaxed arm to the pose and rests
    ``rest_s``; then the *passive* condition (robot holds, user relaxed), the *active* one
    (robot transparent, user holds) and each method in random order (robot adds the method's
    torque, user holds). Each condition lasts ``hold_s`` (J: about 15 s); the robot hands over
    from position control to the condition's law over ``blend_s``.

    Parameters
    ----------
    participant : ArmParticipant
    methods : dict
        Method name → callable ``q -> τ_comp`` [N·m] (e.g. ``ArmWeightModel.torque``).
    robot : ArmRobot, optional
    poses : dict, optional
        Name → anatomical angles [deg]; default J's five (:data:`J_EFFICACY_POSES_DEG`).
    hold_s, move_s, rest_s, blend_s : float, optional
        Durations [s].
    rate_hz : float, optional
        Control and sampling rate [Hz].
    sensor : WrenchSensor, optional
    cuff, drive : optional
        Of the plant, as in :func:`simulate_arm_calibration`.
    reading : {"vertical-90", "neutral-0"}, optional
        How J's axis 3 maps to the shipped robot (:data:`POSE_READINGS`).
    seed : int, optional
        Seed of the orders, the tone and the sensor noise.

    Returns
    -------
    Recording
        As :func:`simulate_arm_calibration` plus ``pose`` (index into ``poses``), ``condition``
        (0 passive, 1 active, 2.. the methods in the order given; −1 in between) and
        ``t_condition`` [s]; the sidecar maps codes to names.
    """
    robot = _robot(robot)
    poses = dict(poses or J_EFFICACY_POSES_DEG)
    names = list(poses)
    targets = _pose_array([poses[n] for n in names], robot, reading)
    rng = np.random.default_rng([seed, 11])
    conditions = ["passive", "active", *methods]
    session = _Session(robot, participant, strap_pose=targets[0], rate_hz=rate_hz, seed=seed,
                       sensor=sensor, cuff=cuff, drive=drive)  # fmt: skip
    session.human.relax()
    session.run(rest_s, log=False)
    order = rng.permutation(len(names))
    previous = session.target.copy()  # the strap pose, where the plant starts
    for index in order:
        target = targets[index]
        method_order = [2 + int(k) for k in rng.permutation(len(methods))]
        for code in (0, 1, *method_order):
            session.human.relax()
            if not np.allclose(previous, target):
                session.move(previous, target, move_s, labels=(-1, -1, 0.0))
            previous = target
            session.support = None
            session.run(rest_s, labels=(-1, -1, 0.0))
            quat, hinges, _ = session.plant.human_state()
            if code == 0:
                session.human.relax()
                session.support = None
            else:
                session.human.hold(quat, hinges)
                law = methods[conditions[code]] if code >= 2 else None
                session.support = law or "zero"  # active: the robot transparent
                session.blend = 0.0
            session.run(hold_s, blend_s=blend_s, labels=(int(index), code, 0.0))
            table, _ = session.chunks[-1]  # t_condition counts from the condition's start
            t_condition = np.arange(len(table)) * session.dt
            session.chunks[-1] = (table, (int(index), code, t_condition))
            session.support = None
            session.clear_integral()
    frame = session.frame(("pose", "condition", "t_condition"))
    meta = RecordingMeta(
        sample_rate_hz=rate_hz,
        subject=f"virtual-{participant.seed}",
        device=f"armweight.sim {robot.model.name} with a human arm (MuJoCo)",
        notes="J efficacy comparison: passive, active and each method, user holding",
        protocol=Protocol("efficacy", poses=tuple(names), conditions=tuple(conditions)),
        extra={
            "truth": _truth(participant),
            "poses_rad": targets.tolist(),
            "pose_reading": reading,
            "mujoco_warnings": session.mujoco_warnings,
        },
    )
    data = validate_recording(frame, name="simulation", required=("t",))
    return Recording(data=data, meta=meta)


def _condition_windows(recording):
    d = recording.data
    if "condition" not in d or "t_condition" not in d:
        raise ArmweightError(f"{recording.name}: not an efficacy recording (no condition column)")
    held = d[d["condition"] >= 0]
    return held.groupby(["pose", "condition"], sort=True)


def efficacy_emg(recording, participant, *, rate_hz=1500.0, co_contraction=0.02,
                 seed=0) -> Recording:  # fmt: skip
    """Synthetic surface EMG of J's six muscles over each condition of an efficacy recording.

    The user's anatomical joint torques (smoothed over 50 ms) are shared among the muscles by
    static optimisation (:func:`armweight.sim.emg.muscle_activations`); a holding user adds a
    small co-contraction (``co_contraction``) to every muscle, a relaxed one does not.

    Parameters
    ----------
    recording : Recording
        From :func:`simulate_efficacy`.
    participant : ArmParticipant
        Gives the electrode gains.
    rate_hz : float, optional
        EMG sampling rate [Hz] (J: 1500 Hz).
    co_contraction : float, optional
        Activation added while holding.
    seed : int, optional

    Returns
    -------
    Recording
        ``t`` (the efficacy recording's time), ``emg_<muscle>`` [V] for :data:`J_MUSCLES`,
        ``pose`` and ``condition``; only the conditions are covered.
    """
    from armweight.sim.emg import ARM_MUSCLES, J_MUSCLES, muscle_activations, synthesize_arm_emg

    names = list(ARM_MUSCLES)
    columns = {"t": [], "pose": [], "condition": []}
    columns.update({f"emg_{m}": [] for m in J_MUSCLES})
    base_rate = recording.meta.sample_rate_hz
    for k, ((pose, condition), group) in enumerate(_condition_windows(recording)):
        t = group["t"].to_numpy()
        torque = group[list(HUMAN_TORQUE_COLUMNS[:4])].to_numpy()
        width = max(1, round(0.05 * base_rate))
        kernel = np.ones(width) / width
        smooth = np.column_stack(
            [np.convolve(np.pad(c, (width // 2, width - 1 - width // 2), mode="edge"), kernel,
                         mode="valid") for c in torque.T]
        )  # fmt: skip
        # Activations at 50 Hz, interpolated to the EMG rate.
        step = max(1, round(base_rate / 50.0))
        coarse = muscle_activations(smooth[::step])
        t_emg = np.arange(t[0], t[-1], 1.0 / rate_hz)
        extra = co_contraction if int(condition) != 0 else 0.0
        activations = {
            m: np.interp(t_emg, t[::step], coarse[:, names.index(m)]) + extra for m in J_MUSCLES
        }
        emg = synthesize_arm_emg(activations, rate_hz=rate_hz, gains=participant.emg_gains,
                                 seed=[seed, 31, k])  # fmt: skip
        columns["t"].append(t_emg)
        columns["pose"].append(np.full(t_emg.size, int(pose)))
        columns["condition"].append(np.full(t_emg.size, int(condition)))
        for name, values in emg.items():
            columns[name].append(values)
    frame = pd.DataFrame({k: np.concatenate(v) for k, v in columns.items()})
    frame = frame.sort_values("t", kind="stable", ignore_index=True)
    efficacy = recording.meta.protocol
    meta = RecordingMeta(
        sample_rate_hz=rate_hz,
        subject=recording.meta.subject,
        device="armweight.sim synthetic surface EMG (J's six muscles)",
        notes="EMG of the efficacy conditions; t is the efficacy recording's time",
        protocol=Protocol("efficacy", poses=efficacy.poses, conditions=efficacy.conditions),
    )
    data = validate_recording(frame, name="simulation", required=("t",))
    return Recording(data=data, meta=meta)
