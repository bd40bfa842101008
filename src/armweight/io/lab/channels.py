"""What a lab file holds: its channels (name, rate, unit, clock) and their samples.

Every reader of :mod:`armweight.io.lab` describes a file as a list of :class:`Channel` (cheap:
headers only, what ``armweight convert --list`` prints) and reads the channels asked for as
:class:`Samples` (times on the file's own clock, values in the file's unit). :func:`to_si`
turns a unit the file states into armweight's SI unit.
"""

import math
import re
from dataclasses import dataclass, field

import numpy as np

from armweight.errors import ArmweightError

__all__ = ["CLOCKS", "Channel", "Samples", "match_channel", "numeric_column", "to_si"]

#: Clock kinds: ``unix`` (seconds since 1970, UTC: ROS 2 header stamps, EDF start times),
#: ``lsl`` (Lab Streaming Layer's ``local_clock`` of the recording host, XDF), ``file``
#: (seconds from the file's own start: C3D, Vicon and Delsys exports).
CLOCKS = ("unix", "lsl", "file")

# Unit as a file writes it (lower case, spaces removed) → (SI unit, factor to SI).
_UNITS = {
    "v": ("V", 1.0),
    "volt": ("V", 1.0),
    "volts": ("V", 1.0),
    "mv": ("V", 1e-3),
    "millivolts": ("V", 1e-3),
    "uv": ("V", 1e-6),
    "µv": ("V", 1e-6),
    "μv": ("V", 1e-6),
    "microvolts": ("V", 1e-6),
    "rad": ("rad", 1.0),
    "radians": ("rad", 1.0),
    "deg": ("rad", math.pi / 180.0),
    "degree": ("rad", math.pi / 180.0),
    "degrees": ("rad", math.pi / 180.0),
    "°": ("rad", math.pi / 180.0),
    "rad/s": ("rad/s", 1.0),
    "deg/s": ("rad/s", math.pi / 180.0),
    "n": ("N", 1.0),
    "newton": ("N", 1.0),
    "nm": ("N·m", 1.0),
    "n·m": ("N·m", 1.0),
    "n.m": ("N·m", 1.0),
    "n*m": ("N·m", 1.0),
    "nmm": ("N·m", 1e-3),
    "m": ("m", 1.0),
    "mm": ("m", 1e-3),
    "s": ("s", 1.0),
}


@dataclass(frozen=True)
class Channel:
    """One channel of a lab file, as ``armweight convert --list`` shows it.

    Attributes
    ----------
    name : str
        Full name, ``<stream>.<label>`` (``/joint_states.position[3]``, ``BioSemi.Ch1``); a
        ``--map`` source matches it, one of ``aliases``, or ``label`` when unique.
    label : str
        The channel's own label in its stream (``EMG3``, ``position[3]``).
    stream : str
        The stream, topic or section holding it (``analog``, ``/joint_states``, ``Devices``).
    rate_hz : float or None
        Nominal sampling rate [Hz]; None for an irregular stream (markers, messages).
    unit : str
        The unit the file states (``V``, ``uV``, ``deg``); ``""`` when the file gives none.
    n_samples : int or None
        Number of samples, when the header says it without reading the data.
    clock : str
        One of :data:`CLOCKS`: the clock of the sample times.
    aliases : tuple of str
        Other full names that match (``/joint_states.position[elbow]`` beside ``...[3]``).
    """

    name: str
    label: str
    stream: str
    rate_hz: float | None
    unit: str
    n_samples: int | None
    clock: str
    aliases: tuple = field(default=())


@dataclass(frozen=True, eq=False)
class Samples:
    """The samples of one channel on its file's clock.

    Attributes
    ----------
    time_s : numpy.ndarray, shape (n,)
        Sample times [s] on the channel's clock after ``epoch_s``, float64.
    values : numpy.ndarray, shape (n,)
        Values in the file's unit, float64.
    channel : Channel
        What was read.
    epoch_s : float, optional
        The clock's time of ``time_s = 0`` [s]: a unix time (1.7e9 s) is kept apart from the
        times after it, which float64 then holds to far better than 0.1 µs.
    """

    time_s: np.ndarray
    values: np.ndarray
    channel: Channel
    epoch_s: float = 0.0


def match_channel(source: str, channels, *, file: str) -> Channel:
    """The channel a ``--map`` source names: its full name, an alias, or a unique label.

    Parameters
    ----------
    source : str
        The source side of ``SRC=DST``.
    channels : sequence of Channel
        The channels of the inputs.
    file : str
        Inputs named in the error message.

    Returns
    -------
    Channel

    Raises
    ------
    ArmweightError
        If no channel has that name, or a bare label is in several streams.

    Examples
    --------
    >>> a = Channel("analog.EMG1", "EMG1", "analog", 2000.0, "V", 10, "file")
    >>> match_channel("EMG1", [a], file="x.c3d").name
    'analog.EMG1'
    """
    exact = [c for c in channels if source == c.name or source in c.aliases]
    if exact:
        return exact[0]
    by_label = [c for c in channels if c.label == source]
    if len(by_label) == 1:
        return by_label[0]
    if len(by_label) > 1:
        names = ", ".join(c.name for c in by_label[:3])
        raise ArmweightError(
            f"{file}: channel '{source}' is in several streams ({names}); give its full name"
        )
    shown = ", ".join(c.name for c in list(channels)[:4]) + (", ..." if len(channels) > 4 else "")
    raise ArmweightError(
        f"{file}: no channel '{source}' (channels: {shown}); list them with "
        "armweight convert --list"
    )


def to_si(unit: str) -> tuple[str, float]:
    """armweight's SI unit and the factor to it of a unit a file states.

    Parameters
    ----------
    unit : str
        As the file writes it: ``V``, ``mV``, ``uV``, ``µV``, ``deg``, ``N``, ``Nm``, ``mm``...

    Returns
    -------
    si : str
        The SI unit (``V``, ``rad``, ``N``, ``N·m``, ``m``...), or ``""`` for a unit unknown here
        (then the factor is 1 and the values are taken as they are).
    factor : float
        Multiply the values by it.

    Examples
    --------
    >>> to_si("uV")
    ('V', 1e-06)
    >>> to_si(" Deg ")[0]
    'rad'
    """
    key = re.sub(r"\s+", "", str(unit)).lower()
    return _UNITS.get(key, ("", 1.0))


def numeric_column(series, *, file: str, what: str, first_row: int = 0) -> np.ndarray:
    """A table column as float64, or an error naming the first cell that is not a number.

    Parameters
    ----------
    series : pandas.Series
        The column as read (empty cells are NaN).
    file : str
        The file's name, for the message.
    what : str
        The column, for the message.
    first_row : int, optional
        The file's line number (1-based) of the column's first cell.

    Returns
    -------
    numpy.ndarray
        float64, NaN where a cell is empty.
    """
    import pandas as pd

    if pd.api.types.is_numeric_dtype(series) and not pd.api.types.is_bool_dtype(series):
        return series.to_numpy(dtype=float, na_value=np.nan)  # pandas read numbers: no copy
    values = pd.to_numeric(series, errors="coerce")
    bad = values.isna() & series.notna() & (series.astype(str).str.strip() != "")
    if bad.any():
        row = int(np.flatnonzero(bad.to_numpy())[0])
        cell = str(series.iloc[row])[:24]
        raise ArmweightError(
            f"{file}: {what} is not a number at line {first_row + row} ({cell!r}); check the export"
        )
    return values.to_numpy(dtype=float, na_value=np.nan)
