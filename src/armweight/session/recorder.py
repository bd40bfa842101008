"""Recording a session as it runs: a crash-safe journal, turned into a recording at the end.

The session host's real-time loop pushes one row of float64 per period into a ring; a Python
thread drains it in blocks and hands each block to :meth:`SessionRecorder.append`. While the
session runs, the rows go into a journal beside the final file, ``<name>.journal`` (an Arrow
IPC stream, one record batch per block), described by ``<name>.journal.json`` (the columns and
the sidecar to write), which is written first. :meth:`SessionRecorder.close` turns the journal
into the final recording (``docs/formats.md``) and removes it; after a crash (the host killed,
the machine down), :func:`recover_recording` does the same with every complete block.

API
---
SessionRecorder    -- the journal while recording, the final recording on ``close()``
recover_recording  -- the final recording from the journal a crashed session left
recover_command    -- ``armweight session recover PATH``: :func:`recover_recording` for the CLI
journal_paths      -- the journal and its description beside a final recording's path

Examples
--------
>>> import tempfile, pathlib, numpy as np
>>> from armweight.io import RecordingMeta, read_recording
>>> path = pathlib.Path(tempfile.mkdtemp()) / "session.parquet"
>>> rows = np.column_stack([np.arange(500) * 1e-3, np.full(500, 0.1), np.full(500, 5.0)])
>>> with SessionRecorder(path, ["t", "q", "F"], meta=RecordingMeta(sample_rate_hz=1000)) as rec:
...     rec.append(rows[:250])
...     rec.append(rows[250:])
>>> read_recording(path).data.shape
(500, 3)
"""

import csv
import io
import json
import math
import os
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq

from armweight.errors import ArmweightError, RecordingError
from armweight.io.atomic import atomic_path, write_json_atomic
from armweight.io.recording import (
    SAGITTAL_COLUMNS,
    RecordingMeta,
    sidecar_path,
    validate_recording,
)

__all__ = ["SessionRecorder", "journal_paths", "recover_command", "recover_recording"]

_JOURNAL_KIND = "session_journal"
_JOURNAL_VERSION = 1
_SUFFIXES = {".csv", ".parquet", ".pq"}
# Rows converted at a time at the end (a Parquet row group): 64 Ki rows of 40 columns are
# 21 MB of float64, whatever the session's length.
_CHUNK_ROWS = 1 << 16
# The named sidecar fields, which close(extra=...) may not override.
_SIDECAR_FIELDS = ("sample_rate_hz", "l_m", "subject", "device", "notes", "protocol")
# Integers stored as float64 in the journal are exact up to 2**53.
_INT_LIMIT = 2.0**53
_FLOAT64 = pa.float64()
_CSV_OPTIONS = pa_csv.WriteOptions(include_header=False, quoting_style="needed")
# The Arrow IPC stream's end: a continuation marker and a zero length.
_END_OF_STREAM = b"\xff\xff\xff\xff\x00\x00\x00\x00"


def journal_paths(path) -> tuple[Path, Path]:
    """The journal of a final recording and its description: ``<name>.journal[.json]``.

    Parameters
    ----------
    path : str or os.PathLike
        The final recording (``.parquet`` or ``.csv``).

    Returns
    -------
    journal, description : pathlib.Path
        ``<name>.journal`` (the Arrow IPC stream) and ``<name>.journal.json``.

    Examples
    --------
    >>> [p.name for p in journal_paths("data/block_P01.parquet")]
    ['block_P01.parquet.journal', 'block_P01.parquet.journal.json']
    """
    path = Path(path)
    journal = path.with_name(path.name + ".journal")
    return journal, journal.with_name(journal.name + ".json")


def _names(values, what: str) -> tuple[str, ...]:
    """A sequence of distinct, non-empty column names, or a one-line error."""
    if isinstance(values, str):
        raise ArmweightError(f"{what} must be a list of column names, not the string {values!r}")
    names = tuple(values)
    bad = [n for n in names if not isinstance(n, str) or not n.strip() or n != n.strip()]
    if bad:
        raise ArmweightError(f"{what}: {bad[0]!r} is not a column name (non-empty text)")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ArmweightError(f"{what}: column(s) {twice} given twice; each column appears once")
    return names


class SessionRecorder:
    """Record a session's rows in a crash-safe journal; write the recording on :meth:`close`.

    Parameters
    ----------
    path : str or os.PathLike
        The final recording, ``.parquet`` (or ``.pq``) or ``.csv``; its folder must exist, and
        neither it, its sidecar ``<stem>.json`` nor a journal ``<name>.journal[.json]`` may.
    columns : sequence of str
        Names of the columns of each row, all float64 in the journal, in SI units
        (``docs/formats.md``), e.g. ``["t", "q", "dq", "F", "tau_motor", "pose"]``.
    meta : RecordingMeta
        The final recording's sidecar.
    integer_columns : sequence of str, optional
        Columns stored as int64 in the final file (``pose``, ``movement``, ``segment``, ``cue``,
        ``status``, ``law_mode``, ``saturated``...); their values must be whole numbers.
    constant_text : dict of str to str, optional
        Text columns with one value for the whole session, added to the final file after
        ``columns``, e.g. ``{"law": "ffcm"}`` (a block's ``law`` column).
    required : sequence of str, optional
        Columns the final recording must have (``t, q, F`` by default, as
        :func:`~armweight.io.read_recording` requires); checked here, not after an hour.
    flush_every_s : float, optional
        Longest time between two ``fsync`` of the journal [s] (default 0.25); 0 syncs every
        block.

    Attributes
    ----------
    path : pathlib.Path
        The final recording.
    journal : pathlib.Path
        The journal, ``<name>.journal``.
    rows : int
        Rows appended so far.

    Notes
    -----
    What a crash loses. Every :meth:`append` writes its block as one record batch and hands it
    to the operating system before it returns, so a killed process (SIGKILL, a segfault of the
    host) loses only a block whose ``append`` had not returned: the block torn mid-write is
    dropped by :func:`recover_recording`. The journal is also ``fsync``'d when ``flush_every_s``
    has passed since the last sync (and on close), so a power loss or a kernel crash loses at
    most the blocks of the last ``flush_every_s`` before the last ``append``.

    Cost of :meth:`append`, measured on a 2-core test machine for blocks of 250 rows of 40
    columns (an 80 kB batch): median 0.5 ms (the shape and dtype check, one transposed copy,
    building the batch, one ``write``); a block that ``fsync``'s waits for the disk, 5 to
    20 ms at the 99th percentile there and 165 ms at worst over an hour. The host's ring must
    hold the rows of the longest such wait (330 rows at 2 kHz for 165 ms).

    Bounded memory. :meth:`close` and :func:`recover_recording` never hold the whole journal:
    they convert it in chunks of 65 536 rows (one Parquet row group each through
    :class:`pyarrow.parquet.ParquetWriter`, or appended CSV lines), validating each chunk with
    :func:`~armweight.io.validate_recording` together with the last row of the chunk before it
    (so time must increase across chunks too; the sidecar's rate is checked on the first
    chunk). Measured peak memory of the whole process (its ``ru_maxrss``) at 2 kHz with
    40 columns: 115 MB while recording, whatever the length; after ``close()`` to Parquet,
    232 MB for a 1-minute session, 285 MB for 10 minutes and 291 MB for 1 hour (7.2 M rows, a
    2.3 GB journal that read whole would need 2.3 GB more); closing took 50 s for the hour.
    To CSV: 228 MB for 1 minute and 240 MB for 10 minutes (21 s to close; the text is 0.8 kB
    a row, Parquet is the format for long sessions).

    Not thread-safe: one thread (the ring's drainer) appends and closes. Used as a context
    manager, a clean exit closes the recorder; an exception leaves the journal complete and in
    place, for :func:`recover_recording`, and writes no final file.
    """

    def __init__(
        self,
        path,
        columns,
        *,
        meta: RecordingMeta,
        integer_columns=(),
        constant_text=None,
        required=SAGITTAL_COLUMNS,
        flush_every_s=0.25,
    ):
        path = Path(path)
        if path.suffix.lower() not in _SUFFIXES:
            raise ArmweightError(
                f"{path.name}: a session is recorded as .parquet or .csv, not '{path.suffix}'"
            )
        if not isinstance(meta, RecordingMeta):
            raise ArmweightError(f"meta must be a RecordingMeta, got {type(meta).__name__}")
        columns = _names(columns, "columns")
        if not columns:
            raise ArmweightError("columns: a session records at least one column")
        integer_columns = _names(integer_columns, "integer_columns")
        unknown = [c for c in integer_columns if c not in columns]
        if unknown:
            raise ArmweightError(f"integer_columns {unknown} are not in columns {list(columns)}")
        constant_text = dict(constant_text or {})
        for key, value in constant_text.items():
            _names([key], "constant_text")
            if key in columns:
                raise ArmweightError(f"constant_text column {key!r} is also a float column")
            if not isinstance(value, str):
                raise ArmweightError(f"constant_text {key!r} must be text, got {value!r}")
        required = _names(required, "required")
        missing = [c for c in required if c not in columns]
        if missing:
            raise ArmweightError(
                f"columns {list(columns)} lack {missing}, which the recording requires"
            )
        if (
            isinstance(flush_every_s, bool)
            or not isinstance(flush_every_s, int | float)
            or not (math.isfinite(flush_every_s) and flush_every_s >= 0)
        ):
            raise ArmweightError(f"flush_every_s must be a time ≥ 0 in s, got {flush_every_s!r}")
        journal, description = journal_paths(path)
        if journal.exists() or description.exists():
            raise ArmweightError(
                f"{path.name}: a journal of an earlier session is here ({journal.name}); "
                f"run `armweight session recover {path}` or pass another path"
            )
        for existing in (path, sidecar_path(path)):
            if existing.exists():
                raise ArmweightError(
                    f"{path.name}: {existing} exists; pass another path (a recording is never "
                    "overwritten)"
                )
        self.path = path
        self.journal = journal
        self.rows = 0
        self._columns = columns
        self._flush_every_s = float(flush_every_s)
        self._schema = pa.schema([(c, pa.float64()) for c in columns])
        info = {
            "kind": _JOURNAL_KIND,
            "schema_version": _JOURNAL_VERSION,
            "final": path.name,
            "columns": list(columns),
            "integer_columns": list(integer_columns),
            "constant_text": constant_text,
            "required": list(required),
            "sidecar": meta.to_dict(),
            "flush_every_s": self._flush_every_s,
            "started_unix_s": time.time(),
        }
        try:
            write_json_atomic(description, info)
        except (TypeError, ValueError) as error:
            if isinstance(error, ArmweightError):
                raise
            raise ArmweightError(f"meta cannot be written as JSON: {error}") from None
        self._info = info
        try:
            self._fd = os.open(journal, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except OSError as error:
            raise ArmweightError(f"cannot create {journal}: {error.strerror}") from None
        self._write(self._schema.serialize())
        self._sync()

    def _write(self, message) -> None:
        """Write one IPC message (a pyarrow Buffer) with one ``write`` call, or more if the
        kernel takes it in parts."""
        view = memoryview(message)
        while view:
            view = view[os.write(self._fd, view) :]

    def _sync(self) -> None:
        os.fsync(self._fd)
        self._synced = time.monotonic()

    def append(self, rows) -> None:
        """Journal a block of rows.

        Parameters
        ----------
        rows : numpy.ndarray
            Shape (n, len(columns)), float64, one row per period in the order of ``columns``;
            n = 0 is allowed (nothing is written).

        Raises
        ------
        ArmweightError
            After :meth:`close`, or for an array of another shape or dtype.
        """
        if self._fd is None:
            raise ArmweightError(f"{self.path.name}: the recorder is closed; start a new one")
        if not isinstance(rows, np.ndarray) or rows.dtype != np.float64:
            what = rows.dtype if isinstance(rows, np.ndarray) else type(rows).__name__
            raise ArmweightError(f"append takes a float64 numpy array, got {what}")
        if rows.ndim != 2 or rows.shape[1] != len(self._columns):
            raise ArmweightError(
                f"append takes an array of shape (n, {len(self._columns)}), got {rows.shape}"
            )
        if rows.shape[0] == 0:
            return
        by_column = np.ascontiguousarray(rows.T)
        n = rows.shape[0]
        batch = pa.RecordBatch.from_arrays(
            [pa.Array.from_buffers(_FLOAT64, n, [None, pa.py_buffer(c)]) for c in by_column],
            schema=self._schema,
        )
        try:
            self._write(batch.serialize())
        except OSError as error:
            # A block written in part ends the journal: nothing may follow its torn bytes.
            os.close(self._fd)
            self._fd = None
            raise ArmweightError(
                f"cannot write {self.journal}: {error.strerror or error}; the {self.rows} rows "
                f"before are kept: run `armweight session recover {self.path}`"
            ) from None
        self.rows += rows.shape[0]
        if time.monotonic() - self._synced >= self._flush_every_s:
            self._sync()

    def _finish_journal(self) -> None:
        """End the stream (its end-of-stream marker), sync and close the journal file."""
        if self._fd is None:
            return
        try:
            self._write(_END_OF_STREAM)
            self._sync()
        finally:
            os.close(self._fd)
            self._fd = None

    def close(self, *, extra=None) -> Path:
        """Write the final recording from the journal, then remove the journal.

        Parameters
        ----------
        extra : dict, optional
            Keys added to the sidecar's extra keys (e.g. the loop's timing figures: period
            percentiles, overruns, lost packets); they may not replace a named sidecar field.

        Returns
        -------
        pathlib.Path
            The final recording.

        Raises
        ------
        ArmweightError
            When the rows do not make a valid recording (a NaN, a time that does not increase,
            fewer than 2 rows...): the journal is then kept, and the message says where.
        """
        if self._fd is None:
            raise ArmweightError(f"{self.path.name}: the recorder is already closed")
        sidecar = _sidecar(self._info, extra)  # a bad extra leaves the recorder open
        self._finish_journal()
        _convert(self.journal, self._info, self.path, sidecar=sidecar, strict=True)
        return self.path

    def __enter__(self) -> "SessionRecorder":
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is None:
            if self._fd is not None:
                self.close()
        else:
            self._finish_journal()
        return False


def _sidecar(info: dict, extra) -> dict:
    """The journal's sidecar with ``extra`` merged in, checked as JSON before any writing."""
    sidecar = dict(info["sidecar"])
    if extra is not None:
        if not isinstance(extra, dict):
            raise ArmweightError(f"extra must be a dict, got {type(extra).__name__}")
        clash = sorted(set(extra) & set(_SIDECAR_FIELDS))
        if clash:
            raise ArmweightError(f"extra may not replace the sidecar field(s) {clash}; use meta")
        sidecar.update(extra)
    try:
        json.dumps(sidecar, allow_nan=False)
    except (TypeError, ValueError) as error:
        raise ArmweightError(f"the sidecar cannot be written as JSON: {error}") from None
    return sidecar


def _read_info(description: Path) -> dict:
    """The journal's description, checked enough to convert the journal."""
    try:
        info = json.loads(description.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise RecordingError(
            f"{description.name}: not a readable journal description ({error})"
        ) from None
    ok = (
        isinstance(info, dict)
        and info.get("kind") == _JOURNAL_KIND
        and isinstance(info.get("columns"), list)
        and isinstance(info.get("integer_columns"), list)
        and isinstance(info.get("constant_text"), dict)
        and isinstance(info.get("required"), list)
        and isinstance(info.get("sidecar"), dict)
    )
    if not ok:
        raise RecordingError(f"{description.name}: not a session journal description")
    if info.get("schema_version") != _JOURNAL_VERSION:
        raise RecordingError(
            f"{description.name}: journal schema_version {info.get('schema_version')!r}; this "
            f"armweight reads version {_JOURNAL_VERSION}: use the armweight that recorded it"
        )
    return info


def _as_integers(frame: pd.DataFrame, column: str, first_row: int, name: str) -> np.ndarray:
    values = frame[column].to_numpy()
    bad = ~np.isfinite(values) | (values != np.round(values)) | (np.abs(values) > _INT_LIMIT)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        value = float(values[row])
        raise RecordingError(
            f"{name}: integer column '{column}' holds {value!r} at row {first_row + row}; "
            "the host must log whole numbers there"
        )
    return values.astype(np.int64)


class _Converter:
    """Write validated chunks of the journal into the final file (one open temporary file)."""

    def __init__(self, tmp: Path, info: dict, *, name: str):
        self.tmp, self.info, self.name = tmp, info, name
        self.csv = tmp.suffix.lower() == ".csv"
        self.rows = 0
        self.last = None  # the last row written, validated with the next chunk
        self.writer = None
        self.handle = None
        sidecar = info["sidecar"]
        self.meta = RecordingMeta(sample_rate_hz=sidecar.get("sample_rate_hz"))

    def write(self, batches: list) -> None:
        frame = pa.Table.from_batches(batches).to_pandas()
        overlap = self.last is not None
        if overlap:
            frame = pd.concat([self.last, frame], ignore_index=True)
        first_row = self.rows - overlap
        for column in self.info["integer_columns"]:
            frame[column] = _as_integers(frame, column, first_row, self.name)
        for column, value in self.info["constant_text"].items():
            frame[column] = value
        # The sidecar's rate is checked against the first chunk's median step only.
        meta = None if self.rows else self.meta
        try:
            frame = validate_recording(
                frame, required=tuple(self.info["required"]), name=self.name, meta=meta
            )
        except RecordingError as error:
            message = str(error)
            if first_row:  # rows are numbered within the chunk: say where the chunk starts
                message += f" (row numbers from row {first_row} of the session)"
            raise RecordingError(message) from None
        self.last = frame.iloc[-1:][list(self.info["columns"])].astype(np.float64)
        frame = frame.iloc[1:] if overlap else frame
        table = pa.Table.from_pandas(frame, preserve_index=False)
        if self.csv:
            if self.handle is None:
                self.handle = open(self.tmp, "wb")  # noqa: SIM115 (closed by finish)
                header = io.StringIO()
                csv.writer(header, lineterminator="\n").writerow(table.column_names)
                self.handle.write(header.getvalue().encode("utf-8"))
            # Arrow writes the shortest text that reads back as the same float64, as pandas
            # does, ten times faster.
            pa_csv.write_csv(table, self.handle, _CSV_OPTIONS)
        else:
            if self.writer is None:
                self.writer = pq.ParquetWriter(self.tmp, table.schema)
            self.writer.write_table(table)
        self.rows += len(frame)

    def finish(self) -> None:
        if self.writer is not None:
            self.writer.close()
        if self.handle is not None:
            self.handle.close()


def _convert(journal: Path, info: dict, path: Path, *, sidecar: dict, strict: bool) -> dict:
    """Turn a journal into the final recording and its sidecar, then remove the journal.

    ``strict`` (a clean close) refuses a torn batch; otherwise (recovery) the batches up to the
    first torn one are kept. Returns what was read: rows, batches, bytes kept and in total.
    """
    description = journal_paths(path)[1]
    total_bytes = journal.stat().st_size
    read = {"rows": 0, "batches": 0, "journal_bytes": total_bytes, "complete_bytes": 0}
    try:
        _convert_batches(journal, info, path, read=read, strict=strict)
    except RecordingError as error:
        raise RecordingError(f"{error}; the journal is kept ({journal})") from None
    if not strict:
        recovered = {
            "rows": read["rows"],
            "batches": read["batches"],
            "journal_bytes": total_bytes,
            "dropped_bytes": total_bytes - read["complete_bytes"],
        }
        sidecar = {**sidecar, "recovered": recovered}
    write_json_atomic(sidecar_path(path), sidecar)
    journal.unlink()
    description.unlink()
    return read


def _convert_batches(journal: Path, info: dict, path: Path, *, read: dict, strict: bool) -> None:
    """Read the journal's batches in order and write them, chunk by chunk, to ``path``."""
    try:
        source = pa.OSFile(str(journal))
    except OSError as error:
        raise RecordingError(f"{journal.name}: cannot be read ({error})") from None
    empty = f"{journal.name}: the journal has no complete block of rows; nothing to write"
    try:
        try:
            reader = pa.ipc.open_stream(source)
        except (pa.ArrowException, OSError):
            raise RecordingError(empty) from None
        if reader.schema.names != info["columns"]:
            raise RecordingError(
                f"{journal.name}: its columns {reader.schema.names} are not those of its "
                "description; the two files are not from the same session"
            )
        with atomic_path(path) as tmp:
            converter = _Converter(tmp, info, name=path.name)
            try:
                chunk, chunk_rows = [], 0
                while True:
                    try:
                        batch = reader.read_next_batch()
                    except StopIteration:  # the end marker, or the end of a killed stream
                        read["complete_bytes"] = source.tell()
                        break
                    except (pa.ArrowException, OSError) as error:
                        if strict:
                            raise RecordingError(
                                f"{journal.name}: damaged after {read['rows']} rows "
                                f"({error}); run `armweight session recover {path}`"
                            ) from None
                        break  # a torn last block: keep everything before it
                    read["rows"] += batch.num_rows
                    read["batches"] += 1
                    read["complete_bytes"] = source.tell()
                    chunk.append(batch)
                    chunk_rows += batch.num_rows
                    if chunk_rows >= _CHUNK_ROWS:
                        converter.write(chunk)
                        chunk, chunk_rows = [], 0
                if read["rows"] == 0:
                    raise RecordingError(empty)
                if chunk:
                    converter.write(chunk)
            finally:
                converter.finish()
    finally:
        source.close()


def recover_recording(path) -> Path:
    """Write the recording a crashed session's journal holds, then remove the journal.

    Every complete block of ``<name>.journal`` is kept; a block torn by the crash (the last
    one) is dropped. The sidecar is the session's, with ``"recovered": {"rows", "batches",
    "journal_bytes", "dropped_bytes"}`` added (rows and blocks kept, the journal's size and
    the bytes of the torn block dropped). A final file already there (a close interrupted
    after writing it) is replaced: the journal is the session's record until it is removed.

    Parameters
    ----------
    path : str or os.PathLike
        The final recording the session was writing (``<name>``), or its journal
        ``<name>.journal``.

    Returns
    -------
    pathlib.Path
        The final recording.

    Raises
    ------
    ArmweightError
        When there is no journal, it has no complete block, or the rows it holds do not make
        a valid recording (the journal is then kept).
    """
    path = Path(path)
    if path.name.endswith(".journal"):
        path = path.with_name(path.name.removesuffix(".journal"))
    journal, description = journal_paths(path)
    if not description.exists():
        if journal.exists():
            raise RecordingError(
                f"{journal.name}: its description {description.name} is missing; the journal "
                "cannot be read without it"
            )
        raise ArmweightError(f"{path.name}: no session journal ({journal}) to recover")
    info = _read_info(description)
    if not journal.exists():
        raise RecordingError(
            f"{journal.name}: missing (only {description.name}: the session stopped before "
            f"recording); nothing to recover, remove {description}"
        )
    _convert(journal, info, path, sidecar=_sidecar(info, None), strict=False)
    return path


def recover_command(args) -> int:
    """``armweight session recover PATH``: recover a crashed session's recording.

    Parameters
    ----------
    args : argparse.Namespace
        With ``path``: the final recording the session was writing, or its ``.journal``.

    Returns
    -------
    int
        0; prints one line: the file written and the rows recovered. User errors raise
        :class:`~armweight.errors.ArmweightError` (the CLI prints them as one line).
    """
    path = recover_recording(args.path)
    side = json.loads(sidecar_path(path).read_text(encoding="utf-8"))["recovered"]
    blocks = f"{side['batches']} block{'s' * (side['batches'] != 1)}"
    if side["dropped_bytes"]:
        blocks += f", {side['dropped_bytes']} bytes of a torn block dropped"
    print(f"recovered {side['rows']} rows ({blocks}) into {path}")
    return 0
