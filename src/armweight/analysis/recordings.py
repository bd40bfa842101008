"""Reading recordings by protocol, the whole analysis over a list of files, and its output.

:func:`load_recording` reads a recording, its protocol (:func:`recording_kind`, one of
:data:`KINDS`) and its EMG companion (:func:`companion_path`); :func:`analyze_recordings` reads
every file first, hands each kind to its module's function, pools the subjects and runs
:func:`~armweight.analysis.statistics.statistics_tables`; :func:`write_analysis` writes the
tables (CSV, :func:`output_paths`) and ``analysis.json`` (provenance, notes), each file
atomically.
"""

import contextlib
import dataclasses
import json
from datetime import UTC, datetime
from pathlib import Path

import pandas as pd

from armweight.analysis._common import TABLE_COLUMNS, concat_tables
from armweight.analysis.arm import analyze_arm_calibration, analyze_efficacy
from armweight.analysis.blocks import analyze_blocks
from armweight.analysis.calibration import analyze_calibration
from armweight.analysis.statistics import statistics_tables
from armweight.analysis.workspace import analyze_workspace
from armweight.errors import ArmweightError
from armweight.evaluate.holding import HUMAN_TORQUE_COLUMNS

__all__ = [
    "KINDS",
    "Analysis",
    "analyze_recordings",
    "companion_path",
    "load_recording",
    "output_paths",
    "recording_kind",
    "write_analysis",
]

#: The protocols ``armweight analyze`` knows (the sidecar's ``protocol``).
KINDS = ("calibration", "block", "arm-calibration", "efficacy", "workspace")

# Required columns per protocol, checked when the recording is read.
_REQUIRED = {
    "calibration": ("t", "q", "F"),
    "block": ("t", "q", "F", "F_target", "movement", "pose"),
    "arm-calibration": ("t", "pose"),
    "efficacy": ("t", "pose", "condition", "t_condition", *HUMAN_TORQUE_COLUMNS),
    "workspace": ("t", "x", "y"),
}


# --------------------------------------------------------------------------------------------
# reading
# --------------------------------------------------------------------------------------------


def recording_kind(recording) -> str:
    """The protocol of a recording, from its sidecar's ``protocol``.

    Parameters
    ----------
    recording : Recording

    Returns
    -------
    str
        One of :data:`KINDS`.

    Raises
    ------
    ArmweightError
        No ``protocol`` in the sidecar, or one that ``armweight analyze`` does not know.

    Examples
    --------
    >>> import pandas as pd
    >>> from armweight.io import Protocol, Recording, RecordingMeta
    >>> rec = Recording(pd.DataFrame({"t": [0.0, 1.0]}),
    ...                 RecordingMeta(protocol=Protocol("workspace")))
    >>> recording_kind(rec)
    'workspace'
    """
    protocol = recording.meta.protocol.name if recording.meta.protocol else None
    known = ", ".join(KINDS)
    if protocol is None:
        raise ArmweightError(
            f"{recording.name}: the sidecar names no 'protocol'; add one of {known}"
        )
    if protocol not in KINDS:
        raise ArmweightError(
            f"{recording.name}: unknown protocol {protocol!r}; armweight analyze reads {known}"
        )
    return str(protocol)


def companion_path(path, recording) -> Path:
    """The EMG companion of a block or efficacy recording.

    The sidecar's ``emg_file`` (relative to the recording's folder), else
    ``<stem>_emg<suffix>`` beside the recording, as ``armweight simulate block`` writes it.

    Parameters
    ----------
    path : str or os.PathLike
        The recording's file.
    recording : Recording
        The recording read from it (its sidecar's protocol may name the companion).

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    protocol = recording.meta.protocol
    name = protocol.emg_file if protocol else None
    return path.with_name(str(name)) if name else path.with_name(f"{path.stem}_emg{path.suffix}")


def load_recording(path):
    """Read a recording for analysis: ``(recording, kind, emg)``.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    recording : Recording
    kind : str
        Its protocol (:func:`recording_kind`).
    emg : Recording or None
        The EMG companion of a block or an efficacy recording (:func:`companion_path`), or
        None when there is none (a block's EMG tables are then skipped; an efficacy recording
        needs one).

    Raises
    ------
    ArmweightError
        An unreadable file, an unknown protocol, a missing column, no ``subject`` in the
        sidecar, or an EMG companion that is named but absent.
    """
    from armweight.io import read_recording

    path = Path(path)
    recording = read_recording(path, required=("t",))
    kind = recording_kind(recording)
    missing = [c for c in _REQUIRED[kind] if c not in recording.data]
    if missing:
        raise ArmweightError(
            f"{recording.name}: a '{kind}' recording needs the column(s) {missing}; "
            "see docs/formats.md"
        )
    if not recording.meta.subject:
        raise ArmweightError(
            f'{recording.name}: the sidecar names no \'subject\'; add one, e.g. "subject": "P01"'
        )
    emg = None
    if kind in ("block", "efficacy"):
        companion = companion_path(path, recording)
        named = recording.meta.protocol.emg_file is not None
        if companion.exists():
            emg = read_recording(companion, required=("t",))
        elif named or kind == "efficacy":
            raise ArmweightError(
                f"{recording.name}: its EMG companion {companion.name} does not exist; "
                "give it beside the recording (sidecar 'emg_file')"
            )
    return recording, kind, emg


# --------------------------------------------------------------------------------------------
# the whole analysis
# --------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Analysis:
    """Tables computed from a set of recordings.

    Attributes
    ----------
    tables : dict
        Name → DataFrame with the columns of :data:`TABLE_COLUMNS`.
    notes : list of str
        What was skipped and why.
    inputs : list of pathlib.Path
        Every file read: recordings, sidecars, EMG companions.
    recordings : list of dict
        Per recording given: ``path``, ``protocol``, ``subject``.
    """

    tables: dict
    notes: list
    inputs: list
    recordings: list


def _inputs_of(path, recording, emg):
    from armweight.io import sidecar_path

    files = [Path(path)]
    for other in (sidecar_path(path), emg.source if emg is not None else None):
        if other is not None and Path(other).exists():
            files.append(Path(other))
    if emg is not None and sidecar_path(emg.source).exists():
        files.append(sidecar_path(emg.source))
    return files


def _listed_companions(paths) -> dict:
    """Resolved path of each listed file that is the EMG companion of another listed one."""
    from armweight.io import sidecar_path
    from armweight.io.protocol import split_legacy

    listed = {p.resolve() for p in paths}
    found = {}
    for path in paths:
        side = sidecar_path(path)
        try:
            raw = json.loads(side.read_text(encoding="utf-8-sig")) if side.is_file() else {}
            protocol = split_legacy(raw)[0] if isinstance(raw, dict) else None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, ArmweightError):
            continue  # read_recording reports it
        if protocol is None or protocol.name not in ("block", "efficacy"):
            continue
        name = protocol.emg_file or f"{path.stem}_emg{path.suffix}"
        companion = path.with_name(str(name)).resolve()
        if companion in listed and companion != path.resolve():
            found[companion] = path
    return found


def analyze_recordings(
    paths, *, min_subjects=3, mei_reference="equilibrium", progress=None
) -> Analysis:
    """Read every recording, analyse it by kind, pool the subjects and run the statistics.

    Parameters
    ----------
    paths : sequence of str or os.PathLike
        Recordings (any mix of :data:`KINDS`); EMG companions are found from the sidecars and
        should not be listed.
    min_subjects : int, optional
        See :func:`statistics_tables`.
    mei_reference : str, optional
        See :func:`statistics_tables`.
    progress : callable, optional
        Called with a one-line message per recording read.

    Returns
    -------
    Analysis

    Raises
    ------
    ArmweightError
        A file given twice, an unreadable or unknown recording (every file is read and checked
        before any analysis). A listed EMG companion of a listed recording is skipped.
    """
    paths = _distinct_paths(paths)
    loaded, inputs, listing = _read_all(paths, progress=progress)
    tables, notes = _analyze_loaded(loaded)
    stats, stat_notes = statistics_tables(
        tables, min_subjects=min_subjects, mei_reference=mei_reference
    )
    tables.update(stats)
    notes += stat_notes
    ordered = {name: tables[name] for name in TABLE_COLUMNS if name in tables}
    unique_inputs = list(dict.fromkeys(p.resolve() for p in inputs))
    return Analysis(tables=ordered, notes=notes, inputs=unique_inputs, recordings=listing)


def _distinct_paths(paths) -> list:
    """The paths given, as Paths; an ArmweightError when there is none or one is given twice."""
    paths = [Path(p) for p in paths]
    if not paths:
        raise ArmweightError("no recording given")
    seen = set()
    for path in paths:
        key = path.resolve()
        if key in seen:
            raise ArmweightError(f"{path} is given twice")
        seen.add(key)
    return paths


def _read_all(paths, *, progress):
    """Read and check every recording before any analysis; listed EMG companions are skipped.

    Returns ``(loaded, inputs, listing)``: ``(recording, kind, emg)`` per recording, every file
    read (:func:`_inputs_of`) and the ``path, protocol, subject`` records of
    :attr:`Analysis.recordings`.
    """
    companions = _listed_companions(paths)
    loaded, inputs, listing = [], [], []
    first_of = {}
    for path in paths:
        if path.resolve() in companions:
            if progress is not None:
                progress(f"skip {path.name}: the EMG of {companions[path.resolve()].name}")
            continue
        recording, kind, emg = load_recording(path)
        # A copy under another name would be counted twice (a subject listed twice in the
        # identification table, its blocks pooled twice): the same bytes are one recording.
        earlier = first_of.setdefault(recording.sha256, path)
        if earlier is not path:
            raise ArmweightError(
                f"{path} has the same content as {earlier} (a copy?): it would be counted "
                "twice; give each recording once"
            )
        loaded.append((recording, kind, emg))
        inputs += _inputs_of(path, recording, emg)
        listing.append({"path": str(path), "protocol": kind, "subject": recording.meta.subject})
        if progress is not None:
            extra = f" + EMG {emg.name}" if emg is not None else ""
            progress(f"read {path.name}: {kind}, subject {recording.meta.subject}{extra}")
    return loaded, inputs, listing


def _analyze_loaded(loaded):
    """Each recording analysed by kind, the tables pooled over recordings: ``(tables, notes)``.

    The blocks of a subject are analysed together (:func:`analyze_blocks`), and so are all the
    workspace recordings (:func:`analyze_workspace`).
    """
    frames, notes = {}, []
    by_subject, workspace = {}, []
    for recording, kind, emg in loaded:
        if kind == "calibration":
            _collect(frames, analyze_calibration(recording))
        elif kind == "arm-calibration":
            _collect(frames, analyze_arm_calibration(recording))
        elif kind == "efficacy":
            _collect(frames, analyze_efficacy(recording, emg))
        elif kind == "workspace":
            workspace.append(recording)
        else:
            by_subject.setdefault(recording.meta.subject, []).append((recording, emg))
    for subject, items in by_subject.items():
        _collect(frames, _subject_blocks(subject, items, notes=notes))
    if workspace:
        result = analyze_workspace(workspace)
        notes += result["notes"]
        _collect(frames, result)
    return {name: concat_tables(parts, name) for name, parts in frames.items()}, notes


def _collect(frames, result):
    """Append the tables (DataFrames) of one result to ``frames`` (name → list of tables)."""
    for name, table in result.items():
        if isinstance(table, pd.DataFrame):
            frames.setdefault(name, []).append(table)


def _subject_blocks(subject, items, *, notes):
    """:func:`analyze_blocks` of one subject's ``(block, emg)`` pairs; notes what it left out."""
    result = analyze_blocks([r for r, _ in items], emg=[e for _, e in items])
    missing = [r.name for r, e in items if e is None]
    if missing:
        notes.append(f"subject {subject}: no EMG for {missing}; left out of the EMG tables")
    if result["n_emg_outliers"]:
        notes.append(
            f"subject {subject}: {result['n_emg_outliers']} EMG burst row(s) beyond "
            "3 SD removed from emg_dynamic"
        )
    return result


def output_paths(directory) -> dict:
    """Table name → its CSV path in ``directory``, plus ``analysis`` → ``analysis.json``.

    Parameters
    ----------
    directory : str or os.PathLike
        An analysis folder (``armweight analyze --out``).

    Returns
    -------
    dict
    """
    directory = Path(directory)
    paths = {name: directory / f"{name}.csv" for name in TABLE_COLUMNS}
    paths["analysis"] = directory / "analysis.json"
    return paths


def _previous_tables(summary_path) -> set:
    """Names of the tables a previous ``analysis.json`` lists (empty when there is none)."""
    try:
        summary = json.loads(Path(summary_path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return set()
    if not isinstance(summary, dict) or summary.get("kind") != "analysis":
        return set()
    tables = summary.get("tables")
    return {name for name in tables if name in TABLE_COLUMNS} if isinstance(tables, dict) else set()


def write_analysis(analysis, directory) -> list:
    """Write the tables (CSV) and ``analysis.json`` into ``directory``, each atomically.

    Tables of a previous analysis that this one did not produce are removed, so that the folder
    describes one analysis: only those its ``analysis.json`` lists, never another file that
    happens to have a table's name.

    Parameters
    ----------
    analysis : Analysis
    directory : str or os.PathLike
        An existing folder.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    from armweight import __version__
    from armweight.io import atomic_path
    from armweight.io.params import provenance

    directory = Path(directory)
    paths = output_paths(directory)
    previous = _previous_tables(paths["analysis"])
    summary = {
        "kind": "analysis",
        "schema_version": 1,
        "armweight_version": __version__,
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "recordings": analysis.recordings,
        "tables": {
            name: {"file": paths[name].name, "rows": len(table), "columns": list(table.columns)}
            for name, table in analysis.tables.items()
        },
        "notes": list(analysis.notes),
        "provenance": provenance(analysis.inputs),
    }
    text = json.dumps(json.loads(json.dumps(summary, default=str)), indent=2, allow_nan=False,
                      ensure_ascii=False) + "\n"  # fmt: skip
    written = [*(paths[name] for name in analysis.tables), paths["analysis"]]
    # Every file is written to its temporary name first, and only once all are complete are
    # they renamed into place: a failure midway (a full disk) leaves the folder as it was, not
    # 5 of 11 tables and no analysis.json.
    # The stack renames in reverse: the tables, then analysis.json, which lists them, last.
    with contextlib.ExitStack() as stack:
        stack.enter_context(atomic_path(paths["analysis"])).write_text(text, encoding="utf-8")
        for name, table in analysis.tables.items():
            table.to_csv(stack.enter_context(atomic_path(paths[name])), index=False)
    for name in TABLE_COLUMNS:
        if name in previous and name not in analysis.tables and paths[name].is_file():
            paths[name].unlink()
    return written
