"""Statistics of both papers as tidy tables: paired tests, repeated-measures ANOVA, mixed models.

V (sections 2.1 and 2.3.2, "Statistical analysis") compares conditions within participants:
a paired t-test, a repeated-measures ANOVA (one- and two-way) with the Greenhouse–Geisser
correction and η², then Bonferroni-corrected pairwise t-tests. Those post-hoc tests must be
**paired**: the participants are the same in every condition (:func:`pairwise_paired`).
J ("Statistical methods", J(11)) fits ``MEI ~ method + pose + (1|subject)``, tests each effect
by a likelihood-ratio χ² of maximum-likelihood fits and compares every method with a reference
inside the model (Dunnett, with Holm as well): :func:`mixed_model` and
:func:`dunnett_contrasts`.

Every function returns a :class:`pandas.DataFrame` (or, for the mixed model, an object holding
them) with one fixed column vocabulary; nothing is rounded.

=============  ==================================================================================
column         meaning
=============  ==================================================================================
``Source``     the effect tested (a factor name, ``"A * B"`` for an interaction)
``Contrast``   the factor whose levels are compared; ``A``, ``B`` the levels (difference A − B)
``n``          number of subjects
``SS``, ``MS`` sum of squares and mean square of an effect; ``SS_error`` its error term
``T``, ``F``   t and F statistics; ``chi2`` a likelihood-ratio χ² statistic
``dof``        degrees of freedom of ``T`` or ``chi2``; ``ddof1``, ``ddof2`` those of ``F``
``p_val``      unadjusted two-sided p-value
``eps``        Greenhouse–Geisser ε; ``p_GG`` the p-value with both F dofs multiplied by ε
``np2``        partial η² = SS / (SS + SS_error) — the η² that V reports
``ng2``        generalised η² (Olejnik & Algina 2003) = SS / (SS + SS_subjects + Σ SS_errors)
``mean_diff``  mean over subjects of the within-subject difference A − B
``estimate``   a model coefficient or contrast (level A − level B); ``SE`` its standard error
``CI95_low``   bounds of the 95 % confidence interval (``CI95_high``); simultaneous in
               :func:`dunnett_contrasts`
``cohen_dz``   Cohen's d_z = mean of the differences / their standard deviation
``p_adj``      p-value adjusted for multiplicity (``p_adjust`` names the method); ``p_holm``
               Holm-adjusted
=============  ==================================================================================

Input is long format: one row per observation, a subject column, one column per factor and the
dependent variable. Tests of repeated measures need every subject in every cell once; replicates
(several rows per subject and cell) are an error unless ``aggregate="mean"`` averages them.
"""

import dataclasses
import itertools
import math
import warnings
from collections.abc import Mapping

import numpy as np
import pandas as pd
from scipy import linalg, optimize, stats

from armweight.errors import ArmweightError

__all__ = [
    "MixedModelResult",
    "dunnett_contrasts",
    "mixed_model",
    "paired_ttest",
    "pairwise_paired",
    "rm_anova",
]


# ---------------------------------------------------------------------------------------------
# input checks shared by every test
# ---------------------------------------------------------------------------------------------


def _require_columns(data, columns):
    if not isinstance(data, pd.DataFrame):
        raise ArmweightError(f"statistics need a pandas DataFrame, got {type(data).__name__}")
    missing = [c for c in columns if c not in data.columns]
    if missing:
        raise ArmweightError(
            f"missing column(s) {', '.join(map(repr, missing))}; the table has "
            f"{', '.join(map(repr, map(str, data.columns)))}"
        )


def _levels(values: pd.Series) -> list:
    """Levels in the categorical order, else sorted (else in order of appearance)."""
    if isinstance(values.dtype, pd.CategoricalDtype):
        present = set(values.dropna().unique())
        return [c for c in values.cat.categories if c in present]
    unique = list(pd.unique(values.dropna()))
    try:
        return sorted(unique)
    except TypeError:
        return unique


def _as_factors(within) -> list[str]:
    factors = [within] if isinstance(within, str) else list(within)
    if not 1 <= len(factors) <= 2 or not all(isinstance(f, str) for f in factors):
        raise ArmweightError(f"within is a column name or a list of two, got {within!r}")
    if len(set(factors)) != len(factors):
        raise ArmweightError(f"within names the same factor twice: {within!r}")
    return factors


def _wide(data, *, dv, factors, subject, aggregate):
    """Subjects × cells table of ``dv`` (cells in the product order of the factor levels)."""
    _require_columns(data, [dv, subject, *factors])
    if aggregate not in (None, "mean"):
        raise ArmweightError(f"aggregate is None or 'mean', got {aggregate!r}")
    frame = data[[subject, *factors, dv]]
    if frame[[subject, *factors]].isna().any().any():
        raise ArmweightError(f"missing subject or factor labels in {[subject, *factors]}")
    values = pd.to_numeric(frame[dv], errors="coerce")
    if values.isna().any():
        raise ArmweightError(f"'{dv}' has {int(values.isna().sum())} missing or non-numeric values")
    frame = frame.assign(**{dv: values.astype(float)})
    levels = {}
    for f in factors:
        levels[f] = _levels(frame[f])
        if len(levels[f]) < 2:
            raise ArmweightError(
                f"factor '{f}' has one level ({levels[f]!r}); it needs two or more"
            )
    counts = frame.groupby([subject, *factors], observed=True)[dv].size()
    if aggregate is None and (counts > 1).any():
        where = counts[counts > 1].index[0]
        raise ArmweightError(
            f"{int((counts > 1).sum())} cell(s) have several rows per subject (first: {where}); "
            "pass aggregate='mean' to average them"
        )
    cells = frame.groupby([subject, *factors], observed=True)[dv].mean()
    columns = pd.MultiIndex.from_product([levels[f] for f in factors], names=factors)
    wide = cells.unstack(factors) if len(factors) > 1 else cells.unstack(factors[0])
    wide = wide.reindex(columns=columns if len(factors) > 1 else columns.get_level_values(0))
    if wide.isna().any().any():
        subj, cell = next(
            (s, c) for s, row in wide.iterrows() for c, v in row.items() if pd.isna(v)
        )
        raise ArmweightError(
            f"unbalanced design: subject {subj!r} has no observation in cell {cell!r}; repeated "
            "measures need every subject in every cell"
        )
    if len(wide) < 2:
        raise ArmweightError(f"repeated measures need at least two subjects, got {len(wide)}")
    return wide, levels


def _orthonormal_contrasts(k: int) -> np.ndarray:
    """k × (k − 1) orthonormal basis of the contrasts (columns orthogonal to the ones vector)."""
    return linalg.null_space(np.ones((1, k)))


# ---------------------------------------------------------------------------------------------
# paired t-tests
# ---------------------------------------------------------------------------------------------


def _paired_row(x: np.ndarray, y: np.ndarray) -> dict:
    d = x - y
    n = d.size
    mean = float(d.mean())
    sd = float(d.std(ddof=1))
    if not sd > 0:
        raise ArmweightError("the paired differences are all equal; the t statistic is undefined")
    se = sd / math.sqrt(n)
    T = mean / se
    dof = n - 1
    half = stats.t.ppf(0.975, dof) * se
    return {
        "n": n,
        "mean_diff": mean,
        "SE": se,
        "T": T,
        "dof": float(dof),
        "p_val": float(2 * stats.t.sf(abs(T), dof)),
        "CI95_low": mean - half,
        "CI95_high": mean + half,
        "cohen_dz": mean / sd,
    }


def paired_ttest(data, *, dv, within, subject, a=None, b=None, aggregate=None) -> pd.DataFrame:
    """Paired t-test of level ``a`` against level ``b`` of a within-subject factor.

    Parameters
    ----------
    data : pandas.DataFrame
        Long format: one row per subject and level.
    dv, within, subject : str
        Columns of the dependent variable, the factor and the subject identifier.
    a, b : optional
        The two levels compared (difference ``a − b``); default the two levels of a factor that
        has exactly two.
    aggregate : {None, "mean"}
        ``None``: one row per subject and level is required; ``"mean"`` averages replicates.

    Returns
    -------
    pandas.DataFrame
        One row: ``Contrast, A, B, n, mean_A, mean_B, mean_diff, SE, T, dof, p_val, CI95_low,
        CI95_high, cohen_dz``.

    Notes
    -----
    With the differences ``d_i = a_i − b_i`` of ``n`` subjects, ``T = mean(d) / (sd(d)/√n)``
    with ``n − 1`` degrees of freedom, two-sided; the CI is that of ``mean(d)``;
    ``d_z = mean(d) / sd(d)`` (Cohen 1988, ch. 2.3). V uses this test for the fits with and
    without joint misalignment (V section 2.1, "Statistical analysis").

    References
    ----------
    .. [1] Verdel D. et al., 2021, doi:10.1186/s12984-021-00823-7.
    .. [2] Cohen J., 1988, *Statistical Power Analysis for the Behavioral Sciences*, 2nd ed.

    Examples
    --------
    >>> import pandas as pd
    >>> d = pd.DataFrame({"subject": [1, 1, 2, 2, 3, 3, 4, 4],
    ...                   "fit": ["JM", "noJM"] * 4,
    ...                   "rmse": [1.0, 1.6, 1.2, 1.5, 0.9, 1.7, 1.1, 1.3]})
    >>> r = paired_ttest(d, dv="rmse", within="fit", subject="subject")
    >>> print(f"{r.mean_diff[0]:.3f} {r['T'][0]:.2f} {r.dof[0]:.0f}")
    -0.475 -3.45 3
    """
    wide, levels = _wide(data, dv=dv, factors=[within], subject=subject, aggregate=aggregate)
    names = levels[within]
    if a is None and b is None:
        if len(names) != 2:
            raise ArmweightError(
                f"factor '{within}' has {len(names)} levels {names!r}; name the two compared "
                "with a= and b="
            )
        a, b = names
    for level in (a, b):
        if level not in names:
            raise ArmweightError(f"level {level!r} is not among the levels {names!r} of '{within}'")
    if a == b:
        raise ArmweightError(f"a and b are the same level {a!r}")
    x, y = wide[a].to_numpy(), wide[b].to_numpy()
    row = {"Contrast": within, "A": a, "B": b}
    row |= _paired_row(x, y)
    row = {**row, "mean_A": float(x.mean()), "mean_B": float(y.mean())}
    order = ["Contrast", "A", "B", "n", "mean_A", "mean_B", "mean_diff", "SE", "T", "dof"]
    order += ["p_val", "CI95_low", "CI95_high", "cohen_dz"]
    return pd.DataFrame([row])[order]


def _holm(p: np.ndarray) -> np.ndarray:
    """Holm's step-down adjustment (Holm 1979)."""
    p = np.asarray(p, float)
    m = p.size
    order = np.argsort(p, kind="stable")
    stepped = np.maximum.accumulate((m - np.arange(m)) * p[order])
    out = np.empty(m)
    out[order] = np.minimum(stepped, 1.0)
    return out


def _adjust(p: np.ndarray, method: str) -> np.ndarray:
    if method == "bonf":
        return np.minimum(np.asarray(p) * len(p), 1.0)
    if method == "holm":
        return _holm(p)
    if method == "none":
        return np.asarray(p, float)
    raise ArmweightError(f"padjust is 'bonf', 'holm' or 'none', got {method!r}")


def pairwise_paired(data, *, dv, within, subject, padjust="bonf", aggregate=None) -> pd.DataFrame:
    """Paired t-tests between every pair of levels, adjusted for multiplicity (V's post-hoc).

    Parameters
    ----------
    data : pandas.DataFrame
        Long format.
    dv, within, subject : str
        Columns of the dependent variable, the within-subject factor and the subject.
    padjust : {"bonf", "holm", "none"}
        Multiplicity adjustment over the ``k(k − 1)/2`` comparisons (V: Bonferroni).
    aggregate : {None, "mean"}
        ``"mean"`` averages the rows of a subject within a level first — a post-hoc test of a
        main effect in a two-way design ("better than BC overall", V section 3.2) compares these
        marginal means.

    Returns
    -------
    pandas.DataFrame
        One row per pair ``A < B`` in level order: ``Contrast, A, B, n, mean_diff, SE, T, dof,
        p_val, p_adj, p_adjust, CI95_low, CI95_high, cohen_dz``. The CIs are per comparison
        (not adjusted).

    Notes
    -----
    The tests are paired (the same subjects in every level), as the design demands: V's own
    analysis ran unpaired tests on these within-subject data, which ignores the between-subject
    variance shared by the conditions. Bonferroni: ``p_adj = min(1, m · p_val)`` for ``m``
    comparisons; Holm (1979) is the step-down version. Equal to pingouin's
    ``pairwise_tests(..., within=within, subject=subject)`` for one factor.

    References
    ----------
    .. [1] Holm S., 1979, A simple sequentially rejective multiple test procedure,
       *Scand. J. Stat.* 6(2), 65–70.
    .. [2] Vallat R., 2018, Pingouin: statistics in Python, doi:10.21105/joss.01026.

    Examples
    --------
    >>> import pandas as pd
    >>> d = pd.DataFrame({"subject": [1, 2, 3, 4] * 3,
    ...                   "law": ["BC"] * 4 + ["FFTF"] * 4 + ["FFCM"] * 4,
    ...                   "mae": [3.1, 2.8, 3.5, 3.0, 2.2, 2.1, 2.9, 2.3, 1.5, 1.7, 2.0, 1.4]})
    >>> r = pairwise_paired(d, dv="mae", within="law", subject="subject")
    >>> r[["A", "B"]].values.tolist()
    [['BC', 'FFCM'], ['BC', 'FFTF'], ['FFCM', 'FFTF']]
    >>> bool((r.p_adj == (3 * r.p_val).clip(upper=1)).all())
    True
    """
    wide, levels = _wide(data, dv=dv, factors=[within], subject=subject, aggregate=aggregate)
    rows = []
    for a, b in itertools.combinations(levels[within], 2):
        row = {"Contrast": within, "A": a, "B": b}
        rows.append(row | _paired_row(wide[a].to_numpy(), wide[b].to_numpy()))
    table = pd.DataFrame(rows)
    table["p_adj"] = _adjust(table["p_val"].to_numpy(), padjust)
    table["p_adjust"] = padjust
    order = ["Contrast", "A", "B", "n", "mean_diff", "SE", "T", "dof", "p_val", "p_adj"]
    order += ["p_adjust", "CI95_low", "CI95_high", "cohen_dz"]
    return table[order]


# ---------------------------------------------------------------------------------------------
# repeated-measures ANOVA
# ---------------------------------------------------------------------------------------------


def rm_anova(data, *, dv, within, subject, aggregate=None) -> pd.DataFrame:
    """One- or two-way repeated-measures ANOVA with Greenhouse–Geisser correction and η².

    Parameters
    ----------
    data : pandas.DataFrame
        Long format, every subject observed once in every cell (balanced, complete).
    dv, subject : str
        Columns of the dependent variable and the subject identifier.
    within : str or list of two str
        The within-subject factor(s).
    aggregate : {None, "mean"}
        ``None``: replicates in a cell are an error; ``"mean"`` averages them.

    Returns
    -------
    pandas.DataFrame
        One row per effect (``A``; or ``A``, ``B``, ``A * B``): ``Source, SS, SS_error, ddof1,
        ddof2, MS, F, p_val, eps, p_GG, np2, ng2, n``.

    Notes
    -----
    Each effect is tested through its orthonormal contrasts ``C`` (``k × q``, ``q`` = effect
    dof): for the subjects × cells matrix ``Y``, ``Z = Y C``; ``SS = n ‖mean(Z)‖²``,
    ``SS_error = ‖Z − mean(Z)‖²``, ``F = (SS/q) / (SS_error/(q(n − 1)))``. For two factors,
    ``C`` is ``H_A ⊗ 1/√k_B`` for A, ``1/√k_A ⊗ H_B`` for B and ``H_A ⊗ H_B`` for the
    interaction (``H`` orthonormal contrasts), as in R, SPSS and pingouin. This is the
    univariate mixed-model ANOVA (statsmodels ``AnovaRM``), written so that every effect has its
    own error term and its own sphericity estimate.

    Greenhouse–Geisser ε = tr(S)² / (q · tr(S²)) with ``S`` the covariance of ``Z``
    (Greenhouse & Geisser 1959, Box 1954); ``p_GG`` is F's p-value with dofs ``ε·ddof1`` and
    ``ε·ddof2``. ε = 1 exactly for one-dof effects. ``np2`` is the partial η² (V's η²: its
    F(2,36) = 36.7 with η² = 0.67 and F(3,54) = 553 with η² = 0.97 are partial η²);
    ``ng2`` the generalised η², comparable across designs (Bakeman 2005).

    References
    ----------
    .. [1] Greenhouse S.W., Geisser S., 1959, On methods in the analysis of profile data,
       *Psychometrika* 24, 95–112, doi:10.1007/BF02289823.
    .. [2] Box G.E.P., 1954, *Ann. Math. Statist.* 25(3), 484–498, doi:10.1214/aoms/1177728717.
    .. [3] Olejnik S., Algina J., 2003, *Psychol. Methods* 8(4), 434–447,
       doi:10.1037/1082-989X.8.4.434.
    .. [4] Bakeman R., 2005, *Behav. Res. Methods* 37(3), 379–384, doi:10.3758/BF03192707.

    Examples
    --------
    >>> import pandas as pd
    >>> d = pd.DataFrame({"subject": [1, 2, 3, 4, 5] * 3,
    ...                   "law": ["BC"] * 5 + ["FFTF"] * 5 + ["FFCM"] * 5,
    ...                   "mae": [3.1, 2.8, 3.5, 3.0, 3.3, 2.2, 2.1, 2.9, 2.3, 2.6,
    ...                           1.5, 1.7, 2.0, 1.4, 1.9]})
    >>> r = rm_anova(d, dv="mae", within="law", subject="subject")
    >>> print(f"F({r.ddof1[0]:.0f},{r.ddof2[0]:.0f}) = {r.F[0]:.1f}, eps = {r.eps[0]:.3f}")
    F(2,8) = 160.3, eps = 0.716
    """
    factors = _as_factors(within)
    wide, levels = _wide(data, dv=dv, factors=factors, subject=subject, aggregate=aggregate)
    Y = wide.to_numpy(dtype=float)
    n, k = Y.shape
    sizes = [len(levels[f]) for f in factors]
    H = [_orthonormal_contrasts(s) for s in sizes]
    if len(factors) == 1:
        effects = [(factors[0], H[0])]
    else:
        mean_a = np.full((sizes[0], 1), 1 / math.sqrt(sizes[0]))
        mean_b = np.full((sizes[1], 1), 1 / math.sqrt(sizes[1]))
        effects = [
            (factors[0], np.kron(H[0], mean_b)),
            (factors[1], np.kron(mean_a, H[1])),
            (f"{factors[0]} * {factors[1]}", np.kron(H[0], H[1])),
        ]
    ss_subjects = k * float(((Y.mean(axis=1) - Y.mean()) ** 2).sum())
    rows = []
    for source, C in effects:
        Z = Y @ C
        q = C.shape[1]
        zbar = Z.mean(axis=0)
        ss = n * float(zbar @ zbar)
        ss_error = float(((Z - zbar) ** 2).sum())
        if not ss_error > 0:
            raise ArmweightError(f"no within-subject variability for '{source}': F is undefined")
        ddof1, ddof2 = q, q * (n - 1)
        F = (ss / ddof1) / (ss_error / ddof2)
        S = np.atleast_2d(np.cov(Z, rowvar=False))
        eps = 1.0 if q == 1 else float(np.trace(S) ** 2 / (q * np.trace(S @ S)))
        rows.append(
            {
                "Source": source,
                "SS": ss,
                "SS_error": ss_error,
                "ddof1": float(ddof1),
                "ddof2": float(ddof2),
                "MS": ss / ddof1,
                "F": F,
                "p_val": float(stats.f.sf(F, ddof1, ddof2)),
                "eps": eps,
                "p_GG": float(stats.f.sf(F, eps * ddof1, eps * ddof2)),
                "np2": ss / (ss + ss_error),
                "n": n,
            }
        )
    table = pd.DataFrame(rows)
    table["ng2"] = table["SS"] / (table["SS"] + ss_subjects + table["SS_error"].sum())
    order = ["Source", "SS", "SS_error", "ddof1", "ddof2", "MS", "F", "p_val", "eps", "p_GG"]
    return table[[*order, "np2", "ng2", "n"]]


# ---------------------------------------------------------------------------------------------
# linear mixed model, J(11)
# ---------------------------------------------------------------------------------------------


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
    fixed = (fixed,) if isinstance(fixed, str) else tuple(fixed)
    if not fixed or not all(isinstance(f, str) for f in fixed) or len(set(fixed)) != len(fixed):
        raise ArmweightError(f"fixed is a sequence of distinct column names, got {fixed!r}")
    _require_columns(data, [dv, group, *fixed])
    frame = data[[dv, group, *fixed]]
    if frame[[group, *fixed]].isna().any().any():
        raise ArmweightError(f"missing labels in {[group, *fixed]}")
    y = pd.to_numeric(frame[dv], errors="coerce").to_numpy(dtype=float)
    if np.isnan(y).any():
        raise ArmweightError(f"'{dv}' has {int(np.isnan(y).sum())} missing or non-numeric values")
    levels, refs = {}, {}
    if reference is None:
        wanted = {}
    elif isinstance(reference, Mapping):
        wanted = dict(reference)
        unknown = set(wanted) - set(fixed)
        if unknown:
            raise ArmweightError(f"reference names factors {sorted(unknown)} not in {fixed!r}")
    else:
        wanted = {fixed[0]: reference}
    for f in fixed:
        found = _levels(frame[f])
        if len(found) < 2:
            raise ArmweightError(f"factor '{f}' has one level ({found!r}); it needs two or more")
        ref = wanted.get(f, found[0])
        if ref not in found:
            raise ArmweightError(f"reference {ref!r} is not among the levels {found!r} of '{f}'")
        levels[f] = tuple(found)
        refs[f] = ref
    groups = frame[group].to_numpy()
    n_groups = len(pd.unique(groups))
    if n_groups < 2:
        raise ArmweightError(f"a random intercept needs at least two '{group}' groups")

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
    p = X.shape[1]
    if dof is None:
        dof = float(len(y) - n_groups - (p - 1))
    dof = float(dof)
    if not dof > 0:
        raise ArmweightError(f"the model leaves {dof:g} residual degrees of freedom; need > 0")

    y_scale = float(np.std(y))
    if not y_scale > 0:
        raise ArmweightError(f"'{dv}' is constant; there is nothing to model")
    y = y / y_scale
    fit, ok, messages = _fit_mixed(y, X, groups, reml=True, label="REML")
    converged = ok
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

    full, ok, found = _fit_mixed(y, X, groups, reml=False, label="ML full")
    converged &= ok
    messages += found
    rows = []
    for f in fixed:
        keep = [c for i, c in enumerate(names) if i not in blocks[f]]
        reduced, ok, found = _fit_mixed(y, X[keep], groups, reml=False, label=f"ML without {f}")
        converged &= ok
        messages += found
        q = len(blocks[f])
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
    return MixedModelResult(
        coefficients=coefficients,
        lr_tests=pd.DataFrame(rows),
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
        converged=bool(converged),
        messages=tuple(messages),
    )


def _max_abs_cdf(x, R, dof, maxpts_per_dim):
    """P(max_i |T_i| ≤ x) for T ~ multivariate t (correlation R, dof; ∞ = normal)."""
    m = R.shape[0]
    if np.linalg.eigvalsh(R)[0] < 1e-9:
        # All-pairs contrasts are linearly dependent and scipy's integration is wrong for a
        # singular R (0.888 instead of 0.954 for 3 levels); a ridge of 1e-6 keeps the
        # probability and brings the error to about 2e-4.
        R = (R + 1e-6 * np.eye(m)) / (1 + 1e-6)
    upper = np.full(m, float(x))
    # A fixed seed for the quasi-Monte-Carlo integration makes the result a deterministic
    # function of x (needed to solve for the critical value); the integration error at
    # 10 000 points per dimension is about 1e-5.
    seed = np.random.default_rng(20200211)
    if math.isinf(dof):  # scipy's multivariate_t(df=inf) is the normal, with its own options
        dist = stats.multivariate_normal(cov=R, maxpts=maxpts_per_dim * m)
        value = dist.cdf(upper, lower_limit=-upper, rng=seed)
    else:
        dist = stats.multivariate_t(shape=R, df=dof)
        value = dist.cdf(upper, lower_limit=-upper, maxpts=maxpts_per_dim * m, random_state=seed)
    return float(np.clip(value, 0.0, 1.0))


def dunnett_contrasts(
    result,
    *,
    factor="method",
    reference=None,
    comparisons="reference",
    dof=None,
    maxpts_per_dim=10_000,
) -> pd.DataFrame:
    """Dunnett (all vs a reference) or all-pairs contrasts inside a mixed model, J's post-hoc.

    Parameters
    ----------
    result : MixedModelResult
        The output of :func:`mixed_model`.
    factor : str
        The factor whose levels are compared (one of ``result.fixed``).
    reference : optional
        The level every other is compared with; default the model's reference of ``factor``.
    comparisons : {"reference", "pairwise"}
        ``"reference"``: every level − ``reference`` (Dunnett 1955); ``"pairwise"``: every pair
        ``A − B``, ``A`` before ``B`` in level order (Tukey-type, multcomp's ``"Tukey"``).
    dof : float, optional
        Degrees of freedom of the multivariate t; default ``result.dof`` (see
        :func:`mixed_model`); ``math.inf`` uses the multivariate normal, which is what multcomp
        does for lme4 fits and so what J computed.
    maxpts_per_dim : int
        Quasi-Monte-Carlo points per dimension for the multivariate-t integral.

    Returns
    -------
    pandas.DataFrame
        One row per contrast: ``Contrast, A, B, estimate, SE, T, dof, p_val, p_adj, p_holm,
        CI95_low, CI95_high, t_crit``. ``estimate`` is the difference of the model means of
        levels ``A`` and ``B`` (at any level of the other factors); ``p_adj`` the single-step
        multivariate-t adjusted p-value; ``p_holm`` Holm's adjustment of ``p_val`` (as J did);
        the CIs are simultaneous 95 % intervals ``estimate ± t_crit · SE``.

    Notes
    -----
    For a contrast vector ``c`` on the REML fixed effects ``β`` with covariance ``V``, the
    estimate is ``c'β`` and its SE ``√(c'Vc)`` (Hothorn, Bretz & Westfall 2008). With ``K`` the
    matrix of the ``m`` contrasts, ``T = Kβ / SE`` is approximately multivariate t with the
    correlation ``R`` of ``KVKᵀ``. The adjusted p-value of contrast ``j`` is
    ``1 − P(max_i |T_i| ≤ |t_j|)`` and ``t_crit`` solves ``P(max_i |T_i| ≤ t_crit) = 0.95``.
    The probabilities are integrated by ``scipy.stats.multivariate_t`` (Genz–Bretz
    quasi-Monte Carlo, error about 1e-5, seeded so that results are reproducible; about 2e-4
    for ``"pairwise"``, whose correlation matrix is singular and is regularised); ``p_adj``
    is then kept within its exact bounds ``[p_val, min(1, m · p_val)]``, so that it is exact for
    a single contrast and does not lose its digits for tiny p-values. The marginal p-values
    ``p_val`` use the same t.

    References
    ----------
    .. [1] Dunnett C.W., 1955, A multiple comparison procedure for comparing several treatments
       with a control, *J. Am. Stat. Assoc.* 50(272), 1096–1121, doi:10.2307/2281208.
    .. [2] Hothorn T., Bretz F., Westfall P., 2008, Simultaneous inference in general
       parametric models, *Biom. J.* 50(3), 346–363, doi:10.1002/bimj.200810425.
    .. [3] Genz A., Bretz F., 2009, *Computation of Multivariate Normal and t Probabilities*,
       doi:10.1007/978-3-642-01689-9.

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> rng = np.random.default_rng(1)
    >>> d = pd.DataFrame([(s, m, p) for s in range(8) for m in ("Average", "Equilibrium", "Full")
    ...                   for p in ("P1", "P2", "P3")], columns=["subject", "method", "pose"])
    >>> d["MEI"] = (0.3 - 0.1 * (d.method == "Equilibrium") + rng.normal(0, 0.05, 8)[d.subject]
    ...             + rng.normal(0, 0.03, len(d)))
    >>> c = dunnett_contrasts(mixed_model(d), reference="Equilibrium")
    >>> c[["A", "B"]].values.tolist()
    [['Average', 'Equilibrium'], ['Full', 'Equilibrium']]
    >>> bool((c.p_adj >= c.p_val).all() and (c.CI95_low > 0).all())
    True
    """
    if not isinstance(result, MixedModelResult):
        raise ArmweightError(
            f"dunnett_contrasts needs the result of mixed_model, got {type(result).__name__}"
        )
    if factor not in result.fixed:
        raise ArmweightError(f"factor {factor!r} is not in the model's {result.fixed!r}")
    levels = list(result.levels[factor])
    model_ref = result.reference[factor]
    if reference is None:
        reference = model_ref
    if reference not in levels:
        raise ArmweightError(
            f"reference {reference!r} is not among the levels {levels!r} of '{factor}'"
        )
    if comparisons == "reference":
        pairs = [(level, reference) for level in levels if level != reference]
    elif comparisons == "pairwise":
        pairs = list(itertools.combinations(levels, 2))
    else:
        raise ArmweightError(f"comparisons is 'reference' or 'pairwise', got {comparisons!r}")
    dof = result.dof if dof is None else float(dof)
    if not dof > 0:
        raise ArmweightError(f"dof must be > 0, got {dof!r}")
    if not isinstance(maxpts_per_dim, int | np.integer) or maxpts_per_dim < 100:
        raise ArmweightError(f"maxpts_per_dim is an integer ≥ 100, got {maxpts_per_dim!r}")

    names = list(result.beta.index)
    beta = result.beta.to_numpy()
    V = result.cov_beta.to_numpy()

    def unit(level):
        e = np.zeros(len(beta))
        if level != model_ref:
            e[names.index(result.term(factor, level))] = 1.0
        return e

    K = np.array([unit(a) - unit(b) for a, b in pairs])
    estimate = K @ beta
    cov = K @ V @ K.T
    se = np.sqrt(np.diag(cov))
    R = cov / np.outer(se, se)
    T = estimate / se
    p_val = 2 * stats.t.sf(np.abs(T), dof)
    m = len(pairs)
    p_adj = np.array([1.0 - _max_abs_cdf(abs(t), R, dof, maxpts_per_dim) for t in T])
    # The exact value lies between the single-test and the Bonferroni p-values (P(max|T| > t)
    # is at least P(|T_j| > t) and at most the sum); clipping removes integration noise where
    # 1 − cdf loses its digits (tiny p) and makes m = 1 exact.
    p_adj = np.clip(p_adj, p_val, np.minimum(m * p_val, 1.0))
    single = stats.t.ppf(0.975, dof)
    bonferroni = stats.t.ppf(1 - 0.025 / m, dof)
    if m == 1:
        t_crit = float(single)
    else:
        t_crit = optimize.brentq(
            lambda x: _max_abs_cdf(x, R, dof, maxpts_per_dim) - 0.95,
            0.99 * single,
            1.01 * bonferroni,
            xtol=1e-4,
        )
        t_crit = float(np.clip(t_crit, single, bonferroni))
    return pd.DataFrame(
        {
            "Contrast": factor,
            "A": [a for a, _ in pairs],
            "B": [b for _, b in pairs],
            "estimate": estimate,
            "SE": se,
            "T": T,
            "dof": dof,
            "p_val": p_val,
            "p_adj": p_adj,
            "p_holm": _holm(p_val),
            "CI95_low": estimate - t_crit * se,
            "CI95_high": estimate + t_crit * se,
            "t_crit": t_crit,
        }
    )
