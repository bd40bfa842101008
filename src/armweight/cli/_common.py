"""Helpers shared by the subcommands: argument types and output checks."""

import argparse
import contextlib
import json
import os
from pathlib import Path

from armweight.errors import ArmweightError, path_problem, shown_path

__all__ = [
    "add_subcommand",
    "check_output_folder",
    "check_output_path",
    "help_from_doc",
    "non_negative_float",
    "params_output",
    "positive_float",
]


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def non_negative_float(text: str) -> float:
    """argparse type: a finite number ≥ 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not 0 <= value < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a number ≥ 0, got {text!r}")
    return abs(value)


def check_output_path(path, *, suffixes, protect=(), kind=None) -> Path:
    """Fail before any work if ``path`` cannot be written, has the wrong suffix, would
    overwrite one of the ``protect`` files (an input, its sidecar), or (with ``kind``) would
    replace an existing JSON file that is not a parameter file of that kind."""
    path = Path(path)
    try:
        return _check_output_path(path, suffixes=suffixes, protect=protect, kind=kind)
    except (OSError, RuntimeError) as error:  # a symlink loop, a name too long for the disk
        raise ArmweightError(
            f"output {shown_path(path)} cannot be used: {path_problem(error)}; choose another name"
        ) from None


def _refuse_link_loop(path: Path) -> None:
    """A symbolic link that never reaches a file or folder raises ELOOP here (one that points
    nowhere yet, a dangling link, is written through as before)."""
    if path.is_symlink():
        with contextlib.suppress(FileNotFoundError):
            os.stat(path)


def check_output_folder(path, *, what="--out") -> Path:
    """Fail before any work if folder ``path`` cannot be used: a file, a symbolic link loop, a
    name too long for the disk, or under a file. Missing folders are fine (created later).

    Parameters
    ----------
    path : str or os.PathLike
    what : str, optional
        How the message names the option.

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    try:
        _refuse_link_loop(path)
        if path.exists() and not path.is_dir():
            raise ArmweightError(f"{what} {shown_path(path)} is a file; give a folder")
        for parent in path.parents:
            if parent.exists():
                if not parent.is_dir():
                    raise ArmweightError(
                        f"{what} {shown_path(path)} is under the file {shown_path(parent)}; "
                        f"choose another {what}"
                    )
                break
    except (OSError, RuntimeError) as error:
        raise ArmweightError(
            f"{what} {shown_path(path)} cannot be used: {path_problem(error)}; "
            "choose another folder"
        ) from None
    return path


def _check_output_path(path: Path, *, suffixes, protect, kind) -> Path:
    _refuse_link_loop(path)
    for other in protect:
        if Path(other).resolve() == path.resolve():
            raise ArmweightError(
                f"output {path} would overwrite the input file {other}; choose another name"
            )
    if kind is not None and path.is_file():
        try:
            existing = json.loads(path.read_text(encoding="utf-8-sig"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            existing = None
        if not isinstance(existing, dict) or existing.get("kind") != kind:
            raise ArmweightError(
                f"output {path} exists and is not a '{kind}' file (a recording's sidecar?); "
                "choose another name"
            )
    if path.suffix.lower() not in suffixes:
        wanted = " or ".join(sorted(suffixes))
        raise ArmweightError(f"output {path} must end in {wanted}")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise ArmweightError(f"output folder {folder} does not exist; create it first")
    if path.is_dir():
        raise ArmweightError(f"output {path} is a folder; give a file name")
    if not os.access(folder, os.W_OK):
        raise ArmweightError(f"output folder {folder} is not writable")
    return path


def help_from_doc(module) -> tuple[str, str]:
    """(one-line help, full description) from a subcommand module's docstring."""
    doc = (module.__doc__ or "").strip()
    first = doc.partition("\n")[0]
    return first.strip(), doc


def add_subcommand(subparsers, name: str, module) -> argparse.ArgumentParser:
    """Register subcommand ``name`` with its help and description from ``module``'s docstring."""
    summary, description = help_from_doc(module)
    parser = subparsers.add_parser(
        name,
        help=summary,
        description=description,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.set_defaults(run=module.run)
    return parser


def params_output(out, source, kind):
    """``--out`` of a command that writes a ``kind`` parameter file from recording ``source``:
    checked before any work (never the recording or its sidecar), or None when not given."""
    if not out:
        return None
    from armweight.io.recording import sidecar_path

    return check_output_path(out, suffixes={".json"}, protect=(source, sidecar_path(source)),
                             kind=kind)  # fmt: skip
