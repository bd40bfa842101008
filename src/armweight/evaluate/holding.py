"""Residual human holding torques of an efficacy recording, the torque side of J's comparison.

J compared its weight compensation methods by the EMG of a subject holding five poses in five
conditions (passive, active, then each method; J "Efficacy comparison", Figs 4–5). When a
recording also carries the human's active joint torques, the torque the user still has to
produce to hold each pose says the same thing in N·m: :func:`holding_torques` takes their means
over the stationary part of each condition, trimmed as J trimmed its EMG.
"""

import numpy as np
import pandas as pd

from armweight.errors import ArmweightError
from armweight.io.protocol import HUMAN_TORQUE_COLUMNS, SHOULDER_TORQUE_COLUMNS

__all__ = ["HUMAN_TORQUE_COLUMNS", "SHOULDER_TORQUE_COLUMNS", "holding_torques"]


def _conditions(recording):
    """The samples of each (pose, condition) of an efficacy recording, grouped in code order."""
    d = recording.data
    if "condition" not in d or "t_condition" not in d:
        raise ArmweightError(f"{recording.name}: not an efficacy recording (no condition column)")
    missing = [c for c in ("pose", *HUMAN_TORQUE_COLUMNS, *SHOULDER_TORQUE_COLUMNS) if c not in d]
    if missing:
        raise ArmweightError(f"{recording.name}: holding torques need the column(s) {missing}")
    held = d[d["condition"] >= 0]
    return held.groupby(["pose", "condition"], sort=True)


def holding_torques(recording, *, fraction=1 / 6) -> pd.DataFrame:
    """The residual human joint torque needed to hold each pose, per condition.

    The mean of the user's active joint torques over each condition, without the first and
    last ``fraction`` of its samples (J's trimming of its EMG recordings).

    Parameters
    ----------
    recording : Recording
        An efficacy recording: ``pose`` and ``condition`` codes (``condition`` < 0 between the
        conditions), ``t_condition`` [s], the human torques :data:`HUMAN_TORQUE_COLUMNS` and
        :data:`SHOULDER_TORQUE_COLUMNS` [N·m]; its ``meta.protocol`` lists the names of the codes
        under ``poses`` and ``conditions`` (``passive``, ``active``, then the methods).
    fraction : float, optional
        Share of each condition's samples left out at its start and again at its end
        (J: 1/6, keeping the middle 10 s of 15 s).

    Returns
    -------
    pandas.DataFrame
        One row per pose × condition: ``pose`` and ``condition`` (names), the mean of each of
        :data:`HUMAN_TORQUE_COLUMNS` [N·m], and ``tau_h_norm_Nm``, the magnitude of the mean
        shoulder torque vector and the elbow torque together, ``√(|τ_shoulder|² + τ_elbow²)``
        [N·m].

    Raises
    ------
    ArmweightError
        No ``condition`` or ``t_condition`` column, or a missing torque column.

    Notes
    -----
    J measured no joint torques: its outcome is the EMG of six muscles, normalised between the
    passive and the active condition into the mean effort index, J(8)–J(10)
    (:func:`armweight.evaluate.effort.effort_index`). The holding torque is the mechanical
    counterpart: what a method leaves the user to hold. The anatomical shoulder components are
    projections on non-orthogonal axes when the arm is not horizontal, so the size of the
    torque uses the shoulder torque vector, which does not depend on that basis.

    References
    ----------
    J: Just F. et al. (2020), J NeuroEng Rehabil 17:109, doi:10.1186/s12984-020-00734-7,
    "Primary outcomes: efficacy comparison of the arm weight compensation methods".

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> from armweight.io import Protocol, Recording, RecordingMeta
    >>> n = 12  # samples per condition
    >>> data = pd.DataFrame({"t": np.arange(2 * n) / 100, "pose": 0,
    ...                      "condition": np.repeat([0, 1], n),
    ...                      "t_condition": np.tile(np.arange(n) / 100, 2)})
    >>> for c in HUMAN_TORQUE_COLUMNS + SHOULDER_TORQUE_COLUMNS:
    ...     data[c] = 0.0
    >>> data["tau_h_elbow_flexion"] = np.repeat([0.0, 3.0], n)
    >>> data["tau_h_shoulder_y"] = np.repeat([0.0, 4.0], n)
    >>> protocol = Protocol("efficacy", poses=("P1",), conditions=("passive", "active"))
    >>> meta = RecordingMeta(protocol=protocol)
    >>> holding_torques(Recording(data, meta))[["pose", "condition", "tau_h_norm_Nm"]]
      pose condition  tau_h_norm_Nm
    0   P1   passive            0.0
    1   P1    active            5.0
    """
    protocol = recording.meta.protocol
    rows = []
    for (pose, condition), group in _conditions(recording):
        n = len(group)
        cut = int(np.floor(n * fraction))
        kept = group.iloc[cut : n - cut]
        means = kept[list(HUMAN_TORQUE_COLUMNS)].mean()
        shoulder = kept[list(SHOULDER_TORQUE_COLUMNS)].mean().to_numpy()
        rows.append(
            {
                "pose": protocol.poses[int(pose)],
                "condition": protocol.conditions[int(condition)],
                **means.to_dict(),
                "tau_h_norm_Nm": float(
                    np.hypot(np.linalg.norm(shoulder), means["tau_h_elbow_flexion"])
                ),
            }
        )
    return pd.DataFrame(rows)
