"""One- and two-way repeated-measures ANOVA with the Greenhouse–Geisser correction and η².

V (sections 2.1 and 2.3.2) tests the control laws and poses within participants; every effect
is tested through its own orthonormal contrasts, with its own error term and sphericity estimate.
"""

import math

import numpy as np
import pandas as pd
from scipy import linalg, stats

from armweight.errors import ArmweightError
from armweight.evaluate.statistics._common import _require_residual, _wide

__all__ = ["rm_anova"]


def _as_factors(within) -> list[str]:
    factors = [within] if isinstance(within, str) else list(within)
    if not 1 <= len(factors) <= 2 or not all(isinstance(f, str) for f in factors):
        raise ArmweightError(f"within is a column name or a list of two, got {within!r}")
    if len(set(factors)) != len(factors):
        raise ArmweightError(f"within names the same factor twice: {within!r}")
    return factors


def _orthonormal_contrasts(k: int) -> np.ndarray:
    """k × (k − 1) orthonormal basis of the contrasts (columns orthogonal to the ones vector)."""
    return linalg.null_space(np.ones((1, k)))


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

    An effect whose ``SS_error`` is at most 1e-12 of the total sum of squares of ``Y`` (noise-free
    data: rounding noise) raises :class:`~armweight.errors.ArmweightError` rather than returning
    F ≈ 1e30 (pingouin returns F = inf, p = 0); the ratio is relative so that it does not depend
    on the units of ``dv``.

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
    ss_total = float(((Y - Y.mean()) ** 2).sum())
    rows = []
    for source, C in effects:
        Z = Y @ C
        q = C.shape[1]
        zbar = Z.mean(axis=0)
        ss = n * float(zbar @ zbar)
        ss_error = float(((Z - zbar) ** 2).sum())
        _require_residual(ss_error, ss_total, f"'{source}'")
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
