"""Atomic file output: a file is either written completely or not at all.

Every writer in armweight goes through :func:`atomic_path`: the content is written to a temporary
file in the destination folder, flushed to disk, then renamed over the destination, which POSIX
makes atomic. An exception while writing removes the temporary file and leaves any previous
version of the destination untouched. A process killed while writing (SIGKILL, a power cut)
cannot remove its temporary file: the name says whose it was
(``.<name>.armweight-<pid>-<random>~<suffix>``), and the next write of the same destination
removes those whose process is gone.
"""

import contextlib
import hashlib
import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from armweight.errors import ArmweightError

__all__ = ["atomic_path", "file_sha256", "write_json_atomic", "write_text_atomic"]


@contextmanager
def atomic_path(path) -> Iterator[Path]:
    """Yield a temporary path that replaces ``path`` when the block exits without error.

    Parameters
    ----------
    path : str or os.PathLike
        Final destination. Its folder must exist.

    Yields
    ------
    pathlib.Path
        Where to write; it has the destination's suffix, so format detection by suffix works.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "x.txt"
    >>> with atomic_path(out) as tmp:
    ...     _ = tmp.write_text("done")
    >>> out.read_text()
    'done'
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise ArmweightError(f"cannot write {path}: folder {folder} does not exist; create it")
    _remove_stale(folder, path)
    try:
        fd, tmp_name = tempfile.mkstemp(
            prefix=f".{path.name}.armweight-{os.getpid()}-", suffix=f"~{path.suffix}", dir=folder
        )
    except OSError as error:
        raise ArmweightError(f"cannot write in {folder}: {error.strerror}") from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        with open(tmp, "rb+") as handle:
            os.fsync(handle.fileno())
        # mkstemp creates the file readable by its owner only; give it the usual mode.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except OSError as error:
        tmp.unlink(missing_ok=True)
        raise ArmweightError(f"cannot write {path}: {error.strerror or error}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _remove_stale(folder: Path, path: Path) -> None:
    """Remove the temporary files of ``path`` left by processes that no longer run."""
    prefix = f".{path.name}.armweight-"
    try:
        leftovers = [p for p in folder.iterdir() if p.name.startswith(prefix)]
    except OSError:
        return
    for leftover in leftovers:
        pid = leftover.name[len(prefix) :].partition("-")[0]
        if not pid.isdigit() or _alive(int(pid)):
            continue
        with contextlib.suppress(OSError):
            leftover.unlink()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def write_text_atomic(path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Destination; its folder must exist.
    text : str
        The whole content.
    """
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_json_atomic(path, obj) -> None:
    """Write ``obj`` as indented JSON to ``path`` atomically; NaN or inf is refused.

    Parameters
    ----------
    path : str or os.PathLike
        Destination; its folder must exist.
    obj : dict or list
        JSON-serialisable content (``json.dumps`` with ``allow_nan=False``).
    """
    text = json.dumps(obj, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
    write_text_atomic(path, text)


def file_sha256(path) -> str:
    """SHA-256 of a file's bytes, as lowercase hex.

    Parameters
    ----------
    path : str or os.PathLike
        The file, read in 1 MiB blocks.

    Returns
    -------
    str
        64 hexadecimal digits.
    """
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()
