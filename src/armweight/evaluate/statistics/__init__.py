"""Statistics of both papers as tidy tables (see :mod:`armweight.evaluate.statistics._mixed`)."""

from armweight.evaluate.statistics._mixed import (
    MixedModelResult,
    _max_abs_cdf,  # noqa: F401  (private; tested directly)
    dunnett_contrasts,
    mixed_model,
    paired_ttest,
    pairwise_paired,
    rm_anova,
)

__all__ = [
    "MixedModelResult",
    "dunnett_contrasts",
    "mixed_model",
    "paired_ttest",
    "pairwise_paired",
    "rm_anova",
]
