"""The virtual study (the main job): both papers' experiments on virtual participants, end to end.

- :mod:`~armweight.study.config`: every setting in one place (:class:`StudyConfig`, with the
  devices and the :class:`LawSettings` every V law is built with);
- :mod:`~armweight.study.stages`: resumable stages, each result stored with the hash of its
  inputs (:class:`~armweight.study.stages.Stages`);
- :mod:`~armweight.study.v_tasks`: V's per-participant tasks (calibration and identification,
  learning blocks, the validation session) with typed items;
- :mod:`~armweight.study.j_tasks`: J's tasks (sensitivity, efficacy, workspace) with typed items;
- :mod:`~armweight.study.headline`: the papers' headline figures as data and the table that puts
  the study's values beside them;
- :mod:`~armweight.study.run`: :func:`run_study`, the stages in order and the files written.

V (Verdel et al. 2021): per participant, the calibration and its identification with and
without joint misalignment (V Tables 3–4); BC blocks, FFTF learned from them, FFTF blocks, FFCM
learned from them; then the validation session (transparent, BC, FFTF and FFCM in a random order
per participant, each block ending with static holds, with EMG). J (Just et al. 2020): the
27-pose sensitivity protocol on a cohort and its estimation poses; per participant a
calibration at those poses, Average, Full and Equilibrium and the 5-pose efficacy protocol; the
workspace of stroke-like participants at three heights (J Table 4). Every task carries its own
seed, so the tables do not depend on the number or kind of workers.
"""

from armweight.study.config import LawSettings, StudyConfig
from armweight.study.headline import PAPER_FIGURES, PaperFigure, format_headline, headline_table
from armweight.study.run import run_study

__all__ = [
    "PAPER_FIGURES",
    "LawSettings",
    "PaperFigure",
    "StudyConfig",
    "format_headline",
    "headline_table",
    "run_study",
]
