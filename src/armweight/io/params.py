"""Parameter files: JSON with ``schema_version``, ``kind``, SI units and provenance.

Every result armweight writes for later use (a user's weight parameters, a robot model, learned
feedforward terms) is a JSON object with at least ``schema_version`` (an integer, bumped on
incompatible changes), ``kind`` (what the file holds, e.g. ``"sagittal_weight"``) and
``provenance`` (the SHA-256 of every input, the armweight version and the UTC time). Field names
carry their unit (``m_eq_kg``, ``phi_rad``, ``mae_N``) so that a file reads without a manual.
"""

import json
import platform
from datetime import UTC, datetime
from pathlib import Path

from armweight.errors import ArmweightError
from armweight.io.atomic import file_sha256, write_text_atomic

__all__ = ["SCHEMA_VERSION", "provenance", "read_params", "recording_provenance", "write_params"]

#: Version of the parameter-file schemas written by this armweight.
SCHEMA_VERSION = 1


def provenance(inputs=(), *, sha256=None) -> dict:
    """Provenance block for a result derived from ``inputs``.

    Parameters
    ----------
    inputs : sequence of str or os.PathLike, optional
        Files the result was computed from (a recording and its sidecar, say); their absolute
        path and SHA-256 are recorded.
    sha256 : sequence of str, optional
        Already computed hashes of ``inputs``, in the same order (avoids reading them twice).

    Returns
    -------
    dict
        ``input_sha256`` (of the first input), ``inputs`` (path and hash of each),
        ``armweight_version``, ``python``, ``created_utc`` (ISO 8601).
    """
    from armweight import __version__

    paths = [Path(p).resolve() for p in inputs]
    hashes = list(sha256) if sha256 is not None else [file_sha256(p) for p in paths]
    entries = [{"path": str(p), "sha256": h} for p, h in zip(paths, hashes, strict=True)]
    return {
        "input_sha256": hashes[0] if hashes else None,
        "inputs": entries,
        "armweight_version": __version__,
        "python": platform.python_version(),
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
    }


def recording_provenance(source, sha256=None) -> dict:
    """Provenance of a result from a recording file and, when it has one, its sidecar.

    Parameters
    ----------
    source : str or os.PathLike or None
        The recording; None for a result computed from memory.
    sha256 : str, optional
        Its already computed SHA-256.
    """
    from armweight.io.recording import sidecar_path

    if source is None:
        return provenance([])
    inputs, hashes = [source], [sha256 if sha256 is not None else file_sha256(source)]
    side = sidecar_path(source)
    if side.exists():
        inputs.append(side)
        hashes.append(file_sha256(side))
    return provenance(inputs, sha256=hashes)


def write_params(path, params: dict) -> Path:
    """Write a parameter file atomically, checking it has the common fields.

    Parameters
    ----------
    path : str or os.PathLike
        Destination ``.json``.
    params : dict
        Must contain ``schema_version``, ``kind`` and ``provenance``; values must be JSON
        serialisable and finite.

    Returns
    -------
    pathlib.Path
    """
    missing = [k for k in ("schema_version", "kind", "provenance") if k not in params]
    if missing:
        raise ArmweightError(f"parameter file lacks {missing}; this is a bug in the caller")
    try:
        text = json.dumps(params, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
    except ValueError as exc:
        raise ArmweightError(f"cannot write {path}: {exc} (NaN or inf in a result?)") from exc
    write_text_atomic(path, text)
    return Path(path)


def read_params(path, *, kind: str | None = None) -> dict:
    """Read a parameter file and check its kind and schema version.

    Parameters
    ----------
    path : str or os.PathLike
        A JSON file written by armweight.
    kind : str, optional
        Expected ``kind`` (e.g. ``"sagittal_weight"``); a different kind is an error.

    Returns
    -------
    dict
    """
    path = Path(path)
    try:
        params = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ArmweightError(f"{path}: no such parameter file; check the path") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ArmweightError(f"{path.name}: not a valid JSON parameter file ({exc})") from None
    if not isinstance(params, dict) or "kind" not in params:
        raise ArmweightError(f"{path.name}: not an armweight parameter file (no 'kind' field)")
    if kind is not None and params["kind"] != kind:
        raise ArmweightError(
            f"{path.name}: holds kind '{params['kind']}', expected '{kind}'; pass the right file"
        )
    version = params.get("schema_version")
    if not isinstance(version, int) or version > SCHEMA_VERSION:
        raise ArmweightError(
            f"{path.name}: schema_version {version!r} is not readable by this armweight "
            f"(reads up to {SCHEMA_VERSION}); upgrade armweight"
        )
    return params
