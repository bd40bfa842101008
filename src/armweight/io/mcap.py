"""Read a session's MCAP file (``armweight session run --mcap``) as a recording.

The file holds the session's channels (:mod:`armweight.session.channels`: ``/q``, ``/dq``,
``/force``, ``/force_target``, ``/torque``, ``/mode``, ``/phase``, ``/loop``, JSON messages that
carry the recording's columns as fields and ``t``, the recording's clock) and one metadata
record, ``armweight.recording``: the columns in order, which topic carries which, the table's
rate, the decimation, ``start_unix_ns`` (the origin of the log times) and the recording's
sidecar. :func:`read_mcap` joins the topics' messages on ``t`` into the recording's table and
validates it as :func:`~armweight.io.read_recording` validates a Parquet file, which reads an
``.mcap`` path through this function.

At the default (every row) the table is the recording's, value for value. A decimated file
(``--mcap-rate``) holds window means stamped with each window's last row (labels picked
there): holds' means, and with them V's identification, survive; tracking errors, movement
kinematics and the loop's timing are computed at the lower rate and differ (docs/session.md).
"""

import json
from pathlib import Path

import numpy as np
import pandas as pd

from armweight.errors import RecordingError
from armweight.io.atomic import file_sha256

__all__ = ["MCAP_METADATA", "read_mcap"]

#: The metadata record a session's MCAP carries (:class:`armweight.session.live.McapLog`).
MCAP_METADATA = "armweight.recording"


def _layout(reader, name):
    """The ``armweight.recording`` metadata, parsed."""
    found = None
    for record in reader.iter_metadata():
        if record.name == MCAP_METADATA:
            found = record.metadata
    if found is None:
        raise RecordingError(
            f"{name}: no '{MCAP_METADATA}' metadata; this MCAP was not written by "
            "`armweight session run --mcap` (or the session did not end)"
        )
    try:
        return {
            "columns": json.loads(found["columns"]),
            "topics": json.loads(found["topics"]),
            "constant_text": json.loads(found.get("constant_text", "{}")),
            "rate_hz": float(found["rate_hz"]),
            "decimation": int(found["decimation"]),
            "start_unix_ns": int(found["start_unix_ns"]),
            "sidecar": json.loads(found["sidecar"]),
            "integer_columns": json.loads(found.get("integer_columns", "[]")),
        }
    except (KeyError, ValueError, TypeError) as error:
        message = f"{name}: its '{MCAP_METADATA}' metadata is damaged ({error})"
        raise RecordingError(message) from None


def read_mcap(path, *, required=("t", "q", "F")):
    """Read a session's MCAP file into the recording it was logged from.

    Parameters
    ----------
    path : str or os.PathLike
        An ``.mcap`` file written by :class:`armweight.session.live.McapLog`.
    required : sequence of str, optional
        Columns that must be present, as :func:`~armweight.io.read_recording`.

    Returns
    -------
    Recording
        ``data``: the recording's columns, in its order (the loop's rows, or the windows of a
        decimated file), ``law`` re-added; ``meta``: the recording's sidecar, with
        ``sample_rate_hz`` the file's rate and ``extra["mcap"]`` its decimation.

    Raises
    ------
    RecordingError
        A file that is not MCAP, lacks the metadata, or whose topics disagree on ``t``.
    """
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    from armweight.io.recording import Recording, _meta_from_dict, validate_recording

    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"{path.name}: no such file ({path}); check the path")
    try:
        with open(path, "rb") as handle:
            reader = make_reader(handle)
            layout = _layout(reader, path.name)
            wanted = set(layout["topics"])
            fields = {topic: [] for topic in wanted}
            # In the file's order (the reader's log-time heap costs 4 times the rest); each
            # topic is sorted by t below.
            messages = reader.iter_messages(topics=sorted(wanted), log_time_order=False)
            for _schema, channel, message in messages:
                fields[channel.topic].append(message.data)
    except RecordingError:
        raise
    except (McapError, OSError, ValueError, EOFError) as error:
        raise RecordingError(
            f"{path.name}: cannot be read as MCAP ({error}); check the file is complete"
        ) from None
    table = _join(fields, layout, path.name)
    meta = _meta_from_dict(layout["sidecar"], path.name)
    data = validate_recording(table, required=required, name=path.name, meta=meta)
    return Recording(data=data, meta=meta, source=path, sha256=file_sha256(path))


def _join(fields, layout, name) -> pd.DataFrame:
    """The recording's table from each topic's JSON messages, joined on ``t``."""
    columns, out, t = layout["columns"], {}, None
    for topic, names in layout["topics"].items():
        # One JSON array of a topic's messages: one parse, not one per message.
        messages = json.loads(b"[" + b",".join(fields[topic]) + b"]")
        times = np.array([m["t"] for m in messages], dtype=float)
        order = np.argsort(times, kind="stable")
        messages, times = [messages[k] for k in order], times[order]
        if t is None:
            t = times
        elif times.shape != t.shape or np.any(times != t):
            raise RecordingError(
                f"{name}: topic {topic} has {len(times)} messages, another {len(t)} (or other "
                "times); the file is incomplete"
            )
        for column in names:
            # None (a NaN written as null) becomes NaN in a float array.
            out[column] = np.array([m[column] for m in messages], dtype=float)
    if t is None:
        raise RecordingError(f"{name}: no messages")
    out["t"] = t
    table = pd.DataFrame({c: out[c] for c in columns if c in out})
    for column in layout["integer_columns"]:
        if column in table:
            table[column] = table[column].astype(np.int64)
    for column, value in layout["constant_text"].items():
        table[column] = value
    return table
