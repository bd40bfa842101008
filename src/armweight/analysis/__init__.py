"""From recordings to the tidy tables behind both papers' figures (``armweight analyze``).

Each kind of recording, recognised from its sidecar's ``protocol``, has one function, in one
module per protocol. Units are SI and angles radians; the columns of every table are
:data:`TABLE_COLUMNS`, documented in ``docs/formats.md`` ("Analysis tables").

Protocols
=========

=================  ====================================  =========================================
protocol           function (module)                     tables
=================  ====================================  =========================================
``calibration``    :func:`analyze_calibration`           ``identification``, ``calibration_holds``,
                   (:mod:`~.calibration`)                ``calibration_fits`` (V Tables 3–4, Fig. 6)
``block``          :func:`analyze_blocks` (one subject,  ``tracking``, ``static``,
                   :mod:`~.blocks`)                      ``tracking_samples`` (V Figs 3, 7, 8),
                                                         ``movements``, ``traces`` (V Table 5,
                                                         Fig. 9), ``emg_static``, ``emg_dynamic``
                                                         (V Figs 10–11)
``arm-calibration``:func:`analyze_arm_calibration`       ``sensitivity``, ``sensitivity_summary``
                   (:mod:`~.arm`)                        (J's sensitivity analysis)
``efficacy``       :func:`analyze_efficacy`              ``holding_torques``, ``mei`` (J Figs 4–5)
                   (:mod:`~.arm`)
``workspace``      :func:`analyze_workspace`             ``workspace``, ``workspace_outlines``
                   (:mod:`~.workspace`)                  (J Table 4, Fig. 7)
=================  ====================================  =========================================

:func:`workspace_tables` gives the two workspace tables from a long table of hand paths
(``subject, height, condition, x, y``) rather than from recordings.

Statistics
==========

- :func:`statistics_tables` (:mod:`~.statistics`): ``stats_tracking`` (V: repeated-measures
  ANOVA across laws and Bonferroni-corrected *paired* post-hoc tests) and ``stats_mei`` (J(11):
  mixed-model likelihood-ratio tests and Dunnett contrasts against a reference method) when
  there are enough subjects.

Recordings and the whole analysis (:mod:`~.recordings`)
========================================================

- :data:`KINDS`, :func:`recording_kind`, :func:`companion_path`, :func:`load_recording`: a
  recording, its protocol and its EMG companion;
- :func:`analyze_recordings` → :class:`Analysis`: all of the above over a list of files;
- :func:`output_paths`, :func:`write_analysis`: the tables (CSV) and ``analysis.json``
  (provenance, notes), each file atomically.

Vocabulary
==========

- :data:`TABLE_COLUMNS`: table name → its columns, in order.
"""

from armweight.analysis._common import TABLE_COLUMNS
from armweight.analysis.arm import analyze_arm_calibration, analyze_efficacy
from armweight.analysis.blocks import analyze_blocks
from armweight.analysis.calibration import analyze_calibration
from armweight.analysis.recordings import (
    KINDS,
    Analysis,
    analyze_recordings,
    companion_path,
    load_recording,
    output_paths,
    recording_kind,
    write_analysis,
)
from armweight.analysis.statistics import statistics_tables
from armweight.analysis.workspace import analyze_workspace, workspace_tables

__all__ = [
    "KINDS",
    "TABLE_COLUMNS",
    "Analysis",
    "analyze_arm_calibration",
    "analyze_blocks",
    "analyze_calibration",
    "analyze_efficacy",
    "analyze_recordings",
    "analyze_workspace",
    "companion_path",
    "load_recording",
    "output_paths",
    "recording_kind",
    "statistics_tables",
    "workspace_tables",
    "write_analysis",
]
