"""What runs beside a session's real-time loop: EMG in, a live view, an MCAP log, a gate.

A companion is given the session (:class:`SessionContext`) before the loop starts, every batch
of rows the host's ring yields, in order, and the end; what it returns at the end joins the
recording's sidecar under its :attr:`Companion.name`. Companions run in the session's
non-real-time thread (the one draining the ring, every 50 ms) or in threads of their own; they
never touch the loop but through the host's atomics (:meth:`armweight._core.Host.set_gate`).
A companion that fails is stopped and its error reported in the sidecar; the session goes on,
because a live view that dies must not end a participant's calibration halfway.
"""

import contextlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Companion", "SessionContext", "run_companions"]


@dataclass(frozen=True)
class SessionContext:
    """What a companion may know of the session it runs beside.

    Attributes
    ----------
    host : armweight._core.Host
        The native host (started after every companion's :meth:`Companion.start`).
    columns : tuple of str
        The recording's columns, in a row's order.
    rate_hz : float
        The loop's rate [Hz].
    phases : tuple of str
        Phase ``k`` of the ``phase`` column names ``phases[k]``.
    segments : tuple
        The compiled schedule (:class:`~armweight.session.schedule.Segment`).
    out : pathlib.Path
        The recording being written; companions put their files beside it (``<stem>_emg``).
    device : object
        The :class:`~armweight.session.host.DeviceSpec`.
    protocol_name : str
    law_name : str or None
    meta : armweight.io.recording.RecordingMeta or None
        The recording's sidecar as the session starts (without its ``session_result``).
    index : dict
        Column name → its position in a row (derived from ``columns``).
    """

    host: object
    columns: tuple
    rate_hz: float
    phases: tuple
    segments: tuple
    out: Path
    device: object
    protocol_name: str
    law_name: str | None = None
    meta: object = None
    index: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "index", {name: k for k, name in enumerate(self.columns)})

    def column(self, rows: np.ndarray, name: str) -> np.ndarray:
        """One column of a batch of rows (``rows[:, k]`` of the column named ``name``)."""
        return rows[:, self.index[name]]


class Companion:
    """Base of what runs beside a session: override what you need.

    Attributes
    ----------
    name : str
        The sidecar key of what :meth:`stop` returns.
    """

    name = "companion"

    def start(self, session: SessionContext) -> None:
        """Before the loop starts: open streams, sockets, files."""

    def rows(self, rows: np.ndarray) -> None:
        """A batch of rows (n × columns), in the recording's order, as they are drained."""

    def poll(self) -> None:
        """Each drain cycle (every 50 ms), rows or not."""

    def stop(self, reason: str) -> dict | None:
        """After the loop ended (``reason`` as the host says it); returns sidecar entries."""
        return None


class run_companions:  # noqa: N801 - used as a context manager, like contextlib's
    """Start, feed and stop companions, isolating their failures from the session.

    Parameters
    ----------
    companions : iterable of Companion
    session : SessionContext
    warn : callable, optional
        Called with one line when a companion fails.
    """

    def __init__(self, companions, session, *, warn=print):
        self.companions = list(companions)
        self.session = session
        self.warn = warn
        self.failed = {}
        self.stopped = None
        names = [c.name for c in self.companions]
        duplicate = next((n for n in names if names.count(n) > 1), None)
        if duplicate is not None:
            raise ValueError(f"two session companions are named {duplicate!r}")

    def _call(self, companion, method, *args):
        if companion.name in self.failed:
            return None
        try:
            return getattr(companion, method)(*args)
        except Exception as error:  # a companion must not end the session
            self.failed[companion.name] = f"{type(error).__name__}: {error}"
            self.warn(f"warning: {companion.name} stopped ({error}); the session goes on")
            return None

    def __enter__(self):
        for companion in self.companions:
            self._call(companion, "start", self.session)
        return self

    def rows(self, rows: np.ndarray) -> None:
        for companion in self.companions:
            self._call(companion, "rows", rows)

    def poll(self) -> None:
        for companion in self.companions:
            self._call(companion, "poll")

    def stop(self, reason: str) -> dict:
        """Stop every companion (once); their sidecar entries (and failures) by name."""
        if self.stopped is not None:
            return self.stopped
        out = self.stopped = {}
        for companion in self.companions:
            failed_before = companion.name in self.failed
            entries = None if failed_before else self._call(companion, "stop", reason)
            if companion.name in self.failed:
                # A failed companion still gets its stop, to close what it opened.
                if failed_before:
                    with contextlib.suppress(Exception):  # already reported
                        companion.stop(reason)
                out[companion.name] = {"failed": self.failed[companion.name]}
            elif entries:
                out[companion.name] = entries
        return out

    def __exit__(self, *exc):
        # The session failed before its end: still close what the companions opened.
        self.stop("error")
        return False
