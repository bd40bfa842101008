"""Horizontal hand paths: workspace areas and outlines (J "Workspace analysis", Table 4, Fig. 7)."""

import numpy as np
import pandas as pd

from armweight.analysis._common import as_table, concat_tables
from armweight.errors import ArmweightError

__all__ = ["analyze_workspace"]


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
        ``workspace`` (``n_points``, ``area_m2``, ``percent_of_reference``), ``workspace_outlines``
        (the boundary's vertices ``x_m``, ``y_m`` [m]) and ``notes`` (list of str).
    """
    from armweight.evaluate.workspace import (
        REFERENCE_CONDITION,
        workspace_area,
        workspace_boundary,
        workspace_table,
    )

    reference = reference or REFERENCE_CONDITION
    paths = []
    for rec in recordings:
        extra = rec.meta.extra
        missing = [k for k in ("height", "condition") if k not in extra]
        if missing:
            raise ArmweightError(f"{rec.name}: a workspace sidecar needs {missing}")
        paths.append(
            pd.DataFrame(
                {
                    "subject": rec.meta.subject,
                    "height": str(extra["height"]),
                    "condition": str(extra["condition"]),
                    "x": rec.data["x"].to_numpy(float),
                    "y": rec.data["y"].to_numpy(float),
                }
            )
        )
    paths = pd.concat(paths, ignore_index=True)
    notes = []
    try:
        table = workspace_table(paths, reference=reference, shrink=shrink)
    except ArmweightError as error:
        if "to normalise by" not in str(error):
            raise
        notes.append(f"workspace: {error}; percentages left empty")
        rows = [
            (*key, len(p), workspace_area(p["x"], p["y"], shrink=shrink))
            for key, p in paths.groupby(["subject", "height", "condition"], sort=True)
        ]
        table = pd.DataFrame(
            rows, columns=["subject", "height", "condition", "n_points", "area_m2"]
        ).assign(percent_of_reference=np.nan)
    outlines = []
    for (subject, height, condition), p in paths.groupby(["subject", "height", "condition"]):
        x, y = np.asarray(workspace_boundary(p["x"], p["y"], shrink=shrink).exterior.coords).T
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
        "notes": notes,
    }
