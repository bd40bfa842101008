"""Horizontal hand paths: workspace areas and outlines (J "Workspace analysis", Table 4, Fig. 7)."""

import numpy as np
import pandas as pd

from armweight.analysis._common import as_table, concat_tables
from armweight.errors import ArmweightError
from armweight.evaluate.workspace import REFERENCE_CONDITION, workspace_boundary, workspace_table

__all__ = ["analyze_workspace", "workspace_tables"]

_PATH = ["subject", "height", "condition"]


def workspace_tables(paths, *, reference=REFERENCE_CONDITION, shrink=0.5, notes=None) -> dict:
    """J Table 4 and the outlines of J Fig. 7 from a long table of hand paths.

    Parameters
    ----------
    paths : pandas.DataFrame
        One row per sample: ``subject``, ``height``, ``condition``, ``x``, ``y`` [m]. All samples
        of a subject, height and condition are one path; a condition a subject did at another
        height but not at this one (the start could not be held) may have no samples.
    reference : str, optional
        Condition the areas are a percent of (J: the haptic table).
    shrink : float, optional
        MATLAB ``boundary`` shrink factor (J: 0.5).
    notes : list, optional
        Receives a line for each path counted as area 0 and each subject and height whose
        percentages are left empty.

    Returns
    -------
    dict
        ``workspace``: :func:`armweight.evaluate.workspace.workspace_table` (``n_points``,
        ``area_m2`` [m²], ``percent_of_reference`` [%]; a missing or cut-short path has area 0,
        and a subject and height without a reference area get NaN percentages);
        ``workspace_outlines``: the vertices ``x_m``, ``y_m`` [m] of
        :func:`~armweight.evaluate.workspace.workspace_boundary` of every path of 3 samples or
        more. Both with the columns of :data:`~armweight.analysis.TABLE_COLUMNS`.

    Examples
    --------
    >>> import pandas as pd
    >>> square = pd.DataFrame({"x": [0, 1, 1, 0, 0.5], "y": [0, 0, 1, 1, 0.5]})
    >>> paths = pd.concat([
    ...     square.assign(subject="P1", height="chest", condition="haptic_table"),
    ...     (square / 2).assign(subject="P1", height="chest", condition="equilibrium"),
    ...     square.assign(subject="P1", height="shoulder", condition="haptic_table"),
    ... ])
    >>> tables = workspace_tables(paths)
    >>> tables["workspace"][["height", "condition", "n_points", "area_m2",
    ...                      "percent_of_reference"]]
         height     condition  n_points  area_m2  percent_of_reference
    0     chest   equilibrium         5     0.25                  25.0
    1     chest  haptic_table         5     1.00                 100.0
    2  shoulder   equilibrium         0     0.00                   0.0
    3  shoulder  haptic_table         5     1.00                 100.0
    >>> len(tables["workspace_outlines"])  # three closed squares, 5 vertices each
    15
    """
    table = workspace_table(paths, reference=reference, shrink=shrink, missing_reference="nan")
    if notes is not None:
        notes += _notes(table, reference)
    outlines = []
    for (subject, height, condition), path in paths.groupby(_PATH, sort=True):
        if len(path) < 3:
            continue  # no outline: the table has area 0
        x, y = np.asarray(workspace_boundary(path["x"], path["y"], shrink=shrink).exterior.xy)
        outlines.append(
            pd.DataFrame(
                {
                    "subject": subject,
                    "height": height,
                    "condition": condition,
                    "vertex": np.arange(x.size),
                    "x_m": x,
                    "y_m": y,
                }
            )
        )
    return {
        "workspace": as_table(table, "workspace"),
        "workspace_outlines": concat_tables(outlines, "workspace_outlines"),
    }


def _notes(table, reference):
    """Lines for the paths counted as area 0 and the percentages left empty."""
    notes = [
        f"workspace: subject {r.subject}, {r.height}, {r.condition}: {r.n_points} sample(s), "
        "counted as area 0"
        for r in table[table["n_points"] < 3].itertuples(index=False)
    ]
    for (subject, height), group in table.groupby(["subject", "height"], sort=True):
        ref = group[group["condition"] == reference]
        if ref.empty:
            why = f"no '{reference}' path to normalise by"
        elif not ref["area_m2"].iloc[0] > 0:
            why = f"its '{reference}' path has area 0"
        else:
            continue
        notes.append(f"workspace: subject {subject}, {height}: {why}; percentages left empty")
    return notes


def analyze_workspace(recordings, *, reference=None, shrink=0.5) -> dict:
    """Areas and outlines of horizontal hand paths (J "Workspace analysis", Table 4, Fig. 7).

    Parameters
    ----------
    recordings : sequence of Recording
        Hand paths: ``t``, ``x``, ``y`` [m]; the sidecar gives ``subject``, ``height`` (the
        table level) and ``condition`` (e.g. ``haptic_table``, ``transparent``,
        ``equilibrium``). Several recordings of one subject, height and condition are one path.
    reference : str, optional
        Condition the areas are a percent of (default J's haptic table). A subject and height
        without it get NaN percentages and a note.
    shrink : float, optional
        MATLAB ``boundary`` shrink factor.

    Returns
    -------
    dict
        ``workspace`` and ``workspace_outlines`` (:func:`workspace_tables`: ``n_points``,
        ``area_m2``, ``percent_of_reference``; the boundary's vertices ``x_m``, ``y_m`` [m]) and
        ``notes`` (list of str). A path with fewer than 3 samples, or none where the subject has
        the condition at another height, has area 0.
    """
    paths = []
    for rec in recordings:
        protocol = rec.meta.protocol
        missing = [k for k in ("height", "condition") if getattr(protocol, k, None) is None]
        if missing:
            raise ArmweightError(f"{rec.name}: a workspace sidecar needs {missing}")
        paths.append(
            pd.DataFrame(
                {
                    "subject": rec.meta.subject,
                    "height": protocol.height,
                    "condition": protocol.condition,
                    "x": rec.data["x"].to_numpy(float),
                    "y": rec.data["y"].to_numpy(float),
                }
            )
        )
    notes = []
    tables = workspace_tables(
        pd.concat(paths, ignore_index=True),
        reference=reference or REFERENCE_CONDITION,
        shrink=shrink,
        notes=notes,
    )
    return {**tables, "notes": notes}
