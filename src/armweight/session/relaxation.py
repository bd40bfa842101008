"""The relaxation gate: a verdict source's ``relaxed_now()`` fed into the real-time host.

The host counts a checked hold (:mod:`armweight.session.checks`) only while its gate says
"relaxed" (``armweight._core.Host.set_relaxed``: one atomic). What decides it is a *relaxation
source*: any object with ``relaxed_now() -> bool | None`` (True relaxed, False not, None
unknown: no EMG, a stale stream, no resting level yet), thread-safe and cheap; the EMG
companion's live envelope against the resting level is the real one, and
:class:`ScheduledRelaxation` a stand-in whose verdict follows a schedule of host times (tests,
dry runs).

:class:`RelaxationGate` polls the source every ``poll_s`` (5 ms) in a thread of its own and
stamps each verdict with the host's clock. A thread rather than the session's drain cycle
(every 50 ms, and behind the recorder's writes and the journal's fsync): the loop then sees a
verdict at most a few milliseconds older than the source's, and the host's staleness bound
(``check_stale``, 0.25 s) needs to cover only a pause of this process, not the recorder's I/O.
A source that raises counts as unknown (not relaxed) for that poll; the first error is kept.
"""

import threading
import time

from armweight.session.companion import Companion

__all__ = ["POLL_S", "RelaxationGate", "ScheduledRelaxation"]

#: How often the gate asks its source [s]: a choice, 5 of the loop's 1 ms periods and a
#: fiftieth of the staleness bound (armweight.session.schedule.STALE_S).
POLL_S = 0.005


def _code(verdict) -> int:
    """The host's gate code of a source's verdict: 1 relaxed, 0 not, -1 unknown."""
    if verdict is None:
        return -1
    return 1 if bool(verdict) else 0


class RelaxationGate(Companion):
    """Feeds a relaxation source's verdict into the host's gate, every ``poll_s``.

    Parameters
    ----------
    source : object
        Has ``relaxed_now() -> bool | None``, safe to call from another thread.
    poll_s : float, optional
        The poll period [s] (default :data:`POLL_S`).

    Notes
    -----
    Its sidecar entry (``companions.relaxation_gate``) counts the polls by verdict, the
    errors of the source, and the source's type; every checked hold's verdict is the host's
    own, in the sidecar's ``relaxation`` (:func:`armweight.session.checks.verdicts_entry`).
    """

    name = "relaxation_gate"

    def __init__(self, source, *, poll_s=POLL_S):
        if not callable(getattr(source, "relaxed_now", None)):
            raise TypeError("a relaxation source has relaxed_now() -> bool | None")
        if not poll_s > 0:
            raise ValueError(f"poll_s must be > 0 s, got {poll_s!r}")
        self.source, self.poll_s = source, float(poll_s)
        self._stop = threading.Event()
        self._thread = None
        self._counts = {"relaxed": 0, "not_relaxed": 0, "unknown": 0, "refused": 0}
        self._errors, self._first_error = 0, None

    def start(self, session) -> None:
        """Start the feeding thread (it waits for the loop's first period)."""
        self._host = session.host
        self._thread = threading.Thread(target=self._feed, name="relaxation-gate", daemon=True)
        self._thread.start()

    def _feed(self) -> None:
        names = {1: "relaxed", 0: "not_relaxed", -1: "unknown"}
        while not self._stop.is_set():
            start = self._host.start_monotonic_s
            if start is not None:
                try:
                    code = _code(self.source.relaxed_now())
                except Exception as error:  # an EMG hiccup: unknown, not the session's end
                    code = -1
                    self._errors += 1
                    if self._first_error is None:
                        self._first_error = f"{type(error).__name__}: {error}"
                stored = self._host.set_relaxed(code, time.monotonic() - start)
                self._counts[names[code] if stored else "refused"] += 1
            self._stop.wait(self.poll_s)

    def stop(self, reason) -> dict:
        """Stop the thread; the polls by verdict and the source's errors."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        return {
            "source": type(self.source).__name__,
            "poll_s": self.poll_s,
            "polls": dict(self._counts),
            "errors": self._errors,
            "first_error": self._first_error,
        }


class ScheduledRelaxation(Companion):
    """A relaxation source that follows a schedule of host times: a stand-in for EMG.

    Not relaxed within the ``tense`` windows, unknown within the ``unknown`` ones, relaxed
    elsewhere, by the session's ``host_time`` (the loop's clock since its first period); unknown
    before the loop starts. ``tense_in`` gives windows from the start of a segment instead (as
    the source first sees the host in it): a schedule that follows the protocol, whose holds
    move in host time as checks extend them and as a device's periods run late. Put it among
    the session's companions (it reads the host's clock and segment) and give it to a
    :class:`RelaxationGate`.

    Parameters
    ----------
    tense : sequence of (float, float), optional
        ``[start, end)`` windows of host time [s] where the user is not relaxed.
    unknown : sequence of (float, float), optional
        Windows where the verdict is unknown (no EMG).
    tense_in : dict, optional
        Segment index → ``[start, end)`` windows [s] from the segment's start, while the host
        runs it, where the user is not relaxed.

    Examples
    --------
    >>> source = ScheduledRelaxation(tense=[(3.0, 7.5)])
    >>> source.verdict_at(2.0), source.verdict_at(3.0), source.verdict_at(7.5)
    (True, False, True)
    """

    name = "scheduled_relaxation"

    def __init__(self, tense=(), *, unknown=(), tense_in=None):
        self.tense = tuple((float(a), float(b)) for a, b in tense)
        self.unknown = tuple((float(a), float(b)) for a, b in unknown)
        self.tense_in = {int(k): tuple((float(a), float(b)) for a, b in w)
                         for k, w in (tense_in or {}).items()}  # fmt: skip
        for a, b in self.tense + self.unknown + sum(self.tense_in.values(), ()):
            if not a < b:
                raise ValueError(f"a window [start, end) needs start < end, got [{a}, {b})")
        self._host = None
        self.began = {}  # segment → host time [s] it was first seen running

    def start(self, session) -> None:
        """Keep the host, whose clock the schedule follows."""
        self._host = session.host

    def verdict_at(self, host_time_s) -> bool | None:
        """The schedule's verdict at a host time [s]."""
        if any(a <= host_time_s < b for a, b in self.tense):
            return False
        if any(a <= host_time_s < b for a, b in self.unknown):
            return None
        return True

    def relaxed_now(self) -> bool | None:
        """The verdict now (None before the loop's first period); one caller at a time."""
        start = None if self._host is None else self._host.start_monotonic_s
        if start is None:
            return None
        now = time.monotonic() - start
        segment = int(self._host.segment)
        if segment in self.tense_in:
            since = now - self.began.setdefault(segment, now)
            if any(a <= since < b for a, b in self.tense_in[segment]):
                return False
        return self.verdict_at(now)

    def stop(self, reason) -> dict:
        """The schedule, and when each scheduled segment was first seen [s], for the sidecar."""
        return {"tense_s": [list(w) for w in self.tense],
                "unknown_s": [list(w) for w in self.unknown],
                "tense_in_s": {str(k): [list(w) for w in v] for k, v in self.tense_in.items()},
                "segments_began_s": {str(k): v for k, v in self.began.items()}}  # fmt: skip
