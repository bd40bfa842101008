"""Recordings in, parameter files out: the file formats of ``docs/formats.md``.

All writers are atomic (:mod:`armweight.io.atomic`); all readers validate and raise
:class:`armweight.RecordingError` or :class:`armweight.ArmweightError` with a one-line message.
"""

from armweight.io.atomic import atomic_path, file_sha256, write_json_atomic, write_text_atomic
from armweight.io.params import SCHEMA_VERSION, provenance, read_params, write_params
from armweight.io.recording import (
    SAGITTAL_COLUMNS,
    Recording,
    RecordingMeta,
    read_recording,
    sidecar_path,
    validate_recording,
    write_recording,
)
from armweight.io.sagittal_params import sagittal_weight_params

__all__ = [
    "SAGITTAL_COLUMNS",
    "SCHEMA_VERSION",
    "Recording",
    "RecordingMeta",
    "atomic_path",
    "file_sha256",
    "provenance",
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
