"""EMG in over Lab Streaming Layer beside a session: recorded, enveloped, judged relaxed or not.

:class:`EmgCompanion` is a session companion (:mod:`armweight.session.companion`). Made before
the session, it finds the EMG stream (:func:`~armweight.session.lsl.resolve_emg_stream`) and
maps its channels to muscles; beside the loop, a thread of its own pulls the samples, maps
their LSL time stamps onto the host's clock, runs V's envelope causally
(:class:`~armweight.signals.live_emg.LiveEnvelope`) and judges each instant relaxed or not
against the resting level (:class:`~armweight.signals.live_emg.RestingLevel`); at the end it
writes the block's EMG companion ``<stem>_emg<suffix>`` (``t`` on the recording's clock,
``emg_<muscle>`` in volts, and ``host_time``; what :func:`armweight.analysis.load_recording`
reads) and returns its sidecar entry.

**The clock.** An LSL time stamp is on the sender's ``local_clock``; ``inlet.time_correction()``
is the offset that maps it onto this machine's ``local_clock`` (CLOCK_MONOTONIC on Linux),
re-estimated every second. The host's ``start_monotonic_s`` is CLOCK_MONOTONIC at host_time 0:
``host_time = stamp + offset − start_monotonic_s``. The recording's ``t`` is the period's index
times the period, and its ``host_time`` when the loop woke for it, within a wake-up latency of
``t`` (docs/session.md, "The recording"), and by more where a device-clocked loop waited for
late states: the EMG's ``t`` is its host_time mapped through the recording's rows
(``host_time`` → ``t``, interpolated), so that it lines up with what the robot did. The live
verdicts and envelopes stay on host_time.

**The resting level** is the envelope over the rest window: by default from 0.5 s (the
envelope's start transient) to the end of the schedule's first ``rest`` phase, else of its
``approach`` (V's calibration: the first 3 s, the robot moving the relaxed arm to its first
pose). Before it is known, and when the stream is stale, :meth:`EmgCompanion.relaxed_now` is
None.
"""

import contextlib
import re
import threading
import time

import numpy as np

from armweight.errors import ArmweightError
from armweight.session.companion import Companion
from armweight.session.lsl import channel_meta, median_spread, resolve_emg_stream, unit_scale
from armweight.signals.emg import EXTENSORS, FLEXORS
from armweight.signals.live_emg import (
    ONSET_MIN_S,
    ONSET_SD,
    ONSET_WINDOW_S,
    LiveEnvelope,
    OnsetFilter,
    RestingLevel,
    moving_mean,
)

__all__ = ["EmgCompanion", "parse_emg_map"]

#: The muscles a channel's label maps to by itself (V's four, armweight.sim.emg.MUSCLES).
KNOWN_MUSCLES = FLEXORS + EXTENSORS
#: A stream whose newest sample is older than this is stale: no verdict [s] (the relax side's
#: interface; a choice, 4 LSL chunks of a 20 Hz app).
STALE_S = 0.2
#: The live view's rate of envelope samples [Hz] (issue 27: ≥ 50 Hz).
ENVELOPE_RATE_HZ = 100.0
#: Skipped at the start of the rest window: the envelope's filters settling from zero [s] (the
#: 10 Hz 5th-order low-pass's step response is within 1 % after about 0.3 s; a choice).
REST_SETTLE_S = 0.5
#: Fewer envelope seconds than this in the rest window: no resting level (a choice).
REST_MIN_S = 0.5
#: Time-correction estimates: how often [s] (LSL's own default interval is 5 s; a choice).
CLOCK_EVERY_S = 1.0
#: An interval between two samples' time stamps longer than the nominal one by more than this
#: is a gap [s]: an app that stamps its chunks when it pushes them jitters by a few ms, a lost
#: packet of a wireless sensor is longer (a choice).
GAP_S = 0.02
#: The written ``t``'s median rate differs from the nominal one by more than this fraction:
#: the file's rate is the measured one, with a note (a choice; the reader refuses 5 %).
RATE_NOTE = 0.01
#: Verdict changes kept for the sidecar (the counts cover all).
MAX_CHANGES = 2000

_MUSCLE = re.compile(r"^[a-z][a-z0-9_]*$")


def parse_emg_map(texts) -> dict:
    """``--emg-map CH=MUSCLE`` texts → ``{channel: muscle}``.

    Parameters
    ----------
    texts : iterable of str
        ``CH=MUSCLE``: ``CH`` a channel index (from 0) or label, ``MUSCLE`` a muscle name
        (lower case, e.g. ``biceps``).

    Returns
    -------
    dict
        Channel (int index or str label) → muscle.
    """
    out = {}
    for text in texts or ():
        channel, sep, muscle = str(text).partition("=")
        channel, muscle = channel.strip(), muscle.strip()
        if not sep or not channel or not _MUSCLE.match(muscle):
            raise ArmweightError(
                f"--emg-map {text!r}: give CH=MUSCLE, CH a channel index (from 0) or label and "
                "MUSCLE a lower-case name such as biceps"
            )
        out[int(channel) if channel.isdigit() else channel] = muscle
    return out


def _label_muscle(label):
    if not label:
        return None
    key = label.strip().lower().replace(" ", "_").removeprefix("emg_")
    return key if key in KNOWN_MUSCLES else None


class EmgCompanion(Companion):
    """Records an LSL EMG stream beside a session, and judges the user relaxed or not.

    Parameters
    ----------
    stream : str, optional
        The stream's name; default the only stream of type ``EMG``.
    channel_map : dict, optional
        Channel (index from 0, or label) → muscle (:func:`parse_emg_map`); overrides the
        labels. Default: each channel whose label is a known muscle (``biceps``,
        ``emg_biceps``, ``Biceps``), the others ignored.
    timeout_s : float, optional
        How long to look for the stream [s].
    rest_window_s : tuple of float, optional
        ``(start, end)`` host_time of the resting level [s]; default from the schedule.
    k : float, optional
        Hodges & Bui's multiple of the resting SD (default 3).
    write : bool, optional
        Write ``<stem>_emg<suffix>`` at the end (default True).

    Raises
    ------
    ArmweightError
        No stream or several, a channel map naming no channel of the stream, no channel
        mapped, an unknown unit.
    """

    name = "emg"

    def __init__(self, stream=None, *, channel_map=None, timeout_s=5.0, rest_window_s=None,
                 k=ONSET_SD, write=True):  # fmt: skip
        import pylsl

        info = resolve_emg_stream(stream, timeout_s=timeout_s)
        self._inlet = pylsl.StreamInlet(info, max_buflen=60, recover=True)
        try:
            self.info = self._inlet.info(timeout=float(timeout_s))
        except pylsl.util.TimeoutError:
            raise ArmweightError(
                f"the LSL stream {info.name()!r} did not send its description within "
                f"{timeout_s:g} s"
            ) from None
        self.rate_hz = float(self.info.nominal_srate())
        if not self.rate_hz > 0.0:
            raise ArmweightError(
                f"the LSL stream {info.name()!r} has no nominal rate: EMG needs one"
            )
        meta = channel_meta(self.info)
        self.channels, self.muscles, self._scale = self._map(meta, channel_map or {})
        self.k = float(k)
        self.rest_window_s = rest_window_s
        self.write = bool(write)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = None
        self._clock_rows = []
        self._reset()

    def _map(self, meta, channel_map):
        labels = [m[0] for m in meta]
        mapped = {}
        for key, muscle in channel_map.items():
            if isinstance(key, int):
                if not 0 <= key < len(meta):
                    raise ArmweightError(
                        f"--emg-map {key}={muscle}: the stream has channels 0-{len(meta) - 1}"
                    )
                mapped[key] = muscle
            elif key in labels:
                mapped[labels.index(key)] = muscle
            else:
                raise ArmweightError(
                    f"--emg-map {key}={muscle}: no channel labelled {key!r}; the stream's "
                    f"labels are {', '.join(str(x) for x in labels)}"
                )
        if not channel_map:
            for k, label in enumerate(labels):
                if (muscle := _label_muscle(label)) is not None:
                    mapped[k] = muscle
        if not mapped:
            raise ArmweightError(
                f"no channel of the LSL stream {self.info.name()!r} maps to a muscle (labels "
                f"{', '.join(str(x) for x in labels)}): give --emg-map CH=MUSCLE"
            )
        muscles = list(mapped.values())
        if len(set(muscles)) != len(muscles):
            raise ArmweightError(f"--emg-map: two channels map to one muscle ({muscles})")
        channels = sorted(mapped)
        scale = np.array([unit_scale(meta[c][1]) for c in channels])
        self.units = {mapped[c]: meta[c][1] or "V (assumed)" for c in channels}
        return channels, [mapped[c] for c in channels], scale

    def _reset(self):
        self._times, self._values = [], []
        self._envelope = LiveEnvelope(len(self.channels), rate_hz=self.rate_hz)
        self._window = max(1, round(ONSET_WINDOW_S * self.rate_hz))
        self._history = np.zeros((0, len(self.channels)))
        self._onsets = OnsetFilter(max(1, round(ONSET_MIN_S * self.rate_hz)))
        self._rest_samples = []
        self.resting = None
        self._rest_note = None
        self._verdict = None
        self._newest = None
        self._out_t, self._out_env = [], []
        self._next_emit = 0.0
        self._offsets = []
        self._received = 0
        self._gaps = 0
        self._missing = 0
        self._last_stamp = None
        self._counts = {"relaxed": 0, "not_relaxed": 0, "unknown": 0}
        self._changes = []
        self._last_state = "start"
        self._error = None

    # -- the companion's hooks ----------------------------------------------------------------

    def start(self, session) -> None:
        """Open the stream and start pulling (before the loop starts)."""
        self.session = session
        self._host = session.host
        self._host_column = session.index["host_time"]
        self._t_column = session.index["t"]
        self._clock_rows = []
        if self.rest_window_s is None:
            self.rest_window_s = self._schedule_rest(session.segments)
        self._inlet.open_stream(timeout=5.0)
        self._offsets.append(self._inlet.time_correction(timeout=2.0))
        self._thread = threading.Thread(target=self._pull, name="armweight-emg", daemon=True)
        self._thread.start()

    def rows(self, rows) -> None:
        """Keep each row's ``(host_time, t)``: the EMG's times are mapped through them."""
        self._clock_rows.append(rows[:, [self._host_column, self._t_column]].copy())

    def poll(self) -> None:
        """Raise the pulling thread's error, if it had one (the session goes on without it)."""
        if self._error is not None:
            raise self._error

    def stop(self, reason: str) -> dict:
        """Stop pulling, write ``<stem>_emg<suffix>``, return the sidecar entry."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self._inlet.close_stream()
        entry = self._entry()
        if self.write and self._times:
            path, notes = self._write()
            entry["file"] = path.name
            entry.update(notes)
        return entry

    # -- the relax side's and the live view's interface ---------------------------------------

    def relaxed_now(self) -> bool | None:
        """True: every muscle's envelope has been at its resting level over the last 50 ms of
        EMG; False: one was not; None: no EMG yet, the stream stale (its newest sample older
        than 0.2 s), or no resting level yet. Thread-safe and cheap."""
        with self._lock:
            verdict, newest = self._verdict, self._newest
        if verdict is None or newest is None:
            return None
        if self._host_now() - newest > STALE_S:
            return None
        return verdict

    def drain_envelopes(self) -> tuple:
        """The envelope samples since the last call, at 100 Hz: ``(host_time [s], {muscle:
        envelope / resting mean})`` (NaN before the resting level is known)."""
        with self._lock:
            t, env = self._out_t, self._out_env
            self._out_t, self._out_env = [], []
        if not t:
            return np.empty(0), {m: np.empty(0) for m in self.muscles}
        values = np.vstack(env)
        return np.concatenate(t), {m: values[:, k] for k, m in enumerate(self.muscles)}

    # -- inside ---------------------------------------------------------------------------------

    @staticmethod
    def _schedule_rest(segments):
        start = 0.0
        spans = {}
        for segment in segments:
            spans.setdefault(segment.phase, (start, start + segment.duration_s))
            start += segment.duration_s
        span = spans.get("rest") or spans.get("approach")
        if span is None:
            return None
        return (span[0] + REST_SETTLE_S, span[1])

    def _host_now(self) -> float:
        start = self._host.start_monotonic_s
        return -np.inf if start is None else time.monotonic() - start

    def _pull(self):
        import pylsl

        last_clock = time.monotonic()
        pending = []
        try:
            while not self._stop.is_set():
                samples, stamps = self._inlet.pull_chunk(timeout=0.05, max_samples=4096)
                if time.monotonic() - last_clock >= CLOCK_EVERY_S:
                    last_clock = time.monotonic()
                    with contextlib.suppress(pylsl.util.TimeoutError):
                        self._offsets.append(self._inlet.time_correction(timeout=0.5))
                if stamps:
                    pending.append((np.asarray(samples, dtype=float), np.asarray(stamps)))
                start = self._host.start_monotonic_s
                if start is not None and pending:
                    for values, stamps_ in pending:
                        self._take(values, stamps_, start)
                    pending = []
            # The samples sent before the stop but not yet pulled.
            samples, stamps = self._inlet.pull_chunk(timeout=0.0, max_samples=1 << 20)
            start = self._host.start_monotonic_s
            if stamps and start is not None:
                pending.append((np.asarray(samples, dtype=float), np.asarray(stamps)))
            if start is not None:
                for values, stamps_ in pending:
                    self._take(values, stamps_, start)
        except Exception as error:  # reported through poll(): the session goes on
            self._error = error

    def _take(self, samples, stamps, start):
        """A chunk: onto the host's clock, into volts, enveloped and judged."""
        self._received += stamps.size
        if self._last_stamp is not None:
            steps = np.diff(np.concatenate([[self._last_stamp], stamps])) * self.rate_hz
        else:
            steps = np.diff(stamps) * self.rate_hz
        # A gap: an interval longer than the nominal one by more than GAP_S (samples missing).
        late = steps > 1.0 + GAP_S * self.rate_hz
        self._gaps += int(late.sum())
        self._missing += int(np.round(steps[late] - 1.0).sum())
        self._last_stamp = float(stamps[-1])
        offset = float(np.median(self._offsets))
        t = stamps + offset - start
        volts = samples[:, self.channels] * self._scale
        self._times.append(stamps)  # LSL's; mapped with the final offset when written
        self._values.append(volts.astype(np.float64))
        envelope = self._envelope.push(volts)
        means, self._history = moving_mean(self._history, envelope, self._window)
        self._rest(t, envelope)
        # The live view's samples and the verdicts at 100 Hz: the first sample at or after
        # each 10 ms tick.
        ticks = np.arange(np.ceil(max(self._next_emit, t[0]) * ENVELOPE_RATE_HZ),
                          np.floor(t[-1] * ENVELOPE_RATE_HZ) + 1) / ENVELOPE_RATE_HZ  # fmt: skip
        rows = np.searchsorted(t, ticks)
        rows = rows[rows < t.size]
        if rows.size:
            self._next_emit = ticks[-1] + 0.5 / ENVELOPE_RATE_HZ
        verdicts = None if self.resting is None else self._onsets.push(self.resting.relaxed(means))
        if self.resting is not None:
            normalised = envelope[rows] / self.resting.mean_V
        else:
            normalised = np.full((rows.size, len(self.channels)), np.nan)
        self._judge(t[rows], None if verdicts is None else verdicts[rows])
        with self._lock:
            self._out_t.append(t[rows])
            self._out_env.append(normalised)
            self._newest = float(t[-1])
            self._verdict = None if verdicts is None else bool(verdicts[-1])

    def _rest(self, t, envelope):
        if self.resting is not None or self._rest_note is not None:
            return
        if self.rest_window_s is None:
            self._rest_note = "no rest window: the schedule has no rest or approach phase"
            return
        lo, hi = self.rest_window_s
        inside = (t >= lo) & (t <= hi)
        self._rest_samples.append(envelope[inside])
        if t[-1] < hi:
            return
        rest = np.vstack(self._rest_samples)
        if rest.shape[0] < REST_MIN_S * self.rate_hz:
            self._rest_note = (f"no resting level: {rest.shape[0] / self.rate_hz:.2f} s of EMG in "
                               f"the rest window [{lo:.2f}, {hi:.2f}] s")  # fmt: skip
            return
        self.resting = RestingLevel.from_envelope(rest, k=self.k)
        self._rest_samples = []

    def _judge(self, t, verdicts):
        states = ["unknown"] * t.size if verdicts is None else [
            "relaxed" if v else "not_relaxed" for v in verdicts]  # fmt: skip
        for time_s, state in zip(t, states, strict=True):
            self._counts[state] += 1
            if state != self._last_state:
                self._last_state = state
                if len(self._changes) < MAX_CHANGES:
                    self._changes.append([round(float(time_s), 4), state])

    def _entry(self) -> dict:
        median, spread = median_spread(self._offsets)
        entry = {
            "stream": {
                "name": self.info.name(),
                "source_id": self.info.source_id(),
                "type": self.info.type(),
                "nominal_rate_hz": self.rate_hz,
                "channels": self.info.channel_count(),
            },
            "channel_map": {str(c): m for c, m in zip(self.channels, self.muscles, strict=True)},
            "units": self.units,
            "clock_offset_s": {"median": median, "spread": spread, "estimates": len(self._offsets)},
            "samples_received": self._received,
            "samples_before_start": int((self._host_times() < 0.0).sum()) if self._times else 0,
            "gaps": self._gaps,
            "samples_missing": self._missing,
            "rest_window_s": None if self.rest_window_s is None else list(self.rest_window_s),
            "relaxed_rule": (
                f"every muscle's {ONSET_WINDOW_S * 1e3:g} ms envelope mean ≤ resting "
                f"mean + {self.k:g} SD (Hodges & Bui 1996); not relaxed once above it for "
                f"{ONSET_MIN_S * 1e3:g} ms"
            ),
            "verdicts_100hz": dict(self._counts),
            "verdict_changes": self._changes,
        }
        if self.resting is not None:
            entry["resting_level_V"] = {
                m: {"mean": float(self.resting.mean_V[k]), "sd": float(self.resting.sd_V[k])}
                for k, m in enumerate(self.muscles)
            }
        if self._rest_note:
            entry["note"] = self._rest_note
        return entry

    def _recording_t(self, host_time):
        """host_time → the recording's ``t``, through its rows (slope 1 beyond them).

        ``t`` counts periods; ``host_time`` is when the loop woke for each. They differ by the
        wake-up latency, and by more where a device-clocked loop waited for late states.
        """
        if not self._clock_rows:
            return host_time.copy()
        clock = np.vstack(self._clock_rows)
        xp, fp = clock[:, 0], clock[:, 1]
        t = np.interp(host_time, xp, fp)
        after, before = host_time > xp[-1], host_time < xp[0]
        t[after] = host_time[after] - xp[-1] + fp[-1]
        t[before] = host_time[before] - xp[0] + fp[0]
        return t

    def _write(self):
        import pandas as pd

        from armweight.io.recording import (
            Recording,
            RecordingMeta,
            validate_recording,
            write_recording,
        )

        host_time = self._host_times()
        values = np.vstack(self._values)
        # The recording starts at host_time 0 (the sidecar counts the samples before); a
        # sample stamped no later than the one before it is dropped and counted.
        keep = host_time >= 0.0
        later = np.concatenate([[True], np.diff(host_time) > 0.0])
        notes = {"samples_out_of_order": int((keep & ~later).sum())}
        keep &= later
        host_time = host_time[keep]
        t = self._recording_t(host_time)
        rate = self.rate_hz
        if t.size > 1:
            measured = 1.0 / float(np.median(np.diff(t)))
            if abs(measured - rate) > RATE_NOTE * rate:
                notes["t_rate_note"] = (
                    f"t's median rate {measured:.1f} Hz differs from the stream's nominal "
                    f"{rate:g} Hz: the loop fell behind real time (host_time ran ahead of t); "
                    "the file's sample_rate_hz is the measured one"
                )
                rate = measured
        frame = pd.DataFrame({"t": t, "host_time": host_time}
                             | {f"emg_{m}": values[keep, k]
                                for k, m in enumerate(self.muscles)})  # fmt: skip
        out = self.session.out
        path = out.with_name(f"{out.stem}_emg{out.suffix}")
        recording = Recording(
            data=validate_recording(frame, required=("t",)),
            meta=RecordingMeta(sample_rate_hz=rate,
                               device=f"LSL stream {self.info.name()} ({self.info.source_id()})",
                               notes="EMG over Lab Streaming Layer, t on the recording's clock "
                               "(host_time)"),
        )  # fmt: skip
        write_recording(recording, path)
        return path, notes

    def _host_times(self):
        """Every sample's host_time, through the median of the clock offsets [s]."""
        offset = float(np.median(self._offsets))
        return np.concatenate(self._times) + offset - self._host.start_monotonic_s
