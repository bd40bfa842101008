"""Dunnett (all vs a reference) and all-pairs contrasts inside a mixed model, J's post-hoc.

J compares every method with a reference inside the model of J(11), adjusting for multiplicity
through the joint multivariate-t distribution of the contrasts (Holm as well).
"""

import itertools
import math

import numpy as np
import pandas as pd
from scipy import optimize, stats

from armweight.errors import ArmweightError
from armweight.evaluate.statistics._common import _holm
from armweight.evaluate.statistics._mixed import MixedModelResult

__all__ = ["dunnett_contrasts"]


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
    >>> from armweight.evaluate.statistics import mixed_model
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
