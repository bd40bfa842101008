"""Dunnett (all vs a reference) and all-pairs contrasts inside a mixed model, J's post-hoc.

J compares every method with a reference inside the model of J(11), adjusting for multiplicity
through the joint multivariate-t distribution of the contrasts (Holm as well).
"""

import itertools
import math

import numpy as np
import pandas as pd
from scipy import linalg, optimize, special, stats
from scipy.stats import qmc

from armweight.errors import ArmweightError
from armweight.evaluate.statistics._common import _holm
from armweight.evaluate.statistics._mixed import MixedModelResult

__all__ = ["dunnett_contrasts"]


def _staircase(R):
    """A factor ``G`` (m × r, ``R = G Gᵀ``, r = rank R) whose row i ends in column ``last[i]``.

    From the eigendecomposition of ``R`` (so a singular ``R`` — all pairs of k levels have
    rank k − 1 — is exact, no ridge) and a pivoted QR that makes ``G`` lower trapezoidal: the
    first r rows are triangular, the others are linear combinations whose constraints all fall
    on the variable of their last non-zero column.
    """
    w, U = np.linalg.eigh(R)
    keep = w > 1e-10 * w.max()
    _, upper, _ = linalg.qr((U[:, keep] * np.sqrt(w[keep])).T, pivoting=True, mode="economic")
    G = upper.T
    nonzero = np.abs(G) > 1e-12 * np.abs(G).max(axis=1, keepdims=True)
    last = G.shape[1] - 1 - np.argmax(nonzero[:, ::-1], axis=1)
    return G, last


def _outside(c, G, last, U):
    """P(max_i |(G y)_i| > c | the sample) for the Genz (1992) sequential conditioning.

    ``c`` has shape (K,), ``U`` (N, r) points of the unit cube; returns (K, N). Variable j of
    ``y ~ N(0, I)`` is drawn within the intersection of the intervals that the rows ending in
    column j allow given ``y_<j``; the product of their probabilities is the estimate, and its
    complement is accumulated as ``−expm1(Σ log1p(−e_j))`` so that small p keep their digits.
    """
    K, (N, r) = c.size, U.shape
    y = np.zeros((K, N, r))
    log_inside = np.zeros((K, N))
    bound = c[:, None, None]
    for j in range(r):
        rows = np.flatnonzero(last == j)
        shift = y[..., :j] @ G[rows, :j].T
        g = G[rows, j]
        a, b = (-bound - shift) / g, (bound - shift) / g
        lo = np.where(g > 0, a, b).max(axis=-1)
        hi = np.where(g > 0, b, a).min(axis=-1)
        p_lo = special.ndtr(lo)
        e = np.where(hi > lo, np.minimum(p_lo + special.ndtr(-hi), 1.0), 1.0)
        log_inside += np.log1p(-e)
        y[..., j] = special.ndtri(np.clip(p_lo + U[:, j] * (1.0 - e), 1e-300, 1.0 - 1e-16))
    return -np.expm1(log_inside)


def _scale_nodes(x, m, dof, n_nodes=64):
    """Nodes and weights in s = √(χ²_ν/ν) for E_s[P(max|Z| > x s)] (one node for the normal).

    Gauss–Legendre in log s over the range where the Bonferroni proxy ``min(1, 2m Φ(−xs))``
    times the density of s exceeds 1e-14 of its maximum; the true integrand lies between 1/m
    and 1 times the proxy, so the range holds its mass.
    """
    if math.isinf(dof):
        return np.ones(1), np.ones(1)
    log_s = np.linspace(math.log(1e-4), math.log(20.0), 4001)
    s = np.exp(log_s)
    density = stats.chi.logpdf(s * math.sqrt(dof), dof) + 0.5 * math.log(dof) + log_s
    proxy = np.minimum(0.0, math.log(2 * m) + special.log_ndtr(-x * s)) + density
    inside = np.flatnonzero(proxy > proxy.max() + math.log(1e-14))
    lo, hi = log_s[max(inside[0] - 1, 0)], log_s[min(inside[-1] + 1, s.size - 1)]
    t, w = np.polynomial.legendre.leggauss(n_nodes)
    u = 0.5 * (hi - lo) * t + 0.5 * (hi + lo)
    weights = (
        0.5
        * (hi - lo)
        * w
        * np.exp(stats.chi.logpdf(np.exp(u) * math.sqrt(dof), dof) + 0.5 * math.log(dof) + u)
    )
    return np.exp(u), weights


def _max_abs_sf(x, R, dof, *, rtol=0.01, n_points=None):
    """P(max_i |T_i| > x), T ~ multivariate t (correlation R, possibly singular; ∞ = normal).

    Randomised quasi-Monte Carlo (8 scrambled Sobol sequences, seeded) on :func:`_outside`,
    Gauss–Legendre over the χ scale. Points double (from 8 × 2048 to 8 × 16 384) until three
    standard errors of the 8 replicates are below half of ``rtol`` of the estimate, or
    ``n_points`` per replicate fixed (then a deterministic function of x). Returns
    (estimate, standard error).
    """
    G, last = _staircase(np.asarray(R, float))
    nodes, weights = _scale_nodes(float(x), R.shape[0], dof)
    sizes = [n_points] if n_points else [2048 * 2**i for i in range(4)]
    for size in sizes:
        reps = []
        for rep in range(8):
            U = qmc.Sobol(G.shape[1], scramble=True, seed=20200211 + rep).random(size)
            reps.append(weights @ _outside(float(x) * nodes, G, last, U).mean(axis=1))
        est, se = float(np.mean(reps)), float(np.std(reps, ddof=1) / math.sqrt(8))
        if 6 * se <= rtol * est:  # three standard errors within half of rtol
            break
    return min(max(est, 0.0), 1.0), se


def _max_abs_cdf(x, R, dof, n_points=None):
    """P(max_i |T_i| ≤ x) (see :func:`_max_abs_sf`); ``n_points`` (rounded up to a power of
    two) fixes the points per replicate."""
    if n_points is not None:
        n_points = 1 << (int(n_points) - 1).bit_length()
    return 1.0 - _max_abs_sf(x, R, dof, n_points=n_points)[0]


def _tukey_levels(R, pairs):
    """k if ``R`` is the correlation of all pairs of k independent equal-variance means."""
    levels = list(dict.fromkeys(itertools.chain(*pairs)))
    if len(pairs) != len(levels) * (len(levels) - 1) // 2:
        return None
    index = {level: i for i, level in enumerate(levels)}
    E = np.eye(len(levels))
    K = np.array([E[index[a]] - E[index[b]] for a, b in pairs])
    return len(levels) if np.allclose(R, K @ K.T / 2, rtol=0, atol=1e-9) else None


def dunnett_contrasts(
    result,
    *,
    factor="method",
    reference=None,
    comparisons="reference",
    dof=None,
    rtol=0.01,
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
    rtol : float
        Relative accuracy aimed at for ``p_adj`` (three standard errors of the quasi-Monte-Carlo
        estimate, see Notes); not used where the studentized range is exact.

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
    Where ``R`` is the correlation of all pairs of k independent equal-variance means
    (``"pairwise"`` in a balanced design), ``max|T|·√2`` is Tukey's studentized range and
    ``p_adj``, ``t_crit`` come exactly from ``scipy.stats.studentized_range``. Otherwise the
    probability is integrated in the r = rank(R) dimensional space of the contrasts (k − 1 for
    all pairs of k levels: no ridge on the singular matrix): Genz's (1992) sequential
    conditioning on a lower-trapezoidal factor of ``R``, rows that are combinations of earlier
    ones tightening the interval of the last variable they involve, by randomised quasi-Monte
    Carlo (8 scrambled Sobol replicates, seeded: reproducible), and Gauss–Legendre quadrature
    over the χ scale of the t. The complement is accumulated per sample (``−expm1``), so that
    small ``p_adj`` keep their relative digits; points double until three standard errors are
    below half of ``rtol`` of ``p_adj`` (up to 8 × 16 384). Measured against the exact Dunnett
    integral (ν = 24, three contrasts): relative error below 1 % for p ≥ 1e-8. For unbalanced
    all-pairs contrasts with ``p_adj`` < 1e-6 the sample cap can leave a larger relative error
    (the standard error is reported by the integrator, not in the table). ``p_adj`` is then
    kept within its exact bounds ``[p_val, min(1, m · p_val)]``, so that it is exact for a
    single contrast. The marginal p-values ``p_val`` use the same t.

    References
    ----------
    .. [1] Dunnett C.W., 1955, A multiple comparison procedure for comparing several treatments
       with a control, *J. Am. Stat. Assoc.* 50(272), 1096–1121, doi:10.2307/2281208.
    .. [2] Hothorn T., Bretz F., Westfall P., 2008, Simultaneous inference in general
       parametric models, *Biom. J.* 50(3), 346–363, doi:10.1002/bimj.200810425.
    .. [3] Genz A., 1992, Numerical computation of multivariate normal probabilities,
       *J. Comput. Graph. Stat.* 1(2), 141–149, doi:10.1080/10618600.1992.10477010.
    .. [4] Genz A., Bretz F., 2009, *Computation of Multivariate Normal and t Probabilities*,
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
    if not 1e-4 <= rtol <= 0.5:
        raise ArmweightError(f"rtol is between 1e-4 and 0.5, got {rtol!r}")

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
    single = stats.t.ppf(0.975, dof)
    bonferroni = stats.t.ppf(1 - 0.025 / m, dof)
    k = _tukey_levels(R, pairs) if m > 1 else None
    if k is not None:  # exact: Tukey's studentized range (balanced all pairs)
        p_adj = stats.studentized_range.sf(np.sqrt(2) * np.abs(T), k, dof)
        t_crit = float(stats.studentized_range.ppf(0.95, k, dof) / math.sqrt(2))
    else:
        p_adj = np.array([_max_abs_sf(abs(t), R, dof, rtol=rtol)[0] for t in T])
        # fixed points: a deterministic function of x for the root finder
        t_crit = (
            single
            if m == 1
            else optimize.brentq(
                lambda x: _max_abs_sf(x, R, dof, n_points=2048)[0] - 0.05,
                0.99 * single,
                1.01 * bonferroni,
                xtol=1e-4,
            )
        )
    # The exact value lies between the single-test and the Bonferroni p-values (P(max|T| > t)
    # is at least P(|T_j| > t) and at most the sum); clipping removes integration noise and
    # makes m = 1 exact.
    p_adj = np.clip(p_adj, p_val, np.minimum(m * p_val, 1.0))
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
