"""A session's rows as Foxglove channels: topics, JSON schemas, decimation, log times.

The live view (:class:`~armweight.session.live.LiveView`) and the MCAP log
(:class:`~armweight.session.live.McapLog`) publish the same channels, built here from the
recording's columns (:attr:`SessionContext.columns`):

=================  ==========================================================================
topic              fields (besides ``t`` [s] and ``n``)
=================  ==========================================================================
``/q``             ``q`` [rad] (``q_<joint>`` on an arm), ``reference_q`` [rad] (NaN: null)
``/dq``            ``dq`` [rad/s] (``dq_<joint>``)
``/force``         ``F`` [N] (an arm's cuff wrenches ``<cuff>_fx`` ... [N, N·m]; ``sensor_*``)
``/force_target``  ``F_target`` [N], the law's target force
``/torque``        ``tau_cmd`` [N·m], the host's command; ``tau_motor`` [N·m], the device's
``/mode``          ``law_mode``, ``saturated``, ``ramp`` (the torque's ramp factor, 0..1)
``/phase``         ``phase`` (index), ``phase_name``, ``segment``, ``pose``, ``movement``,
                   ``target`` [rad], ``cue``
``/loop``          ``host_time``, ``device_time`` [s], ``state_sequence``, ``fresh``,
                   ``status``, ``period_s``, ``latency_s``, ``work_s`` [s]
=================  ==========================================================================

Every message carries ``t``, the recording's clock (the period's index times the nominal
period), and ``n``, the rows it summarises. Its log time is :func:`log_time_ns`: the loop's
start on the wall clock plus ``t``, in nanoseconds.

**Decimation.** A window of ``n`` consecutive rows becomes one message, stamped with the
window's last row (its ``t``, its labels). Continuous signals are the window's mean: a boxcar
that attenuates what lies above the message rate before it is sampled (a pick would alias the
force sensor's noise into the plot), at the cost of a lag of ``(n − 1)/2`` periods (4.5 ms at
1 kHz into 100 Hz). Labels and codes (phase, pose, mode, status...) are picked from the last
row: a mean of labels means nothing. The loop's timing figures (``period_s``, ``latency_s``,
``work_s``) are the window's maximum, so that a late period is never averaged away. With
``n = 1`` (the MCAP's default) a message is exactly one row.
"""

import json
from dataclasses import dataclass

import numpy as np

from armweight.session.host import INTEGER_COLUMNS

__all__ = [
    "EMG_TOPIC",
    "Topic",
    "Windows",
    "decimation_for",
    "emg_schema",
    "log_time_ns",
    "message_payloads",
    "session_topics",
]

#: The EMG envelopes' topic: one field per muscle [V].
EMG_TOPIC = "/emg/envelope"

#: How each decimated column is reduced over its window (module docstring); others: mean.
_LAST = ("t", "host_time", "device_time", "state_sequence", "fresh", "status", "law_mode",
         "saturated", "segment", "pose", "movement", "target", "cue", "phase")  # fmt: skip
_MAX = ("period_s", "latency_s", "work_s")

#: Integer columns (written as JSON integers): the recording's.
_INTEGER = INTEGER_COLUMNS

_DESCRIPTIONS = {
    "/q": "joint angles [rad] and the position mode's reference (null outside it)",
    "/dq": "joint velocities [rad/s]",
    "/force": "the interaction force F [N] of V(7) or the cuff wrenches [N, N·m]",
    "/force_target": "the law's target force F_target [N]",
    "/torque": "the host's commanded torque tau_cmd and the device's applied tau_motor [N·m]",
    "/mode": "the law's mode, torque saturation and the ramp factor",
    "/phase": "the protocol's phase (index and name), segment, pose, movement, target, cue",
    "/loop": "the loop's clocks [s], state sequence and period, latency and work [s]",
}


@dataclass(frozen=True)
class Topic:
    """One channel: its topic, the recording's columns it carries and its JSON schema.

    Attributes
    ----------
    name : str
        The topic (``/q``).
    columns : tuple of str
        The recording's columns, as the message's fields.
    index : tuple of int
        Their positions in a row.
    schema : dict
        The JSON schema of a message.
    """

    name: str
    columns: tuple
    index: tuple
    schema: dict


def _belongs(column: str, joints) -> str:
    """The topic of a recording's column."""
    if column in ("t",):
        return ""
    prefixes = {"/q": ("q", "reference_q"), "/dq": ("dq",), "/torque": ("tau_cmd", "tau_motor")}
    for topic, names in prefixes.items():
        for name in names:
            if column == name or column in {f"{name}_{j}" for j in joints}:
                return topic
    if column == "F_target":
        return "/force_target"
    if column in ("law_mode", "saturated", "ramp"):
        return "/mode"
    if column in ("phase", "segment", "pose", "movement", "target", "cue"):
        return "/phase"
    return "/loop"


def _field_schema(column: str) -> dict:
    if column in _INTEGER:
        return {"type": "integer"}
    # NaN (reference_q under a law, a target while moving) is written as null.
    return {"type": ["number", "null"]}


def session_topics(columns, *, joint_names=(), force_names=()) -> list:
    """The channels of a session's rows (module docstring), in a fixed order.

    Parameters
    ----------
    columns : sequence of str
        The recording's columns, in a row's order.
    joint_names : sequence of str, optional
        An arm's joints (their columns are ``q_<joint>``...); a sagittal device has none.
    force_names : sequence of str, optional
        The force channels (``F``, the cuffs' ``<cuff>_fx``...), also as ``sensor_<name>``.

    Returns
    -------
    list of Topic
        Every column but ``t`` in exactly one topic; topics without columns are left out.
    """
    columns = list(columns)
    forces = set(force_names) | {f"sensor_{name}" for name in force_names}
    order = ["/q", "/dq", "/force", "/force_target", "/torque", "/mode", "/phase", "/loop"]
    members = {topic: [] for topic in order}
    for column in columns:
        topic = "/force" if column in forces else _belongs(column, joint_names)
        if topic:
            members[topic].append(column)
    out = []
    for topic in order:
        names = tuple(members[topic])
        if not names:
            continue
        properties = {"t": {"type": "number", "description": "the recording's clock [s]"},
                      "n": {"type": "integer", "description": "rows in the window"}}  # fmt: skip
        properties |= {name: _field_schema(name) for name in names}
        if topic == "/phase":
            properties["phase_name"] = {"type": "string"}
        schema = {
            "title": f"armweight{topic.replace('/', '.')}",
            "description": _DESCRIPTIONS[topic],
            "type": "object",
            "properties": properties,
            "required": ["t", "n", *names],
        }
        out.append(Topic(topic, names, tuple(columns.index(c) for c in names), schema))
    return out


def emg_schema(muscles) -> dict:
    """The JSON schema of ``/emg/envelope``: ``t`` [s], ``n`` and one field per muscle [V].

    Parameters
    ----------
    muscles : sequence of str
        The muscles, as the EMG source names them (``biceps``...).

    Returns
    -------
    dict
    """
    properties = {"t": {"type": "number", "description": "the recording's clock [s]"},
                  "n": {"type": "integer", "description": "envelope samples averaged"}}  # fmt: skip
    properties |= {m: {"type": ["number", "null"], "description": "envelope [V] (null: NaN)"}
                   for m in muscles}  # fmt: skip
    return {
        "title": "armweight.emg.envelope",
        "description": "each muscle's EMG envelope (V's band-pass, rectification, 10 Hz)",
        "type": "object",
        "properties": properties,
        "required": ["t", "n", *muscles],
    }


def decimation_for(rate_hz: float, target_hz: float | None) -> int:
    """Rows per message for a message rate of at least ``target_hz`` (None: every row).

    Parameters
    ----------
    rate_hz : float
        The loop's rate [Hz].
    target_hz : float or None
        The least message rate wanted [Hz].

    Returns
    -------
    int
        ``floor(rate_hz / target_hz)``, at least 1: the message rate ``rate_hz / n`` is never
        below ``target_hz``.

    Examples
    --------
    >>> decimation_for(1000.0, 100.0), decimation_for(1800.0, 100.0), decimation_for(1000.0, None)
    (10, 18, 1)
    """
    if target_hz is None:
        return 1
    return max(1, int(np.floor(rate_hz / float(target_hz) + 1e-9)))


def log_time_ns(epoch_ns: int, t) -> np.ndarray:
    """Log times [ns since the Unix epoch] of the recording's clock ``t`` [s].

    ``epoch_ns + round(t · 10⁹)``: ``epoch_ns`` is the loop's start on the wall clock (the
    MCAP's metadata keeps it as ``start_unix_ns``), so that Foxglove shows the session's date
    and ``(log_time − start_unix_ns) / 10⁹`` gives ``t`` back to the nanosecond.

    Parameters
    ----------
    epoch_ns : int
        The loop's start [ns since the Unix epoch].
    t : float or array_like
        The recording's clock [s].

    Returns
    -------
    numpy.ndarray of int64
    """
    return int(epoch_ns) + np.rint(np.asarray(t, dtype=float) * 1e9).astype(np.int64)


class Windows:
    """Groups rows into windows of ``n`` consecutive rows, across batches.

    Parameters
    ----------
    columns : sequence of str
        The row's columns (their reduction: module docstring).
    n : int
        Rows per window.
    """

    def __init__(self, columns, n: int):
        self.n = int(n)
        self.carry = np.zeros((0, len(columns)))
        columns = list(columns)
        self.last = [k for k, c in enumerate(columns) if c in _LAST]
        self.max = [k for k, c in enumerate(columns) if c in _MAX]
        self.mean = [k for k, c in enumerate(columns) if c not in _LAST and c not in _MAX]

    def push(self, rows: np.ndarray, *, flush=False):
        """The reduced rows of the windows completed by ``rows``: ``(values, counts)``.

        ``flush`` also closes the incomplete window left at the end (the session's end).
        """
        rows = np.concatenate([self.carry, np.asarray(rows, dtype=float)])
        whole = (len(rows) // self.n) * self.n
        self.carry = rows[whole:]
        full = rows[:whole].reshape(-1, self.n, rows.shape[1])
        values, counts = self._reduce(full), np.full(len(full), self.n)
        if flush and len(self.carry):
            tail = self._reduce(self.carry[None])
            values = np.concatenate([values, tail])
            counts = np.concatenate([counts, [len(self.carry)]])
            self.carry = self.carry[:0]
        return values, counts

    def _reduce(self, windows: np.ndarray) -> np.ndarray:
        out = np.empty((windows.shape[0], windows.shape[2]))
        if windows.shape[0] == 0:
            return out
        out[:, self.last] = windows[:, -1, self.last]
        out[:, self.max] = windows[:, :, self.max].max(axis=1)
        with np.errstate(invalid="ignore"):
            # A window all NaN (reference_q under a law) stays NaN, without a warning.
            sums = np.nansum(windows[:, :, self.mean], axis=1)
            finite = np.isfinite(windows[:, :, self.mean]).sum(axis=1)
            out[:, self.mean] = np.where(finite == windows.shape[1], sums / windows.shape[1],
                                         np.nan)  # fmt: skip
        return out


def _json_value(value: float, integer: bool):
    if integer:
        return int(value)
    return float(value) if np.isfinite(value) else None


def _phase_slot(value, count) -> int:
    """The index into the phase names of a phase code (``count``, the "" slot, when none)."""
    k = int(value)
    return k if 0 <= k < count else count


def message_payloads(topic: Topic, values: np.ndarray, counts, *, t_index: int, phases=()):
    """The JSON payloads (bytes) of one topic for reduced rows ``values``.

    Parameters
    ----------
    topic : Topic
    values : numpy.ndarray
        Reduced rows (windows × columns), from :meth:`Windows.push`.
    counts : sequence of int
        Rows per window.
    t_index : int
        The ``t`` column's position.
    phases : sequence of str, optional
        Phase ``k``'s name (``/phase``'s ``phase_name``; ``""`` for −1, the ramp-out).

    Returns
    -------
    list of bytes
    """
    # One %-template per topic: a row's text is ``template % values`` (a float's %r is its
    # shortest round-trip repr, as json.dumps writes it); a row with a NaN goes through
    # json.dumps, which writes it as null.
    integer = [c in _INTEGER for c in topic.columns]
    fields = [f"{json.dumps(c)}: " + ("%d" if i else "%r") for c, i in zip(topic.columns, integer,
                                                                         strict=True)]  # fmt: skip
    phase_at = topic.columns.index("phase") if "phase" in topic.columns else None
    tail = ', "phase_name": %s' if phase_at is not None else ""
    template = '{"t": %r, "n": %d, ' + ", ".join(fields) + tail + "}"
    names = [json.dumps(name) for name in phases] + [json.dumps("")]  # −1 (and beyond): ""
    table = values[:, list(topic.index)]
    finite = np.isfinite(table).all(axis=1)
    out = []
    for row, t, count, plain in zip(table.tolist(), values[:, t_index].tolist(), counts, finite,
                                    strict=True):  # fmt: skip
        extra = (names[_phase_slot(row[phase_at], len(phases))],) if phase_at is not None else ()
        if plain:
            out.append((template % (t, count, *row, *extra)).encode())
            continue
        message = {"t": t, "n": int(count)}
        for name, value, is_int in zip(topic.columns, row, integer, strict=True):
            message[name] = _json_value(value, is_int)
        if phase_at is not None:
            message["phase_name"] = json.loads(extra[0])
        out.append(json.dumps(message, allow_nan=False).encode())
    return out
