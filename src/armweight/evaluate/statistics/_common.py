"""Input checks and helpers shared by the tests of :mod:`armweight.evaluate.statistics`.

Every test reads a long-format table (one row per observation); the repeated-measures tests
reshape it to a subjects × cells table with :func:`_wide`. Holm's adjustment serves both the
paired post-hoc tests and the Dunnett contrasts.
"""

import numpy as np
import pandas as pd

from armweight.errors import ArmweightError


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


def _factor_levels(values: pd.Series, name: str) -> list:
    """The levels of factor ``name`` (see :func:`_levels`); a factor needs two or more."""
    levels = _levels(values)
    if len(levels) < 2:
        raise ArmweightError(f"factor '{name}' has one level ({levels!r}); it needs two or more")
    return levels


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
    levels = {f: _factor_levels(frame[f], f) for f in factors}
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


#: An error sum of squares at most this fraction of the total sum of squares is treated as zero.
#: Rounding leaves relative residuals of about 1e-16 per value (an SS ratio near 1e-30); 1e-12 is
#: a residual standard deviation of one millionth of the data's spread, finer than any
#: measurement, so the test refuses rounding noise and nothing measured.
NOISE_FREE_RATIO = 1e-12


def _require_residual(ss_error: float, ss_total: float, what: str) -> None:
    """Refuse an F or t statistic whose error term is rounding noise (``NOISE_FREE_RATIO``)."""
    if not ss_error > NOISE_FREE_RATIO * ss_total:
        raise ArmweightError(
            f"no residual variability for {what} (error SS {ss_error:.3g} ≤ 1e-12 × total SS "
            f"{ss_total:.3g}): the data are noise-free and the statistic is undefined"
        )


def _holm(p: np.ndarray) -> np.ndarray:
    """Holm's step-down adjustment (Holm 1979)."""
    p = np.asarray(p, float)
    m = p.size
    order = np.argsort(p, kind="stable")
    stepped = np.maximum.accumulate((m - np.arange(m)) * p[order])
    out = np.empty(m)
    out[order] = np.minimum(stepped, 1.0)
    return out
