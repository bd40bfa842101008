"""EDF, EDF+ and BDF files (European Data Format, 16 and 24 bit), read with ``pyedflib``.

Each signal is a channel of the stream ``edf``, named ``edf.<label>`` with its own rate; its
unit is the header's physical dimension (``uV``, ``mV``...), its values the physical values
(digital values through the header's calibration). Times are ``unix`` seconds from the
header's start date and time, taken as UTC (EDF stores no time zone), plus ``i / rate``.
Discontinuous EDF+D files are refused.

Memory: the header is read for the list; each channel asked for is read whole (8 bytes per
sample), the others never.
"""

import calendar
from pathlib import Path

import numpy as np

from armweight.errors import ArmweightError
from armweight.io.lab.channels import Channel, Samples

__all__ = ["list_edf", "read_edf"]


def _open(path: Path):
    import pyedflib

    try:
        reader = pyedflib.EdfReader(str(path))
    except OSError as exc:
        text = " ".join(str(exc).split())[:80]
        raise ArmweightError(
            f"{path.name}: cannot be read as EDF/BDF ({text}); check the file"
        ) from None
    with open(path, "rb") as handle:
        reserved = handle.read(236)[192:236]  # the header's "reserved" field: EDF+C or EDF+D
    if reserved.startswith((b"EDF+D", b"BDF+D")):
        reader.close()
        raise ArmweightError(
            f"{path.name}: a discontinuous EDF+D/BDF+D file; export it as continuous (EDF+C)"
        )
    return reader


def _start_unix(reader) -> float:
    start = reader.getStartdatetime()
    return calendar.timegm(start.timetuple()) + start.microsecond * 1e-6


def _channels(reader) -> list[Channel]:
    labels = [str(label).strip() for label in reader.getSignalLabels()]
    rates = reader.getSampleFrequencies()
    counts = reader.getNSamples()
    return [
        Channel(
            f"edf.{label}",
            label,
            "edf",
            float(rates[k]),
            str(reader.getPhysicalDimension(k)).strip(),
            int(counts[k]),
            "unix",
        )
        for k, label in enumerate(labels)
    ]


def list_edf(path) -> list[Channel]:
    """The signals of an EDF or BDF file.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.edf`` or ``.bdf`` file.

    Returns
    -------
    list of Channel
        One per signal (annotations excluded), on the ``unix`` clock.
    """
    path = Path(path)
    reader = _open(path)
    try:
        return _channels(reader)
    finally:
        reader.close()


def read_edf(path, channels) -> list[Samples]:
    """The physical samples of some signals of an EDF or BDF file.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.edf`` or ``.bdf`` file.
    channels : sequence of Channel
        Channels of :func:`list_edf`.

    Returns
    -------
    list of Samples
        Unix times [s] (start time + i / rate) and physical values in the header's unit.
    """
    path = Path(path)
    reader = _open(path)
    try:
        start = _start_unix(reader)
        names = [c.name for c in _channels(reader)]
        out = []
        for channel in channels:
            index = names.index(channel.name)
            values = np.asarray(reader.readSignal(index), dtype=float)
            times = start + np.arange(values.size) / channel.rate_hz
            out.append(Samples(times, values, channel))
        return out
    finally:
        reader.close()
