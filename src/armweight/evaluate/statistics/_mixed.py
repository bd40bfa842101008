"""Linear mixed model with a random intercept per subject, J(11), and LR tests of its effects.

J ("Statistical methods") fits ``MEI ~ method + pose + (1|subject)`` and tests each effect by a
likelihood-ratio χ² of maximum-likelihood fits; the REML estimates and their covariance feed
the Dunnett contrasts of :mod:`armweight.evaluate.statistics._dunnett`.
"""

import dataclasses
import math
import warnings
from collections.abc import Mapping

import numpy as np
import pandas as pd
from scipy import stats

from armweight.errors import ArmweightError
from armweight.evaluate.statistics._common import (
    _factor_levels,
    _require_columns,
    _require_residual,
)

__all__ = ["MixedModelResult", "mixed_model"]


@dataclasses.dataclass(frozen=True)
class MixedModelResult:
    """A fitted ``dv ~ factors + (1|group)`` model (see :func:`mixed_model`).

    Attributes
    ----------
    coefficients : pandas.DataFrame
        REML fixed effects: ``term, estimate, SE, T, dof, p_val, CI95_low, CI95_high``.
    lr_tests : pandas.DataFrame
        One row per factor: ``Source, chi2, dof, p_val, llf_full, llf_reduced`` (ML fits).
    beta : pandas.Series
        REML fixed effects, indexed by term (``"Intercept"``, ``"method[Full]"``, ...).
    cov_beta : pandas.DataFrame
        Their covariance matrix (term × term).
    fit : statsmodels MixedLMResults
        The REML fit, of ``dv / y_scale`` (see Notes of :func:`mixed_model`).
    y_scale : float
        The standard deviation of ``dv`` by which it was divided before fitting.
    dv, group : str
        Dependent variable and grouping (subject) column.
    fixed : tuple of str
        The factors.
    levels : dict
        Factor → tuple of its levels (categorical order, else sorted).
    reference : dict
        Factor → its reference level (absorbed into the intercept).
    dof : float
        Degrees of freedom of the t statistics (``math.inf``: normal).
    n_obs, n_groups : int
        Observations and groups.
    var_group, var_resid : float
        REML variance of the random intercept and of the residual.
    converged : bool
        Every fit (REML and the ML fits of the LR tests) converged.
    messages : tuple of str
        Warnings raised by statsmodels (convergence, boundary, singular random-effects
        covariance), prefixed with the fit they came from.
    """

    coefficients: pd.DataFrame
    lr_tests: pd.DataFrame
    beta: pd.Series
    cov_beta: pd.DataFrame
    fit: object
    y_scale: float
    dv: str
    group: str
    fixed: tuple
    levels: dict
    reference: dict
    dof: float
    n_obs: int
    n_groups: int
    var_group: float
    var_resid: float
    converged: bool
    messages: tuple

    def term(self, factor, level) -> str:
        """Name of the coefficient of ``level`` of ``factor`` (e.g. ``"method[Full]"``)."""
        return f"{factor}[{level}]"


def _fit_mixed(endog, exog, groups, *, reml, label):
    """Fit a random-intercept model; convergence problems are returned, never raised."""
    from statsmodels.regression.mixed_linear_model import MixedLM
    from statsmodels.tools.sm_exceptions import ModelWarning

    messages = []
    # BFGS first: on small balanced designs L-BFGS-B can step to variance parameters where
    # X'V⁻¹X is singular (numpy LinAlgError); then L-BFGS-B, then Nelder–Mead.
    for method in ("bfgs", "lbfgs", "nm"):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ModelWarning)
            try:
                fit = MixedLM(endog, exog, groups=groups).fit(reml=reml, method=[method])
            except (np.linalg.LinAlgError, ValueError) as err:
                messages.append(f"{label} ({method}): {err}")
                continue
        others = [w for w in caught if not issubclass(w.category, ModelWarning)]
        for w in others:  # not ours to hide
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        found = [f"{label} ({method}): {w.message}" for w in caught if w not in others]
        messages.extend(found)
        # A log-likelihood of ±inf is a numerical failure (a variance parameter driven to a
        # singular covariance), not a fit: try the next optimiser.
        if not np.isfinite(fit.llf):
            messages.append(f"{label} ({method}): non-finite log-likelihood {fit.llf}")
            continue
        if fit.converged and np.all(np.isfinite(fit.bse_fe)):
            return fit, True, messages
    if "fit" not in locals():
        raise ArmweightError(f"the mixed model could not be fitted: {messages[-1]}")
    return fit, False, messages


def _as_fixed(fixed) -> tuple:
    fixed = (fixed,) if isinstance(fixed, str) else tuple(fixed)
    if not fixed or not all(isinstance(f, str) for f in fixed) or len(set(fixed)) != len(fixed):
        raise ArmweightError(f"fixed is a sequence of distinct column names, got {fixed!r}")
    return fixed


def _model_frame(data, *, dv, group, fixed):
    """The model's columns of ``data`` and the dependent variable as floats."""
    _require_columns(data, [dv, group, *fixed])
    frame = data[[dv, group, *fixed]]
    if frame[[group, *fixed]].isna().any().any():
        raise ArmweightError(f"missing labels in {[group, *fixed]}")
    y = pd.to_numeric(frame[dv], errors="coerce").to_numpy(dtype=float)
    if np.isnan(y).any():
        raise ArmweightError(f"'{dv}' has {int(np.isnan(y).sum())} missing or non-numeric values")
    return frame, y


def _reference_levels(frame, fixed, reference):
    """Factor → tuple of its levels, and factor → its reference level (see :func:`mixed_model`)."""
    if reference is None:
        wanted = {}
    elif isinstance(reference, Mapping):
        wanted = dict(reference)
        unknown = set(wanted) - set(fixed)
        if unknown:
            raise ArmweightError(f"reference names factors {sorted(unknown)} not in {fixed!r}")
    else:
        wanted = {fixed[0]: reference}
    levels, refs = {}, {}
    for f in fixed:
        found = _factor_levels(frame[f], f)
        ref = wanted.get(f, found[0])
        if ref not in found:
            raise ArmweightError(f"reference {ref!r} is not among the levels {found!r} of '{f}'")
        levels[f] = tuple(found)
        refs[f] = ref
    return levels, refs


def _design(frame, fixed, levels, refs):
    """Treatment-coded design matrix, its column names and factor → indices of its columns."""
    names = ["Intercept"]
    blocks = {}
    columns = [np.ones(len(frame))]
    for f in fixed:
        blocks[f] = []
        values = frame[f].to_numpy()
        for level in levels[f]:
            if level == refs[f]:
                continue
            blocks[f].append(len(names))
            names.append(f"{f}[{level}]")
            columns.append((values == level).astype(float))
    X = pd.DataFrame(np.column_stack(columns), columns=names, index=frame.index)
    if np.linalg.matrix_rank(X.to_numpy()) < X.shape[1]:
        raise ArmweightError(f"the factors {fixed!r} are confounded: the design is rank deficient")
    return X, names, blocks


def _residual_dof(dof, *, n_obs, n_groups, n_params) -> float:
    """The dof of the t statistics: as given, else that of a fixed effect per group."""
    if dof is None:
        dof = float(n_obs - n_groups - (n_params - 1))
    dof = float(dof)
    if not dof > 0:
        raise ArmweightError(f"the model leaves {dof:g} residual degrees of freedom; need > 0")
    return dof


def _require_within_noise(y, X, groups) -> None:
    """Refuse noise-free data: the fixed-effect-per-group least squares must leave a residual."""
    dummies = pd.get_dummies(pd.Series(groups), dtype=float).to_numpy()
    design = np.column_stack([dummies, X.to_numpy()[:, 1:]])
    fitted = design @ np.linalg.lstsq(design, y, rcond=None)[0]
    ss_total = float(((y - y.mean()) ** 2).sum())
    _require_residual(float(((y - fitted) ** 2).sum()), ss_total, "the mixed model's residual")


def _coefficients(fit, names, *, y_scale, dof):
    """REML fixed effects in the units of ``dv``, their covariance and the coefficient table."""
    p = len(names)
    beta = fit.fe_params.to_numpy() * y_scale
    cov_beta = np.asarray(fit.cov_params())[:p, :p] * y_scale**2
    se = np.sqrt(np.diag(cov_beta))
    T = beta / se
    half = stats.t.ppf(0.975, dof) * se
    coefficients = pd.DataFrame(
        {
            "term": names,
            "estimate": beta,
            "SE": se,
            "T": T,
            "dof": dof,
            "p_val": 2 * stats.t.sf(np.abs(T), dof),
            "CI95_low": beta - half,
            "CI95_high": beta + half,
        }
    )
    return beta, cov_beta, coefficients


def _lr_tests(y, X, groups, *, names, blocks, y_scale):
    """LR χ² test of each factor (ML fits without its columns); the table, converged, messages."""
    full, converged, messages = _fit_mixed(y, X, groups, reml=False, label="ML full")
    rows = []
    for f, block in blocks.items():
        keep = [c for i, c in enumerate(names) if i not in block]
        reduced, ok, found = _fit_mixed(y, X[keep], groups, reml=False, label=f"ML without {f}")
        converged &= ok
        messages += found
        q = len(block)
        chi2 = 2.0 * (full.llf - reduced.llf)
        if not (np.isfinite(full.llf) and np.isfinite(reduced.llf)):
            # No optimiser found a finite likelihood: the test is undefined, not p = 1.
            chi2 = float("nan")
            converged = False
            messages.append(f"LR test of {f}: a log-likelihood is not finite; chi2 undefined")
        rows.append(
            {
                "Source": f,
                "chi2": chi2,
                "dof": q,
                "p_val": float(stats.chi2.sf(chi2, q)) if np.isfinite(chi2) else float("nan"),
                "llf_full": float(full.llf) - len(y) * math.log(y_scale),
                "llf_reduced": float(reduced.llf) - len(y) * math.log(y_scale),
            }
        )
    return pd.DataFrame(rows), converged, messages


def mixed_model(
    data, *, dv="MEI", fixed=("method", "pose"), group="subject", reference=None, dof=None
) -> MixedModelResult:
    """Linear mixed model with a random intercept per subject, J(11), and LR tests of its effects.

    Parameters
    ----------
    data : pandas.DataFrame
        Long format: one row per observation.
    dv : str
        Column of the dependent variable (J: ``MEI``).
    fixed : sequence of str
        Categorical fixed effects, additive (J(11): ``method + pose``).
    group : str
        Column of the random-intercept grouping (the subject).
    reference : None, level or mapping
        Reference level of each factor (absorbed into the intercept). ``None``: the first level
        (categorical order, else sorted); a single level applies to ``fixed[0]``; a mapping
        ``{factor: level}`` sets any of them.
    dof : float, optional
        Degrees of freedom of the t statistics of the coefficients (and the default of
        :func:`dunnett_contrasts`). Default ``n_obs − n_groups − (p − 1)``, ``p`` the number of
        fixed-effect columns with the intercept; ``math.inf`` gives Wald z statistics.

    Returns
    -------
    MixedModelResult
        Coefficients (REML), LR χ² tests (ML), variances, convergence.

    Notes
    -----
    The model is ``y_ij = x_ij'β + u_i + e_ij``, ``u_i ~ N(0, σ_u²)``, ``e_ij ~ N(0, σ²)``,
    fitted by statsmodels ``MixedLM`` with treatment (dummy) coding. Each factor is tested the
    way J did with lme4's ``anova``: the model without the factor against the full model, both
    fitted by **maximum likelihood** (``reml=False``; REML likelihoods of models with different
    fixed effects are not comparable), ``χ² = 2 (llf_full − llf_reduced)`` with as many dofs as
    columns dropped (levels − 1). Estimates and SEs come from the REML fit (lme4's default).

    The default dof is the residual dof of the same model with a fixed effect per subject. For
    within-subject contrasts in a balanced, complete design the REML estimate of σ² equals that
    model's residual mean square (as long as σ_u² > 0) and the contrast t statistic is then
    exactly t-distributed with those dofs; the normal (lme4/multcomp's z) is anti-conservative
    with few subjects. The t statistic of the intercept has fewer effective dofs (between
    subjects); it is rarely of interest.

    Noise-free data (the residual sum of squares of the model with a fixed effect per group at
    most 1e-12 of the total, i.e. rounding noise) raise :class:`~armweight.errors.ArmweightError`:
    σ² would be estimated at the optimiser's tolerance and every t statistic be ≈ 1e6.

    The model is fitted to ``dv / sd(dv)`` and the estimates scaled back (``beta``, ``cov_beta``,
    variances; the LR statistics are scale-free). Without this, statsmodels' boundary check
    (random-effect variance < 0.01 in the units of ``dv``) fires for every MEI-sized variable.
    Fitting tries BFGS, then L-BFGS-B, then Nelder–Mead; statsmodels' ``ConvergenceWarning``
    (also raised when σ_u² is estimated near the boundary 0) and other statsmodels model
    warnings (``SingularMatrixWarning`` when σ_u² = 0) are caught and reported in ``messages``
    and ``converged`` rather than escaping.

    References
    ----------
    .. [1] Just F. et al., 2020, doi:10.1186/s12984-020-0644-3, J(11).
    .. [2] Bates D., Mächler M., Bolker B., Walker S., 2015, Fitting linear mixed-effects
       models using lme4, *J. Stat. Softw.* 67(1), doi:10.18637/jss.v067.i01.
    .. [3] Pinheiro J.C., Bates D.M., 2000, *Mixed-Effects Models in S and S-PLUS*, ch. 2.4,
       doi:10.1007/b98882.

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> rng = np.random.default_rng(1)
    >>> d = pd.DataFrame([(s, m, p) for s in range(8) for m in ("Average", "Equilibrium", "Full")
    ...                   for p in ("P1", "P2", "P3")], columns=["subject", "method", "pose"])
    >>> d["MEI"] = (0.3 - 0.1 * (d.method == "Equilibrium") + rng.normal(0, 0.05, 8)[d.subject]
    ...             + rng.normal(0, 0.03, len(d)))
    >>> r = mixed_model(d)
    >>> r.lr_tests[["Source", "dof"]].values.tolist()
    [['method', 2], ['pose', 2]]
    >>> bool(r.lr_tests.p_val[0] < 1e-6), r.converged
    (True, True)
    >>> row = r.coefficients.set_index("term").loc["method[Equilibrium]"]
    >>> print(f"{row.estimate:.3f} ± {row.SE:.3f}")
    -0.090 ± 0.008
    """
    fixed = _as_fixed(fixed)
    frame, y = _model_frame(data, dv=dv, group=group, fixed=fixed)
    levels, refs = _reference_levels(frame, fixed, reference)
    groups = frame[group].to_numpy()
    n_groups = len(pd.unique(groups))
    if n_groups < 2:
        raise ArmweightError(f"a random intercept needs at least two '{group}' groups")
    X, names, blocks = _design(frame, fixed, levels, refs)
    dof = _residual_dof(dof, n_obs=len(y), n_groups=n_groups, n_params=X.shape[1])

    y_scale = float(np.std(y))
    if not y_scale > 0:
        raise ArmweightError(f"'{dv}' is constant; there is nothing to model")
    y = y / y_scale
    _require_within_noise(y, X, groups)
    fit, converged, messages = _fit_mixed(y, X, groups, reml=True, label="REML")
    beta, cov_beta, coefficients = _coefficients(fit, names, y_scale=y_scale, dof=dof)
    lr_tests, lr_converged, lr_messages = _lr_tests(
        y, X, groups, names=names, blocks=blocks, y_scale=y_scale
    )
    return MixedModelResult(
        coefficients=coefficients,
        lr_tests=lr_tests,
        beta=pd.Series(beta, index=names),
        cov_beta=pd.DataFrame(cov_beta, index=names, columns=names),
        fit=fit,
        y_scale=y_scale,
        dv=dv,
        group=group,
        fixed=fixed,
        levels=levels,
        reference=refs,
        dof=dof,
        n_obs=len(y),
        n_groups=n_groups,
        var_group=float(np.asarray(fit.cov_re)[0, 0]) * y_scale**2,
        var_resid=float(fit.scale) * y_scale**2,
        converged=bool(converged and lr_converged),
        messages=tuple(messages + lr_messages),
    )
