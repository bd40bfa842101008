"""Delsys CSV exports (EMGworks Analysis, Trigno Discover): a time column before each channel.

The header row is the first of the file's first 64 lines with a time column (``X[s]``,
``X [s]``, ``Time Series (s)``, ``Time (s)``); each other non-empty cell of that row is a
channel, sampled at the times of the nearest time column on its left (Delsys sensors run at
their own rates: EMG near 2 kHz, accelerometers near 150 Hz). A unit in brackets or parentheses
ends the label (``EMG 1 (mV)``, ``R BICEPS: EMG 1 [V]``); a non-numeric row just above the
header names the sensors (``Biceps (81590)``) and becomes the stream. A channel is named
``<stream>.<label>`` (the stream is ``delsys`` without a sensor row); its rate is measured from
the first data rows. Lines after the header that do not start with a number (a ``Sample Rate``
row) are skipped. Times are ``file`` seconds.

Memory: the header is read line by line; the channels asked for and their time columns are
read with ``pandas.read_csv(usecols=...)``: 8 bytes per sample per column read.
"""

import re
from pathlib import Path

import numpy as np
import pandas as pd

from armweight.errors import ArmweightError
from armweight.io.lab._csvtext import cells as split_cells
from armweight.io.lab._csvtext import is_number
from armweight.io.lab.channels import Channel, Samples, numeric_column

__all__ = ["is_delsys_csv", "list_delsys", "read_delsys"]

_TIME = re.compile(r"^(x\s*\[s\]|x\s*\(s\)|time(\s*series)?\s*[\[(]s[\])])$", re.IGNORECASE)
_UNIT = re.compile(r"^(.*?)\s*[\[(]\s*([^\])]*)\s*[\])]\s*$")
_HEAD_LINES = 64
_RATE_ROWS = 200


def _header(path: Path):
    """(header row index, header cells, sensor row cells or None, first data row index)."""
    previous = None
    with open(path, encoding="utf-8-sig", errors="replace") as handle:
        for row, line in enumerate(handle):
            if row >= _HEAD_LINES:
                break
            cells = split_cells(line)
            if any(_TIME.match(c) for c in cells):
                skip = row + 1
                for data in handle:
                    first = split_cells(data)[0]
                    if is_number(first):
                        break
                    skip += 1
                sensors = previous if previous and any(previous) else None
                return row, cells, sensors, skip
            previous = cells
    return None


def is_delsys_csv(path) -> bool:
    """Whether a ``.csv`` file has a Delsys header row (a time column like ``X[s]``).

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    bool
    """
    try:
        return _header(Path(path)) is not None
    except OSError:
        return False


def _layout(path: Path):
    """[(Channel without rate, value column, time column)] and the first data row."""
    found = _header(path)
    if found is None:
        raise ArmweightError(
            f"{path.name}: no Delsys header row (a column 'X[s]') in the first {_HEAD_LINES} lines"
        )
    _, cells, sensors, skip = found
    out, time_column, stream = [], None, "delsys"
    for k, cell in enumerate(cells):
        if sensors is not None and k < len(sensors) and sensors[k]:
            stream = sensors[k]
        if _TIME.match(cell):
            time_column = k
            continue
        if not cell or time_column is None:
            continue
        match = _UNIT.match(cell)
        label, unit = (match.group(1), match.group(2)) if match else (cell, "")
        out.append((f"{stream}.{label}", label, stream, unit, k, time_column))
    return out, skip


def _read(path: Path, columns, skip, nrows=None) -> pd.DataFrame:
    try:
        return pd.read_csv(
            path,
            skiprows=skip,
            header=None,
            usecols=sorted(set(columns)),
            nrows=nrows,
            encoding="utf-8-sig",
            skip_blank_lines=True,
        )
    except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        text = " ".join(str(exc).split())[:80]
        raise ArmweightError(f"{path.name}: the Delsys data cannot be read ({text})") from None


def _rate(times) -> float | None:
    times = times[np.isfinite(times)]
    steps = np.diff(times)
    return float(1.0 / np.median(steps)) if steps.size and np.median(steps) > 0 else None


def list_delsys(path) -> list[Channel]:
    """The channels of a Delsys CSV export, with rates measured from the first rows.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.csv`` export.

    Returns
    -------
    list of Channel
        One per channel, on the ``file`` clock (``n_samples`` left None: not counted).
    """
    path = Path(path)
    layout, skip = _layout(path)
    head = _read(path, [c[5] for c in layout], skip, nrows=_RATE_ROWS)

    def times(column):
        return numeric_column(
            head[column], file=path.name, what=f"column {column + 1}", first_row=skip + 1
        )

    return [
        Channel(name, label, stream, _rate(times(tc)), unit, None, "file")
        for name, label, stream, unit, _, tc in layout
    ]


def read_delsys(path, channels) -> list[Samples]:
    """The samples of some channels of a Delsys CSV export.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.csv`` export.
    channels : sequence of Channel
        Channels of :func:`list_delsys`.

    Returns
    -------
    list of Samples
        File times [s] of each channel's time column and values in the label's unit; rows
        where a slower channel has no sample are dropped.
    """
    path = Path(path)
    layout, skip = _layout(path)
    where = {name: (vc, tc) for name, _, _, _, vc, tc in layout}
    wanted = [where[c.name] for c in channels]
    table = _read(path, [k for pair in wanted for k in pair], skip)
    out = []
    for channel, (vc, tc) in zip(channels, wanted, strict=True):
        times, values = (
            numeric_column(table[c], file=path.name, what=f"column {c + 1}", first_row=skip + 1)
            for c in (tc, vc)
        )
        keep = np.isfinite(times) & np.isfinite(values)
        out.append(Samples(times[keep], values[keep], channel))
    return out
