"""A protocol compiled for the session host: a list of :class:`Segment`, walked in real time.

The host's real-time thread never interprets a protocol: before the loop starts, the protocol
(a TOML file, :mod:`armweight.session.protocols`) is compiled into segments, each a stretch of
whole periods with one controller, one reference and one cue, and the thread only walks them.
Nothing is decided on the real-time path but the fault reactions of the supervision.
"""

import math
from dataclasses import dataclass

import numpy as np

from armweight.errors import ArmweightError

__all__ = ["CONTROLLERS", "CUES", "REFERENCES", "Segment", "check_schedule"]

#: What drives the device during a segment: no torque, the position mode (PID over the robot's
#: own compensation, V(14) or the URDF's gravity), or the session's law (``--law``).
CONTROLLERS = ("idle", "position", "law")

#: The position mode's reference: none (another controller), a fixed angle (``q_to``), a
#: minimum-jerk move from ``q_from`` (None: where the device is at the segment's start) to
#: ``q_to`` over the segment, or a table of ``(q_ref, dq_ref)`` rows, one per period.
REFERENCES = ("none", "hold", "move", "table")

#: The cues a device shows its user (``AW_CUE_*`` of ``armweight/device.h``): ``target`` adds
#: the lit LED's index (V: 0 T_bot, 1 T_mid, 2 T_up).
CUES = {"none": 0, "relax": 1, "hold": 2, "target": 16}


@dataclass(frozen=True)
class Segment:
    """One stretch of a compiled protocol.

    Attributes
    ----------
    controller : str
        One of :data:`CONTROLLERS`.
    duration_s : float
        How long [s]; rounded to whole periods of the device's rate.
    reference : str
        One of :data:`REFERENCES` (``"none"`` unless ``controller == "position"``).
    q_from, q_to : tuple of float or None
        Joint angles [rad], one per joint.
    table : numpy.ndarray or None
        ``(n, 2 · joints)``: ``q_ref`` then ``dq_ref`` [rad, rad/s] per period; ``n`` periods.
    cue : int
        What the device shows its user (:data:`CUES`).
    pose, movement : int
        Labels written into every row of the segment (−1: none): the held pose's index, the
        pointing movement's index.
    target : float
        The lit target's robot angle [rad] (NaN: none), a label.
    phase : str
        The protocol step's name (e.g. ``"hold"``, ``"move"``, ``"block"``), a label. The
        shipped protocols' (:mod:`armweight.session.protocols`): ``approach`` (the leading
        position-mode move from wherever the device is), ``hold``, ``move``, ``settle``,
        ``rest``, ``excitation``, ``start``, ``first-target``, ``movement``, ``reach``,
        ``static``, ``passive`` and ``support`` (J's efficacy conditions).
    hand_over_s : float
        For a law segment after a position one: the blend time from the position mode [s]
        (0: at once).
    """

    controller: str
    duration_s: float
    reference: str = "none"
    q_from: tuple | None = None
    q_to: tuple | None = None
    table: np.ndarray | None = None
    cue: int = 0
    pose: int = -1
    movement: int = -1
    target: float = math.nan
    phase: str = ""
    hand_over_s: float = 0.0


def check_schedule(segments, *, joints: int, rate_hz: float) -> None:
    """Refuse a schedule the host cannot walk, naming the first bad segment.

    Parameters
    ----------
    segments : list of Segment
    joints : int
        The device's joints.
    rate_hz : float
        The device's rate [Hz].
    """
    if not segments:
        raise ArmweightError("the protocol has no segments: give it at least one step")
    for k, s in enumerate(segments):
        where = f"segment {k} ({s.phase or s.controller})"
        if s.controller not in CONTROLLERS:
            raise ArmweightError(f"{where}: controller must be one of {', '.join(CONTROLLERS)}")
        if s.reference not in REFERENCES:
            raise ArmweightError(f"{where}: reference must be one of {', '.join(REFERENCES)}")
        if not (math.isfinite(s.duration_s) and s.duration_s * rate_hz >= 1):
            raise ArmweightError(f"{where}: duration must be at least one period")
        if (s.reference != "none") != (s.controller == "position"):
            raise ArmweightError(f"{where}: only the position mode has a reference")
        for name in ("q_from", "q_to"):
            value = getattr(s, name)
            if value is not None and (
                len(value) != joints or not all(math.isfinite(v) for v in value)
            ):
                raise ArmweightError(f"{where}: {name} needs {joints} finite angles [rad]")
        if s.reference in ("hold", "move") and s.q_to is None:
            raise ArmweightError(f"{where}: a {s.reference} needs q_to")
        if s.reference == "table":
            table = s.table
            n = round(s.duration_s * rate_hz)
            if table is None or table.shape != (n, 2 * joints) or not np.isfinite(table).all():
                raise ArmweightError(
                    f"{where}: a table reference needs {n} finite rows of {2 * joints} values"
                )
