"""Lab files to armweight's recording format: channels mapped, units converted, clocks aligned.

:func:`convert_lab` reads the channels a mapping names from one or more lab files
(:mod:`armweight.io.lab.formats`), converts their units to SI, puts every file's times on one
clock (the files' own absolute clocks, or a sync pulse's edges, :mod:`armweight.io.lab.align`),
keeps the time span that every mapped channel covers and returns two tables: the recording
(``t`` and the robot's channels, on the grid of the first robot channel mapped) and its EMG
companion (``t`` and the ``emg_<muscle>`` channels at their own rate, on the grid of the first
EMG channel). :func:`write_conversion` writes both and their sidecars, each atomically, with
the provenance: source files and their SHA-256, the mapping, the unit conversions and the
alignment. The format is in ``docs/formats.md``.
"""

import math
from contextlib import ExitStack
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pandas as pd

from armweight.errors import ArmweightError
from armweight.io.atomic import atomic_path
from armweight.io.lab.align import ClockMap, clock_map, rising_edges
from armweight.io.lab.channels import match_channel, to_si
from armweight.io.lab.formats import open_lab

__all__ = [
    "Conversion",
    "convert_lab",
    "emg_companion_path",
    "list_channels",
    "parse_map",
    "write_conversion",
]

# A destination's required SI unit (a channel without a unit is taken to be in it).
_EXPECTED = {"q": "rad", "dq": "rad/s", "F": "N", "tau_motor": "N·m"}
_LIST_COLUMNS = ("file", "format", "channel", "stream", "rate_hz", "unit", "n_samples", "clock")


@dataclass(frozen=True, eq=False)
class Conversion:
    """What :func:`convert_lab` made, ready for :func:`write_conversion`.

    Attributes
    ----------
    recording : pandas.DataFrame or None
        ``t`` [s] and the robot's channels in SI units; None when only EMG was mapped.
    emg : pandas.DataFrame or None
        ``t`` [s] and the ``emg_<muscle>`` channels [V]; None when no EMG was mapped.
    sidecar : dict
        The recording's sidecar (``sample_rate_hz``, subject..., ``convert`` provenance).
    emg_sidecar : dict or None
        The companion's sidecar.
    notes : tuple of str
        What was done that a user should know (units converted or assumed, interpolation).
    """

    recording: pd.DataFrame | None
    emg: pd.DataFrame | None
    sidecar: dict
    emg_sidecar: dict | None
    notes: tuple = field(default=())


def parse_map(text: str) -> tuple[str, str]:
    """``SRC=DST`` as ``(SRC, DST)``; the last ``=`` splits.

    Parameters
    ----------
    text : str
        E.g. ``EMG3=emg_biceps`` or ``/joint_states.position[3]=q``.

    Returns
    -------
    tuple of str

    Examples
    --------
    >>> parse_map("/joint_states.position[3]=q")
    ('/joint_states.position[3]', 'q')
    """
    source, sep, destination = str(text).rpartition("=")
    source, destination = source.strip(), destination.strip()
    if not sep or not source or not destination:
        raise ArmweightError(f"--map {text!r}: give SRC=DST, e.g. EMG3=emg_biceps")
    if destination == "t" or not destination.replace("_", "a").isalnum():
        raise ArmweightError(
            f"--map {text!r}: '{destination}' is not a channel name (letters, "
            "digits and _; t is the time)"
        )
    return source, destination


def list_channels(inputs) -> pd.DataFrame:
    """Every channel of some lab files, one row each: what ``armweight convert --list`` prints.

    Parameters
    ----------
    inputs : sequence of str or os.PathLike
        Lab files (:data:`~armweight.io.lab.formats.FORMATS`).

    Returns
    -------
    pandas.DataFrame
        ``file, format, channel, stream, rate_hz, unit, n_samples, clock`` (``rate_hz`` NaN for an
        irregular stream, ``n_samples`` -1 when the header does not say).
    """
    rows = []
    for path in inputs:
        lab = open_lab(path)
        for c in lab.channels:
            rows.append(
                (
                    lab.path.name,
                    lab.format,
                    c.name,
                    c.stream,
                    math.nan if c.rate_hz is None else c.rate_hz,
                    c.unit,
                    -1 if c.n_samples is None else c.n_samples,
                    c.clock,
                )
            )
    return pd.DataFrame(rows, columns=list(_LIST_COLUMNS))


def _find(source, labs):
    """(file index, Channel) of a source name across the inputs (``FILE:CHANNEL`` picks one
    input by its file name)."""
    prefix, _, rest = source.partition(":")
    named = [k for k, lab in enumerate(labs) if lab.path.name == prefix and rest]
    if named:
        lab = labs[named[0]]
        return named[0], match_channel(rest, lab.channels, file=lab.path.name)
    found, errors = [], []
    for k, lab in enumerate(labs):
        try:
            found.append((k, match_channel(source, lab.channels, file=lab.path.name)))
        except ArmweightError as error:
            errors.append(error)
    if len(found) == 1:
        return found[0]
    if found:
        names = ", ".join(labs[k].path.name for k, _ in found)
        raise ArmweightError(
            f"channel '{source}' is in several inputs ({names}); name one: FILE:{source}"
        )
    if len(labs) == 1:
        raise errors[0]
    names = ", ".join(lab.path.name for lab in labs)
    raise ArmweightError(
        f"no channel '{source}' in {names}; list them with armweight convert --list"
    )


def _si(samples, destination, notes):
    """Values in SI and the record of the conversion."""
    unit = samples.channel.unit
    si, factor = to_si(unit)
    expected = "V" if destination.startswith("emg_") else _EXPECTED.get(destination)
    if destination.startswith("q_"):
        expected = "rad"
    where = f"{samples.channel.name} → {destination}"
    if expected is not None and si and si != expected:
        raise ArmweightError(
            f"{where}: the file gives '{unit}' ({si}), {destination} is in "
            f"{expected}; map another channel"
        )
    if not si:
        si = expected or ""
        notes.append(
            f"{where}: no unit{f' ({unit!r})' if unit else ''} known from the file, "
            f"taken as {si or 'given'}"
        )
    elif factor != 1.0:
        notes.append(f"{where}: converted from {unit} to {si} (× {factor:.12g})")
    return samples.values * factor, {"unit_source": unit, "unit": si, "scale": factor}


def _increasing(t, v, name, notes):
    keep = np.isfinite(t)
    t, v = t[keep], v[keep]
    if t.size and np.any(np.diff(t) <= 0):
        order = np.argsort(t, kind="stable")
        t, v = t[order], v[order]
        first = np.concatenate(([True], np.diff(t) > 0))
        notes.append(
            f"{name}: {int((~first).sum())} sample(s) with a repeated or earlier time dropped"
        )
        t, v = t[first], v[first]
    if t.size < 2:
        raise ArmweightError(f"{name}: fewer than 2 samples with a time")
    return t, v


def _clock_maps(labs, sync, read, notes):
    """The map of each input's clock onto the reference clock and the alignment record."""
    reference = 0
    edges = {}
    if len(sync) == 1:
        raise ArmweightError(
            "--sync needs the pulse channel of two inputs (one per clock), "
            "e.g. --sync /sync.data --sync Analog1"
        )
    for source in sync:
        k, channel = _find(source, labs)
        if k in edges:
            raise ArmweightError(
                f"--sync: two sync channels in {labs[k].path.name}; give one per input"
            )
        samples = read[(k, channel.name)]
        edges[k] = (
            channel.name,
            rising_edges(
                samples.epoch_s + samples.time_s,
                samples.values,
                name=f"{labs[k].path.name}: {channel.name}",
            ),
        )
    if edges:
        reference = next(iter(edges))
    maps, record = {}, []
    for k, lab in enumerate(labs):
        if k == reference:
            maps[k] = ClockMap(0.0, 0.0, 0, 0.0)
            method = "reference"
        elif k in edges:
            maps[k] = clock_map(edges[reference][1], edges[k][1], name=lab.path.name)
            method = "sync"
            if maps[k].n_edges == 1:
                notes.append(f"{lab.path.name}: one sync edge: offset aligned, drift not corrected")
        else:
            clocks = {labs[reference].channels[0].clock, lab.channels[0].clock}
            if clocks != {"unix"}:
                raise ArmweightError(
                    f"{lab.path.name} ({lab.channels[0].clock} clock) and "
                    f"{labs[reference].path.name} ({labs[reference].channels[0].clock} clock) "
                    "share no clock; give --sync with the pulse channel of each"
                )
            maps[k] = ClockMap(0.0, 0.0, 0, 0.0)
            method = "timestamps"
        record.append(
            {
                "file": lab.path.name,
                "method": method,
                "sync_channel": edges[k][0] if k in edges else None,
                "edges_found": int(edges[k][1].size) if k in edges else 0,
                **maps[k].to_dict(),
            }
        )
    return maps, {
        "reference": labs[reference].path.name,
        "clock": labs[reference].channels[0].clock,
        "files": record,
    }


def _grid(entries, start, end, notes):
    """Times of the first entry within [start, end] and every entry's values on them."""
    t0, _ = entries[0][1], None
    grid = t0[(t0 >= start) & (t0 <= end)]
    columns = {}
    for destination, t, v, name in entries:
        if t is t0 or (t.size == t0.size and np.array_equal(t, t0)):
            columns[destination] = v[(t0 >= start) & (t0 <= end)]
        else:
            columns[destination] = np.interp(grid, t, v)
            notes.append(
                f"{name} → {destination}: interpolated linearly onto the times of {entries[0][3]}"
            )
    return grid, columns


def _rate(channel, grid) -> float:
    measured = 1.0 / float(np.median(np.diff(grid)))
    nominal = channel.rate_hz
    if nominal and abs(measured - nominal) <= 0.01 * nominal:
        return float(nominal)
    return measured


def convert_lab(
    inputs, *, mapping, sync=(), subject=None, device=None, l_m=None, protocol=None
) -> Conversion:
    """Convert lab files to a recording and its EMG companion.

    Parameters
    ----------
    inputs : sequence of str or os.PathLike
        Lab files (:data:`~armweight.io.lab.formats.FORMATS`): e.g. a robot's bag and an EMG
        file. The first is the reference clock unless ``sync`` names another first.
    mapping : sequence of (str, str)
        ``(source, destination)`` pairs (:func:`parse_map`): ``emg_<muscle>`` destinations go
        to the companion, the others to the recording. Only mapped channels are written.
    sync : sequence of str, optional
        One pulse channel per input to align (two or more): each clock is mapped onto the
        first one's through their rising edges (offset, and drift with two edges or more).
        Without it the inputs must share an absolute (``unix``) clock, or be one file.
    subject, device : str, optional
        The sidecar's ``subject`` and ``device``.
    l_m : float, optional
        The lever arm of V(8) [m], for the sidecar.
    protocol : str, optional
        The sidecar's protocol name (``calibration``, ``block``...), with the companion's
        ``emg_file`` and ``emg_rate_hz``.

    Returns
    -------
    Conversion

    Raises
    ------
    ArmweightError
        Naming the file and the problem: an unknown format, a mapped channel that does not
        exist, a unit that cannot be the destination's, inputs on different clocks without
        ``sync``, a sync channel with no edge, or inputs that never overlap in time.
    """
    if not mapping:
        raise ArmweightError(
            "nothing to convert: give --map SRC=DST for each channel (see armweight convert --list)"
        )
    destinations = [d for _, d in mapping]
    twice = sorted({d for d in destinations if destinations.count(d) > 1})
    if twice:
        raise ArmweightError(f"--map: {twice} mapped twice; each destination once")
    labs = [open_lab(p) for p in inputs]
    wanted = [(*_find(source, labs), destination) for source, destination in mapping]
    sync_channels = [_find(s, labs) for s in sync]
    read = {}
    for k, lab in enumerate(labs):
        names = {c.name: c for j, c, *_ in [*wanted, *sync_channels] if j == k}
        for samples in lab.read(list(names.values())) if names else ():
            read[(k, samples.channel.name)] = samples
    notes: list[str] = []
    maps, alignment = _clock_maps(labs, sync, read, notes)
    entries, record, epoch = [], [], None
    for k, channel, destination in wanted:
        samples = read[(k, channel.name)]
        values, units = _si(samples, destination, notes)
        name = f"{labs[k].path.name}: {channel.name}"
        if epoch is None:  # the reference clock's time of the first channel's epoch
            epoch = float(maps[k].apply(0.0, epoch_s=samples.epoch_s))
        times = maps[k].apply(samples.time_s, epoch_s=samples.epoch_s, to_epoch_s=epoch)
        t, v = _increasing(times, values, name, notes)
        entries.append((destination, t, v, channel.name, channel, k))
        record.append(
            {
                "source": channel.name,
                "file": labs[k].path.name,
                "destination": destination,
                "rate_hz": channel.rate_hz,
                **units,
            }
        )
    start = max(e[1][0] for e in entries)
    end = min(e[1][-1] for e in entries)
    if not start < end:
        first = min(e[1][0] for e in entries)
        spans = "; ".join(
            f"{e[3]} [{e[1][0] - first:.6g}, {e[1][-1] - first:.6g}] s" for e in entries[:3]
        )
        raise ArmweightError(
            "the mapped channels never overlap in time on the reference clock (from the "
            f"earliest sample: {spans}); check the files or --sync"
        )
    tables, rates = {}, {}
    for kind in ("robot", "emg"):
        group = [e for e in entries if e[0].startswith("emg_") == (kind == "emg")]
        if not group:
            continue
        grid, columns = _grid([(d, t, v, n) for d, t, v, n, *_ in group], start, end, notes)
        if grid.size < 2:
            raise ArmweightError(
                f"{group[0][3]}: fewer than 2 samples where all the mapped channels overlap"
            )
        tables[kind] = pd.DataFrame({"t": grid - start, **columns})
        rates[kind] = _rate(group[0][4], grid)
    provenance = {
        "sources": [
            {"path": str(lab.path.resolve()), "format": lab.format, "sha256": lab.sha256}
            for lab in labs
        ],
        "mapping": record,
        "alignment": {**alignment, "t0_reference_s": float(epoch + start)},
        "notes": list(notes),
        "armweight_version": _version(),
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    base = {
        k: v for k, v in (("subject", subject), ("device", device), ("l_m", l_m)) if v is not None
    }
    robot, emg = tables.get("robot"), tables.get("emg")
    main_rate = rates["robot"] if robot is not None else rates["emg"]
    sidecar = {"sample_rate_hz": main_rate, **base, "convert": provenance}
    if protocol is not None:
        sidecar["protocol"] = {"name": protocol}
    emg_sidecar = None
    if robot is not None and emg is not None:
        emg_sidecar = {"sample_rate_hz": rates["emg"], **base, "convert": provenance}
        if protocol is not None:
            sidecar["protocol"]["emg_rate_hz"] = rates["emg"]
    main = robot if robot is not None else emg
    companion = emg if robot is not None else None
    return Conversion(main, companion, sidecar, emg_sidecar, tuple(notes))


def _version() -> str:
    from armweight import __version__

    return __version__


def emg_companion_path(out) -> Path:
    """The EMG companion of a recording: ``<stem>_emg<suffix>`` beside it.

    Parameters
    ----------
    out : str or os.PathLike
        The recording.

    Returns
    -------
    pathlib.Path

    Examples
    --------
    >>> emg_companion_path("out/block_P01.parquet").as_posix()
    'out/block_P01_emg.parquet'
    """
    out = Path(out)
    return out.with_name(f"{out.stem}_emg{out.suffix}")


def write_conversion(conversion: Conversion, out) -> list[Path]:
    """Write a conversion: the recording, its companion, their sidecars; all or nothing.

    Parameters
    ----------
    conversion : Conversion
        From :func:`convert_lab`.
    out : str or os.PathLike
        The recording, ``.parquet``, ``.pq`` or ``.csv``; the companion is
        :func:`emg_companion_path`, each sidecar ``<stem>.json``.

    Returns
    -------
    list of pathlib.Path
        The files written.

    Notes
    -----
    Every table is validated as a recording (``docs/formats.md``) before anything is written;
    each file goes to a temporary file renamed over its destination only once all are
    complete, so a failure leaves none of them.
    """
    import json

    from armweight.io.recording import sidecar_path, validate_recording

    out = Path(out)
    if out.suffix.lower() not in (".parquet", ".pq", ".csv"):
        raise ArmweightError(f"output {out} must end in .parquet, .pq or .csv")
    files = [(out, conversion.recording, conversion.sidecar)]
    if conversion.emg is not None:
        companion = emg_companion_path(out)
        files.append((companion, conversion.emg, conversion.emg_sidecar))
        protocol = conversion.sidecar.get("protocol")
        if protocol is not None:
            protocol["emg_file"] = companion.name
        conversion.sidecar["convert"]["emg_file"] = companion.name
    checked = [(p, validate_recording(t, required=("t",), name=p.name), s) for p, t, s in files]
    written = []
    with ExitStack() as stack:
        for path, table, sidecar in checked:
            tmp = stack.enter_context(atomic_path(path))
            if path.suffix.lower() == ".csv":
                table.to_csv(tmp, index=False)
            else:
                table.to_parquet(tmp, index=False)
            side = stack.enter_context(atomic_path(sidecar_path(path)))
            side.write_text(
                json.dumps(sidecar, indent=2, allow_nan=False, ensure_ascii=False) + "\n",
                encoding="utf-8",
            )
            written += [path, sidecar_path(path)]
    return written
