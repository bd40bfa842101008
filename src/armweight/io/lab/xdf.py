"""XDF files (Lab Streaming Layer's recordings, LabRecorder), read with ``pyxdf``.

Every numeric stream is a stream of channels named ``<stream name>.<channel label>`` (the
labels of the stream header's ``desc/channels``, else ``ch1``, ``ch2``...); text streams
(markers) are skipped. Times are on the recording host's LSL clock: ``pyxdf`` applies the
clock offsets the file records (``synchronize_clocks``) and, for regular streams, replaces
jittered time stamps by a fitted line (``dejitter_timestamps``), its defaults.

Memory: ``pyxdf`` loads the whole file (about the file's size, as float64 for the numeric
streams); only the channels asked for are copied out.
"""

import logging
from pathlib import Path

import numpy as np

from armweight.errors import ArmweightError
from armweight.io.lab.channels import Channel, Samples

__all__ = ["list_xdf", "read_xdf"]


def _load(path: Path):
    import pyxdf

    # pyxdf reports clock-segment details through logging; the result is what matters here.
    logger = logging.getLogger("pyxdf.pyxdf")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        streams, _ = pyxdf.load_xdf(str(path))
    except Exception as exc:  # pyxdf raises bare Exceptions, struct and XML errors
        raise ArmweightError(
            f"{path.name}: cannot be read as XDF ({_first(exc)}); check the "
            "file is a complete LabRecorder recording"
        ) from None
    finally:
        logger.setLevel(level)
    return streams


def _first(exc) -> str:
    text = str(exc).strip().splitlines()
    return (text[0] if text else type(exc).__name__)[:80]


def _labels(info, count):
    """(label, unit) per channel from the stream header's ``desc/channels/channel``."""
    labels = [(f"ch{k + 1}", "") for k in range(count)]
    try:
        entries = info["desc"][0]["channels"][0]["channel"]
    except (IndexError, KeyError, TypeError):
        return labels
    for k, entry in enumerate(entries[:count]):
        label = (entry.get("label") or [""])[0] or labels[k][0]
        unit = (entry.get("unit") or [""])[0] or ""
        labels[k] = (str(label).strip(), str(unit).strip())
    return labels


def _streams(path: Path):
    """(stream name, info, times, data, [(label, unit)]) of every numeric stream."""
    out, seen = [], set()
    for stream in _load(path):
        info = stream["info"]
        if info["channel_format"][0] == "string":
            continue
        name = info["name"][0]
        if name in seen:
            name = f"{name}#{info['stream_id']}"
        seen.add(name)
        data = np.asarray(stream["time_series"], dtype=float)
        count = int(info["channel_count"][0])
        data = data.reshape(-1, count)
        out.append(
            (name, info, np.asarray(stream["time_stamps"], dtype=float), data, _labels(info, count))
        )
    return out


def _channels(name, info, times, labels):
    rate = float(info["nominal_srate"][0])
    return [
        Channel(f"{name}.{label}", label, name, rate if rate > 0 else None, unit, times.size, "lsl")
        for label, unit in labels
    ]


def list_xdf(path) -> list[Channel]:
    """The channels of an XDF file.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.xdf`` file.

    Returns
    -------
    list of Channel
        One per channel of every numeric stream, on the ``lsl`` clock.
    """
    path = Path(path)
    return [
        c for name, info, t, _, labels in _streams(path) for c in _channels(name, info, t, labels)
    ]


def read_xdf(path, channels) -> list[Samples]:
    """The samples of some channels of an XDF file.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.xdf`` file.
    channels : sequence of Channel
        Channels of :func:`list_xdf` to read.

    Returns
    -------
    list of Samples
        In the order of ``channels``: LSL times [s] and values in the file's unit.
    """
    path = Path(path)
    table = {}
    for name, info, times, data, labels in _streams(path):
        for k, channel in enumerate(_channels(name, info, times, labels)):
            table[channel.name] = (times, data[:, k], channel)
    return [
        Samples(table[c.name][0], np.ascontiguousarray(table[c.name][1]), table[c.name][2])
        for c in channels
    ]
