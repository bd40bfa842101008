"""Paired t-tests: one contrast, and every pair of levels adjusted for multiplicity (V's post-hoc).

V (section 2.1, "Statistical analysis") compares the fits with and without joint misalignment by
a paired t-test and follows its ANOVAs with Bonferroni-corrected pairwise tests, which must be
**paired**: the participants are the same in every condition.
"""

import itertools
import math

import numpy as np
import pandas as pd
from scipy import stats

from armweight.errors import ArmweightError
from armweight.evaluate.statistics._common import _holm, _wide

__all__ = ["paired_ttest", "pairwise_paired"]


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
