"""Recordings: CSV or Parquet tables in SI units with an optional JSON sidecar.

The format is specified in ``docs/formats.md``. In short, a sagittal recording has the columns
``t`` [s], ``q`` [rad, from the horizontal, positive up] and ``F`` [N, positive when the robot
carries weight, the sign of V(7)], optionally ``pose`` (int, −1 while moving) and
``emg_<muscle>`` [V]. The sidecar ``<recording stem>.json`` may give ``sample_rate_hz``, ``l_m``
(the lever arm l of V(8)), ``subject``, ``device``, ``notes`` and the ``protocol``
(:class:`~armweight.io.protocol.Protocol`); other keys are kept.

The reader validates everything a later step relies on and raises :class:`RecordingError` with
the file name, the problem and the fix. Nothing downstream knows whether a recording came from a
robot or from the simulator.
"""

import csv
import json
import math
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from armweight.errors import ArmweightError, RecordingError, path_problem, shown_path
from armweight.io.atomic import atomic_path, file_sha256, write_json_atomic
from armweight.io.protocol import Protocol, split_legacy

__all__ = [
    "SAGITTAL_COLUMNS",
    "Recording",
    "RecordingMeta",
    "RecordingNote",
    "read_recording",
    "sidecar_path",
    "validate_recording",
    "write_recording",
]

#: Required columns of a sagittal recording.
SAGITTAL_COLUMNS = ("t", "q", "F")

_CSV_SUFFIXES = {".csv"}
_PARQUET_SUFFIXES = {".parquet", ".pq"}
# Optional channels that are checked like the required ones when present.
_STRICT_PREFIXES = ("emg_", "q_")
_SIDECAR_FIELDS = ("sample_rate_hz", "l_m", "subject", "device", "notes")
# Relative disagreement tolerated between the sidecar rate and the median sample interval.
_RATE_TOLERANCE = 0.05
# A CSV is scanned in blocks of this size before pandas reads it (bounded memory).
_SCAN_BYTES = 1 << 20
# The longest CSV line accepted [bytes]: a row of hundreds of channels is far shorter.
_MAX_LINE_BYTES = 1 << 16
# Most characters of a file's content quoted in a message.
_QUOTE_CHARS = 24
# A number written with a decimal comma (a European spreadsheet's export).
_DECIMAL_COMMA = re.compile(r"^\s*[-+]?\d+,\d+(?:[eE][-+]?\d+)?\s*$")


class RecordingNote(UserWarning):
    """How a recording was read when it departs from the plain format (a ``;``-separated CSV
    with decimal commas): a warning, which the command line prints as a ``note:`` line."""


def _quote(value) -> str:
    """``repr`` of a file's content, cut to a few dozen characters."""
    text = repr(value)
    return text if len(text) <= _QUOTE_CHARS else text[: _QUOTE_CHARS - 3] + "..."


@dataclass(frozen=True)
class RecordingMeta:
    """Sidecar metadata of a recording; every field is optional.

    Attributes
    ----------
    sample_rate_hz : float or None
        Nominal sampling rate [Hz].
    l_m : float or None
        Lever arm l of V(8): robot elbow axis to slider [m].
    subject, device, notes : str or None
        Free text.
    protocol : Protocol or None
        The protocol the recording follows and its facts (a block's law, an efficacy
        recording's pose and condition names, the EMG companion...).
    extra : dict
        Any other sidecar keys, kept verbatim.
    """

    sample_rate_hz: float | None = None
    l_m: float | None = None
    subject: str | None = None
    device: str | None = None
    notes: str | None = None
    protocol: Protocol | None = None
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The sidecar as a JSON-ready dict (unset fields omitted)."""
        out = {name: getattr(self, name) for name in _SIDECAR_FIELDS}
        out = {k: v for k, v in out.items() if v is not None}
        if self.protocol is not None:
            out["protocol"] = self.protocol.to_dict()
        out.update(self.extra)
        return out


@dataclass(frozen=True)
class Recording:
    """A validated recording.

    Attributes
    ----------
    data : pandas.DataFrame
        The table, float64 for every numeric channel and int64 for ``pose``.
    meta : RecordingMeta
        Sidecar metadata.
    source : pathlib.Path or None
        File it was read from.
    sha256 : str or None
        SHA-256 of that file's bytes (provenance of every result derived from it).
    """

    data: pd.DataFrame
    meta: RecordingMeta = field(default_factory=RecordingMeta)
    source: Path | None = None
    sha256: str | None = None

    @property
    def name(self) -> str:
        """File name, or ``"<memory>"`` for a recording built in memory."""
        return self.source.name if self.source is not None else "<memory>"

    @property
    def t(self) -> np.ndarray:
        """Time [s]."""
        return self.data["t"].to_numpy()

    @property
    def q(self) -> np.ndarray:
        """Robot elbow angle from the horizontal [rad]."""
        return self.data["q"].to_numpy()

    @property
    def F(self) -> np.ndarray:
        """Normal interaction force [N], V(7) sign."""
        return self.data["F"].to_numpy()

    @property
    def pose(self) -> np.ndarray | None:
        """Pose label per sample (−1 while moving), or None when the file has none."""
        return self.data["pose"].to_numpy() if "pose" in self.data else None

    @property
    def emg_channels(self) -> list[str]:
        """Names of the EMG columns (``emg_<muscle>``)."""
        return [c for c in self.data.columns if c.startswith("emg_")]

    def to_pandas(self) -> pd.DataFrame:
        """The table (a copy)."""
        return self.data.copy()


def sidecar_path(path) -> Path:
    """Path of the JSON sidecar of a recording: the same stem with ``.json``.

    Parameters
    ----------
    path : str or os.PathLike
        The recording's CSV or Parquet file.

    Returns
    -------
    pathlib.Path

    Examples
    --------
    >>> sidecar_path("data/calib_P01.csv").as_posix()
    'data/calib_P01.json'
    """
    return Path(path).with_suffix(".json")


def _fail(name: str, message: str):
    raise RecordingError(f"{name}: {message}")


def _read_meta(path: Path) -> RecordingMeta:
    side = sidecar_path(path)
    if not side.exists():
        return RecordingMeta()
    try:
        raw = json.loads(side.read_text(encoding="utf-8-sig"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        _fail(side.name, f"the sidecar is not valid JSON ({exc}); fix or remove it")
    if not isinstance(raw, dict):
        _fail(side.name, 'the sidecar must be a JSON object, e.g. {"sample_rate_hz": 1000}')
    return _meta_from_dict(raw, side.name)


def _meta_from_dict(raw: dict, name: str) -> RecordingMeta:
    values = {}
    for key in ("sample_rate_hz", "l_m"):
        value = raw.get(key)
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
            unit = "Hz" if key == "sample_rate_hz" else "m"
            _fail(name, f"'{key}' must be a positive number in {unit}, got {value!r}")
        if not math.isfinite(value):
            _fail(name, f"'{key}' must be finite, got {value!r}")
        values[key] = float(value)
    if values.get("l_m", 0.0) > 2.0:
        _fail(name, f"'l_m' = {values['l_m']} m is not a lever arm; give it in metres")
    for key in ("subject", "device", "notes"):
        value = raw.get(key)
        if value is not None:
            values[key] = str(value)
    try:
        protocol, rest = split_legacy(raw)
    except ArmweightError as exc:
        _fail(name, str(exc))
    extra = {k: v for k, v in rest.items() if k not in _SIDECAR_FIELDS}
    return RecordingMeta(**values, protocol=protocol, extra=extra)


def _scan_csv(path: Path) -> dict:
    """``pandas.read_csv`` options for a CSV text file, checked in bounded memory first.

    The file is read in blocks: NUL bytes (binary data, a disk that lost its content), a first
    block that is not UTF-8 or a line longer than ``_MAX_LINE_BYTES`` is refused before pandas
    sees it. A header without a comma but with ``;`` (or a tab) sets the separator, and data
    with decimal commas under ``;`` sets the decimal mark, with a :class:`RecordingNote`.
    """
    head, line = b"", 0
    unreadable = "cannot be read as CSV: {}; check the file or export it again"
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(_SCAN_BYTES), b""):
            offset = handle.tell() - len(block)
            nul = block.find(b"\0")
            if nul >= 0:
                where = f"NUL bytes (byte {offset + nul}), binary data or a damaged disk"
                _fail(path.name, unreadable.format(where))
            head = head or block
            lines = block.split(b"\n")
            longest = max([line + len(lines[0]), *map(len, lines[1:-1])])
            line = len(lines[-1]) if len(lines) > 1 else line + len(lines[0])
            if max(longest, line) > _MAX_LINE_BYTES:
                _fail(path.name, unreadable.format(f"a line is over {_MAX_LINE_BYTES} bytes"))
    try:
        text = head.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        if len(head) < _SCAN_BYTES or error.start < len(head) - 3:  # not a cut character
            where = f"not UTF-8 text (byte 0x{head[error.start]:02x} at {error.start})"
            _fail(path.name, f"cannot be read as CSV: {where}; export the CSV as UTF-8")
        text = head[: error.start].decode("utf-8-sig")
    rows = text.splitlines()
    header = rows[0] if rows else ""
    comma = "," in header or not (";" in header or "\t" in header)
    sep = "," if comma else ";" if ";" in header else "\t"
    _check_unique(next(csv.reader([header], delimiter=sep), []), path.name)
    if comma:
        return {}
    cells = [cell for row in rows[1:50] for cell in row.split(sep)]
    options = {"sep": sep}
    if any(_DECIMAL_COMMA.match(cell) for cell in cells):
        options["decimal"] = ","
    shown = "a tab" if sep == "\t" else "';'"
    mark = " with decimal commas" if "decimal" in options else ""
    note = f"{path.name}: read as a {shown}-separated table{mark} (a spreadsheet's export)"
    warnings.warn(note, RecordingNote, stacklevel=4)
    return options


def _check_unique(names, name: str) -> None:
    """Refuse a header that names a column twice (surrounding spaces stripped), before pandas
    renames the second copy (``F.1``) and the first is used without a word."""
    columns = [str(n).strip() for n in names]
    duplicated = sorted({c for c in columns if columns.count(c) > 1})
    if duplicated:
        shown = ", ".join(_quote(c) for c in duplicated[:4])
        _fail(name, f"duplicated column(s) [{shown}]; each channel appears once")


def _read_table(path: Path) -> pd.DataFrame:
    suffix = path.suffix.lower()
    try:
        found, folder = path.exists(), path.is_dir()
    except (OSError, RuntimeError) as error:  # a path too long for the system, a link loop
        _fail(shown_path(path.name), f"cannot be read: {path_problem(error)}; check the path")
    if not found:
        _fail(path.name, f"no such file ({path}); check the path")
    if folder:
        _fail(path.name, "is a folder, not a recording; give a .csv or .parquet file")
    kind = "CSV" if suffix in _CSV_SUFFIXES else "Parquet"
    options = _scan_csv(path) if suffix in _CSV_SUFFIXES else {}
    try:
        if suffix in _CSV_SUFFIXES:
            return pd.read_csv(path, **options)
        if suffix in _PARQUET_SUFFIXES:
            import pyarrow.parquet as pq

            _check_unique(pq.read_schema(path).names, path.name)
            return pd.read_parquet(path)
    except pd.errors.EmptyDataError:
        _fail(path.name, "the file is empty; it needs a header row with t, q, F and data rows")
    except (OSError, UnicodeDecodeError, ValueError, pd.errors.ParserError) as exc:
        _fail(path.name, f"cannot be read as {kind} ({_first_line(exc)}); check the file is not "
              "corrupt")  # fmt: skip
    except Exception as exc:  # pyarrow raises its own hierarchy on corrupt Parquet
        if type(exc).__module__.startswith("pyarrow"):
            _fail(path.name, f"cannot be read as Parquet ({_first_line(exc)}); check the file is "
                  "not corrupt")  # fmt: skip
        raise
    _fail(
        path.name,
        f"unknown file type '{suffix}'; recordings are .csv or .parquet (see docs/formats.md)",
    )


def _first_line(exc: Exception) -> str:
    """The first line of an exception's message, cut to 80 characters."""
    text = str(exc).strip()
    first = text.splitlines()[0] if text else type(exc).__name__
    return first if len(first) <= 80 else first[:77] + "..."


def _numeric_column(df: pd.DataFrame, column: str, name: str) -> np.ndarray:
    series = df[column]
    if pd.api.types.is_datetime64_any_dtype(series) or pd.api.types.is_timedelta64_dtype(series):
        _fail(
            name,
            f"column '{column}' holds dates or durations; write it as a number (seconds for t)",
        )
    if not (pd.api.types.is_numeric_dtype(series) and not pd.api.types.is_bool_dtype(series)):
        converted = pd.to_numeric(series, errors="coerce")
        bad = converted.isna() & series.notna()
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0])
            _fail(
                name,
                f"column '{column}' is not numeric (row {row}: {_quote(series.iloc[row])}); "
                "write plain numbers in SI units",
            )
        # Every cell reads as a number but the column stores text (a Parquet string column):
        # converting it silently would hide a wrong export.
        _fail(
            name,
            f"column '{column}' holds numbers stored as text (type {series.dtype}, row 0: "
            f"{_quote(series.iloc[0])}); store it as float64",
        )
    values = series.to_numpy(dtype=float, na_value=np.nan)
    finite = np.isfinite(values)
    if not finite.all():
        row = int(np.flatnonzero(~finite)[0])
        what = "NaN (empty cell)" if np.isnan(values[row]) else "inf"
        count = int((~finite).sum())
        _fail(
            name,
            f"column '{column}' has {count} non-finite value(s), first {what} at row {row}; "
            "remove or interpolate those samples",
        )
    return values


def validate_recording(
    data: pd.DataFrame,
    *,
    required=SAGITTAL_COLUMNS,
    name="<memory>",
    meta: RecordingMeta | None = None,
) -> pd.DataFrame:
    """Check a table against ``docs/formats.md`` and return it with clean dtypes.

    Parameters
    ----------
    data : pandas.DataFrame
        The table.
    required : sequence of str, optional
        Columns that must be present; the sagittal set by default.
    name : str, optional
        Name used in error messages (the file name).
    meta : RecordingMeta, optional
        Sidecar, checked for consistency with the time column.

    Returns
    -------
    pandas.DataFrame
        A copy with float64 channels and an int64 ``pose``.

    Raises
    ------
    RecordingError
        Naming the first problem found and its fix: a missing or non-numeric column, NaN or
        inf, a time that is not strictly increasing, angles that look like degrees, an invalid
        ``pose`` label, or a sidecar rate that contradicts the time column.
    """
    data = _checked_columns(data, required=required, name=name)
    out = _channels(data, required=required, name=name)
    if "t" in out:
        _check_time(out["t"], meta=meta, name=name)
    _check_angles(out, name=name)
    if "pose" in data.columns:
        out["pose"] = _pose_labels(data, name=name)
    return pd.DataFrame({c: out[c] for c in data.columns})


def _checked_columns(data, *, required, name) -> pd.DataFrame:
    """The table with stripped column names: each required one, none twice, two rows or more."""
    if not isinstance(data, pd.DataFrame):
        _fail(name, "a recording must be a pandas DataFrame")
    _check_unique(data.columns, name)
    columns = [str(c).strip() for c in data.columns]
    data = data.set_axis(columns, axis=1)
    missing = [c for c in required if c not in data.columns]
    if missing:
        found = ", ".join(_quote(c) for c in columns[:5]) + (", ..." if len(columns) > 5 else "")
        found = f"[{found}]"
        _fail(
            name,
            f"missing required column(s) {missing} (found {found}); "
            f"a sagittal recording needs {list(required)}, see docs/formats.md",
        )
    if len(data) < 2:
        _fail(name, f"has {len(data)} data row(s); a recording needs at least 2 samples")
    return data


def _channels(data, *, required, name) -> dict:
    """Column → values, every column but ``pose``: float64 for the required and strict ones."""
    out = {}
    for column in data.columns:
        if column == "pose":
            continue
        if column in required or column.startswith(_STRICT_PREFIXES):
            out[column] = _numeric_column(data, column, name)
        else:
            # Extra channels (a law name, a target that is NaN while moving...) pass through.
            out[column] = data[column].to_numpy()
    return out


def _check_time(t, *, meta, name) -> None:
    """Refuse a time [s] that does not increase, is in ms or contradicts the sidecar's rate."""
    steps = np.diff(t)
    if np.any(steps <= 0):
        row = int(np.flatnonzero(steps <= 0)[0]) + 1
        _fail(
            name,
            f"time 't' is not strictly increasing at row {row} "
            f"(t = {float(t[row - 1])!r} then {float(t[row])!r}); "
            "sort the file or drop repeated samples",
        )
    median_step = float(np.median(steps))
    if median_step >= 0.5 and t.size > 1000:
        _fail(
            name,
            f"time 't' looks like milliseconds (median step {median_step:g}); "
            "t is in seconds: divide it by 1000",
        )
    if meta is not None and meta.sample_rate_hz is not None:
        measured = 1.0 / float(np.median(steps))
        if abs(measured - meta.sample_rate_hz) > _RATE_TOLERANCE * meta.sample_rate_hz:
            _fail(
                name,
                f"the sidecar says sample_rate_hz = {meta.sample_rate_hz:g} but the time "
                f"column has a median rate of {measured:.6g} Hz; is 't' in seconds?",
            )


def _check_angles(out, *, name) -> None:
    """Refuse an angle channel (``q``, ``q_<joint>``) that looks like degrees."""
    for column in [c for c in out if c == "q" or c.startswith("q_")]:
        peak = float(np.max(np.abs(out[column])))
        if peak > 2 * np.pi:
            _fail(
                name,
                f"column '{column}' looks like degrees (max |{column}| = {peak:.4g} > 2π); "
                "angles are in radians: convert with numpy.deg2rad",
            )


def _pose_labels(data, *, name) -> np.ndarray:
    """The ``pose`` column as int64: ≥ 0 for a held pose, −1 while moving."""
    pose = _numeric_column(data, "pose", name)
    if np.any(pose != np.round(pose)) or np.any(pose < -1):
        row = int(np.flatnonzero((pose != np.round(pose)) | (pose < -1))[0])
        _fail(
            name,
            f"column 'pose' must hold integers ≥ 0 for held poses and −1 while moving "
            f"(row {row}: {float(pose[row])!r})",
        )
    return pose.astype(np.int64)


def read_recording(path, *, required=SAGITTAL_COLUMNS) -> Recording:
    """Read and validate a recording and its sidecar.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.csv``, ``.parquet`` or ``.pq`` file; its sidecar is ``<stem>.json`` if present.
        A session's ``.mcap`` file (``session run --mcap``) is read by
        :func:`armweight.io.mcap.read_mcap`, its sidecar from its metadata.
    required : sequence of str, optional
        Columns that must be present (the sagittal set ``t, q, F`` by default).

    Returns
    -------
    Recording

    Raises
    ------
    RecordingError
        With the file name, what is wrong and how to fix it (see :func:`validate_recording`).
    """
    path = Path(path)
    if path.suffix.lower() == ".mcap":
        from armweight.io.mcap import read_mcap

        return read_mcap(path, required=required)
    table = _read_table(path)
    meta = _read_meta(path)
    data = validate_recording(table, required=required, name=path.name, meta=meta)
    return Recording(data=data, meta=meta, source=path, sha256=file_sha256(path))


def write_recording(
    recording: Recording | pd.DataFrame, path, *, meta: RecordingMeta | None = None
) -> Path:
    """Write a recording (and its sidecar when there is metadata), each file atomically.

    Parameters
    ----------
    recording : Recording or pandas.DataFrame
        What to write; a DataFrame is validated first.
    path : str or os.PathLike
        Destination, ``.csv`` or ``.parquet``/``.pq``.
    meta : RecordingMeta, optional
        Overrides ``recording.meta``.

    Returns
    -------
    pathlib.Path
        The data file written.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in _CSV_SUFFIXES | _PARQUET_SUFFIXES:
        raise RecordingError(f"{path.name}: write recordings as .csv or .parquet, not '{suffix}'")
    if isinstance(recording, Recording):
        data, meta = recording.data, meta or recording.meta
    else:
        data = validate_recording(recording, name=path.name, meta=meta)
    meta = meta or RecordingMeta()
    with atomic_path(path) as tmp:
        if suffix in _CSV_SUFFIXES:
            # pandas writes the shortest repr that round-trips float64 exactly.
            data.to_csv(tmp, index=False)
        else:
            data.to_parquet(tmp, index=False)
    sidecar = meta.to_dict()
    # An existing sidecar is replaced even by an empty one: it must not describe other data.
    if sidecar or sidecar_path(path).exists():
        write_json_atomic(sidecar_path(path), sidecar)
    return path
