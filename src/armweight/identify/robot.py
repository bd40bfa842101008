"""Identification of the robot's own dynamics for its compensation, V(14).

From a run of the robot alone (``t``, ``q``, ``tau_motor``), the joint model

    τ = M q̈ + a cos q + b sin q + τ_C tanh(q̇ / ω_C) + ν q̇

is linear in its parameters ``(M, a, b, τ_C, ν)`` for a fixed smoothing velocity ``ω_C`` of the
Coulomb term, and is fitted by linear least squares. The derivatives follow V section 2.3.2:
the velocity by numerical differentiation of q, low-passed at 5 Hz (Butterworth, zero phase),
and the acceleration by numerical differentiation of that filtered velocity. The torque is not
filtered: the Coulomb term is nonlinear in the velocity, and a low-passed ``tanh(q̇)`` is not the
``tanh`` of a low-passed ``q̇``, which would bias the friction estimates; its noise only widens
the intervals. The first and last second (the filter's transients) are discarded.

The residuals of such a regression are correlated in time, so the confidence intervals use the
Newey–West (Bartlett kernel) covariance with a bandwidth of four filter time constants,
computed on the data decimated to 50 Hz. They cover the noise, not the model's own error: on a
robot whose friction is not exactly ``tanh`` plus viscous (the simulated one), the Coulomb and
viscous estimates trade off and can lie outside their intervals while the friction torque they
predict is right within 15 %.
"""

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import signal, special

from armweight.errors import IdentificationError
from armweight.models.robot import RobotCompensation

__all__ = ["ROBOT_PARAMETERS", "RobotFit", "identify_robot", "newey_west_covariance"]

#: Parameter names of V(14), in the order of the regression.
ROBOT_PARAMETERS = ("inertia_kgm2", "gravity_cos_Nm", "gravity_sin_Nm", "coulomb_Nm",
                    "viscous_Nms_rad")  # fmt: skip
_UNITS = {"inertia_kgm2": "kg·m²", "gravity_cos_Nm": "N·m", "gravity_sin_Nm": "N·m",
          "coulomb_Nm": "N·m", "viscous_Nms_rad": "N·m·s/rad"}  # fmt: skip


@dataclass(frozen=True)
class RobotFit:
    """Result of :func:`identify_robot`.

    Attributes
    ----------
    compensation : RobotCompensation
        The fitted V(14) parameters, ready for a control law.
    table : pandas.DataFrame
        One row per parameter: ``parameter``, ``value``, ``stderr``, ``ci_low``, ``ci_high``,
        ``unit``.
    rmse_Nm : float
        RMS of the residual torque [N·m].
    r2 : float
        Share of the torque's variance explained.
    residual : numpy.ndarray
        Residual torque over the samples used [N·m].
    n_samples : int
        Samples in the regression.
    cutoff_hz : float
        Low-pass cutoff used on the velocity [Hz].
    condition_number : float
        Of the column-scaled regressor matrix: above ~1e3 the run does not excite every term.
    """

    compensation: RobotCompensation
    table: pd.DataFrame
    rmse_Nm: float
    r2: float
    residual: np.ndarray
    n_samples: int
    cutoff_hz: float
    condition_number: float

    def to_params(self, *, source=None, sha256=None) -> dict:
        """The ``robot_dynamics`` parameter file (see docs/formats.md)."""
        from armweight.io.params import SCHEMA_VERSION, recording_provenance

        values = dict(zip(self.table["parameter"], self.table["value"], strict=True))
        return {
            "schema_version": SCHEMA_VERSION,
            "kind": "robot_dynamics",
            **{k: float(v) for k, v in values.items()},
            "coulomb_velocity_rad_s": self.compensation.coulomb_velocity_rad_s,
            "ci95": {
                row.parameter: [float(row.ci_low), float(row.ci_high)]
                for row in self.table.itertuples(index=False)
            },
            "units": dict(_UNITS),
            "fit": {
                "method": "linear least squares, V(14); Newey-West intervals",
                "rmse_Nm": self.rmse_Nm,
                "r2": self.r2,
                "n_samples": self.n_samples,
                "cutoff_hz": self.cutoff_hz,
                "condition_number": self.condition_number,
            },
            "provenance": recording_provenance(source, sha256),
        }


# The least range of motion [rad] (3°) over which V(14)'s terms can be told apart.
_MIN_SPAN_RAD = np.radians(3.0)


def newey_west_covariance(X, e, lags):
    """Newey–West (Bartlett kernel) covariance of OLS coefficients.

    Parameters
    ----------
    X : numpy.ndarray, shape (n, p)
        Regressors.
    e : numpy.ndarray, shape (n,)
        Residuals.
    lags : int
        Bandwidth: autocovariances up to this lag, weighted ``1 − l / (lags + 1)``.

    Returns
    -------
    numpy.ndarray, shape (p, p)
    """
    scores = X * e[:, None]
    meat = scores.T @ scores
    for lag in range(1, lags + 1):
        weight = 1.0 - lag / (lags + 1.0)
        gamma = scores[lag:].T @ scores[:-lag]
        meat += weight * (gamma + gamma.T)
    bread = np.linalg.inv(X.T @ X)
    return bread @ meat @ bread


def identify_robot(
    t,
    q,
    tau,
    *,
    cutoff_hz=5.0,
    coulomb_velocity_rad_s=0.02,
    discard_s=1.0,
) -> RobotFit:
    """Fit V(14) to a run of the robot alone.

    Parameters
    ----------
    t : array_like, shape (n,)
        Time [s], uniformly sampled.
    q : array_like, shape (n,)
        Joint angle [rad].
    tau : array_like, shape (n,)
        Motor torque at the joint [N·m].
    cutoff_hz : float, optional
        Low-pass cutoff of the velocity [Hz] (V: 5 Hz).
    coulomb_velocity_rad_s : float, optional
        ``ω_C``, the smoothing velocity of the Coulomb term [rad/s].
    discard_s : float, optional
        Time dropped at each end (filter transients) [s].

    Returns
    -------
    RobotFit

    Raises
    ------
    IdentificationError
        A run too short for the filter, or one that does not excite every term.
    """
    t, q, tau = (np.asarray(a, dtype=float) for a in (t, q, tau))
    dt = float(np.median(np.diff(t)))
    rate = 1.0 / dt
    if cutoff_hz >= rate / 2:
        raise IdentificationError(
            f"the cutoff {cutoff_hz} Hz is at or above the Nyquist frequency {rate / 2:g} Hz"
        )
    keep = (t >= t[0] + discard_s) & (t <= t[-1] - discard_s)
    if keep.sum() < 20 * rate / cutoff_hz:
        raise IdentificationError(
            f"the run lasts {t[-1] - t[0]:.1f} s: too short to identify the robot; record at "
            "least 30 s of varied motion (armweight simulate robot-excitation)"
        )
    sos = signal.butter(2, cutoff_hz, fs=rate, output="sos")
    dq = signal.sosfiltfilt(sos, np.gradient(q, t))
    ddq = np.gradient(dq, t)
    X = np.column_stack([ddq, np.cos(q), np.sin(q), np.tanh(dq / coulomb_velocity_rad_s), dq])[keep]
    y = tau[keep]
    scale = np.linalg.norm(X, axis=0)
    if np.any(scale == 0):
        raise IdentificationError("the run does not move the joint: nothing to identify")
    span = float(np.ptp(q[keep]))
    if span < _MIN_SPAN_RAD:
        raise IdentificationError(
            f"the run does not move the joint enough ({np.degrees(span):.2g}° of range): "
            "move over the whole range, in both directions, at several speeds"
        )
    condition = float(np.linalg.cond(X / scale))
    if not condition <= 1e4:
        raise IdentificationError(
            f"the run does not excite every term of V(14) (condition number {condition:.2g}); "
            "move over the whole range, in both directions, at several speeds"
        )
    y_span = float(np.ptp(y))
    if not y_span > 1e-9 * max(1.0, float(np.max(np.abs(y)))):
        raise IdentificationError(
            f"the motor torque is constant ({float(y[0]):.4g} N·m on every sample): it cannot "
            "identify V(14); log the torque the motor applied (column tau_motor)"
        )
    theta, *_ = np.linalg.lstsq(X, y, rcond=None)
    residual = y - X @ theta
    # Intervals on the data decimated to ~50 Hz (the 5 Hz filter left nothing above).
    step = max(1, round(rate / (10 * cutoff_hz)))
    Xd, ed = X[::step], residual[::step]
    lags = max(1, round(4 * (rate / step) / (2 * np.pi * cutoff_hz)))
    # After the low-pass the decimated run carries the same information as the full one.
    cov = newey_west_covariance(Xd, ed, lags)
    stderr = np.sqrt(np.diag(cov))
    z = float(special.ndtri(0.975))
    table = pd.DataFrame(
        {
            "parameter": list(ROBOT_PARAMETERS),
            "value": theta,
            "stderr": stderr,
            "ci_low": theta - z * stderr,
            "ci_high": theta + z * stderr,
            "unit": [_UNITS[p] for p in ROBOT_PARAMETERS],
        }
    )
    compensation = RobotCompensation(
        inertia_kgm2=float(theta[0]),
        gravity_cos_Nm=float(theta[1]),
        gravity_sin_Nm=float(theta[2]),
        coulomb_Nm=float(theta[3]),
        viscous_Nms_rad=float(theta[4]),
        coulomb_velocity_rad_s=float(coulomb_velocity_rad_s),
    )
    total = float(np.sum((y - y.mean()) ** 2))
    return RobotFit(
        compensation=compensation,
        table=table,
        rmse_Nm=float(np.sqrt(np.mean(residual**2))),
        r2=1.0 - float(residual @ residual) / total if total > 0 else 0.0,
        residual=residual,
        n_samples=int(y.size),
        cutoff_hz=float(cutoff_hz),
        condition_number=condition,
    )
