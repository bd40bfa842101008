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

__all__ = [
    "ATTEMPTS",
    "CONTROLLERS",
    "CUES",
    "EXTEND_S",
    "REFERENCES",
    "STALE_S",
    "Check",
    "Segment",
    "check_schedule",
]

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

# The relaxation check's bounds (docs/session.md, "The relaxation check"); each is a protocol
# parameter of the shipped calibrations, these are their defaults. All three are choices: V
# checked "in real-time that the participant was relaxed" (section 2.1) and says no more.
#: How long an attempt may run beyond its nominal hold before it is repeated [s]: one of V's
#: 5 s holds, so that a cough, a word or a twitch (a second or two) costs an extension, not a
#: repetition.
EXTEND_S = 5.0
#: Attempts at a hold before its verdict is "not relaxed": the first and two repetitions; a
#: user who tenses three times at a pose will not relax there, and V's 20 poses leave plenty
#: for identify (it needs 4) when one is dropped.
ATTEMPTS = 3
#: A verdict further than this from the loop's time is unknown [s]: 50 of the gate feeder's
#: 5 ms polls, so that a pause of the Python process (a garbage collection, the journal's
#: fsync every 0.25 s) does not read as unknown, yet a feeder that died stops a 5 s hold from
#: counting within a twentieth of it.
STALE_S = 0.25


@dataclass(frozen=True)
class Check:
    """A hold's relaxation check: it counts once the user was relaxed for its whole duration.

    Attributes
    ----------
    extend_s : float
        An attempt fails once more than this of it did not count (and it lasted the hold's
        duration) [s]; default :data:`EXTEND_S`.
    attempts : int
        Attempts before the hold's verdict is "not relaxed" (≥ 1); default :data:`ATTEMPTS`.
    stale_s : float
        A verdict further than this from the loop's time is unknown [s] (> 0); default
        :data:`STALE_S`.
    """

    extend_s: float = EXTEND_S
    attempts: int = ATTEMPTS
    stale_s: float = STALE_S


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
    check : Check or None
        A position hold's relaxation check (``check = "relaxed"`` in a protocol): the hold
        counts once the user was relaxed for ``duration_s`` without a break; None: unchecked.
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
    check: Check | None = None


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
        if s.check is not None:
            c = s.check
            if s.reference != "hold":
                raise ArmweightError(f"{where}: only a position hold can be checked")
            if not (math.isfinite(c.extend_s) and c.extend_s >= 0):
                raise ArmweightError(f"{where}: a check's extend_s must be ≥ 0 s")
            if (
                isinstance(c.attempts, bool)
                or not isinstance(c.attempts, int)
                or not (1 <= c.attempts <= 1000)
            ):
                raise ArmweightError(f"{where}: a check's attempts must be a whole number 1..1000")
            if not (math.isfinite(c.stale_s) and c.stale_s > 0):
                raise ArmweightError(f"{where}: a check's stale_s must be > 0 s")
        if s.reference in ("hold", "move") and s.q_to is None:
            raise ArmweightError(f"{where}: a {s.reference} needs q_to")
        if s.reference == "table":
            table = s.table
            n = round(s.duration_s * rate_hz)
            if table is None or table.shape != (n, 2 * joints) or not np.isfinite(table).all():
                raise ArmweightError(
                    f"{where}: a table reference needs {n} finite rows of {2 * joints} values"
                )
