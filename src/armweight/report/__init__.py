"""Figures and the HTML report: both papers' figures from the analysis tables.

Every plot function takes ``ax=None`` and returns the Axes; none calls ``plt.show()``.

V's figures
-----------
plot_calibration_fits -- holds and both models against the angle, V Fig. 6 (identification)
plot_error_vs         -- signed tracking error against F̂ or q per law, V Fig. 3 (tracking)
plot_mae_per_law      -- mean absolute tracking error per law, V Figs 7–8 (tracking)
plot_traces           -- time-normalised angle traces of a law's movements, V Fig. 9 (movements)
plot_emg_static       -- RMS of the normalised EMG in the static holds, V Fig. 10 (emg)
plot_emg_dynamic      -- agonist peaks in each movement's acceleration phase, V Fig. 11 (emg)

J's figures
-----------
plot_sensitivity      -- upper-arm against forearm support-force estimates (sensitivity)
plot_mei              -- MEI per pose and method over subjects, J Fig. 4 (effort)
plot_mei_means        -- mean MEI per method with its 95 % interval, J Fig. 5 (effort)
plot_holding_torques  -- residual holding torque per pose and condition (effort)
plot_workspace        -- the workspace outlines per condition, J Fig. 7 (workspace)

The page, ``armweight report`` (:mod:`armweight.report.html`, :mod:`armweight.report.sections`)
----------------------------------------------------------------------------------------------
write_report          -- ``directory/index.html`` from the tables ``armweight analyze`` wrote
render_report         -- the HTML page of a set of tables (read_tables reads them)
SECTIONS              -- the page's sections, one builder per group of tables
headline_section      -- a study's key numbers beside the papers'

The package namespace exports :func:`plot_sensitivity` and :func:`plot_workspace`; the others
are imported from their modules, named in parentheses.
"""

from armweight.report.sensitivity import plot_sensitivity
from armweight.report.workspace import plot_workspace

__all__ = ["plot_sensitivity", "plot_workspace"]
