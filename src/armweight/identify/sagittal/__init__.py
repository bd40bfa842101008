"""Identification of a user's sagittal weight parameters from a static calibration, V(10)–V(11).

The model is V(7), ``F = m_eq g cos(q + φ_h(q)) / cos φ_h(q)``, fitted to the samples of the
holds by nonlinear least squares (V used Matlab ``lsqnonlin``; here
``scipy.optimize.least_squares`` with the analytic Jacobian of
:func:`~armweight.models.interaction_force_jacobian`), with ``m_eq > 0`` and ``|φ_h| < π/3``.
The model without joint misalignment (φ ≡ 0, V(9)) is fitted beside it, and the mean absolute
error V(11) is reported for both.

Uncertainty
-----------
The force noise inside a hold is not independent from sample to sample (sensor drift, postural
sway, cuff creep) and the model error is a property of the pose, not of the sample, so
sample-level standard errors would be far too small: thousands of samples per hold carry the
information of a few. Hence two choices. Every hold counts equally in the fit, whatever its
length (each sample is weighted by the inverse of its hold's size): a longer hold does not
average away its pose's error. And the confidence intervals are computed **at pose level**: the
fit is, to first order, the least-squares fit of the G hold means, so its covariance is
``s² (JᵀJ)⁻¹`` with ``J`` the Jacobian averaged over each hold and ``s² = Σ r_i² / (G − p)``
from the hold-mean residuals, with Student's t on ``G − p`` degrees of freedom (``ci="pose"``,
the default). ``ci="cluster"`` gives instead the cluster-robust sandwich with the holds as
clusters, the small-sample factor ``G / (G − p)`` and t with ``G − 1`` degrees of freedom, which
tolerates holds of different spreads. Coverage with white and AR(1) noise, unequal holds and a
per-pose error is checked in ``tests/test_identify_sagittal.py`` (slow marker).

Outlying poses
--------------
A pose whose mean residual does not belong with the others (the user tensed, the cuff slipped)
is flagged by the classical outlier test of regression (Cook & Weisberg 1982, ch. 2.2): its
externally studentized residual ``t_i = r_i / (s_(i) √(1 − h_ii))`` (``h_ii`` the leverage of
the pose-level fit, ``s_(i)`` the residual scale without pose i) is compared with Student's t
quantile at ``1 − α / (2G)`` with ``G − p − 1`` degrees of freedom, a Bonferroni bound that
keeps the chance of flagging any pose of a clean calibration below ``outlier_alpha`` (1 %). A
pose is flagged only if ``|r_i|`` also exceeds ``outlier_floor_N`` (0.05 N): a significant but
tiny residual does not matter for weight support. With ``robust=True`` the hold means are
refitted with the soft-L1 loss, whose scale (``robust_scale_N``, by default 1.5 times the MAD
of the least-squares hold residuals, like Huber's 1.345 σ) down-weights such poses smoothly;
the covariance is then Huber's sandwich for the M-estimator.

φ_h(q) of higher order
----------------------
V notes that a constant φ_h fails at large amplitude. ``phi_order`` 1 or 2 fits
``φ_h(q) = c0 + c1 q (+ c2 q²)``. The information criteria are computed from the pose-level
residuals (sample-level criteria would treat correlated samples as independent evidence and
always choose the largest model), and the order is chosen by BIC only when asked
(``phi_order="auto"``).

Parts
-----
- :mod:`~armweight.identify.sagittal._fit`, the estimator: :func:`fit_sagittal` and its result
  :class:`SagittalFit` (:data:`POSE_COLUMNS` per hold), with the model V(7) and its Jacobian;
- :mod:`~armweight.identify.sagittal._pose_level`: what is computed from the hold means (the
  pose-level, cluster and Huber covariances, the outlier test, the soft-L1 refit);
- :mod:`~armweight.identify.sagittal._identify`: :func:`identify_sagittal` (checks of the holds,
  choice of the φ_h(q) order, warnings) and its result :class:`SagittalIdentification`, whose
  parameter file is written by :func:`armweight.io.sagittal_weight_params`.
"""

from armweight.identify.sagittal._fit import POSE_COLUMNS, SagittalFit, fit_sagittal
from armweight.identify.sagittal._identify import (
    MIN_HOLDS,
    SagittalIdentification,
    identify_sagittal,
)

__all__ = [
    "MIN_HOLDS",
    "POSE_COLUMNS",
    "SagittalFit",
    "SagittalIdentification",
    "fit_sagittal",
    "identify_sagittal",
]
