"""V's laws on a multi-DoF robot (issue 16): J's compensation with V's force feedback per joint.

``make_arm_law(name, arm="ARM.json", robot="URDF", device="TOML", alpha=1.0, **gains)``:

================ ===========================================================================
``feedforward``  J's compensation as it is: τ = α τ_arm(q), J(2) (Average), J(4) (Full) or
                 J(5) (Equilibrium), the method of the ``arm_weight`` file
``bc``           V(13) per joint toward it: τ = τ̂ + k_p e + k_i ∫ e dt, with τ̂ = α τ_arm(q),
                 e = τ̂ − τ_c and τ_c = −Σ_c ᶜJ_cᵀ ᶜw_c the torques the cuffs carry now (J(6)
                 of the measured wrenches)
================ ===========================================================================

``law.step(q=..., dq=..., wrenches={"upper_arm": w6, "forearm": w6}, dt=...)`` returns the
joint torques [N·m] the robot adds to its own gravity compensation. The wrenches are those of
the cuffs' F/T sensors: force [N] then moment [N·m], by the user on the robot, at the cuff
frame's origin, in the cuff frame (the convention of ``armweight identify-arm``).

V's BC acts on the force error of one joint, ``k_p (F̂ − F)`` with k_p = 0.3 N·m/N over a lever
of about 0.15 m. Written on the joint torques, as V(13) writes it, the same gain is
k_p = 2 N·m per N·m of error (and V's k_i = 0.005 N·m/(N·s) is 0.033 /s): the defaults here.

What feedback can and cannot do. With τ̂ from the arm model, the feedback drives the torques
the cuffs carry towards τ̂: it removes what comes between the motors and the cuffs (drive
friction, an error of the robot's own gravity compensation). It cannot remove an error of
τ̂ itself (a wrong mass or centre of mass): the target is the model's.

Safety, per joint, as :class:`~armweight.control.laws.ForceLaw`'s: anti-windup, magnitude and
rate limits, a hold and then zero torque (the robot's own compensation only) after a
sustained fault — a non-finite input, a period off ``period_s`` by more than
``period_ratio``, a joint outside the URDF's range widened by ``range_margin_rad``, a force at
the sensor's range, an angle jump, frozen wrench readings — kept until :meth:`reset`. The
settings are an :class:`~armweight.control.settings.ArmLawSettings`; joint j's torque limit is
the lower of ``torque_limit`` and the URDF's effort limit (``law.joint_limits``). The law
runs in the native core (``cpp/src/arm_law.cpp``); its step allocates nothing and throws
nothing.
"""

import json
from dataclasses import fields
from pathlib import Path

import numpy as np
import pandas as pd

from armweight import _core
from armweight.control.settings import ArmLawSettings
from armweight.errors import ArmweightError

__all__ = ["ARM_GAIN_NAMES", "ARM_LAW_NAMES", "ArmLaw", "make_arm_law"]

#: Names accepted by :func:`make_arm_law`.
ARM_LAW_NAMES = ("feedforward", "bc")

#: The gain options of :func:`make_arm_law`: the fields of
#: :class:`~armweight.control.settings.ArmLawSettings` but ``alpha`` and ``feedback`` (which the
#: law's name sets): ``kp``, ``ki``, ``torque_limit``, ``rate_limit``, ``force_range``,
#: ``max_speed``, ``stuck_samples``, ``hold_samples``, ``period_s``, ``period_ratio``,
#: ``range_margin_rad``.
ARM_GAIN_NAMES = tuple(
    f.name for f in fields(ArmLawSettings) if f.name not in ("alpha", "feedback")
)

_SEGMENTS = ("upper_arm", "forearm")
_SETTING_NAMES = frozenset(ARM_GAIN_NAMES)


class ArmLaw(_core.ArmLaw):
    """A multi-DoF weight-support law (see the module notes); build it with
    :func:`make_arm_law`.

    Parameters
    ----------
    robot : ArmRobot
        The robot (URDF) and its cuff frames (device file).
    arm : dict
        The ``arm_weight`` parameters.
    name : {"feedforward", "bc"}
    alpha : float
        Support level in [0, 1], times the file's own per-segment levels.
    **gains
        :data:`ARM_GAIN_NAMES`, the fields of
        :class:`~armweight.control.settings.ArmLawSettings`, with their defaults: ``kp``
        (2 N·m/N·m), ``ki`` (0.033 /s), ``torque_limit`` (30 N·m, a cap over the URDF's
        effort limits), ``rate_limit`` (2000 N·m/s), ``force_range`` (150 N), ``max_speed``
        (20 rad/s), ``stuck_samples`` (250), ``hold_samples`` (50), ``period_s`` (1e-3 s, the
        nominal period), ``period_ratio`` (4), ``range_margin_rad`` (0.05 rad beyond the
        URDF's joint range).

    Attributes
    ----------
    settings : ArmLawSettings
        The settings in force; each of its fields but ``alpha`` also reads as an attribute of
        the law (``law.kp``); ``alpha`` is the level applied now.
    joint_limits : pandas.DataFrame
        The limits the supervisor enforces, one row per joint.
    """

    def __init__(self, robot, arm: dict, *, name, alpha=1.0, **gains):
        unknown = sorted(set(gains) - _SETTING_NAMES)
        if unknown:
            raise ArmweightError(f"unknown option(s) {unknown}; known: {', '.join(ARM_GAIN_NAMES)}")
        settings = ArmLawSettings(alpha=alpha, feedback=name == "bc", **gains)
        cuffs = (robot.cuffs["upper_arm"], robot.cuffs["forearm"])
        text = json.dumps({**arm, "kind": "arm_weight"}, default=list)
        try:
            super().__init__(str(robot.urdf), cuffs, text, settings.native())
        except ValueError as error:
            raise ArmweightError(str(error)) from None
        self.name, self.robot, self.method = name, robot, arm.get("method")

    @property
    def settings(self) -> ArmLawSettings:
        """The settings in force, as an :class:`ArmLawSettings`."""
        return ArmLawSettings.from_native(super().settings)

    def __getattr__(self, name):
        # The settings' fields as read-only attributes (law.kp): one spelling, ArmLawSettings's.
        if name in _SETTING_NAMES:
            return getattr(self.settings, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @property
    def joint_limits(self) -> pd.DataFrame:
        """The per-joint limits the supervisor enforces: a tidy frame indexed by ``joint`` (the
        URDF's actuated joints, in order) with ``torque_limit_Nm`` (the lower of
        ``settings.torque_limit`` and the URDF's effort, or :meth:`set_joint_limits`'s),
        ``q_min_rad`` and ``q_max_rad`` (the URDF's range widened by
        ``settings.range_margin_rad``, or :meth:`set_joint_limits`'s)."""
        torque, low, high = super().joint_limits
        names = list(getattr(self.robot, "joint_names", range(len(torque))))
        frame = pd.DataFrame(
            {"torque_limit_Nm": torque, "q_min_rad": low, "q_max_rad": high},
            index=pd.Index(names, name="joint"),
        )
        return frame

    def set_joint_limits(self, *, torque_limit=None, q_min=None, q_max=None) -> None:
        """Per-joint torque limits and ranges, in place of those from the URDF.

        :meth:`set_settings` recomputes them from the URDF.

        Parameters
        ----------
        torque_limit : array_like, shape (nq,), optional
            |τ_j| limits [N·m], > 0; None keeps the current ones.
        q_min, q_max : array_like, shape (nq,), optional
            The joints' ranges [rad], q_min < q_max; None keeps the current ones.

        Raises
        ------
        ArmweightError
            Not nq values, or a limit that cannot work (one line).
        """

        def values(x):
            return None if x is None else np.asarray(x, dtype=float).reshape(-1).tolist()

        try:
            super().set_joint_limits(values(torque_limit), values(q_min), values(q_max))
        except ValueError as error:
            raise ArmweightError(str(error)) from None

    def set_settings(self, settings: ArmLawSettings) -> None:
        """New gains, limits and safety from the next period on, with the state kept.

        Parameters
        ----------
        settings : ArmLawSettings
            The new settings, checked field by field (``feedback`` cannot change); on error
            the law is unchanged. The per-joint limits are recomputed from the URDF.

        Raises
        ------
        ArmweightError
            Settings that cannot work (one line naming the field).
        """
        if not isinstance(settings, ArmLawSettings):
            raise ArmweightError(
                f"set_settings takes an ArmLawSettings, got {type(settings).__name__}"
            )
        try:
            super().set_settings(settings.native())
        except ValueError as error:
            raise ArmweightError(str(error)) from None

    def set_alpha(self, alpha: float, *, ramp_s: float = 0.0) -> None:
        """Move the support level to ``alpha``, linearly over ``ramp_s`` of normal periods.

        Parameters
        ----------
        alpha : float
            The new support level, in [0, 1].
        ramp_s : float, optional
            Duration of the ramp [s] (0: at the next period).

        Raises
        ------
        ArmweightError
            alpha outside [0, 1] or a negative or non-finite ramp.
        """
        try:
            super().set_alpha(float(alpha), float(ramp_s))
        except (ValueError, TypeError) as error:
            raise ArmweightError(str(error).splitlines()[0]) from None

    def step(self, *, q, dq, wrenches, dt):
        """One control period.

        Parameters
        ----------
        q, dq : array_like, shape (nq,)
            Joint angles [rad] and rates [rad/s], in the URDF's actuated-joint order.
        wrenches : dict
            ``upper_arm`` and ``forearm`` → (6,) wrench [N, N·m] by the user on the robot at
            the cuff, in the cuff frame.
        dt : float
            The control period [s].

        Returns
        -------
        numpy.ndarray, shape (nq,)
            Torques [N·m] to add to the robot's own gravity compensation.
        """
        try:
            w = np.concatenate([np.asarray(wrenches[s], dtype=float).reshape(6) for s in _SEGMENTS])
        except (KeyError, ValueError, TypeError):
            raise ArmweightError(
                "wrenches must map 'upper_arm' and 'forearm' to six values each (force, moment)"
            ) from None
        try:
            tau = self.step_native(np.asarray(q, float).tolist(), np.asarray(dq, float).tolist(),
                                   w.tolist(), float(dt))  # fmt: skip
        except ValueError as error:
            raise ArmweightError(str(error)) from None
        return np.asarray(tau)


def make_arm_law(name, arm, robot=None, device=None, alpha=1.0, **gains) -> ArmLaw:
    """Build a multi-DoF weight-support law from an ``arm_weight`` file on a URDF robot.

    Parameters
    ----------
    name : {"feedforward", "bc"}
    arm : str, os.PathLike or dict
        The ``arm_weight`` file of ``armweight identify-arm`` (Average, Full or Equilibrium),
        or the dict it holds.
    robot : str, os.PathLike or ArmRobot, optional
        The robot's URDF; default the shipped ARMin-like robot.
    device : str or os.PathLike, optional
        Its device file (the ``[cuffs]`` frames); default the shipped one.
    alpha : float, optional
        Support level in [0, 1].
    **gains
        :data:`ARM_GAIN_NAMES`: the fields of
        :class:`~armweight.control.settings.ArmLawSettings` but ``alpha`` and ``feedback``.

    Returns
    -------
    ArmLaw
        ``law.step(q=..., dq=..., wrenches={"upper_arm": w6, "forearm": w6}, dt=...)``.

    Raises
    ------
    ArmweightError
        An unknown name or option, unusable files, or settings that cannot work.

    Examples
    --------
    >>> arm = {"kind": "arm_weight", "method": "equilibrium",
    ...        "support_N": {"upper_arm": 10.0, "forearm": 8.0}}
    >>> law = make_arm_law("bc", arm=arm)
    >>> zero = {"upper_arm": [0.0] * 6, "forearm": [0.0] * 6}
    >>> law.step(q=[0.0, 0.0, 0.0, 0.5, 0.0], dq=[0.0] * 5, wrenches=zero, dt=1e-3).shape
    (5,)
    >>> law.joint_limits["torque_limit_Nm"].tolist()  # min(30 N·m, the URDF's effort)
    [30.0, 30.0, 30.0, 30.0, 10.0]
    """
    from armweight.arm import ArmRobot
    from armweight.arm.robot import file_at_fault
    from armweight.io.params import read_params

    if name not in ARM_LAW_NAMES:
        raise ArmweightError(f"unknown arm law {name!r}; choose one of {', '.join(ARM_LAW_NAMES)}")
    unknown = sorted(set(gains) - set(ARM_GAIN_NAMES))
    if unknown:
        raise ArmweightError(f"unknown option(s) {unknown}; known: {', '.join(ARM_GAIN_NAMES)}")
    if isinstance(arm, dict):
        if arm.get("kind") != "arm_weight":
            raise ArmweightError("expected an 'arm_weight' parameter dict")
        params = arm
    else:
        params = read_params(Path(arm), kind="arm_weight")
    arm_robot = robot if isinstance(robot, ArmRobot) else ArmRobot(robot, device)
    try:
        return ArmLaw(arm_robot, params, name=name, alpha=alpha, **gains)
    except ArmweightError as error:
        where = None if isinstance(arm, dict) else arm
        raise ArmweightError(file_at_fault(str(error), robot=arm_robot, arm=where)) from None
