"""Evaluation: how well weight support worked, and the statistics of a study.

Force tracking, V section 3.2 (:mod:`armweight.evaluate.tracking`)
------------------------------------------------------------------
tracking_errors       -- dynamic and static tracking errors of one block
relative_reductions   -- relative change of the mean error between laws, per condition
TARGET_NAMES          -- V's three targets by index: T_up, T_bot, T_mid

Effort, J(8)–J(10) (:mod:`armweight.evaluate.effort`)
-----------------------------------------------------
nsre                  -- mean SRE normalised between the passive and active references, J(8)
mei_weights           -- the muscles' weights, J(10)
mei                   -- mean effort index of one pose, J(9)
effort_index          -- MEI per subject, pose and method from a long table of mean SRE
EFFORT_COLUMNS        -- the columns of that table

Holding torques, J's efficacy comparison (:mod:`armweight.evaluate.holding`)
----------------------------------------------------------------------------
holding_torques       -- the residual human joint torque that holds each pose, per condition
HUMAN_TORQUE_COLUMNS  -- its anatomical components [N·m]

Workspace, J Table 4 (:mod:`armweight.evaluate.workspace`)
----------------------------------------------------------
workspace_boundary    -- the region a hand path encloses, as MATLAB ``boundary(x, y, shrink)``
workspace_area        -- its area [m²]
workspace_percent     -- an area as a percent of the reference condition's
workspace_table       -- one row per hand path: its area and its percent of the reference
REFERENCE_CONDITION   -- ``haptic_table``

Statistics, V section 2.3.2 and J(11) (:mod:`armweight.evaluate.statistics`)
----------------------------------------------------------------------------
paired_ttest          -- one paired t-test of two levels
pairwise_paired       -- every pair of levels, Bonferroni- or Holm-adjusted (V's post-hoc)
rm_anova              -- one- or two-way repeated-measures ANOVA, Greenhouse–Geisser, η²
mixed_model           -- ``dv ~ factors + (1|subject)`` and its LR tests, J(11) (MixedModelResult)
dunnett_contrasts     -- each method against a reference inside the mixed model (J's post-hoc)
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
