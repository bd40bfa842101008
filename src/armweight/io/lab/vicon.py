"""Vicon Nexus CSV exports: the ``Devices`` section (analog: EMG, force plates) and the
``Trajectories`` section (markers), read in bounded memory.

Each section is its name on a line, its rate [Hz] on the next, a row of device (or marker)
names, a row of labels starting ``Frame,Sub Frame``, a row of units and the data, up to a blank
line. A channel is named ``<device>.<label>`` (``Imported Delsys Trigno EMG 2.0 - Sensor
1.EMG1``; the bare label ``EMG1`` matches when it is unique) in the stream ``<device>``, at its
section's rate, with the unit of the units row (``V``, ``mV``, ``mm``...).

Times are ``file`` seconds, ``(Frame - 1) / frame_rate + Sub Frame / rate``: frame 1 at 0 s
(as a C3D file of the same trial), ``frame_rate`` the Trajectories section's rate, or the rate
over the sub-frames per frame found in the section.

Memory: the file is scanned line by line (one line at a time) to find the sections; the
channels asked for are then read with ``pandas.read_csv(usecols=...)``: 8 bytes per sample per
channel read, plus pandas' buffer for one block of lines.
"""

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from armweight.errors import ArmweightError
from armweight.io.lab._csvtext import cells, is_number
from armweight.io.lab.channels import Channel, Samples, numeric_column

__all__ = ["is_vicon_csv", "list_vicon", "read_vicon"]


@dataclass(frozen=True)
class _Section:
    name: str
    rate_hz: float
    first_row: int  # index (0-based) of the first data row
    n_rows: int
    columns: tuple  # (column index, device, label, unit) of every channel
    max_sub_frame: int


def is_vicon_csv(path) -> bool:
    """Whether a ``.csv`` file starts like a Vicon Nexus export (a section name, then a rate).

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    bool
    """
    try:
        with open(path, encoding="utf-8-sig", errors="replace") as handle:
            first = handle.readline().split(",")[0].strip()
            second = handle.readline().split(",")[0].strip()
    except OSError:
        return False
    return first in ("Devices", "Trajectories", "Model Outputs", "Joints") and is_number(second)


def _scan(path: Path) -> list[_Section]:
    sections, row = [], 0
    bad = f"{path.name}: not a Vicon Nexus CSV export"
    with open(path, encoding="utf-8-sig", errors="replace") as handle:
        lines = iter(handle)
        for line in lines:
            name = cells(line)[0]
            row += 1
            if not name:
                continue
            try:
                rate = float(cells(next(lines))[0])
                groups, labels, units = [cells(next(lines)) for _ in range(3)]
            except (StopIteration, ValueError):
                raise ArmweightError(
                    f"{bad} (section '{name[:24]}' at line {row} lacks its rate "
                    "and three header rows)"
                ) from None
            row += 4
            if labels[:2] != ["Frame", "Sub Frame"] or not rate > 0:
                raise ArmweightError(f"{bad} (line {row - 1} should start 'Frame,Sub Frame')")
            columns, device = [], ""
            for k in range(2, len(labels)):
                device = groups[k] if k < len(groups) and groups[k] else device
                if labels[k]:
                    unit = units[k] if k < len(units) else ""
                    columns.append((k, device or name, labels[k], unit))
            first, count, max_sub = row, 0, 0
            for data in lines:
                row += 1
                head = data.split(",", 2)
                if not head[0].strip():
                    break
                count += 1
                if len(head) > 1 and head[1].strip().isdigit():
                    max_sub = max(max_sub, int(head[1]))
            sections.append(_Section(name, rate, first, count, tuple(columns), max_sub))
    if not sections:
        raise ArmweightError(f"{bad} (no section found)")
    return sections


def _frame_rate(sections, section) -> float:
    for other in sections:
        if other.name == "Trajectories":
            return other.rate_hz
    return section.rate_hz / (section.max_sub_frame + 1)


def _channels(sections) -> list[tuple[Channel, _Section, int]]:
    out = []
    for section in sections:
        for column, device, label, unit in section.columns:
            channel = Channel(
                f"{device}.{label}", label, device, section.rate_hz, unit, section.n_rows, "file"
            )
            out.append((channel, section, column))
    return out


def list_vicon(path) -> list[Channel]:
    """The channels of a Vicon Nexus CSV export.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.csv`` export.

    Returns
    -------
    list of Channel
        One per column of every section, on the ``file`` clock.
    """
    return [c for c, _, _ in _channels(_scan(Path(path)))]


def _read_section(path: Path, section: _Section, columns):
    """(Frame, Sub Frame, the table of ``columns``) of one section."""
    try:
        table = pd.read_csv(
            path,
            skiprows=section.first_row,
            nrows=section.n_rows,
            header=None,
            usecols=[0, 1, *columns],
            encoding="utf-8-sig",
        )
    except (ValueError, pd.errors.ParserError) as exc:
        text = " ".join(str(exc).split())[:80]
        raise ArmweightError(
            f"{path.name}: section '{section.name}' cannot be read ({text})"
        ) from None
    frame, sub = (
        numeric_column(
            table[c], file=path.name, what=f"column {c + 1}", first_row=section.first_row + 1
        )
        for c in (0, 1)
    )
    return frame, sub, table


def read_vicon(path, channels) -> list[Samples]:
    """The samples of some channels of a Vicon Nexus CSV export.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.csv`` export.
    channels : sequence of Channel
        Channels of :func:`list_vicon`.

    Returns
    -------
    list of Samples
        File times [s] (frame 1 at 0 s) and values in the units row's unit.
    """
    path = Path(path)
    sections = _scan(path)
    where = {c.name: (s, k) for c, s, k in _channels(sections)}
    tables = {}
    for section in {id(where[c.name][0]): where[c.name][0] for c in channels}.values():
        # One pass over each section for all its channels asked for.
        columns = sorted({where[c.name][1] for c in channels if where[c.name][0] is section})
        tables[id(section)] = _read_section(path, section, columns)
    out = []
    for channel in channels:
        section, column = where[channel.name]
        frame, sub, table = tables[id(section)]
        values = numeric_column(
            table[column],
            file=path.name,
            what=f"column {column + 1}",
            first_row=section.first_row + 1,
        )
        times = (frame - 1.0) / _frame_rate(sections, section) + sub / section.rate_hz
        out.append(Samples(times, values, channel))
    return out
