"""Reduction of a misaligned 3-D segment to the vertical plane of the robot link, V(1)–V(5).

Given the direction of the robot link ``x_r``, the direction of the human segment ``x_h`` and the
gravity vector, the frame of V(1) is built with ``y_0`` vertical (up, against gravity) and the
robot link in the plane ``(x_0, y_0)``. In that frame the link is one rotation φ_r about ``z_0``
(V(2)–V(3)) and the segment two: φ_h about ``z_0`` then ψ_h about the rotated ``y`` axis (V(4)).
The segment's gravity torque about the robot axis depends only on the projection of its centre
of mass on the vertical plane (V(5)); ψ_h moves the centre of mass out of that plane.

A note on V's argument: the paper states that ψ_h does not affect the weight compensation. Exactly
stated, the torque about ``z_0`` is ``−m g x_g cos ψ_h cos(φ_r + φ_h)``: ψ_h changes neither the
angle at which the torque vanishes nor the shape of V(6)–V(7) in q, only the in-plane lever arm
``x_g cos ψ_h``, which the identified ``m_eq`` absorbs. For a given in-plane centre of mass the
torque does not depend on ψ_h at all. Both facts are checked in ``tests/test_misalignment.py``.
"""

from dataclasses import dataclass

import numpy as np

from armweight.errors import ArmweightError

__all__ = [
    "PlanarReduction",
    "reduce_to_vertical_plane",
    "rotation_y",
    "rotation_z",
    "segment_direction",
    "vertical_plane_frame",
    "weight_torque_about_axis",
]


def rotation_z(angle):
    """Rotation matrix of ``angle`` [rad] about z, the form of V(19), V(20) and V(22).

    Parameters
    ----------
    angle : float or array_like, shape (...)
        Rotation angle [rad].

    Returns
    -------
    numpy.ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> np.round(rotation_z(np.pi / 2) @ [1.0, 0.0, 0.0], 12).tolist()
    [0.0, 1.0, 0.0]
    """
    c, s = np.cos(angle), np.sin(angle)
    zero, one = np.zeros_like(c), np.ones_like(c)
    return np.stack(
        [np.stack([c, -s, zero], -1), np.stack([s, c, zero], -1), np.stack([zero, zero, one], -1)],
        -2,
    )


def rotation_y(angle):
    """Rotation matrix of ``angle`` [rad] about y, the form of V(21).

    Parameters
    ----------
    angle : float or array_like, shape (...)
        Rotation angle [rad].

    Returns
    -------
    numpy.ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> np.round(rotation_y(np.pi / 2) @ [1.0, 0.0, 0.0], 12).tolist()
    [0.0, 0.0, -1.0]
    """
    c, s = np.cos(angle), np.sin(angle)
    zero, one = np.zeros_like(c), np.ones_like(c)
    return np.stack(
        [np.stack([c, zero, s], -1), np.stack([zero, one, zero], -1), np.stack([-s, zero, c], -1)],
        -2,
    )


def _unit(v, name):
    v = np.asarray(v, dtype=float)
    if v.shape[-1:] != (3,):
        raise ArmweightError(f"{name} must be a 3-vector (or an array of them, shape (..., 3))")
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    if np.any(norm == 0) or not np.all(np.isfinite(v)):
        raise ArmweightError(f"{name} must be a finite, non-zero vector")
    return v / norm


def vertical_plane_frame(link_direction, *, gravity=(0.0, 0.0, -1.0)):
    """Reference frame of V(1): ``y_0`` up, robot link in the plane ``(x_0, y_0)``.

    ``y_0 = −g/|g|``, ``z_0 = x_r × y_0 / |x_r × y_0|``, ``x_0 = y_0 × z_0``.

    Parameters
    ----------
    link_direction : array_like, shape (..., 3)
        ``x_r``, direction of the robot link, in any fixed frame.
    gravity : array_like, shape (3,) or (..., 3)
        Gravity in the same frame (only its direction is used).

    Returns
    -------
    x0, y0, z0 : numpy.ndarray, shape (..., 3)
        Unit axes of the frame, in the input frame.

    Raises
    ------
    ArmweightError
        If the link is vertical: the vertical plane containing it is then not unique.

    Examples
    --------
    >>> x0, y0, z0 = vertical_plane_frame([1.0, 1.0, 0.0])
    >>> (y0 + 0.0).tolist(), float(np.round(z0 @ [1.0, 1.0, 0.0], 12))
    ([0.0, 0.0, 1.0], 0.0)
    """
    x_r = _unit(link_direction, "link_direction")
    y0 = -_unit(gravity, "gravity")
    y0 = np.broadcast_to(y0, x_r.shape)
    z0 = np.cross(x_r, y0)
    norm = np.linalg.norm(z0, axis=-1, keepdims=True)
    if np.any(norm < 1e-9):
        raise ArmweightError(
            "the robot link is vertical: the vertical plane of V(1) is undefined; "
            "choose a pose where the link is not aligned with gravity"
        )
    z0 = z0 / norm
    x0 = np.cross(y0, z0)
    return x0, y0, z0


@dataclass(frozen=True)
class PlanarReduction:
    """Angles of a robot link and a human segment in the vertical plane of the link, V(1)–V(4).

    Attributes
    ----------
    phi_r : numpy.ndarray
        Robot link angle from the horizontal ``x_0`` about ``z_0`` [rad], V(2).
    phi_h : numpy.ndarray
        In-plane misalignment of the segment with respect to the link [rad], V(4).
    psi_h : numpy.ndarray
        Out-of-plane rotation of the segment about ``y_{h,p}`` [rad], V(4).
    x0, y0, z0 : numpy.ndarray
        The frame of V(1), expressed in the input frame.
    """

    phi_r: np.ndarray
    phi_h: np.ndarray
    psi_h: np.ndarray
    x0: np.ndarray
    y0: np.ndarray
    z0: np.ndarray


def reduce_to_vertical_plane(link_direction, segment_direction, *, gravity=(0.0, 0.0, -1.0)):
    """Angles (φ_r, φ_h, ψ_h) of V(2)–V(4) from 3-D directions.

    Parameters
    ----------
    link_direction : array_like, shape (..., 3)
        ``x_r``, direction of the robot link.
    segment_direction : array_like, shape (..., 3)
        ``x_h``, direction of the human segment (elbow centre towards the hand).
    gravity : array_like, shape (3,)
        Gravity in the same frame (only its direction is used).

    Returns
    -------
    PlanarReduction

    Notes
    -----
    φ_r + φ_h is the angle of the projection ``x_{h,p}`` of ``x_h`` on ``(x_0, y_0)``, and
    ``x_h = cos ψ_h · x_{h,p} − sin ψ_h · z_0`` (V(4) with V(21)), so
    ``ψ_h = atan2(−x_h·z_0, x_h·x_{h,p})``. Angles are wrapped to (−π, π].

    Examples
    --------
    >>> r = reduce_to_vertical_plane([1, 0, 0], [np.cos(0.2), np.sin(0.2), 0.0])
    >>> round(float(r.phi_r), 6), round(float(r.phi_h), 6), round(float(r.psi_h), 6)
    (0.0, 0.0, 0.2)
    """
    x0, y0, z0 = vertical_plane_frame(link_direction, gravity=gravity)
    x_r = _unit(link_direction, "link_direction")
    x_h = _unit(segment_direction, "segment_direction")
    phi_r = np.arctan2(np.sum(x_r * y0, -1), np.sum(x_r * x0, -1))
    in_plane_x, in_plane_y = np.sum(x_h * x0, -1), np.sum(x_h * y0, -1)
    if np.any(np.hypot(in_plane_x, in_plane_y) < 1e-9):
        raise ArmweightError(
            "the human segment is perpendicular to the vertical plane of the link: "
            "its projection (V(5)) is undefined"
        )
    theta = np.arctan2(in_plane_y, in_plane_x)
    x_hp = np.cos(theta)[..., None] * x0 + np.sin(theta)[..., None] * y0
    psi_h = np.arctan2(-np.sum(x_h * z0, -1), np.sum(x_h * x_hp, -1))
    phi_h = np.angle(np.exp(1j * (theta - phi_r)))
    return PlanarReduction(phi_r=phi_r, phi_h=phi_h, psi_h=psi_h, x0=x0, y0=y0, z0=z0)


def segment_direction(phi_r, phi_h, psi_h, frame):
    """Segment direction ``x_h`` from the angles of V(4): the inverse of the reduction.

    ``x_h = R(z_0, φ_r + φ_h) · R(y, ψ_h) · x_0`` written in the frame of V(1), with V(21)–V(22).

    Parameters
    ----------
    phi_r, phi_h, psi_h : float
        Angles [rad].
    frame : tuple of numpy.ndarray
        ``(x0, y0, z0)`` from :func:`vertical_plane_frame`.

    Returns
    -------
    numpy.ndarray, shape (3,)

    Examples
    --------
    >>> frame = vertical_plane_frame([1.0, 0.0, 0.0])
    >>> np.round(segment_direction(0.0, 0.3, 0.0, frame), 4).tolist()
    [0.9553, 0.0, 0.2955]
    """
    x0, y0, z0 = (np.asarray(a, dtype=float) for a in frame)
    local = rotation_z(phi_r + phi_h) @ rotation_y(psi_h) @ np.array([1.0, 0.0, 0.0])
    return local[0] * x0 + local[1] * y0 + local[2] * z0


def weight_torque_about_axis(com_position, mass, axis, *, gravity=(0.0, 0.0, -9.80665)):
    """Gravity torque of a point mass about an axis through the origin, ``(p × m g) · axis``.

    The general form of V(6): with ``p = x_g x_h`` and ``axis = z_0`` it is τ_h.

    Parameters
    ----------
    com_position : array_like, shape (..., 3)
        Centre of mass relative to a point of the axis [m].
    mass : float
        Mass [kg].
    axis : array_like, shape (3,)
        Unit vector of the axis.
    gravity : array_like, shape (3,)
        Gravity [m/s²].

    Returns
    -------
    numpy.ndarray
        Torque about ``axis`` [N·m].

    Examples
    --------
    >>> round(float(weight_torque_about_axis([0.2, 0.0, 0.0], 1.0, [0.0, -1.0, 0.0])), 5)
    -1.96133
    """
    weight = mass * np.asarray(gravity, dtype=float)
    return np.sum(np.cross(np.asarray(com_position, dtype=float), weight) * axis, -1)
