"""Recordings in, parameter files out: the file formats of ``docs/formats.md``.

Recordings (:mod:`armweight.io.recording`)
------------------------------------------
read_recording          -- read and validate a CSV or Parquet recording and its JSON sidecar
write_recording         -- write one and its sidecar, each file atomically
validate_recording      -- check a table against ``docs/formats.md``, with clean dtypes
Recording, RecordingMeta -- a validated table, and its sidecar's metadata
RecordingNote           -- the warning that says how an unusual CSV (``;``, decimal commas) was read
sidecar_path            -- the sidecar of a recording: the same stem with ``.json``
SAGITTAL_COLUMNS        -- the columns of a sagittal recording

Session MCAP files (:mod:`armweight.io.mcap`)
---------------------------------------------
read_mcap               -- a session's MCAP file (``session run --mcap``) as its recording

Parameter files (:mod:`armweight.io.params`, :mod:`armweight.io.sagittal_params`)
---------------------------------------------------------------------------------
read_params, write_params -- JSON with ``schema_version``, ``kind``, SI units and provenance
provenance              -- the provenance block of a result derived from input files
sagittal_weight_params  -- the ``sagittal_weight`` file of a user's identified parameters
SCHEMA_VERSION          -- the schema version every parameter file carries

Atomic output (:mod:`armweight.io.atomic`)
------------------------------------------
atomic_path             -- a temporary path that replaces the destination once written
write_text_atomic, write_json_atomic -- a text or JSON file, whole or not at all
file_sha256             -- the SHA-256 of a file, for provenance

Every reader validates and raises :class:`armweight.RecordingError` or
:class:`armweight.ArmweightError` with a one-line message.
"""

from armweight.io.atomic import atomic_path, file_sha256, write_json_atomic, write_text_atomic
from armweight.io.mcap import read_mcap
from armweight.io.params import SCHEMA_VERSION, provenance, read_params, write_params
from armweight.io.protocol import (
    HUMAN_TORQUE_COLUMNS,
    PROTOCOL_NAMES,
    SHOULDER_TORQUE_COLUMNS,
    Protocol,
)
from armweight.io.recording import (
    SAGITTAL_COLUMNS,
    Recording,
    RecordingMeta,
    RecordingNote,
    read_recording,
    sidecar_path,
    validate_recording,
    write_recording,
)
from armweight.io.sagittal_params import sagittal_weight_params

__all__ = [
    "HUMAN_TORQUE_COLUMNS",
    "PROTOCOL_NAMES",
    "SAGITTAL_COLUMNS",
    "SCHEMA_VERSION",
    "SHOULDER_TORQUE_COLUMNS",
    "Protocol",
    "Recording",
    "RecordingMeta",
    "RecordingNote",
    "atomic_path",
    "file_sha256",
    "provenance",
    "read_mcap",
    "read_params",
    "read_recording",
    "sagittal_weight_params",
    "sidecar_path",
    "validate_recording",
    "write_json_atomic",
    "write_params",
    "write_recording",
    "write_text_atomic",
]
