"""Watch a session live in Foxglove, and keep it as MCAP: two session companions.

:class:`LiveView` serves the session's channels (:mod:`armweight.session.channels`) over the
Foxglove WebSocket protocol (``foxglove-sdk``'s server, ``ws://HOST:PORT``, subprotocol
``foxglove.sdk.v1``: the frames of ``foxglove.websocket.v1``, renamed), decimated to
``rate_hz`` (100 Hz by default, window means: see :mod:`armweight.session.channels`), with the
EMG envelopes of an optional source on ``/emg/envelope``. :class:`McapLog` writes the same
channels into an MCAP file, at the loop's full rate by default, with the recording's table
layout and sidecar in its metadata, so that :func:`armweight.io.read_mcap` (and ``armweight
analyze``) reads it as it reads the recording.

Both run in the session's drain thread (every 50 ms, :mod:`armweight.session.companion`),
never on the real-time loop. The server's sockets are the SDK's own threads, and it keeps at
most 4500 messages per client, dropping the oldest: a slow or silent client costs the drain a
bounded queue, and the loop nothing; at the end, it holds the server's stop 2 s at most.

:func:`layout_path` is the shipped Foxglove layout that opens these channels as plots.
"""

import contextlib
import json
import threading
import time
from importlib.resources import files
from pathlib import Path

import numpy as np

from armweight.errors import ArmweightError
from armweight.io.atomic import atomic_path
from armweight.io.mcap import MCAP_METADATA
from armweight.session.channels import (
    EMG_TOPIC,
    Windows,
    decimation_for,
    emg_schema,
    log_time_ns,
    message_payloads,
    session_topics,
)
from armweight.session.companion import Companion
from armweight.session.host import INTEGER_COLUMNS

__all__ = ["LIVE_RATE_HZ", "EnvelopeTee", "LiveView", "McapLog", "layout_path", "write_layout"]

#: The live view's least message rate [Hz] (a choice: twice the 50 Hz the issue asks, so that
#: a 1 kHz loop gives windows of 10 rows; V's arm movements lie below 5 Hz).
LIVE_RATE_HZ = 100.0

#: Messages kept per WebSocket client before the oldest is dropped (the SDK's default, 1024,
#: is 1.1 s of 9 channels at 100 Hz; a choice: 5 s).
_BACKLOG = 4500


#: Rows of (host_time, t) kept to map EMG host times onto t: 2 s at 1 kHz, longer than any
#: EMG stream's buffering between two drains (a choice).
_CLOCK_ROWS = 2000

#: How long the session waits for the server to stop [s] (a choice: on loopback it takes
#: milliseconds; only a client that stopped reading holds it longer).
_STOP_WAIT_S = 2.0

#: How long the server stays up after the session's last message, for clients to get it
#: [s] (a choice: loopback and a lab's network deliver in milliseconds).
_LINGER_S = 0.5


def layout_path() -> Path:
    """The shipped Foxglove layout (JSON) of a session's channels.

    Returns
    -------
    pathlib.Path
        ``armweight/data/foxglove/session-layout.json``: plots of q and dq, force and target,
        torques, the EMG envelopes, the phase and the mode as state transitions, and the
        phase as a raw message.
    """
    return Path(str(files("armweight") / "data" / "foxglove" / "session-layout.json"))


def write_layout(out) -> Path:
    """Copy the shipped layout to ``out`` (atomically), for Foxglove's *Import from file*.

    Parameters
    ----------
    out : str or os.PathLike
        The ``.json`` file to write.

    Returns
    -------
    pathlib.Path
    """
    out = Path(out)
    with atomic_path(out) as tmp:
        tmp.write_bytes(layout_path().read_bytes())
    return out


class EnvelopeTee:
    """One EMG source for several companions: each branch gets every envelope sample.

    ``drain_envelopes`` empties a source; the live view and the MCAP log would each get half
    of the samples from the same one. Each :meth:`branch` is a source of its own that sees
    them all.

    Parameters
    ----------
    source : object
        With ``drain_envelopes() -> (host_time, {muscle: envelope})``.
    """

    def __init__(self, source):
        self.source, self.queues = source, []

    def branch(self):
        """A source with ``drain_envelopes()`` that yields every sample once."""
        queue = []
        self.queues.append(queue)
        tee = self

        class _Branch:
            def drain_envelopes(self):
                host_time, envelopes = tee.source.drain_envelopes()
                if len(host_time):
                    for other in tee.queues:
                        other.append((np.asarray(host_time, float), dict(envelopes)))
                taken, queue[:] = list(queue), []
                if not taken:
                    return np.zeros(0), {}
                muscles = list(taken[0][1])
                return (np.concatenate([h for h, _ in taken]),
                        {m: np.concatenate([np.asarray(e[m], float) for _, e in taken])
                         for m in muscles})  # fmt: skip

        return _Branch()


class _Channels:
    """The session's channels in one foxglove context, fed rows and EMG envelopes."""

    def __init__(self, session, *, context, decimation, emg=None, emg_rate_hz=None):
        import foxglove

        device = session.device
        joints = device.joint_names if device.kind != "sagittal" else ()
        self.session, self.context, self.emg = session, context, emg
        self.topics = session_topics(session.columns, joint_names=joints,
                                     force_names=device.force_names)  # fmt: skip
        self.channels = [foxglove.Channel(t.name, schema=t.schema, context=context)
                         for t in self.topics]  # fmt: skip
        self.windows = Windows(session.columns, decimation)
        self.decimation = int(decimation)
        self.t_index = session.index["t"]
        self.counts = {t.name: 0 for t in self.topics}
        self.epoch_ns = None
        # The latest rows' (host_time, t − host_time): maps EMG host times onto t.
        self.clock = np.zeros((0, 2))
        self.emg_bin_s = (1.0 / emg_rate_hz) if emg_rate_hz else None
        self.emg_channel, self.emg_carry = None, None

    def _epoch(self) -> int:
        """The loop's start on the wall clock [ns since the epoch] (its CLOCK_MONOTONIC start
        moved onto CLOCK_REALTIME by the two clocks read now)."""
        if self.epoch_ns is None:
            start = self.session.host.start_monotonic_s
            now_wall, now_mono = time.time_ns(), time.monotonic_ns()
            mono = now_mono if start is None else round(start * 1e9)
            self.epoch_ns = now_wall - (now_mono - mono)
        return self.epoch_ns

    def rows(self, rows, *, flush=False):
        if len(rows):
            host = rows[:, self.session.index["host_time"]]
            pairs = np.column_stack([host, rows[:, self.t_index] - host])
            self.clock = np.concatenate([self.clock, pairs])[-_CLOCK_ROWS:]
        values, counts = self.windows.push(rows, flush=flush)
        if not len(values):
            return
        times = log_time_ns(self._epoch(), values[:, self.t_index])
        phases = self.session.phases
        for topic, channel in zip(self.topics, self.channels, strict=True):
            payloads = message_payloads(topic, values, counts, t_index=self.t_index,
                                        phases=phases)  # fmt: skip
            for payload, stamp in zip(payloads, times, strict=True):
                channel.base.log(payload, int(stamp))
            self.counts[topic.name] += len(payloads)

    def envelopes(self, *, flush=False):
        """Drain the EMG source into ``/emg/envelope``, in bins of ``emg_bin_s`` of t."""
        if self.emg is None or not len(self.clock):
            return
        host_time, envelopes = self.emg.drain_envelopes()
        host_time = np.asarray(host_time, dtype=float)
        muscles = list(envelopes)
        if self.emg_channel is None and muscles:
            import foxglove

            self.emg_channel = foxglove.Channel(EMG_TOPIC, schema=emg_schema(muscles),
                                                context=self.context)  # fmt: skip
            self.emg_muscles = muscles
            self.emg_carry = np.zeros((0, 1 + len(muscles)))
            self.counts[EMG_TOPIC] = 0
        if self.emg_channel is None:
            return
        if not len(host_time):
            envelopes = {m: np.zeros(0) for m in self.emg_muscles}
        # t of each sample: its host time plus the rows' offset t − host_time at that host
        # time (the nearest row's beyond them: an envelope newer than the last row drained).
        fresh = np.column_stack(
            [
                host_time + np.interp(host_time, self.clock[:, 0], self.clock[:, 1]),
                *(np.asarray(envelopes[m], float) for m in self.emg_muscles),
            ]
        )
        samples = np.concatenate([self.emg_carry, fresh.reshape(-1, 1 + len(self.emg_muscles))])
        if not len(samples):
            return
        bins = np.floor(samples[:, 0] / self.emg_bin_s).astype(np.int64)
        # The latest bin may still fill: it waits for the next drain, unless this is the end.
        complete = bins < bins[-1] if not flush else np.ones(len(bins), bool)
        self.emg_carry = samples[~complete]
        done, which = samples[complete], bins[complete]
        if not len(done):
            return
        edges = np.flatnonzero(np.diff(which)) + 1
        for group in np.split(done, edges):
            t = float(group[-1, 0])
            message = {"t": t, "n": len(group)}
            means = group[:, 1:].mean(axis=0)
            # A NaN (an electrode off, a stream's gap) is written as null: JSON has no NaN.
            message |= {m: float(v) if np.isfinite(v) else None
                        for m, v in zip(self.emg_muscles, means, strict=True)}  # fmt: skip
            self.emg_channel.base.log(json.dumps(message).encode(), int(log_time_ns(
                self._epoch(), t)))  # fmt: skip
            self.counts[EMG_TOPIC] += 1


class _Publishing(Companion):
    """A companion that publishes the session's channels (:class:`_Channels`)."""

    channels = None

    def rows(self, rows) -> None:
        self.channels.rows(rows)
        self.channels.envelopes()

    def poll(self) -> None:
        self.channels.envelopes()

    def _flush(self) -> None:
        """The session's end: the last, incomplete windows and envelope bins."""
        self.channels.rows(np.zeros((0, len(self.channels.session.columns))), flush=True)
        self.channels.envelopes(flush=True)


class LiveView(_Publishing):
    """The session over the Foxglove WebSocket protocol (``armweight session run --live``).

    Parameters
    ----------
    port : int, optional
        The TCP port (0: a free one, see :attr:`port` once started). Default 8765, Foxglove's.
    host : str, optional
        The address to bind (default loopback; ``0.0.0.0`` serves the lab's network).
    rate_hz : float, optional
        The least message rate [Hz] (:data:`LIVE_RATE_HZ`); rows are averaged in windows of
        :func:`~armweight.session.channels.decimation_for` rows.
    emg : object, optional
        An EMG source with ``drain_envelopes() -> (host_time, {muscle: envelope})`` (host
        times [s] on the loop's clock, envelopes [V]), published on ``/emg/envelope``.
    announce : callable, optional
        Called with one line once the server listens (``live: ws://127.0.0.1:8765 ...``).
    """

    name = "live"

    def __init__(self, *, port=8765, host="127.0.0.1", rate_hz=LIVE_RATE_HZ, emg=None,
                 announce=None):  # fmt: skip
        if not 0 <= int(port) <= 65535:
            raise ArmweightError(f"--live {port}: give a TCP port, 0-65535 (0: a free one)")
        if not rate_hz >= 50.0:
            raise ArmweightError(f"live rate {rate_hz:g} Hz: give at least 50 Hz")
        self.requested_port, self.host, self.rate_hz = int(port), host, float(rate_hz)
        self.emg, self.announce = emg, announce
        self.server, self.channels, self.port = None, None, None

    def start(self, session) -> None:
        import foxglove

        context = foxglove.Context()
        n = decimation_for(session.rate_hz, self.rate_hz)
        self.channels = _Channels(session, context=context, decimation=n, emg=self.emg,
                                  emg_rate_hz=session.rate_hz / n)  # fmt: skip
        try:
            self.server = foxglove.start_server(
                name=f"armweight {session.protocol_name}", host=self.host,
                port=self.requested_port, context=context, message_backlog_size=_BACKLOG,
            )  # fmt: skip
        except Exception as error:  # the SDK raises its own error type
            raise ArmweightError(
                f"cannot serve the live view on {self.host}:{self.requested_port} ({error}); "
                "give another --live PORT"
            ) from None
        self.port = self.server.port
        if self.announce is not None:
            self.announce(f"live: ws://{self.host}:{self.port} (Foxglove: Open connection, "
                          f"Foxglove WebSocket), {session.rate_hz / n:g} Hz")  # fmt: skip

    def stop(self, reason) -> dict:
        if self.channels is not None:
            self._flush()
        stopped = True
        if self.server is not None:
            # The server's queues still hold the last messages: stopping it drops them.
            time.sleep(_LINGER_S)
            stopped = _stop_within(self.server, _STOP_WAIT_S)
        channels = self.channels
        return {
            "url": f"ws://{self.host}:{self.port}",
            "decimation": channels.decimation if channels else None,
            "messages": dict(channels.counts) if channels else {},
            "server_stopped": stopped,
        }


def _stop_within(server, seconds) -> bool:
    """Stop the server, waiting at most ``seconds`` [s]; False if it is still stopping.

    The SDK's ``stop`` closes every client gracefully, and waits for a client whose socket
    is full (one that stopped reading) as long as that client lives: the session must not.
    The stop goes on in a daemon thread, ended with the process.
    """
    done = threading.Event()

    def stop():
        server.stop()
        done.set()

    threading.Thread(target=stop, name="armweight-live-stop", daemon=True).start()
    return done.wait(seconds)


class McapLog(_Publishing):
    """The session's channels into an MCAP file (``armweight session run --mcap FILE``).

    Written to a temporary file beside ``path`` and renamed at the end; a session that fails
    before its end leaves no file. The metadata record ``armweight.recording`` keeps what
    :func:`armweight.io.read_mcap` needs to rebuild the recording: its columns, the topics
    that carry them, the table's rate, the decimation, ``start_unix_ns`` (the log times'
    origin) and the recording's sidecar.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.mcap`` file.
    rate_hz : float, optional
        The least message rate [Hz]; default None: every row (the loop's full rate), so that
        every analysis gives the recording's figures.
    emg : object, optional
        An EMG source (as :class:`LiveView`'s): its envelopes on ``/emg/envelope``.
    """

    name = "mcap"

    def __init__(self, path, *, rate_hz=None, emg=None):
        self.path = Path(path)
        if self.path.suffix.lower() != ".mcap":
            raise ArmweightError(f"--mcap {self.path}: give a file ending in .mcap")
        if rate_hz is not None and not rate_hz >= 50.0:
            raise ArmweightError(f"MCAP rate {rate_hz:g} Hz: give at least 50 Hz, or all rows")
        self.rate_hz, self.emg = rate_hz, emg
        self.stack, self.writer, self.channels = contextlib.ExitStack(), None, None

    def start(self, session) -> None:
        import foxglove

        self.session = session
        tmp = self.stack.enter_context(atomic_path(self.path))
        context = foxglove.Context()
        n = decimation_for(session.rate_hz, self.rate_hz)
        self.writer = foxglove.open_mcap(tmp, allow_overwrite=True, context=context)
        self.channels = _Channels(session, context=context, decimation=n, emg=self.emg,
                                  emg_rate_hz=session.rate_hz / n)  # fmt: skip

    def stop(self, reason) -> dict:
        if self.writer is None:
            return {}
        channels = self.channels
        if reason == "error":
            self.writer.close()
            with contextlib.suppress(RuntimeError):
                self.stack.__exit__(RuntimeError, RuntimeError("session failed"), None)
            return {}
        self._flush()
        self.writer.write_metadata(MCAP_METADATA, self._metadata(reason))
        self.writer.close()
        self.stack.close()  # the rename
        return {"path": str(self.path), "decimation": channels.decimation,
                "messages": dict(channels.counts)}  # fmt: skip

    def _metadata(self, reason) -> dict:
        session, channels = self.session, self.channels
        meta = session.meta.to_dict() if getattr(session, "meta", None) is not None else {}
        meta["sample_rate_hz"] = session.rate_hz / channels.decimation
        meta["mcap"] = {"reason": reason, "decimation": channels.decimation,
                        "loop_rate_hz": session.rate_hz}  # fmt: skip
        topics = {t.name: list(t.columns) for t in channels.topics}
        return {
            "columns": json.dumps(list(session.columns)),
            "topics": json.dumps(topics),
            "constant_text": json.dumps({"law": session.law_name} if session.law_name else {}),
            "rate_hz": repr(session.rate_hz / channels.decimation),
            "decimation": str(channels.decimation),
            "integer_columns": json.dumps([c for c in session.columns if c in INTEGER_COLUMNS]),
            "start_unix_ns": str(channels._epoch()),
            "sidecar": json.dumps(meta, allow_nan=False),
        }
