"""Lab Streaming Layer (LSL, ``pylsl``) as the session uses it: quiet, found, described.

An EMG system publishes its samples as an LSL stream (Delsys Trigno's LSL app, an Intan or
OpenBCI app, the virtual device's outlet: :mod:`armweight.session.virtual_emg`). Streams are
found by name or type (``resolve_byprop``), and described in the XDF meta-data convention
(``desc/channels/channel/{label,unit,type}``, https://github.com/sccn/xdf/wiki/EMG-Meta-Data).

liblsl logs INFO lines to stderr; :func:`quiet_lsl` sets its log level from the program, with no
configuration file, before any other LSL call.
"""

import numpy as np

from armweight.errors import ArmweightError

__all__ = [
    "UNIT_SCALE",
    "channel_meta",
    "median_spread",
    "quiet_lsl",
    "resolve_emg_stream",
    "unit_scale",
]

#: XDF/LSL unit names → volts per unit (the units EMG apps write; lower-cased, "µ" or "u").
UNIT_SCALE = {
    "v": 1.0,
    "volt": 1.0,
    "volts": 1.0,
    "mv": 1e-3,
    "millivolt": 1e-3,
    "millivolts": 1e-3,
    "uv": 1e-6,
    "µv": 1e-6,
    "μv": 1e-6,
    "microvolt": 1e-6,
    "microvolts": 1e-6,
}

#: liblsl's loguru verbosity: -3 keeps fatal messages only (INFO is 0, ERROR -2). A lost stream
#: is reported by the companion in one line of its own, not by liblsl's reconnection notices.
_LOG_LEVEL = -3


#: After the first stream answered, how long to wait for a second that matches [s] (a choice:
#: on one network segment every outlet answers within milliseconds).
_SECOND_LOOK_S = 0.3


def quiet_lsl() -> None:
    """Silence liblsl's INFO and reconnection lines (call before any other LSL function).

    Uses ``pylsl.set_config_content`` (the ``[log] level`` of ``lsl_api.cfg``): nothing is
    written to disk. Later calls do nothing, as liblsl reads its configuration once.
    """
    import pylsl

    pylsl.set_config_content(f"[log]\nlevel = {_LOG_LEVEL}\n")


def resolve_emg_stream(name=None, *, timeout_s=5.0):
    """The one EMG stream on the network: by name or source_id, or the only one of type EMG.

    Parameters
    ----------
    name : str, optional
        The stream's name or source_id; default: any stream of type ``EMG``.
    timeout_s : float, optional
        How long to look [s].

    Returns
    -------
    pylsl.StreamInfo

    Raises
    ------
    ArmweightError
        No such stream within the timeout, or several (name them with ``--emg NAME``).
    """
    import pylsl

    quiet_lsl()
    if name and "'" in str(name):
        raise ArmweightError(f"--emg {name!r}: a stream name without quotes")
    predicate = f"name='{name}' or source_id='{name}'" if name else "type='EMG'"
    found = pylsl.resolve_bypred(predicate, 1, float(timeout_s))
    if found:
        # The first answer ends the wait; a little longer, for a second stream that matches.
        found += pylsl.resolve_bypred(predicate, 2, _SECOND_LOOK_S)
    if not found:
        what = f"named {name!r}" if name else "of type EMG"
        raise ArmweightError(
            f"no LSL stream {what} found within {timeout_s:g} s: start the EMG app (or "
            "armweight device serve with a user) on this network, or name it with --emg NAME"
        )
    # Several outlets may answer twice (one per interface): one stream per source_id.
    unique = {(info.source_id() or info.uid()): info for info in found}
    if len(unique) > 1:
        names = ", ".join(sorted(f"{i.name()} ({i.source_id()})" for i in unique.values()))
        raise ArmweightError(
            f"{len(unique)} LSL EMG streams found ({names}): pick one with --emg NAME"
        )
    return next(iter(unique.values()))


def channel_meta(info) -> list:
    """Each channel's ``(label, unit, type)`` from a stream's description (None where absent).

    Parameters
    ----------
    info : pylsl.StreamInfo
        With its full description (from an inlet's ``info()``).

    Returns
    -------
    list of tuple
        One ``(label, unit, type)`` per channel, in the stream's order.
    """
    out = []
    channel = info.desc().child("channels").child("channel")
    while not channel.empty() and len(out) < info.channel_count():
        fields = tuple(channel.child_value(key) or None for key in ("label", "unit", "type"))
        out.append(fields)
        channel = channel.next_sibling("channel")
    out += [(None, None, None)] * (info.channel_count() - len(out))
    return out


def unit_scale(unit) -> float:
    """Volts per unit of an LSL channel's unit.

    Parameters
    ----------
    unit : str or None
        The channel's ``unit`` (:data:`UNIT_SCALE`'s names); None or empty: volts assumed.

    Returns
    -------
    float
        [V per unit].
    """
    if unit is None or not str(unit).strip():
        return 1.0
    key = str(unit).strip().lower()
    if key not in UNIT_SCALE:
        raise ArmweightError(
            f"EMG channel unit {unit!r} unknown: the stream must give volts, millivolts or "
            "microvolts"
        )
    return UNIT_SCALE[key]


def median_spread(values) -> tuple:
    """Median and spread (max − min) of some numbers; NaN when there are none.

    Parameters
    ----------
    values : array_like
        [any unit].

    Returns
    -------
    tuple of float
        ``(median, spread)`` in the values' unit.
    """
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return float("nan"), float("nan")
    return float(np.median(values)), float(values.max() - values.min())
