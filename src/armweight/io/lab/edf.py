"""EDF, EDF+ and BDF files (European Data Format, 16 and 24 bit), read with ``pyedflib``.

Each signal is a channel of the stream ``edf``, named ``edf.<label>`` with its own rate; its
unit is the header's physical dimension (``uV``, ``mV``...), its values the physical values
(digital values through the header's calibration). Times are ``unix`` seconds from the
header's start date and time (with EDF+'s sub-second start), taken as UTC (EDF stores no time
zone), plus ``i / rate``.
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
    """The header's start [unix s], its EDF+ sub-second part included.

    EDFlib gives the sub-second part in units of 100 ns; pyedflib 0.1.42's
    ``getStartdatetime`` divides it by 100 as if it were in ns, ten times too small (0.039 s for
    the 0.3945312 s of its own ``test_subsecond.edf``, which edfio reads right), so the fields
    are read here one by one.
    """
    whole = calendar.timegm(
        (
            reader.startdate_year,
            reader.startdate_month,
            reader.startdate_day,
            reader.starttime_hour,
            reader.starttime_minute,
            reader.starttime_second,
            0,
            0,
            0,
        )
    )
    return whole + reader.starttime_subsecond * 1e-7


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
        Times ``i / rate`` [s] after the unix start time (``epoch_s``), and physical values in
        the header's unit.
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
            times = np.arange(values.size) / channel.rate_hz
            out.append(Samples(times, values, channel, start))
        return out
    finally:
        reader.close()
