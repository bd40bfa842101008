"""The one project error type.

Every mistake a user can make with armweight (a malformed recording, too few holds, an impossible
option) raises :class:`ArmweightError` or one of its subclasses with a message that names the
problem and its fix. The command-line interface turns these into one line on stderr and exit
code 2; anything else is a bug and keeps its traceback.
"""

__all__ = ["ArmweightError", "IdentificationError", "RecordingError", "check_seed"]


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
