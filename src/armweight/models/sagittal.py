"""Sagittal weight model of a forearm+hand on a 1-DoF robot elbow, with joint misalignment.

The robot elbow angle ``q`` is measured from the horizontal, positive upward (V(2), V(6) with
φ_r = q). The human forearm is rotated by the misalignment φ_h with respect to the robot link in
the vertical plane (V(4)). ``F`` is the normal interaction force at the slider with the sign of
V(7): positive when the robot carries weight. All quantities are SI: rad, kg, m, N, N·m.

Beyond the paper, φ_h may depend on q as a low-order polynomial
``φ_h(q) = c0 + c1·q + c2·q²`` (V section 2.1 notes that the constant approximation fails at
large amplitude); every function taking ``phi`` accepts either an angle or an array of the same
shape as ``q``, so a polynomial is evaluated first with :func:`phi_of_q`.

References
----------
Verdel D., Bastide S., Vignais N., Bruneau O., Berret B. (2021). A new weight compensation model
considering joint misalignments monitored by a feedforward impedance control method applied to an
active upper-limb exoskeleton.
"""

import numpy as np

from armweight.errors import ArmweightError

__all__ = [
    "STANDARD_GRAVITY",
    "equivalent_mass",
    "interaction_force",
    "interaction_force_jacobian",
    "interaction_torque",
    "phi_of_q",
    "weight_torque",
]

#: Standard acceleration of gravity [m/s²] (CGPM 1901, ISO 80000-3).
STANDARD_GRAVITY = 9.80665


def equivalent_mass(m_f, x_g, l_i):
    """Equivalent mass seen at the interaction point, ``m_eq = m_f · x_g / l_i`` (V(10)).

    Parameters
    ----------
    m_f : float or array_like
        Mass of forearm, hand and cuff [kg].
    x_g : float or array_like
        Distance from the human elbow centre to their centre of mass along the segment [m].
    l_i : float or array_like
        Distance from the human elbow centre to the interaction point along the segment [m].

    Returns
    -------
    numpy.ndarray or float
        ``m_eq`` [kg].

    Examples
    --------
    >>> round(float(equivalent_mass(1.6, 0.17, 0.14)), 4)
    1.9429
    """
    l_i = np.asarray(l_i, dtype=float)
    if np.any(l_i <= 0):
        raise ArmweightError("l_i must be positive: it is the elbow-to-cuff distance in metres")
    return np.asarray(m_f, dtype=float) * np.asarray(x_g, dtype=float) / l_i


def phi_of_q(q, coeffs):
    """Evaluate the misalignment polynomial ``φ_h(q) = Σ_k c_k q^k`` [rad].

    Parameters
    ----------
    q : array_like
        Robot elbow angle from the horizontal [rad].
    coeffs : float or sequence of float
        ``(c0, c1, ...)`` in rad, rad/rad, rad/rad²...; a scalar is a constant φ_h as in V(10).

    Returns
    -------
    numpy.ndarray
        φ_h at each ``q`` [rad], the shape of ``q``.

    Examples
    --------
    >>> phi_of_q([0.0, 1.0], (0.2, 0.1)).tolist()
    [0.2, 0.30000000000000004]
    """
    q = np.asarray(q, dtype=float)
    coeffs = np.atleast_1d(np.asarray(coeffs, dtype=float))
    if coeffs.size == 0:
        return np.zeros_like(q)
    # Horner, lowest order first in the argument, so reverse.
    out = np.full_like(q, coeffs[-1])
    for c in coeffs[-2::-1]:
        out = out * q + c
    return out


def weight_torque(q, *, mass, com, phi=0.0, g=STANDARD_GRAVITY):
    """Gravity torque of the human segment about the elbow, V(6).

    ``τ_h = −m_f · g · x_g · cos(q + φ_h)``: negative (pulling the forearm down) wherever
    ``cos(q + φ_h) > 0``.

    Parameters
    ----------
    q : array_like
        Robot elbow angle from the horizontal [rad].
    mass : float
        ``m_f``, mass of forearm, hand and cuff [kg].
    com : float
        ``x_g``, elbow-to-centre-of-mass distance along the segment [m].
    phi : float or array_like, optional
        Misalignment φ_h [rad], a constant or one value per ``q``.
    g : float, optional
        Gravity [m/s²].

    Returns
    -------
    numpy.ndarray
        τ_h [N·m], the shape of ``q``.

    Examples
    --------
    >>> round(float(weight_torque(0.0, mass=1.5, com=0.2)), 6)
    -2.941995
    """
    q = np.asarray(q, dtype=float)
    return -mass * g * com * np.cos(q + phi)


def interaction_force(q, m_eq, phi=0.0, *, g=STANDARD_GRAVITY):
    """Normal interaction force that carries the segment's weight, V(7).

    ``F = m_eq · g · cos(q + φ_h) / cos(φ_h)`` with ``m_eq = m_f x_g / l_i``. With ``phi=0`` this
    is the model without joint misalignment, V(9) divided by the lever arm ``l``.

    Parameters
    ----------
    q : array_like
        Robot elbow angle from the horizontal [rad].
    m_eq : float
        Equivalent mass at the interaction point [kg].
    phi : float or array_like, optional
        Misalignment φ_h [rad], a constant or one value per ``q`` (see :func:`phi_of_q`).
    g : float, optional
        Gravity [m/s²].

    Returns
    -------
    numpy.ndarray
        F [N], positive when the robot carries weight.

    Notes
    -----
    The form ``cos q − tan φ_h · sin q`` used here is algebraically identical and cheaper.

    Examples
    --------
    >>> round(float(interaction_force(0.0, 1.93, 0.21)), 4)
    18.9268
    """
    q = np.asarray(q, dtype=float)
    return m_eq * g * (np.cos(q) - np.tan(phi) * np.sin(q))


def interaction_force_jacobian(q, m_eq, coeffs, *, g=STANDARD_GRAVITY):
    """Derivatives of V(7) with respect to ``m_eq`` and the φ_h polynomial coefficients.

    Parameters
    ----------
    q : array_like, shape (n,)
        Robot elbow angle [rad].
    m_eq : float
        Equivalent mass [kg].
    coeffs : sequence of float
        φ_h polynomial ``(c0, c1, ...)`` [rad, rad/rad, ...]; empty for the no-JM model.
    g : float, optional
        Gravity [m/s²].

    Returns
    -------
    numpy.ndarray, shape (n, 1 + len(coeffs))
        Columns ``∂F/∂m_eq`` [N/kg] and ``∂F/∂c_k`` [N/rad^(1-k)...].

    Notes
    -----
    With ``F = m g (cos q − tan φ sin q)``: ``∂F/∂m = g (cos q − tan φ sin q)`` and
    ``∂F/∂c_k = −m g sin q · q^k / cos² φ``.
    """
    q = np.asarray(q, dtype=float)
    coeffs = np.asarray(coeffs, dtype=float).ravel()
    phi = phi_of_q(q, coeffs) if coeffs.size else np.zeros_like(q)
    jac = np.empty((q.size, 1 + coeffs.size))
    sin_q = np.sin(q)
    jac[:, 0] = g * (np.cos(q) - np.tan(phi) * sin_q)
    if coeffs.size:
        dphi = -m_eq * g * sin_q / np.cos(phi) ** 2
        power = np.ones_like(q)
        for k in range(coeffs.size):
            jac[:, 1 + k] = dphi * power
            power = power * q
    return jac


def interaction_torque(q, m_eq, phi=0.0, *, l, alpha=1.0, g=STANDARD_GRAVITY):
    """Robot elbow torque that carries a fraction α of the segment's weight, V(8) and V(12).

    ``τ_i = α · l · m_eq · g · cos(q + φ_h) / cos(φ_h)``; ``phi=0`` gives V(9).

    Parameters
    ----------
    q : array_like
        Robot elbow angle from the horizontal [rad].
    m_eq : float
        Equivalent mass at the interaction point [kg].
    phi : float or array_like, optional
        Misalignment φ_h [rad].
    l : float
        Lever arm: distance from the robot elbow axis to the slider [m] (V(8), V(18)).
    alpha : float, optional
        Support level in [0, 1]: 1 carries the whole weight, 0 is transparent (V(12)).
    g : float, optional
        Gravity [m/s²].

    Returns
    -------
    numpy.ndarray
        τ_i [N·m].

    Examples
    --------
    >>> round(float(interaction_torque(0.0, 1.93, 0.21, l=0.3, alpha=0.5)), 4)
    2.839
    """
    alpha_values = np.asarray(alpha, dtype=float)
    if not np.all(np.isfinite(alpha_values) & (alpha_values >= 0.0) & (alpha_values <= 1.0)):
        raise ArmweightError(f"alpha must be in [0, 1] (1 = full weight support), got {alpha}")
    if l is None:
        raise ArmweightError("the lever arm l is unknown: give l_m in the recording's sidecar")
    if not (np.isfinite(l) and l > 0.0):
        raise ArmweightError(f"the lever arm l must be a positive length in metres, got {l}")
    return alpha * l * interaction_force(q, m_eq, phi, g=g)
