"""The Full and Equilibrium methods of J: arm weight from the cuffs' force/torque sensors.

Wrenches are those exerted **by the user on the robot** at each cuff frame origin, expressed in
the cuff frame: ``(fx, fy, fz, tx, ty, tz)`` [N, N·m], recorded while the user is relaxed and
the robot holds a pose.

**Full**, J(3)–J(4): each segment is a point mass ``m`` at ``ᶜr`` in its cuff frame, so its
wrench is ``[m a ; ᶜr × m a]`` with ``a = R₀ᶜ (0, 0, −g)`` the gravity direction seen by the cuff.
The model is linear in ``θ = (m, m r)``: ``f = m a`` and ``t = (m r) × a = −[a]ₓ (m r)``. The
stacked equations of two poses (12 per segment, 4 unknowns) are solved by least squares; one
pose leaves the first moment along ``a`` undetermined, so the second pose must turn gravity in
the cuff frame. The rank and the condition number of the stacked system are reported, and a
rank-deficient or ill-conditioned pair is refused. The compensation is then J(4), the same
mapping as Average with the estimated ``m`` and ``ᶜr``.

**Equilibrium**, J(5)–J(7): one vertical support force per cuff, ``f_ua`` and ``f_la``, found
from one pose so that the joint torques they produce cancel the measured ones,
``τ_meas + ⁰J_uaᵀ [0, 0, f_ua, 0, 0, 0] + ⁰J_laᵀ [0, 0, f_la, 0, 0, 0] = 0`` with
``τ_meas = Σ ⁰J_cᵀ ⁰ω_c`` (J(6)). There is one equation per joint for two unknowns: J solves
it by weighted least squares "with weights from the Jacobian magnitudes, close to zero when the
Jacobian values are". The weighting chosen here: equation ``i`` has the weight
``w_i = ‖(⁰J_ua[z, i], ⁰J_la[z, i])‖ / max_k ‖(⁰J_ua[z, k], ⁰J_la[z, k])‖``, the norm of its
row of the design matrix, so that a joint whose torque hardly depends on the support forces
(its row near zero) hardly counts, whatever its measured torque.
"""

from dataclasses import dataclass

import numpy as np

from armweight.arm.average import SegmentWeightModel
from armweight.arm.robot import SEGMENTS, ArmRobot
from armweight.errors import IdentificationError

__all__ = ["EquilibriumFit", "FullFit", "fit_equilibrium", "fit_full", "measured_torque"]

# Above this condition number the pose pair does not separate mass and centre of mass.
_MAX_CONDITION = 1e3
# Above this condition number of the (weighted, column-scaled) Equilibrium design, sensor noise
# and model error swamp the split between the two support forces.
_MAX_EQUILIBRIUM_CONDITION = 30.0


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@dataclass(frozen=True)
class FullFit:
    """Result of :func:`fit_full`.

    Attributes
    ----------
    mass_kg, com_cuff_m : dict
        Segment → mass [kg] and centre of mass in its cuff frame [m].
    residual_rms : dict
        Segment → RMS of the wrench residual, forces [N] and torques [N·m] together.
    rank, condition_number : dict
        Segment → rank (4 when the pair determines the parameters) and condition number of
        the stacked, column-scaled system.
    """

    mass_kg: dict
    com_cuff_m: dict
    residual_rms: dict
    rank: dict
    condition_number: dict

    def model(self, robot: ArmRobot, **kwargs) -> SegmentWeightModel:
        """The J(4) compensation with these parameters."""
        return SegmentWeightModel(robot=robot, mass_kg=dict(self.mass_kg),
                                  com_cuff_m=dict(self.com_cuff_m), **kwargs)  # fmt: skip


def fit_full(robot: ArmRobot, poses, wrenches) -> FullFit:
    """J(3): mass and 3-D centre of mass per segment from the wrenches of two (or more) poses.

    Parameters
    ----------
    robot : ArmRobot
    poses : sequence of array_like, each shape (nq,)
        Joint angles of the held poses [rad].
    wrenches : sequence of dict
        Per pose, segment → wrench (6,) by the user on the robot at the cuff, in the cuff frame.

    Returns
    -------
    FullFit

    Raises
    ------
    IdentificationError
        Fewer than two poses, or poses that do not turn gravity in a cuff's frame.
    """
    if len(poses) < 2 or len(poses) != len(wrenches):
        raise IdentificationError("Full needs the wrenches of at least two poses (J: two)")
    mass, com, rms, rank, cond = {}, {}, {}, {}, {}
    for segment in SEGMENTS:
        rows, values = [], []
        for q, wrench in zip(poses, wrenches, strict=True):
            R, _ = robot.placement(q, robot.cuffs[segment])
            a = R.T @ robot.gravity
            block = np.zeros((6, 4))
            block[:3, 0] = a
            block[3:, 1:] = -_skew(a)
            rows.append(block)
            values.append(np.asarray(wrench[segment], dtype=float))
        A, b = np.vstack(rows), np.concatenate(values)
        scale = np.linalg.norm(A, axis=0)
        scaled = A / scale
        singular = np.linalg.svd(scaled, compute_uv=False)
        rank[segment] = int(np.sum(singular > 1e-9 * singular[0]))
        cond[segment] = float(singular[0] / singular[-1]) if singular[-1] > 0 else np.inf
        if rank[segment] < 4 or cond[segment] > _MAX_CONDITION:
            raise IdentificationError(
                f"the poses do not determine the {segment}'s centre of mass (rank "
                f"{rank[segment]} of 4, condition {cond[segment]:.3g}): choose poses that turn "
                "gravity in the cuff frame, e.g. differ by an elevation or a rotation"
            )
        theta, *_ = np.linalg.lstsq(A, b, rcond=None)
        if not theta[0] > 0:
            raise IdentificationError(
                f"the {segment}'s estimated mass is not positive ({theta[0]:.3f} kg): check the "
                "wrench sign (by the user on the robot) and the sensor bias"
            )
        mass[segment] = float(theta[0])
        com[segment] = theta[1:] / theta[0]
        rms[segment] = float(np.sqrt(np.mean((b - A @ theta) ** 2)))
    return FullFit(mass_kg=mass, com_cuff_m=com, residual_rms=rms, rank=rank,
                   condition_number=cond)  # fmt: skip


@dataclass(frozen=True)
class EquilibriumFit:
    """Result of :func:`fit_equilibrium`.

    Attributes
    ----------
    support_N : dict
        Segment → vertical support force at its cuff [N].
    weights : numpy.ndarray
        Weight of each joint's equation.
    residual_Nm : numpy.ndarray
        Joint-torque residual of J(7) at the calibration pose [N·m].
    condition_number : float
        Condition number of the weighted, column-scaled design of J(7) (NaN when not computed,
        as for a model loaded from a file).
    """

    support_N: dict
    weights: np.ndarray
    residual_Nm: np.ndarray
    condition_number: float = float("nan")

    def torque(self, robot: ArmRobot, q, *, support=None):
        """J(5): the compensation torques at ``q`` [N·m], scaled per segment by ``support``.

        Computed by the native core (:meth:`ArmRobot.native_arm`), the code a device runs.

        Parameters
        ----------
        robot : ArmRobot
            The robot carrying the arm.
        q : array_like, shape (nq,)
            Joint angles [rad].
        support : dict, optional
            Segment → support level in [0, 1] (default 1 for both).

        Returns
        -------
        numpy.ndarray, shape (nq,)
        """
        levels = support or dict.fromkeys(SEGMENTS, 1.0)
        params = {
            "method": "equilibrium",
            "support_N": {s: float(self.support_N[s]) for s in SEGMENTS},
            "support": {s: float(levels[s]) for s in SEGMENTS},
        }
        return np.asarray(robot.native_arm(params).torque(robot._q(q)))


def measured_torque(robot: ArmRobot, q, wrenches):
    """J(6): joint torques of the measured cuff wrenches, ``Σ ᶜJ_cᵀ ᶜω_c`` [N·m].

    Parameters
    ----------
    robot : ArmRobot
        Gives the cuff frames and their local Jacobians.
    q : array_like, shape (nq,)
        Joint angles [rad].
    wrenches : dict
        Segment → wrench (6,) by the user on the robot at the cuff frame origin, in the cuff
        frame: force [N] then moment [N·m].

    Returns
    -------
    numpy.ndarray, shape (nq,)
        The joint torques the user's load exerts on the robot [N·m].
    """
    tau = np.zeros(robot.nq)
    for segment in SEGMENTS:
        J = robot.jacobian(q, robot.cuffs[segment], local=True)
        tau += J.T @ np.asarray(wrenches[segment], dtype=float)
    return tau


def fit_equilibrium(robot: ArmRobot, q, wrenches) -> EquilibriumFit:
    """J(7): one support force per cuff from one pose, by weighted least squares.

    Parameters
    ----------
    robot : ArmRobot
    q : array_like, shape (nq,)
        The calibration pose [rad].
    wrenches : dict
        Segment → wrench (6,) by the user on the robot at the cuff, in the cuff frame.

    Returns
    -------
    EquilibriumFit
    """
    tau_meas = measured_torque(robot, q, wrenches)
    A = np.column_stack(
        [robot.jacobian(q, robot.cuffs[s], local=False)[2] for s in SEGMENTS]
    )  # column c: joint torques of a unit upward force at cuff c
    norms = np.linalg.norm(A, axis=1)
    if norms.max() == 0 or np.linalg.matrix_rank(A) < 2:
        raise IdentificationError(
            "at this pose the two support forces act on the joints alike (rank-deficient cuff "
            "Jacobians): choose a pose where the upper arm and forearm are not aligned"
        )
    weights = norms / norms.max()
    root = np.sqrt(weights)
    design = root[:, None] * A
    condition = float(np.linalg.cond(design / np.linalg.norm(design, axis=0)))
    if condition > _MAX_EQUILIBRIUM_CONDITION:
        raise IdentificationError(
            f"at this pose the two support forces are hard to tell apart (condition "
            f"{condition:.0f}): choose a pose where the forearm lever about the elbow is large"
        )
    forces, *_ = np.linalg.lstsq(design, -root * tau_meas, rcond=None)
    if np.any(forces <= 0):
        raise IdentificationError(
            f"the support forces at this pose are not both positive ({forces[0]:.1f} N, "
            f"{forces[1]:.1f} N): the pose does not suit Equilibrium, or the user was not relaxed"
        )
    return EquilibriumFit(
        support_N={s: float(f) for s, f in zip(SEGMENTS, forces, strict=True)},
        weights=weights,
        residual_Nm=tau_meas + A @ forces,
        condition_number=condition,
    )
