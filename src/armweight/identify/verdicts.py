"""The relaxation check's verdicts in a recording: only the holds the user was relaxed in.

A session that checked its holds (docs/session.md, "The relaxation check") writes every checked
hold's verdict into the recording's sidecar (``relaxation.holds``): the attempts, and for a
relaxed hold the window of its accepted attempt, the last ``hold_s`` of it, during which the
user was relaxed without a break. A weight model is valid only for a relaxed user (V section
2.1: "we checked in real-time that the participant was relaxed"), so identification uses that
window of each relaxed hold and no other sample of it, and leaves out a hold that was never
relaxed (its verdict ``not_relaxed``, or ``interrupted`` by the session's end).

:func:`select_relaxed` does it on the recording's ``pose`` labels: every labelled sample of a
checked hold outside its accepted window is relabelled −1 (moving, as the holds' finders read
it), so that :func:`~armweight.identify.find_holds` and J's labelled holds find the accepted
windows and nothing else, trimmed as usual. A recording without verdicts (not from a session,
or a session without a relaxation source) comes back unchanged.

A recording recovered from the journal of a host that died has the session's plan but not its
verdicts (``relaxation.planned``); each hold's verdict is then read from the rows: the host's
``attempt`` column numbers a checked hold's attempts and its ``relaxed`` column is the gate as
the loop saw it, so the hold's last attempt was accepted exactly when it ends with ``hold_s`` of
relaxed rows (the host ends a relaxed attempt at that row; a failed or interrupted one ends
shorter), and its accepted window is those rows.
"""

import dataclasses
from dataclasses import dataclass

import numpy as np

from armweight.errors import ArmweightError

__all__ = ["HoldSelection", "select_relaxed"]


@dataclass(frozen=True)
class HoldSelection:
    """Which checked holds a recording's verdicts keep (:func:`select_relaxed`).

    Attributes
    ----------
    checked : int
        Checked holds with a verdict in the sidecar.
    used : tuple of int
        The pose labels of the relaxed holds: their accepted windows are used.
    dropped : tuple of (int, str)
        The pose labels left out, with their verdict (``not_relaxed``, ``interrupted``).
    windows : dict
        Pose label → ``(t_start_s, t_end_s)`` of its accepted window [s].
    """

    checked: int
    used: tuple
    dropped: tuple
    windows: dict

    def message(self) -> str | None:
        """One line naming the holds left out, or None when none was."""
        if not self.dropped:
            return None
        which = ", ".join(f"pose {pose} ({verdict.replace('_', ' ')})" for pose, verdict in
                          self.dropped)  # fmt: skip
        return (
            f"{len(self.dropped)} of {self.checked} checked holds left out, the user never "
            f"relaxed for a whole hold: {which}"
        )


def select_relaxed(recording):
    """The recording with only the accepted windows of its relaxed holds labelled.

    Parameters
    ----------
    recording : Recording
        With a ``pose`` column; its sidecar's ``relaxation`` entry (if any) gives the verdicts.

    Returns
    -------
    (Recording, HoldSelection or None)
        The same recording and None when it has no verdicts; else a copy whose ``pose`` is −1
        on every sample of a checked hold outside its accepted window, and the selection.

    Raises
    ------
    ArmweightError
        Verdicts without a ``pose`` column, or a relaxed hold whose window holds no sample.
    """
    entry = (recording.meta.extra or {}).get("relaxation")
    if not isinstance(entry, dict) or not entry.get("checked"):
        return recording, None
    if not entry.get("holds") and not entry.get("planned"):
        return recording, None
    data = recording.data
    name = recording.name
    if "pose" not in data.columns:
        raise ArmweightError(f"{name}: its sidecar has hold verdicts but it has no pose column")
    t = data["t"].to_numpy(dtype=float)
    holds = entry.get("holds") or _verdicts_from_rows(data, entry["planned"], name)
    pose = data["pose"].to_numpy().copy()
    segment = data["segment"].to_numpy() if "segment" in data.columns else None
    # Half a sample: the windows are the rows' own t, written from the same period indices.
    half = 0.5 / float(recording.meta.sample_rate_hz or 1.0 / np.median(np.diff(t)))
    used, dropped, windows = [], [], {}
    holds = [h for h in holds if h.get("verdict") != "not_reached"]
    for hold in holds:
        label = int(hold["pose"])
        rows = pose == label
        if segment is not None:
            rows &= segment == int(hold["segment"])
        accepted = hold.get("accepted")
        if hold.get("verdict") == "relaxed" and accepted:
            lo, hi = float(accepted["t_start_s"]), float(accepted["t_end_s"])
            keep = rows & (t >= lo - half) & (t <= hi + half)
            if not keep.any():
                raise ArmweightError(
                    f"{name}: hold {label}'s accepted window [{lo:g}, {hi:g}] s holds no sample"
                    " of it: is this the recording the sidecar was written for?"
                )
            pose[rows & ~keep] = -1
            used.append(label)
            windows[label] = (lo, hi)
        else:
            pose[rows] = -1
            dropped.append((label, str(hold.get("verdict"))))
    out = data.copy()
    out["pose"] = pose
    selection = HoldSelection(checked=len(holds), used=tuple(used), dropped=tuple(dropped),
                              windows=windows)  # fmt: skip
    return dataclasses.replace(recording, data=out), selection


def _verdicts_from_rows(data, planned, name) -> list:
    """Each planned hold's verdict and accepted window from the rows (a recovered recording)."""
    missing = [c for c in ("segment", "attempt", "relaxed", "phase") if c not in data.columns]
    if missing:
        raise ArmweightError(
            f"{name}: its sidecar plans checked holds but it has no {missing[0]} column"
        )
    t = data["t"].to_numpy(dtype=float)
    rate = 1.0 / float(np.median(np.diff(t)))
    labelled = data["phase"].to_numpy() != -1
    out = []
    for hold in planned:
        rows = np.flatnonzero(labelled & (data["segment"].to_numpy() == int(hold["segment"])))
        entry = {**hold, "verdict": "not_reached", "accepted": None}
        if rows.size:
            attempt = data["attempt"].to_numpy()[rows]
            last = rows[attempt == attempt.max()]
            relaxed = data["relaxed"].to_numpy()[last] == 1
            # The trailing run of relaxed rows of the last attempt.
            run = relaxed.size - (np.flatnonzero(~relaxed)[-1] + 1 if (~relaxed).any() else 0)
            n = round(float(hold["hold_s"]) * rate)
            entry["verdict"] = "relaxed" if run >= n else "not_relaxed"
            if run >= n:
                window = {"t_start_s": float(t[last[-n]]), "t_end_s": float(t[last[-1]])}
                entry["accepted"] = {"attempt": int(attempt.max()), **window}
        out.append(entry)
    return out
