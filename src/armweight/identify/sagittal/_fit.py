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
"""

from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import optimize, special

from armweight.errors import IdentificationError
from armweight.identify.plateaus import Holds, find_holds
from armweight.io.params import recording_provenance
from armweight.models.sagittal import (
    STANDARD_GRAVITY,
    interaction_force,
    interaction_force_jacobian,
    phi_of_q,
)

__all__ = [
    "POSE_COLUMNS",
    "SagittalFit",
    "SagittalIdentification",
    "fit_sagittal",
    "identify_sagittal",
]

#: Columns of :attr:`SagittalFit.poses`.
POSE_COLUMNS = (
    "hold",
    "n_samples",
    "q_mean_rad",
    "F_mean_N",
    "F_pred_N",
    "residual_N",
    "studentized",
    "outlier",
    "weight",
)

_PHI_BOUND = np.pi / 3
_PHI_CLIP = 1.45  # rad, about 83°
# Bounds of the higher φ_h(q) coefficients [rad/rad, rad/rad²]: generous for any elbow range,
# tight enough to keep cos φ_h away from zero during the iterations.
_HIGHER_COEFF_BOUND = 1.0
_M_EQ_MIN = 1e-6
_MIN_HOLDS = 4
_MIN_SPAN_RAD = np.deg2rad(30.0)
# Share of the hold-mean variance the JM model must explain before a lack-of-fit warning.
_MIN_EXPLAINED = 0.9
# m_eq outside this range [kg] is not a forearm and hand (V Table 2: 2.13 ± 0.56 at most).
_PLAUSIBLE_M_EQ = (0.3, 6.0)


@dataclass(frozen=True)
class SagittalFit:
    """Result of fitting V(7) to calibration samples.

    Attributes
    ----------
    model : str
        ``"jm"`` (with joint misalignment) or ``"nojm"`` (φ ≡ 0, V(9)).
    params : numpy.ndarray
        ``[m_eq, c0, c1, ...]``: mass [kg] then the φ_h(q) coefficients [rad, rad/rad, ...].
    param_names : tuple of str
    cov : numpy.ndarray
        Pose-level (or cluster-robust) covariance of ``params``.
    ci95 : dict
        Name → (low, high), 95 % confidence interval of each parameter.
    dof : int
        Degrees of freedom of the t quantile used for the intervals.
    mae_N, rmse_N : float
        V(11) and the RMS error over the samples of the holds [N].
    residual_scale_N : float
        Pose-level residual standard deviation ``s`` [N].
    aic, bic : float
        Information criteria from the pose-level weighted residuals.
    poses : pandas.DataFrame
        Per hold, the columns of :data:`POSE_COLUMNS`.
    n_samples, n_poses : int
    robust : bool
        Whether the soft-L1 loss was used.
    ci_method : str
        ``"pose"``, ``"cluster"`` or ``"huber"`` (robust fits).
    at_bound : bool
        True when an estimate lies on a bound, where the intervals are not valid.
    success : bool
    message : str
    nfev : int
        Model evaluations of the optimiser.
    g : float
        Gravity used [m/s²].
    """

    model: str
    params: np.ndarray
    param_names: tuple
    cov: np.ndarray
    ci95: dict
    dof: int
    mae_N: float
    rmse_N: float
    residual_scale_N: float
    aic: float
    bic: float
    poses: pd.DataFrame
    n_samples: int
    n_poses: int
    robust: bool
    ci_method: str
    at_bound: bool
    success: bool
    message: str
    nfev: int
    g: float = STANDARD_GRAVITY

    @property
    def m_eq_kg(self) -> float:
        """Equivalent mass ``m_eq`` [kg]."""
        return float(self.params[0])

    @property
    def phi_coeffs_rad(self) -> tuple:
        """φ_h(q) polynomial coefficients (empty for the no-JM model)."""
        return tuple(float(c) for c in self.params[1:])

    @property
    def phi_rad(self) -> float:
        """φ_h at q = 0 [rad]: the constant misalignment of V(10) for order 0; 0 without JM."""
        return float(self.params[1]) if self.params.size > 1 else 0.0

    @property
    def phi_order(self) -> int | None:
        """Polynomial order of φ_h(q), or None for the no-JM model."""
        return self.params.size - 2 if self.params.size > 1 else None

    @property
    def stderr(self) -> np.ndarray:
        """Standard errors of ``params``."""
        return np.sqrt(np.diag(self.cov))

    @property
    def n_outliers(self) -> int:
        """Number of poses flagged as outliers."""
        return int(self.poses["outlier"].sum())

    def phi(self, q):
        """φ_h at the angles ``q`` [rad]."""
        q = np.asarray(q, dtype=float)
        return phi_of_q(q, self.params[1:]) if self.params.size > 1 else np.zeros_like(q)

    def predict(self, q):
        """Force V(7) predicted at the angles ``q`` [N]."""
        return interaction_force(q, self.params[0], self.phi(q), g=self.g)


def _model_and_jacobian(q, params, g):
    coeffs = params[1:]
    phi = phi_of_q(q, coeffs) if coeffs.size else 0.0
    return interaction_force(q, params[0], phi, g=g), interaction_force_jacobian(
        q, params[0], coeffs, g=g
    )


def _pose_means(values, hold, n_poses):
    counts = np.bincount(hold, minlength=n_poses).astype(float)
    if values.ndim == 1:
        return np.bincount(hold, weights=values, minlength=n_poses) / counts
    return (
        np.stack([np.bincount(hold, weights=col, minlength=n_poses) for col in values.T], axis=1)
        / counts[:, None]
    )


def _studentized_residuals(r, J):
    """Externally studentized residuals of the pose-level least-squares fit."""
    Q, _ = np.linalg.qr(J)  # leverages h_ii = Σ_k Q_ik² of the thin QR
    h = np.clip(np.sum(Q**2, axis=1), 0.0, 1.0 - 1e-12)
    n, p = J.shape
    s2_without = (float(r @ r) - r**2 / (1.0 - h)) / (n - p - 1)
    return r / np.sqrt(np.maximum(s2_without, 1e-300) * (1.0 - h))


def _safe_phi(q, coeffs):
    # Keeps cos φ away from 0 while the optimiser explores; the result is checked afterwards.
    return np.clip(phi_of_q(q, coeffs), -_PHI_CLIP, _PHI_CLIP) if coeffs.size else 0.0


def _initial_guess(q, F, order, model, g):
    """Closed-form start: with constant φ, V(7) is linear in (m, m tan φ)."""
    if model == "nojm":
        cos_q = np.cos(q)
        return np.array([max(float(F @ cos_q / (g * cos_q @ cos_q)), 0.1)])
    design = g * np.column_stack([np.cos(q), -np.sin(q)])
    (m, m_tan_phi), *_ = np.linalg.lstsq(design, F, rcond=None)
    m = max(m, 0.1)
    phi = float(np.clip(np.arctan2(m_tan_phi, m), -0.9 * _PHI_BOUND, 0.9 * _PHI_BOUND))
    return np.concatenate([[m, phi], np.zeros(order)])


def fit_sagittal(
    q,
    F,
    hold,
    *,
    model="jm",
    phi_order=0,
    robust=False,
    robust_scale_N=None,
    ci="pose",
    outlier_alpha=0.01,
    outlier_floor_N=0.05,
    g=STANDARD_GRAVITY,
) -> SagittalFit:
    """Fit V(7) to the samples of the holds, V(10), with pose-level uncertainty.

    Parameters
    ----------
    q : array_like, shape (n,)
        Robot elbow angle [rad].
    F : array_like, shape (n,)
        Normal interaction force [N], V(7) sign.
    hold : array_like of int, shape (n,)
        Hold index of each sample (0, 1, ...); samples with −1 are ignored.
    model : {"jm", "nojm"}, optional
        With joint misalignment (m_eq, φ_h) or without (m_eq only, φ ≡ 0, V(9)).
    phi_order : {0, 1, 2}, optional
        Order of the φ_h(q) polynomial (0: constant, as V(10)); ignored for ``"nojm"``.
    robust : bool, optional
        Refit the hold means with the soft-L1 loss, down-weighting outlying poses.
    robust_scale_N : float, optional
        Soft-L1 scale [N]: hold residuals beyond it are progressively down-weighted; default
        1.5 × the MAD of the least-squares hold residuals (at least 0.01 N).
    ci : {"pose", "cluster"}, optional
        Pose-level covariance (default) or cluster-robust sandwich by hold; with
        ``robust=True`` Huber's sandwich is used instead (``ci_method == "huber"``).
    outlier_alpha : float, optional
        Family-wise false-alarm probability of the outlier test over all poses.
    outlier_floor_N : float, optional
        Pose residuals smaller than this [N] are never flagged.
    g : float, optional
        Gravity [m/s²].

    Returns
    -------
    SagittalFit

    Examples
    --------
    >>> q = np.repeat(np.linspace(-1.4, 0.6, 8), 50)
    >>> hold = np.repeat(np.arange(8), 50)
    >>> F = interaction_force(q, 1.93, 0.21)
    >>> fit = fit_sagittal(q, F, hold)
    >>> round(fit.m_eq_kg, 6), round(fit.phi_rad, 6)
    (1.93, 0.21)
    """
    if model not in ("jm", "nojm"):
        raise IdentificationError(f"model must be 'jm' or 'nojm', got {model!r}")
    if phi_order not in (0, 1, 2):
        raise IdentificationError(f"phi_order must be 0, 1 or 2, got {phi_order!r}")
    if ci not in ("pose", "cluster"):
        raise IdentificationError(f"ci must be 'pose' or 'cluster', got {ci!r}")
    q_all, F_all, hold_all = (np.asarray(a) for a in (q, F, hold))
    used = hold_all >= 0
    q, F = q_all[used].astype(float), F_all[used].astype(float)
    # Renumber the holds 0..G-1 so that bincount works whatever labels came in.
    labels, hold = np.unique(hold_all[used], return_inverse=True)
    n_poses = labels.size
    order = phi_order if model == "jm" else None
    n_params = 1 if model == "nojm" else 2 + phi_order
    if n_poses < n_params + 2:
        raise IdentificationError(
            f"{n_poses} holds cannot identify {n_params} parameters with an uncertainty; "
            f"record at least {n_params + 2} poses (V used 20)"
        )

    x0 = _initial_guess(q, F, order or 0, model, g)
    if model == "nojm":
        lower, upper = np.array([_M_EQ_MIN]), np.array([np.inf])
    else:
        extra = np.full(phi_order, _HIGHER_COEFF_BOUND)
        lower = np.concatenate([[_M_EQ_MIN, -_PHI_BOUND], -extra])
        upper = np.concatenate([[np.inf, _PHI_BOUND], extra])

    # Every hold counts equally, whatever its length: the error of a hold mean is mostly the
    # pose's (model error, posture), which more samples do not average away.
    counts = np.bincount(hold, minlength=n_poses)
    root_w = np.sqrt(counts.mean() / counts)[hold]

    def residuals(x):
        return root_w * (interaction_force(q, x[0], _safe_phi(q, x[1:]), g=g) - F)

    def jacobian(x):
        coeffs = np.asarray(x[1:])
        clipped = np.abs(phi_of_q(q, coeffs)) > _PHI_CLIP if coeffs.size else False
        jac = interaction_force_jacobian(q, x[0], np.clip(coeffs, -_PHI_CLIP, _PHI_CLIP), g=g)
        if coeffs.size:
            jac[:, 1:] = np.where(np.asarray(clipped)[:, None], 0.0, jac[:, 1:])
        return root_w[:, None] * jac

    solution = optimize.least_squares(
        residuals, x0, jac=jacobian, bounds=(lower, upper), method="trf", x_scale="jac",
        xtol=1e-12, ftol=1e-12, gtol=1e-12,
    )  # fmt: skip
    params = solution.x
    J_samples = interaction_force_jacobian(q, params[0], params[1:], g=g)
    F_mean = _pose_means(F, hold, n_poses)
    J = _pose_means(J_samples, hold, n_poses)

    def pose_residuals(x):
        phi = phi_of_q(q, x[1:]) if x.size > 1 else 0.0
        return F_mean - _pose_means(interaction_force(q, x[0], phi, g=g), hold, n_poses)

    r = pose_residuals(params)
    dof_pose = n_poses - n_params
    if robust:
        # Outliers are poses: the robust stage refits the hold means with the soft-L1 loss,
        # starting from the least-squares solution.
        if robust_scale_N is None:
            mad = 1.4826 * float(np.median(np.abs(r - np.median(r))))
            robust_scale_N = max(0.01, 1.5 * mad)
        f_scale = float(robust_scale_N)
        solution = optimize.least_squares(
            lambda x: -pose_residuals(x), params, bounds=(lower, upper), method="trf",
            loss="soft_l1", f_scale=f_scale, x_scale="jac", xtol=1e-12, ftol=1e-12, gtol=1e-12,
        )  # fmt: skip
        params = solution.x
        J_samples = interaction_force_jacobian(q, params[0], params[1:], g=g)
        J = _pose_means(J_samples, hold, n_poses)
        r = pose_residuals(params)
        z2 = (r / f_scale) ** 2
        weight = 1.0 / np.sqrt(1.0 + z2)  # IRLS weight ψ(r)/r of soft-L1
        psi, dpsi = r * weight, (1.0 + z2) ** -1.5
    else:
        weight = np.ones(n_poses)
    try:
        if robust:
            bread = np.linalg.inv(J.T @ (dpsi[:, None] * J))
        else:
            bread = np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        raise IdentificationError(
            "the holds do not determine the parameters (singular information matrix); "
            "spread the poses over a wider range"
        ) from None
    rss = float(r @ r)
    if robust:
        # Huber's sandwich for an M-estimator, with the small-sample factor G / (G − p).
        scores = psi[:, None] * J
        cov = bread @ (scores.T @ scores) @ bread * n_poses / dof_pose
        dof = dof_pose
    elif ci == "pose":
        cov = bread * rss / dof_pose
        dof = dof_pose
    else:
        scores = r[:, None] * J
        cov = bread @ (scores.T @ scores) @ bread * n_poses / dof_pose
        dof = n_poses - 1
    quantile = special.stdtrit(dof, 0.975)  # Student's t quantile
    names = ("m_eq_kg", *(f"phi_c{k}" for k in range(params.size - 1)))
    half = quantile * np.sqrt(np.diag(cov))
    ci95 = {
        name: (float(p - h), float(p + h)) for name, p, h in zip(names, params, half, strict=True)
    }

    studentized = _studentized_residuals(r, J)
    critical = special.stdtrit(n_poses - n_params - 1, 1.0 - outlier_alpha / (2 * n_poses))
    outlier = (np.abs(studentized) > critical) & (np.abs(r) > outlier_floor_N)
    predicted = F_mean - r
    poses = pd.DataFrame(
        {
            "hold": labels.astype(np.int64),
            "n_samples": counts.astype(np.int64),
            "q_mean_rad": _pose_means(q, hold, n_poses),
            "F_mean_N": F_mean,
            "F_pred_N": predicted,
            "residual_N": r,
            "studentized": studentized,
            "outlier": outlier,
            "weight": weight,
        },
        columns=list(POSE_COLUMNS),
    )
    phi_samples = phi_of_q(q, params[1:]) if params.size > 1 else 0.0
    sample_residual = F - interaction_force(q, params[0], phi_samples, g=g)

    # Information criteria on the G pose means; a perfect fit is floored to stay finite.
    log_lik_term = n_poses * np.log(max(rss / n_poses, 1e-300))
    aic = float(log_lik_term + 2 * n_params)
    bic = float(log_lik_term + n_params * np.log(n_poses))
    gap = np.minimum(params - lower, upper - params)
    at_bound = bool(np.any(gap <= 1e-9 * np.maximum(1.0, np.abs(params))))
    message = str(solution.message)
    if model == "jm" and phi_order > 0:
        grid = np.linspace(q.min(), q.max(), 201)
        phi_peak = float(np.abs(phi_of_q(grid, params[1:])).max())
        if phi_peak >= _PHI_BOUND:
            at_bound = True
            message += f"; φ_h(q) reaches {np.rad2deg(phi_peak):.1f}° inside the hold range"
    return SagittalFit(
        model=model,
        params=params,
        param_names=names,
        cov=cov,
        ci95=ci95,
        dof=int(dof),
        mae_N=float(np.mean(np.abs(sample_residual))),
        rmse_N=float(np.sqrt(np.mean(sample_residual**2))),
        residual_scale_N=float(np.sqrt(rss / dof_pose)),
        aic=aic,
        bic=bic,
        poses=poses,
        n_samples=int(q.size),
        n_poses=int(n_poses),
        robust=bool(robust),
        ci_method="huber" if robust else ci,
        at_bound=at_bound,
        success=bool(solution.success) and not at_bound,
        message=message,
        nfev=int(solution.nfev),
        g=float(g),
    )


@dataclass(frozen=True)
class SagittalIdentification:
    """A calibration identified with and without joint misalignment.

    Attributes
    ----------
    fit : SagittalFit
        The selected model (``model`` and ``phi_order`` as requested).
    jm : SagittalFit
        The JM fit of the selected order.
    nojm : SagittalFit
        The no-JM fit (φ ≡ 0), reported beside it.
    constant : SagittalFit
        The constant-φ JM fit (the same object as ``jm`` when ``phi_order`` is 0).
    order_selection : pandas.DataFrame
        Orders fitted, with ``n_params``, ``aic``, ``bic`` and ``selected``.
    holds : Holds
        The holds the fits used.
    warnings : list of str
        Things the user should look at (outlying poses, estimates on a bound...).
    """

    fit: SagittalFit
    jm: SagittalFit
    nojm: SagittalFit
    constant: SagittalFit
    order_selection: pd.DataFrame
    holds: Holds
    warnings: list = field(default_factory=list)

    @property
    def mae_ratio(self) -> float:
        """No-JM MAE over JM MAE (V Table 3: 1.9 N / 0.62 N ≈ 3.1)."""
        return self.nojm.mae_N / self.jm.mae_N if self.jm.mae_N > 0 else float("nan")

    def summary(self) -> pd.DataFrame:
        """One row per model: estimates, 95 % CIs, MAE and pose count, as a tidy table.

        Columns: ``model``, ``phi_order``, ``m_eq_kg``, ``m_eq_lo``, ``m_eq_hi``, ``phi_rad``,
        ``phi_lo``, ``phi_hi``, ``mae_N``, ``n_poses``, ``n_outliers``, ``selected``.
        """
        rows = []
        for fit in (self.jm, self.nojm):
            has_phi = fit.model == "jm"
            phi_ci = fit.ci95["phi_c0"] if has_phi else (np.nan, np.nan)
            rows.append(
                {
                    "model": fit.model,
                    "phi_order": fit.phi_order if has_phi else pd.NA,
                    "m_eq_kg": fit.m_eq_kg,
                    "m_eq_lo": fit.ci95["m_eq_kg"][0],
                    "m_eq_hi": fit.ci95["m_eq_kg"][1],
                    "phi_rad": fit.phi_rad if has_phi else np.nan,
                    "phi_lo": phi_ci[0],
                    "phi_hi": phi_ci[1],
                    "mae_N": fit.mae_N,
                    "n_poses": fit.n_poses,
                    "n_outliers": fit.n_outliers,
                    "selected": fit is self.fit,
                }
            )
        return pd.DataFrame(rows)

    def to_params(self, *, source=None, sha256=None, l_m=None) -> dict:
        """The parameter file of ``docs/formats.md`` (``kind: "sagittal_weight"``).

        Parameters
        ----------
        source : str or os.PathLike, optional
            The calibration file, recorded in the provenance.
        sha256 : str, optional
            Its SHA-256 (computed from ``source`` when not given).
        l_m : float, optional
            Lever arm l of V(8) [m], from the recording's sidecar.

        Returns
        -------
        dict
            JSON-ready; see ``docs/formats.md`` for every field.
        """
        from armweight.io.params import SCHEMA_VERSION

        def block(fit):
            out = {
                "m_eq_kg": fit.m_eq_kg,
                "ci95": {"m_eq_kg": list(fit.ci95["m_eq_kg"])},
                "mae_N": fit.mae_N,
                "rmse_N": fit.rmse_N,
                "residual_scale_N": fit.residual_scale_N,
                "n_poses": fit.n_poses,
                "success": fit.success,
            }
            if fit.model == "jm":
                out["phi_rad"] = fit.phi_rad
                out["phi_order"] = fit.phi_order
                out["phi_poly_rad"] = list(fit.phi_coeffs_rad)
                out["ci95"]["phi_rad"] = list(fit.ci95["phi_c0"])
                out["ci95"]["phi_poly_rad"] = [list(fit.ci95[n]) for n in fit.param_names[1:]]
            return out

        fit = self.fit
        params = {
            "schema_version": SCHEMA_VERSION,
            "kind": "sagittal_weight",
            "model": fit.model,
            "m_eq_kg": fit.m_eq_kg,
            "phi_rad": fit.phi_rad,
            "phi_order": fit.phi_order if fit.model == "jm" else 0,
            "phi_poly_rad": list(fit.phi_coeffs_rad) if fit.model == "jm" else [0.0],
            "ci95": block(fit)["ci95"]
            if fit.model == "jm"
            else {
                "m_eq_kg": list(fit.ci95["m_eq_kg"]),
                "phi_rad": [0.0, 0.0],
            },
            "mae_N": fit.mae_N,
            "n_poses": fit.n_poses,
            "jm": block(self.jm),
            "nojm": block(self.nojm),
            "constant": block(self.constant),
            "mae_ratio_nojm_jm": self.mae_ratio if np.isfinite(self.mae_ratio) else None,
            "l_m": l_m,
            "g_m_s2": fit.g,
            "fit": {
                "method": "scipy.optimize.least_squares (trf), analytic Jacobian",
                "loss": "soft_l1" if fit.robust else "linear",
                "ci_method": fit.ci_method,
                "dof": fit.dof,
                "n_samples": fit.n_samples,
            },
            "order_selection": self.order_selection.to_dict(orient="records"),
            "holds": {"method": self.holds.method, **self.holds.settings},
            "poses": [
                {
                    "hold": int(row.hold),
                    "n_samples": int(row.n_samples),
                    "q_rad": float(row.q_mean_rad),
                    "F_N": float(row.F_mean_N),
                    "F_pred_N": float(row.F_pred_N),
                    "residual_N": float(row.residual_N),
                    "outlier": bool(row.outlier),
                }
                for row in fit.poses.itertuples(index=False)
            ],
            "warnings": list(self.warnings),
            "units": {
                "m_eq_kg": "kg",
                "phi_rad": "rad, phi_h(q) = sum_k phi_poly_rad[k] q^k",
                "mae_N": "N",
                "l_m": "m",
                "q": "rad from the horizontal, positive up",
                "F": "N, positive when the robot carries weight (V(7))",
            },
            "provenance": recording_provenance(source, sha256),
        }
        return params


def identify_sagittal(
    recording,
    *,
    model="jm",
    phi_order=0,
    robust=False,
    ci="pose",
    use_labels=True,
    criterion="bic",
    hold_settings=None,
) -> SagittalIdentification:
    """Identify (m_eq, φ_h) from a calibration recording, V(10)–V(11).

    Parameters
    ----------
    recording : Recording
        A sagittal calibration (robot holding poses, user relaxed).
    model : {"jm", "nojm"}, optional
        The model reported as ``fit``; both are always fitted.
    phi_order : {0, 1, 2, "auto"}, optional
        Order of φ_h(q); ``"auto"`` picks among 0, 1, 2 by ``criterion``.
    robust : bool, optional
        Soft-L1 loss (see :func:`fit_sagittal`).
    ci : {"pose", "cluster"}, optional
        Uncertainty method (see the module notes).
    use_labels : bool, optional
        Use ``pose`` labels when the recording has them.
    criterion : {"bic", "aic"}, optional
        Criterion for ``phi_order="auto"``.
    hold_settings : dict, optional
        Passed to :func:`~armweight.identify.detect_holds`.

    Returns
    -------
    SagittalIdentification

    Raises
    ------
    IdentificationError
        Fewer than 4 holds, holds spanning less than 30°, or a force of the wrong sign.
    """
    if phi_order not in (0, 1, 2, "auto"):
        raise IdentificationError(f"phi_order must be 0, 1, 2 or 'auto', got {phi_order!r}")
    if criterion not in ("bic", "aic"):
        raise IdentificationError(f"criterion must be 'bic' or 'aic', got {criterion!r}")
    settings = hold_settings or {}
    holds = find_holds(recording, use_labels=use_labels, **settings)
    name = recording.name
    if holds.n_holds < _MIN_HOLDS:
        if holds.method == "labels" and not np.any(recording.pose >= 0):
            hint = "the pose column has no held pose (all −1): pass --no-labels to detect holds"
        elif holds.method == "labels":
            hint = "record static poses (V: 20 poses of 5 s)"
        else:
            min_hold = holds.settings["min_hold_s"]
            hint = (
                f"holds are still periods of at least {min_hold:g} s; record static poses "
                "(V: 20 poses of 5 s) or relax --velocity-threshold"
            )
        if holds.n_trimmed_away:
            hint += f"; {holds.n_trimmed_away} more were shorter than the trims"
        raise IdentificationError(
            f"{name}: found {holds.n_holds} hold(s), need at least {_MIN_HOLDS}; {hint}"
        )
    if holds.span_rad < _MIN_SPAN_RAD:
        raise IdentificationError(
            f"{name}: the holds span {np.rad2deg(holds.span_rad):.1f}°, need at least 30° to "
            "separate m_eq from φ_h; spread the poses over the elbow range (V: 125°)"
        )
    if holds.table["F_mean_N"].mean() <= 0:
        raise IdentificationError(
            f"{name}: the mean force in the holds is not positive; F must be positive when the "
            "robot carries the arm (V(7) sign): negate the F column if it is reversed"
        )
    q, F, hold = recording.q, recording.F, holds.sample_hold
    common = {"robust": robust, "ci": ci}
    # An order needs at least two holds beyond its parameters (m_eq, c0..ck) for its interval.
    feasible = [k for k in (0, 1, 2) if holds.n_holds >= k + 4]
    if phi_order == "auto":
        orders = tuple(feasible)
    else:
        orders = tuple(sorted({0, phi_order}))
    try:
        fits = {k: fit_sagittal(q, F, hold, model="jm", phi_order=k, **common) for k in orders}
        nojm = fit_sagittal(q, F, hold, model="nojm", **common)
    except IdentificationError as error:
        raise IdentificationError(f"{name}: {error}") from None
    if phi_order == "auto":
        chosen = min(orders, key=lambda k: getattr(fits[k], criterion))
    else:
        chosen = phi_order
    selection = pd.DataFrame(
        {
            "phi_order": list(orders),
            "n_params": [fits[k].params.size for k in orders],
            "mae_N": [fits[k].mae_N for k in orders],
            "aic": [fits[k].aic for k in orders],
            "bic": [fits[k].bic for k in orders],
            "selected": [k == chosen for k in orders],
        }
    )
    jm = fits[chosen]
    selected = jm if model == "jm" else nojm
    warnings = []
    for label, f in (("JM", jm), ("no-JM", nojm)):
        if f.at_bound:
            warnings.append(f"{label} fit: an estimate is on its bound ({f.message}); CIs invalid")
        elif not f.success:
            warnings.append(f"{label} fit did not converge: {f.message}")
    # Lack of fit: the hold means should follow V(7) closely over a 30°+ range.
    spread = float(np.sum((jm.poses["F_mean_N"] - jm.poses["F_mean_N"].mean()) ** 2))
    explained = 1.0 - float(np.sum(jm.poses["residual_N"] ** 2)) / spread if spread > 0 else 0.0
    if explained < _MIN_EXPLAINED:
        warnings.append(
            f"the weight model explains only {100 * explained:.0f} % of the variation of the "
            "hold forces: is this a relaxed calibration with the arm in the cuff?"
        )
    if not _PLAUSIBLE_M_EQ[0] <= jm.m_eq_kg <= _PLAUSIBLE_M_EQ[1]:
        warnings.append(
            f"m_eq = {jm.m_eq_kg:.2f} kg is implausible for a forearm and hand "
            f"(V Table 4: 1.93 ± 0.26 kg); check the force's units and the sensor bias"
        )
    flagged = jm.poses.loc[jm.poses["outlier"]]
    if len(flagged):
        where = ", ".join(
            f"hold {int(h)} at {np.rad2deg(qm):.1f}° ({res:+.2f} N)"
            for h, qm, res in flagged[["hold", "q_mean_rad", "residual_N"]].itertuples(index=False)
        )
        hint = "down-weighted by --robust" if robust else "rerun with --robust to down-weight"
        warnings.append(f"outlying pose(s): {where}; was the user relaxed? ({hint})")
    return SagittalIdentification(
        fit=selected,
        jm=jm,
        nojm=nojm,
        constant=fits[0],
        order_selection=selection,
        holds=holds,
        warnings=warnings,
    )
