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

Paired tests (:mod:`~armweight.evaluate.statistics._paired`)
-------------------------------------------------------------
- :func:`paired_ttest`: one paired t-test of two levels (V section 2.1);
- :func:`pairwise_paired`: every pair of levels, Bonferroni- or Holm-adjusted (V's post-hoc).

Repeated-measures ANOVA (:mod:`~armweight.evaluate.statistics._anova`)
-----------------------------------------------------------------------
- :func:`rm_anova`: one- or two-way, Greenhouse–Geisser ε, partial and generalised η².

Mixed model, J(11) (:mod:`~armweight.evaluate.statistics._mixed`)
------------------------------------------------------------------
- :func:`mixed_model`: ``dv ~ factors + (1|subject)``, REML coefficients, ML LR tests;
- :class:`MixedModelResult`: its tables, estimates, variances and convergence.

Contrasts in the mixed model (:mod:`~armweight.evaluate.statistics._dunnett`)
------------------------------------------------------------------------------
- :func:`dunnett_contrasts`: Dunnett (all vs a reference) or all pairs, simultaneous CIs, Holm.

The input checks shared by these tests are in :mod:`~armweight.evaluate.statistics._common`.
"""

from armweight.evaluate.statistics._anova import rm_anova
from armweight.evaluate.statistics._dunnett import (
    _max_abs_cdf,  # noqa: F401  (tested directly)
    _max_abs_sf,  # noqa: F401  (tested directly)
    dunnett_contrasts,
)
from armweight.evaluate.statistics._mixed import MixedModelResult, mixed_model
from armweight.evaluate.statistics._paired import paired_ttest, pairwise_paired

__all__ = [
    "MixedModelResult",
    "dunnett_contrasts",
    "mixed_model",
    "paired_ttest",
    "pairwise_paired",
    "rm_anova",
]
