"""Evaluation: how well weight support worked, and the statistics of a study.

- :mod:`~armweight.evaluate.tracking`: force-tracking errors (V section 3.2);
- :mod:`~armweight.evaluate.effort`: J's mean effort index from mean SRE, J(8)–J(10);
- :mod:`~armweight.evaluate.holding`: the residual human holding torques of an efficacy
  recording (the torque side of J's efficacy comparison);
- :mod:`~armweight.evaluate.statistics`: paired t-tests, repeated-measures ANOVA with
  Greenhouse–Geisser, paired post-hoc tests, the mixed model of J(11) with Dunnett contrasts;
- :mod:`~armweight.evaluate.workspace`: the area of a horizontal hand path (MATLAB ``boundary``).
"""

from armweight.evaluate.effort import EFFORT_COLUMNS, effort_index, mei, mei_weights, nsre
from armweight.evaluate.holding import HUMAN_TORQUE_COLUMNS, holding_torques
from armweight.evaluate.statistics import (
    MixedModelResult,
    dunnett_contrasts,
    mixed_model,
    paired_ttest,
    pairwise_paired,
    rm_anova,
)
from armweight.evaluate.tracking import TARGET_NAMES, relative_reductions, tracking_errors
from armweight.evaluate.workspace import (
    REFERENCE_CONDITION,
    workspace_area,
    workspace_boundary,
    workspace_percent,
    workspace_table,
)

__all__ = [
    "EFFORT_COLUMNS",
    "HUMAN_TORQUE_COLUMNS",
    "REFERENCE_CONDITION",
    "TARGET_NAMES",
    "MixedModelResult",
    "dunnett_contrasts",
    "effort_index",
    "holding_torques",
    "mei",
    "mei_weights",
    "mixed_model",
    "nsre",
    "paired_ttest",
    "pairwise_paired",
    "relative_reductions",
    "rm_anova",
    "tracking_errors",
    "workspace_area",
    "workspace_boundary",
    "workspace_percent",
    "workspace_table",
]
