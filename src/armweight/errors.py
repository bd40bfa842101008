"""The one project error type.

Every mistake a user can make with armweight (a malformed recording, too few holds, an impossible
option) raises :class:`ArmweightError` or one of its subclasses with a message that names the
problem and its fix. The command-line interface turns these into one line on stderr and exit
code 2; anything else is a bug and keeps its traceback.
"""

import errno

__all__ = [
    "ArmweightError",
    "IdentificationError",
    "RecordingError",
    "check_seed",
    "path_problem",
    "shown_path",
]


class ArmweightError(ValueError):
    """A user error: bad input, options that cannot work together, data that cannot be fitted."""


class RecordingError(ArmweightError):
    """A recording file or table that does not follow ``docs/formats.md``."""


class IdentificationError(ArmweightError):
    """Data that cannot identify the requested model (too few holds, too small a range...)."""


def check_seed(seed, what="seed") -> int:
    """``seed`` as an int, or an :class:`ArmweightError` unless it is an integer ≥ 0.

    Parameters
    ----------
    seed : int or float
        The value to check: an integer ≥ 0, or a float with such a value (not a bool).
    what : str, optional
        What the value is, for the message (e.g. ``"participant seed"``).

    Returns
    -------
    int

    Examples
    --------
    >>> check_seed(3.0)
    3
    """
    if isinstance(seed, bool) or not isinstance(seed, int | float) or int(seed) != seed or seed < 0:
        raise ArmweightError(f"a {what} is an integer ≥ 0, got {seed!r}")
    return int(seed)


#: The system's reasons a path cannot be used, in words a user acts on.
_REASONS = {
    errno.ENAMETOOLONG: "the name is too long for the file system (255 bytes a name, 4096 a path)",
    errno.ELOOP: "it is a loop of symbolic links",
    errno.ENOSPC: "the disk is full",
    errno.EDQUOT: "the disk quota is used up",
    errno.EROFS: "the file system is read-only",
    errno.EACCES: "permission denied",
    errno.EPERM: "permission denied",
    errno.ENOTDIR: "a part of the path is a file, not a folder",
}


def shown_path(path, *, most=80) -> str:
    """``path`` for a one-line message: cut in the middle when longer than ``most`` characters.

    Parameters
    ----------
    path : str or os.PathLike
    most : int, optional
        The longest text returned.

    Returns
    -------
    str

    Examples
    --------
    >>> shown_path("a" * 100, most=11)
    'aaaaa…aaaaa'
    """
    text = str(path)
    if len(text) <= most:
        return text
    half = (most - 1) // 2
    return f"{text[:half]}…{text[-half:]}"


def path_problem(error: BaseException) -> str:
    """Why a path could not be used, from the :class:`OSError` (or pathlib's ``RuntimeError``
    for a symlink loop) the system raised.

    Parameters
    ----------
    error : BaseException

    Returns
    -------
    str
        A reason a user acts on (a name too long, a link loop, a full disk), else the system's.

    Examples
    --------
    >>> import errno
    >>> path_problem(OSError(errno.ENAMETOOLONG, "File name too long"))
    'the name is too long for the file system (255 bytes a name, 4096 a path)'
    """
    if isinstance(error, RuntimeError) and "loop" in str(error).lower():
        return _REASONS[errno.ELOOP]
    code = getattr(error, "errno", None)
    return _REASONS.get(code) or getattr(error, "strerror", None) or str(error)
