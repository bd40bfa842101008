"""Multi-DoF calibrations, the ``arm_weight`` file, and :func:`load_arm_model`.

A calibration recording for a multi-DoF robot has ``t``, one ``q_<joint>`` column [rad] per
actuated URDF joint, and for each cuff frame of the device file the wrench **exerted by the user
on the robot** at the cuff frame origin, in the cuff frame: ``<cuff>_fx, <cuff>_fy, <cuff>_fz``
[N] and ``<cuff>_tx, <cuff>_ty, <cuff>_tz`` [N·m], ``<cuff>`` being the cuff's frame name in
the URDF (``ua_cuff``, ``fa_cuff`` for the shipped robot); ``pose`` labels the holds.

:func:`hold_means` averages each labelled hold (trimmed as in the sagittal case);
:func:`identify_arm` runs one method and returns an :class:`ArmIdentification`, whose
``to_params()`` is the parameter dict of ``docs/formats.md``;
:func:`load_arm_model` turns such a file back into a model whose ``torque(q)`` the robot adds to
carry the arm.
"""

from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from armweight.arm.average import SegmentWeightModel, average_segments
from armweight.arm.calibrated import fit_equilibrium, fit_full, measured_torque
from armweight.arm.robot import SEGMENTS, ArmRobot
from armweight.errors import ArmweightError
from armweight.identify.verdicts import select_relaxed

__all__ = [
    "ArmIdentification",
    "ArmWeightModel",
    "check_calibration",
    "hold_means",
    "identify_arm",
    "load_arm_model",
    "trimmed_holds",
    "wrench_columns",
]

_AXES = ("fx", "fy", "fz", "tx", "ty", "tz")


def wrench_columns(cuff_frame: str) -> list:
    """The six wrench column names of a cuff frame.

    Parameters
    ----------
    cuff_frame : str
        The cuff's frame name in the URDF, e.g. ``"ua_cuff"``.

    Returns
    -------
    list of str
        ``<cuff_frame>_fx, _fy, _fz`` [N] and ``<cuff_frame>_tx, _ty, _tz`` [N·m].

    Examples
    --------
    >>> wrench_columns("ua_cuff")[:2]
    ['ua_cuff_fx', 'ua_cuff_fy']
    """
    return [f"{cuff_frame}_{axis}" for axis in _AXES]


def check_calibration(recording, robot: ArmRobot) -> None:
    """Refuse a recording that is not a labelled multi-DoF calibration for ``robot``.

    Parameters
    ----------
    recording : Recording
        The calibration: ``q_<joint>`` [rad] per actuated joint, ``<cuff>_fx..tz`` [N, N·m] per
        cuff, and a ``pose`` label (holds ≥ 0).
    robot : ArmRobot
        Gives the joint and cuff frame names the columns must have.

    Raises
    ------
    ArmweightError
        A column is missing, or no hold is labelled.
    """
    d = recording.data
    needed = [f"q_{j}" for j in robot.joint_names]
    for segment in SEGMENTS:
        needed += wrench_columns(robot.cuffs[segment])
    missing = [c for c in needed if c not in d]
    if missing:
        raise ArmweightError(
            f"{recording.name}: missing column(s) {missing[:6]}; a multi-DoF calibration has "
            "q_<joint> per URDF joint and <cuff>_fx..tz per cuff (docs/formats.md)"
        )
    if "pose" not in d or not (d["pose"] >= 0).any():
        raise ArmweightError(f"{recording.name}: label the held poses in a 'pose' column")


def trimmed_holds(recording, robot: ArmRobot, *, trim_start_s=0.5, trim_end_s=0.2):
    """Row positions of each labelled hold, trimmed at both ends, after checking the columns.

    Parameters
    ----------
    recording : Recording
        A multi-DoF calibration (:func:`check_calibration`), with its ``t`` column [s].
    robot : ArmRobot
        The robot the calibration was recorded on.
    trim_start_s, trim_end_s : float, optional
        Time dropped at the start (the settling after the move) and at the end of each hold [s].

    Returns
    -------
    list of (int, numpy.ndarray)
        Per hold, in label order: its label and the row positions kept.
    """
    check_calibration(recording, robot)
    d = recording.data
    t = d["t"].to_numpy()
    pose = d["pose"].to_numpy()
    out = []
    for label in sorted(set(pose[pose >= 0])):
        rows = pose == label
        t0, t1 = t[rows].min(), t[rows].max()
        index = np.flatnonzero(rows & (t >= t0 + trim_start_s) & (t <= t1 - trim_end_s))
        if index.size < 10:
            raise ArmweightError(f"{recording.name}: hold {label} is too short once trimmed")
        out.append((int(label), index))
    return out


def hold_means(recording, robot: ArmRobot, *, trim_start_s=0.5, trim_end_s=0.2):
    """Mean joint angles and cuff wrenches of each labelled hold.

    Parameters
    ----------
    recording : Recording
        A multi-DoF calibration (:func:`check_calibration`).
    robot : ArmRobot
        The robot the calibration was recorded on.
    trim_start_s, trim_end_s : float, optional
        Time dropped at the start and at the end of each hold before averaging [s], as in
        :func:`trimmed_holds`.

    Returns
    -------
    list of (numpy.ndarray, dict)
        Per hold, in label order: ``q`` (nq,) and segment → wrench (6,).
    """
    return [(q, wrenches) for _, q, wrenches in _labelled_means(
        recording, robot, trim_start_s=trim_start_s, trim_end_s=trim_end_s)]  # fmt: skip


def _labelled_means(recording, robot, *, trim_start_s=0.5, trim_end_s=0.2):
    """Per hold, in label order: its label, mean ``q`` (nq,) and segment → mean wrench (6,)."""
    d = recording.data
    q_cols = [f"q_{j}" for j in robot.joint_names]
    out = []
    for label, index in trimmed_holds(recording, robot, trim_start_s=trim_start_s,
                                      trim_end_s=trim_end_s):  # fmt: skip
        q = d[q_cols].to_numpy()[index].mean(0)
        wrenches = {
            s: d[wrench_columns(robot.cuffs[s])].to_numpy()[index].mean(0) for s in SEGMENTS
        }
        out.append((label, q, wrenches))
    return out


@dataclass(frozen=True)
class ArmIdentification:
    """Result of :func:`identify_arm`: one of J's methods fitted to a multi-DoF calibration.

    Attributes
    ----------
    method : {"average", "full", "equilibrium"}
    joints : tuple of str
        The robot's actuated URDF joints, in the order of its joint vectors.
    residual_rms_Nm : tuple of float
        Per hold, in label order: RMS over the joints of the model's torque plus the measured
        one, J(6) [N·m] (the torque the model leaves for the user to hold).
    mass_kg : dict or None
        Average and Full: segment → mass [kg].
    com_cuff_m : dict or None
        Average and Full: segment → centre of mass in its cuff frame, shape (3,) [m].
    segments : dict or None
        Average: segment → :class:`~armweight.arm.ArmSegment` from the table (mass [kg], centre
        of mass from the proximal joint centre [m], length [m]).
    table : str or None
        Average: the anthropometric table, e.g. ``"de Leva 1996 Table 4 (male)"``.
    subject : dict or None
        Average: ``height_m`` [m], ``mass_kg`` [kg] and ``sex`` as given.
    support_N : dict or None
        Equilibrium: segment → vertical support force at its cuff, J(7) [N].
    weights : numpy.ndarray or None
        Equilibrium: the weight of each joint's equation in J(7), shape (nq,).
    poses_used : tuple of int or None
        Full (two) and Equilibrium (one): the labels of the holds fitted (the recording's
        ``pose`` values; J's pose numbers in a simulated calibration).
    rank : dict or None
        Full: segment → rank of its stacked system (4 when the pair determines it).
    condition_number : dict or float or None
        Full: segment → condition number of its column-scaled stacked system; Equilibrium:
        that of the weighted, column-scaled design of J(7).
    holds_used : tuple of int
        The labels of the holds the recording offered (after the relaxation check's verdicts,
        when it has them), in label order.
    relaxation : HoldSelection or None
        A relaxation-checked calibration's verdicts (:func:`armweight.identify.verdicts.
        select_relaxed`): only the accepted windows of the relaxed holds are used; None when
        the recording has none.

    Examples
    --------
    >>> from armweight.arm import ArmRobot
    >>> from armweight.sim.arm_participant import sample_arm_participant
    >>> from armweight.sim.arm_protocols import J_EFFICACY_POSES_DEG, simulate_arm_calibration
    >>> robot = ArmRobot()
    >>> poses = [J_EFFICACY_POSES_DEG["P1"], J_EFFICACY_POSES_DEG["P2"]]
    >>> calib = simulate_arm_calibration(sample_arm_participant(0), robot, poses=poses,
    ...                                  hold_s=2.0, move_s=1.0, seed=0)
    >>> fit = identify_arm(calib, robot, method="equilibrium", poses=[1])
    >>> fit.to_params()["support_N"] == fit.support_N
    True
    """

    method: str
    joints: tuple
    residual_rms_Nm: tuple
    mass_kg: dict | None = None
    com_cuff_m: dict | None = None
    segments: dict | None = None
    table: str | None = None
    subject: dict | None = None
    support_N: dict | None = None
    weights: np.ndarray | None = None
    poses_used: tuple | None = None
    rank: dict | None = None
    condition_number: dict | float | None = None
    holds_used: tuple = ()
    relaxation: object = None

    def to_params(self) -> dict:
        """The ``arm_weight`` parameters of ``docs/formats.md`` (full support of both segments).

        Returns
        -------
        dict
            JSON-ready, a new dict at each call; :func:`load_arm_model` reads it.
        """
        params = {"kind": "arm_weight", "method": self.method, "joints": list(self.joints)}
        if self.method == "average":
            params["segments"] = {
                s: {"mass_kg": seg.mass_kg, "com_m": seg.com_m, "length_m": seg.length_m,
                    "com_cuff_m": self.com_cuff_m[s].tolist()}
                for s, seg in self.segments.items()
            }  # fmt: skip
            params["table"] = self.table
            params["subject"] = dict(self.subject)
        elif self.method == "full":
            params["segments"] = {
                s: {"mass_kg": self.mass_kg[s], "com_cuff_m": self.com_cuff_m[s].tolist()}
                for s in SEGMENTS
            }
            params["condition_number"] = dict(self.condition_number)
            params["poses_used"] = list(self.poses_used)
        else:
            params["support_N"] = dict(self.support_N)
            params["weights"] = self.weights.tolist()
            params["poses_used"] = list(self.poses_used)
        params["residual_rms_Nm"] = list(self.residual_rms_Nm)
        params["support"] = dict.fromkeys(SEGMENTS, 1.0)
        return params


def identify_arm(recording, robot: ArmRobot, *, method, height_m=None, mass_kg=None, sex=None,
                 table="de_leva", poses=None) -> ArmIdentification:  # fmt: skip
    """Identify the arm's weight with one of J's methods.

    Parameters
    ----------
    recording : Recording
        The calibration (its holds; Average only uses them to report residuals).
    robot : ArmRobot
    method : {"average", "full", "equilibrium"}
    height_m, mass_kg, sex : optional
        For Average: stature [m], body mass [kg], ``male`` or ``female``.
    table : {"de_leva", "winter"}, optional
        Anthropometric table of Average.
    poses : sequence of int, optional
        Labels of the holds to use (their ``pose`` value): two for Full (default the first two
        labels), one for Equilibrium (default the first).

    Returns
    -------
    ArmIdentification
        The fitted quantities; its :meth:`~ArmIdentification.to_params` is the ``arm_weight``
        file (``docs/formats.md``).

    Raises
    ------
    ArmweightError
        Not a labelled calibration for ``robot``, an unknown method, Average without the
        subject's measures, poses that are not holds of the recording.
    IdentificationError
        Holds that do not determine the parameters (see :func:`fit_full`,
        :func:`fit_equilibrium`).
    """
    # A relaxation-checked calibration: only the accepted windows of the relaxed holds.
    recording, selection = select_relaxed(recording)
    labelled = _labelled_means(recording, robot)
    labels = [label for label, _, _ in labelled]
    holds = {label: (q, wrenches) for label, q, wrenches in labelled}
    if method == "average":
        fitted, torque = _average(robot, height_m=height_m, mass_kg=mass_kg, sex=sex, table=table)
    elif method == "full":
        fitted, torque = _full(robot, holds, _chosen_holds(poses, labels, n=2, method="Full"))
    elif method == "equilibrium":
        chosen = _chosen_holds(poses, labels, n=1, method="Equilibrium")
        fitted, torque = _equilibrium(robot, holds, chosen)
    else:
        raise ArmweightError(f"method must be average, full or equilibrium, got {method!r}")
    return ArmIdentification(method=method, joints=tuple(robot.joint_names),
                             residual_rms_Nm=_residual_rms(robot, list(holds.values()), torque),
                             holds_used=tuple(labels), relaxation=selection,
                             **fitted)  # fmt: skip


def _average(robot, *, height_m, mass_kg, sex, table):
    """Average's fields of :class:`ArmIdentification` and its torque ``q → τ`` [N·m]."""
    if None in (height_m, mass_kg, sex):
        raise ArmweightError("Average needs --height-m, --mass-kg and --sex")
    segments = average_segments(height_m, mass_kg, sex, table=table)
    model = SegmentWeightModel.from_segments(robot, segments)
    cited = {"de_leva": "de Leva 1996 Table 4", "winter": "Winter 2009 Table 4.1"}[table]
    fitted = {
        "mass_kg": {s: seg.mass_kg for s, seg in segments.items()},
        "com_cuff_m": {s: model.com_cuff_m[s] for s in segments},
        "segments": segments,
        "table": cited + (f" ({sex})" if table == "de_leva" else ""),
        "subject": {"height_m": height_m, "mass_kg": mass_kg, "sex": sex},
    }
    return fitted, model.torque


def _chosen_holds(poses, labels, *, n, method) -> list:
    """The labels of the holds a method uses: ``poses``, or the first ``n`` labels."""
    need = "two holds" if n == 2 else "one hold"
    if len(labels) < n:
        raise ArmweightError(f"{method} needs {need}; the recording has {len(labels)}")
    chosen = [int(k) for k in poses] if poses is not None else list(labels[:n])
    valid = _label_range(labels)
    absent = [k for k in chosen if k not in labels]
    if absent:
        raise ArmweightError(
            f"hold {absent[0]} does not exist: the recording's {len(labels)} holds are "
            f"labelled {valid}; choose --poses among them"
        )
    if len(chosen) != n:
        raise ArmweightError(f"{method} uses {need} (chose {chosen}); give --poses in {valid}")
    return chosen


def _label_range(labels) -> str:
    """``1–27`` for consecutive labels, else the first few: ``0, 4, 9, …``."""
    if list(labels) == list(range(labels[0], labels[0] + len(labels))):
        return f"{labels[0]}–{labels[-1]}" if len(labels) > 1 else str(labels[0])
    shown = ", ".join(str(k) for k in labels[:6])
    return shown + (", …" if len(labels) > 6 else "")


def _full(robot, holds, chosen):
    """Full's fields of :class:`ArmIdentification` and its torque ``q → τ`` [N·m]."""
    fit = fit_full(robot, [holds[k][0] for k in chosen], [holds[k][1] for k in chosen])
    fitted = {
        "mass_kg": dict(fit.mass_kg),
        "com_cuff_m": dict(fit.com_cuff_m),
        "poses_used": tuple(chosen),
        "rank": dict(fit.rank),
        "condition_number": dict(fit.condition_number),
    }
    return fitted, fit.model(robot).torque


def _equilibrium(robot, holds, chosen):
    """Equilibrium's fields of :class:`ArmIdentification` and its torque ``q → τ`` [N·m]."""
    q, wrenches = holds[chosen[0]]
    fit = fit_equilibrium(robot, q, wrenches)
    fitted = {
        "support_N": dict(fit.support_N),
        "weights": fit.weights,
        "poses_used": tuple(chosen),
        "condition_number": fit.condition_number,
    }
    return fitted, partial(fit.torque, robot)


def _residual_rms(robot, holds, torque) -> tuple:
    """Per hold: RMS over the joints of the model's torque plus the measured one [N·m]."""
    residuals = []
    for q, wrenches in holds:
        tau_meas = measured_torque(robot, q, wrenches)
        residuals.append(float(np.sqrt(np.mean((torque(q) + tau_meas) ** 2))))
    return tuple(residuals)


class ArmWeightModel:
    """A loaded ``arm_weight`` file on a robot: ``torque(q)`` carries the arm, J(2)/J(4)/J(5).

    Parameters
    ----------
    params : dict
        The ``arm_weight`` parameters (``docs/formats.md``): ``method``, and per method the
        ``segments`` (mass [kg], centre of mass in the cuff frame [m]) or ``support_N`` [N];
        ``support`` levels in [0, 1] per segment (default 1).
    robot : ArmRobot
        The robot that carries the arm.
    """

    def __init__(self, params: dict, robot: ArmRobot):
        self.params, self.robot = params, robot
        self.method = params["method"]
        if self.method not in ("average", "full", "equilibrium"):
            raise ArmweightError(f"unknown arm_weight method {self.method!r}")
        support = {s: float(params.get("support", {}).get(s, 1.0)) for s in SEGMENTS}
        if self.method == "equilibrium":
            missing = [s for s in SEGMENTS if s not in params["support_N"]]
            if missing:
                raise ArmweightError(f"the arm_weight file has no support_N for {missing}")
            native = {"support_N": {s: float(params["support_N"][s]) for s in SEGMENTS}}
        else:
            seg = params["segments"]
            native = {"segments": {s: {"mass_kg": float(seg[s]["mass_kg"]),
                                       "com_cuff_m": [float(x) for x in seg[s]["com_cuff_m"]]}
                                   for s in SEGMENTS}}  # fmt: skip
        # The native core's model, built once: torque(q) is the code a device's loop runs.
        self._native = robot.native_arm({"method": self.method, "support": support, **native})

    @property
    def native(self):
        """The native core's model (``armweight._core.ArmModel``), which the simulator's
        native loop runs without returning to Python."""
        return self._native

    def torque(self, q):
        """Joint torques [N·m], in the URDF's actuated-joint order, that carry the arm.

        Parameters
        ----------
        q : array_like, shape (nq,)
            Joint angles [rad], in the URDF's actuated-joint order.

        Returns
        -------
        numpy.ndarray, shape (nq,)
        """
        return np.asarray(self._native.torque(self.robot._q(q)))


def load_arm_model(params, robot=None, device=None) -> ArmWeightModel:
    """Load an ``arm_weight`` file (path or dict) on a robot (URDF and device file paths).

    Parameters
    ----------
    params : dict or str or os.PathLike
        The ``arm_weight`` parameters, or the path of their JSON file.
    robot : ArmRobot or str or os.PathLike, optional
        The robot, or the path of its URDF; default the shipped ARMin-like robot.
    device : str or os.PathLike, optional
        The device file naming the cuff and segment frames, used unless ``robot`` is an
        :class:`ArmRobot`; default the shipped one.

    Returns
    -------
    ArmWeightModel

    Raises
    ------
    ArmweightError
        Not an ``arm_weight`` file, or one that lacks what its method needs.

    Examples
    --------
    >>> from armweight.arm import ArmRobot, SegmentWeightModel, average_segments
    >>> arm = {"kind": "arm_weight", "method": "equilibrium",
    ...        "support_N": {"upper_arm": 10.0, "forearm": 8.0}}
    >>> load_arm_model(arm).torque([0.0, 0.0, 0.0, 0.5, 0.0]).shape
    (5,)
    """
    from armweight.arm.robot import file_at_fault
    from armweight.io.params import read_params

    path = None
    if not isinstance(params, dict):
        path, params = params, read_params(Path(params), kind="arm_weight")
    elif params.get("kind") != "arm_weight":
        raise ArmweightError("expected an 'arm_weight' parameter dict")
    arm_robot = robot if isinstance(robot, ArmRobot) else ArmRobot(robot, device)
    try:
        return ArmWeightModel(params, arm_robot)
    except (KeyError, TypeError, ValueError) as error:
        message = file_at_fault(str(error), robot=arm_robot, arm=path)
        if message == str(error) and path is None:  # a dict's content
            message = f"not a usable arm_weight dict ({error})"
        elif message.startswith(f"{path}: "):
            message = f"{path}: not a usable arm_weight file ({error})"
        raise ArmweightError(message) from None
