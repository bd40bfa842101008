"""The live view and the MCAP log against the real virtual device, read by real clients.

A session runs ``armweight session run --live 0 --mcap`` in a subprocess against ``armweight
device serve`` (another subprocess, on loopback); a Foxglove WebSocket client written here
from the protocol's specification (``foxglove.sdk.v1``, foxglove.websocket.v1 renamed: JSON
``advertise``,
``subscribe``; binary frames of opcode 1, a uint32 subscription id, a uint64 log time [ns] and
the payload) subscribes to every channel while another client subscribes and never reads. The
messages are checked against the recording the same session wrote, row for row; the MCAP is
read back by :func:`armweight.io.read_mcap` and, independently, by ``mcap``'s streaming record
reader; ``armweight analyze`` gives the same identification from both files. A second session,
in-process, adds an EMG envelope source of known values and a decimated MCAP.
"""

import json
import math
import re
import shutil
import socket
import struct
import subprocess
import sys
import threading
import time
from importlib.resources import files
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pandas as pd
import pytest
from test_session import virtual_device
from websockets.sync.client import connect

from armweight.cli import main
from armweight.errors import ArmweightError
from armweight.io import read_recording
from armweight.io.mcap import MCAP_METADATA
from armweight.io.protocol import Protocol
from armweight.io.recording import RecordingMeta
from armweight.session.channels import EMG_TOPIC, session_topics
from armweight.session.companion import Companion
from armweight.session.host import run_session, sagittal_device
from armweight.session.live import EnvelopeTee, LiveView, McapLog, layout_path
from armweight.session.protocols import compile_protocol
from armweight.sim.able import AbleRobot
from armweight.sim.protocols import PositionLaw, nominal_compensation

# foxglove-sdk's server speaks the Foxglove WebSocket protocol under its new name, the same
# frames as foxglove.websocket.v1 (foxglove/ros-foxglove-bridge#383, lichtblick#819); a client
# offers both, as Foxglove does.
SUBPROTOCOL = "foxglove.sdk.v1"
OFFERED = [SUBPROTOCOL, "foxglove.websocket.v1"]
# A short V calibration: four holds of 1 s (6.5 s with the approach and the ramp-out), away
# from the robot's range limits, where V's first and last poses lie: on this shared machine a
# late period in a fast move to a limit can overshoot it and end the session (joint_range).
SHORT = ("--set", "poses=4", "--set", "hold_s=1", "--set", "move_s=0.5", "--set", "approach_s=0.5")
OVERRIDES = {"poses": 4, "hold_s": 1.0, "move_s": 0.5, "approach_s": 0.5}


def _short_calibration(folder):
    """V's calibration protocol file, its poses spread over [−60°, 25°] instead of V's range."""
    shipped = (files("armweight") / "data" / "protocols" / "v-calibration.toml").read_text()
    assert "linspace_deg = [-85.94, 39.53]" in shipped
    path = folder / "short-calibration.toml"
    path.write_text(
        shipped.replace("linspace_deg = [-85.94, 39.53]", "linspace_deg = [-60.0, 25.0]")
    )
    return path


# The tests' session options (tests/test_session.py): normal priority, a tolerant watchdog.
TOLERANT = ("--priority", "0", "--watchdog-periods", "250")


class FoxgloveClient(threading.Thread):
    """A Foxglove WebSocket client: subscribes to every channel advertised, keeps every message.

    ``read=False``: subscribes to the first advertisement's channels, then never reads again
    (a client whose link stalls); its socket's buffers and the server's queue fill up.
    """

    def __init__(self, port, *, read=True):
        super().__init__(daemon=True)
        self.port, self.read = port, read
        self.channels, self.messages, self.subscribed = {}, [], threading.Event()
        self.server_info, self.error, self.closed = None, None, threading.Event()
        self.connection = None

    def run(self):
        try:
            self._run()
        except Exception as error:  # reported by the test
            self.error = error
        finally:
            self.closed.set()

    def _subscribe(self, connection, channels):
        subscriptions = [{"id": ch["id"], "channelId": ch["id"]} for ch in channels]
        connection.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))

    def _run(self):
        uri = f"ws://127.0.0.1:{self.port}"
        sock = socket.create_connection(("127.0.0.1", self.port), timeout=10)
        if not self.read:
            # A fixed, small receive buffer (no autotuning): the stalled link fills quickly.
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 16384)
        options = {"subprotocols": OFFERED, "max_queue": 4, "open_timeout": 10,
                   "close_timeout": 1, "ping_interval": None}  # fmt: skip
        with connect(uri, sock=sock, **options) as ws:
            self.connection = ws
            assert ws.subprotocol == SUBPROTOCOL
            while True:
                try:
                    frame = ws.recv(timeout=30)
                except Exception:  # the server stopped: the session ended
                    return
                if isinstance(frame, bytes):
                    opcode, sub, log_time = struct.unpack_from("<BIQ", frame)
                    assert opcode == 1, opcode
                    self.messages.append((sub, log_time, json.loads(frame[13:])))
                    continue
                op = json.loads(frame)
                if op["op"] == "serverInfo":
                    self.server_info = op
                elif op["op"] == "advertise":
                    new = [ch for ch in op["channels"] if ch["id"] not in self.channels]
                    self.channels |= {ch["id"]: ch for ch in new}
                    self._subscribe(ws, new)
                    self.subscribed.set()
                    if not self.read:
                        self.closed.wait()  # never read again, until the test is done
                        return

    def by_topic(self):
        """Topic → list of (log_time, message), in arrival order."""
        out = {}
        for sub, log_time, message in self.messages:
            out.setdefault(self.channels[sub]["topic"], []).append((log_time, message))
        return out


def _check_schema(message, schema):
    """A second reading of the channel's JSON schema: required fields, no others, types."""
    properties = schema["properties"]
    assert set(schema["required"]) <= set(message) <= set(properties), (message, schema)
    kinds = {"number": (int, float), "integer": (int,), "string": (str,), "null": (type(None),)}
    for key, value in message.items():
        wanted = properties[key]["type"]
        allowed = tuple(t for name in np.atleast_1d(wanted) for t in kinds[str(name)])
        assert isinstance(value, allowed) and not isinstance(value, bool), (key, value)


def _windows(table, n):
    """The reference reduction of the rows into windows of ``n``, independently of
    :class:`Windows` (pandas): the signals' mean, the last row's labels and t, the timing's
    maximum (armweight.session.channels' docstring)."""
    grouped = table.reset_index(drop=True).astype(float).groupby(np.arange(len(table)) // n)
    expected, last, peak = grouped.mean(), grouped.last(), grouped.max()
    picked = ("t", "host_time", "device_time", "state_sequence", "fresh", "status", "law_mode",
              "saturated", "segment", "pose", "movement", "target", "cue", "phase")  # fmt: skip
    for name in picked:
        expected[name] = last[name]
    for name in ("period_s", "latency_s", "work_s"):
        expected[name] = peak[name]
    return expected


@pytest.fixture(scope="module")
def cli_session(tmp_path_factory):
    """``session run v-calibration --live 0 --mcap`` with a reading and a silent client."""
    folder = tmp_path_factory.mktemp("live")
    out, mcap = folder / "calib.parquet", folder / "calib.mcap"
    with virtual_device() as (port, _, _device):
        protocol = _short_calibration(folder)
        command = [sys.executable, "-m", "armweight.cli", "session", "run", str(protocol),
                   "--device", f"udp://127.0.0.1:{port}", "--subject", "P03", "--l-m", "0.1613",
                   *SHORT, *TOLERANT, "--out", str(out), "--live", "0",
                   "--mcap", str(mcap)]  # fmt: skip
        process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                   text=True)  # fmt: skip
        lines = []
        for line in process.stdout:
            lines.append(line)
            found = re.search(r"live: ws://127\.0\.0\.1:(\d+)", line)
            if found:
                break
        assert found, "".join(lines) + process.stderr.read()
        live_port = int(found.group(1))
        silent, reader = FoxgloveClient(live_port, read=False), FoxgloveClient(live_port)
        for client in (silent, reader):
            client.start()
            assert client.subscribed.wait(10), client.error
        rest, err = process.communicate(timeout=60)
        reader.join(timeout=30)
        silent.closed.set()
        silent.join(timeout=10)
    assert process.returncode == 0, err
    assert reader.error is None, reader.error
    return {"out": out, "mcap": mcap, "stdout": "".join(lines) + rest, "reader": reader,
            "silent": silent, "recording": read_recording(out)}  # fmt: skip


def test_the_live_channels_carry_the_recording_at_100_hz(cli_session):
    reader, recording = cli_session["reader"], cli_session["recording"]
    data, meta = recording.data, recording.meta
    columns = [c for c in data.columns if c != "law"]
    topics = {t.name: t for t in session_topics(columns, force_names=("F",))}
    advertised = {ch["topic"]: ch for ch in reader.channels.values()}
    assert set(advertised) == set(topics)
    by_topic = reader.by_topic()
    expected = _windows(data[columns], 10)
    phases = meta.extra["session"]["phases"]
    offsets = set()
    for name, topic in topics.items():
        channel = advertised[name]
        assert channel["encoding"] == "json" and channel["schemaEncoding"] == "jsonschema"
        schema = json.loads(channel["schema"])
        assert schema["required"][:2] == ["t", "n"]
        messages = by_topic[name]
        # The client subscribed as the loop started: from its first message on, every window
        # reached it, to the session's last, although a silent client sat beside it.
        first = int(np.searchsorted(expected["t"].to_numpy(), messages[0][1]["t"]))
        assert first < 100, first  # within the first second
        window = expected.iloc[first:]
        assert len(messages) == len(window), name
        t = np.array([m["t"] for _, m in messages])
        # At least 50 Hz: one message per 10 ms of the recording's clock, none missing.
        assert np.allclose(np.diff(t), 0.01, atol=1e-9)
        assert len(messages) / (t[-1] - t[0]) >= 50.0
        np.testing.assert_array_equal(t, window["t"].to_numpy())
        for log_time, message in messages:
            _check_schema(message, schema)
            offsets.add(log_time - round(message["t"] * 1e9))
        for column in topic.columns:
            got = np.array([np.nan if m[column] is None else m[column] for _, m in messages])
            np.testing.assert_allclose(got, window[column].to_numpy(), rtol=1e-12, atol=0,
                                       err_msg=f"{name}.{column}")  # fmt: skip
    # The log time is the recording's clock plus one origin: the loop's start on the wall clock.
    assert len(offsets) == 1
    started = offsets.pop() / 1e9
    assert abs(started - cli_session["out"].stat().st_mtime) < 60.0
    names = [m["phase_name"] for _, m in by_topic["/phase"]]
    codes = [m["phase"] for _, m in by_topic["/phase"]]
    assert names == [phases[k] if k >= 0 else "" for k in codes]
    assert {"approach", "hold", "move"} <= set(names)


def test_a_client_that_reads_nothing_costs_the_loop_nothing(cli_session):
    recording, silent = cli_session["recording"], cli_session["silent"]
    result = recording.meta.extra["session_result"]
    counters, period = result["counters"], result["timing"]["period"]
    print(
        f"\nsilent client: {len(silent.messages)} messages taken of "
        f"{len(cli_session['reader'].messages)} sent to the reader; loop: {result['periods']} "
        f"periods, "
        f"period p50 {period['p50_s'] * 1e3:.3f} ms, p99.9 {period['p999_s'] * 1e3:.3f} ms, "
        f"max {period['max_s'] * 1e3:.3f} ms, {counters['overruns']} overruns, "
        f"{counters['ring_overflows']} ring overflows"
    )
    assert result["reason"] == "completed"
    # The silent client never read a message: the server queued and dropped for it alone.
    assert silent.messages == []
    assert counters["ring_overflows"] == 0
    # The device's clock paces the loop: its median period stays 1 ms.
    assert 0.9e-3 <= period["p50_s"] <= 1.1e-3
    assert "live: ws://127.0.0.1:" in cli_session["stdout"]
    live = recording.meta.extra["companions"]["live"]
    assert live["decimation"] == 10 and live["messages"]["/q"] == math.ceil(
        len(recording.data) / 10
    )


def test_the_mcap_reads_back_as_the_recording(cli_session):
    recording = cli_session["recording"]
    from_mcap = read_recording(cli_session["mcap"])
    # At the default (every row) the MCAP is the recording, value for value, dtype for dtype.
    pd.testing.assert_frame_equal(from_mcap.data, recording.data)
    assert from_mcap.meta.sample_rate_hz == recording.meta.sample_rate_hz == 1000.0
    for key in ("subject", "l_m", "protocol", "device"):
        assert getattr(from_mcap.meta, key) == getattr(recording.meta, key)
    assert from_mcap.meta.extra["session"] == recording.meta.extra["session"]


def test_a_second_mcap_reader_agrees(cli_session):
    """mcap's streaming record reader (no index, no seeking) against read_mcap."""
    from mcap.records import Channel, Message, Metadata
    from mcap.stream_reader import StreamReader

    table = read_recording(cli_session["mcap"]).data
    channels, counts, q, metadata = {}, {}, [], None
    with open(cli_session["mcap"], "rb") as handle:
        for record in StreamReader(handle).records:
            if isinstance(record, Channel):
                channels[record.id] = record.topic
            elif isinstance(record, Metadata) and record.name == MCAP_METADATA:
                metadata = record.metadata
            elif isinstance(record, Message):
                topic = channels[record.channel_id]
                counts[topic] = counts.get(topic, 0) + 1
                if topic == "/q":
                    q.append((record.log_time, json.loads(record.data)))
    assert metadata is not None
    # Count: one message per row on every topic.
    assert set(counts.values()) == {len(table)}
    q.sort(key=lambda item: item[0])
    t = np.array([m["t"] for _, m in q])
    np.testing.assert_array_equal(t, table["t"].to_numpy())
    np.testing.assert_array_equal([m["q"] for _, m in q], table["q"].to_numpy())
    # Rate: the metadata's, and the messages' own spacing.
    assert float(metadata["rate_hz"]) == 1000.0
    assert abs(1.0 / np.median(np.diff(t)) - 1000.0) < 1e-6
    # Time base: log time = start_unix_ns + t · 10⁹, to the nanosecond.
    start = int(metadata["start_unix_ns"])
    log_times = np.array([log_time for log_time, _ in q])
    np.testing.assert_array_equal(log_times - start, np.rint(t * 1e9).astype(np.int64))


def test_analyze_gives_the_same_identification_from_the_mcap(cli_session, tmp_path, capsys):
    assert main(["analyze", str(cli_session["out"]), "--out", str(tmp_path / "pq")]) == 0
    assert main(["analyze", str(cli_session["mcap"]), "--out", str(tmp_path / "mcap")]) == 0
    capsys.readouterr()
    for table in ("identification", "calibration_holds", "calibration_fits"):
        parquet = pd.read_csv(tmp_path / "pq" / f"{table}.csv")
        mcap = pd.read_csv(tmp_path / "mcap" / f"{table}.csv")
        if "recording" in parquet:
            assert set(parquet["recording"]) == {"calib.parquet"}
            assert set(mcap["recording"]) == {"calib.mcap"}
            parquet, mcap = parquet.drop(columns="recording"), mcap.drop(columns="recording")
        # V(10) with and without JM from four holds: the same figures, to the last digit.
        pd.testing.assert_frame_equal(mcap, parquet, check_exact=True)
    identification = pd.read_csv(tmp_path / "mcap" / "identification.csv")
    assert list(identification["model"]) == ["jm", "no_jm"]
    assert (identification["n_poses"] == 4).all()


class _Envelopes(Companion):
    """A known EMG source: envelopes of the loop's clock, e = a_m (1.5 + sin(2π f host_time)),
    2 kHz, on ``drain_envelopes`` (the EMG companion's interface); drained in pieces."""

    name = "test-emg"
    AMPLITUDE = MappingProxyType({"biceps": 1e-4, "triceps_long": 2e-4})
    F_HZ = 0.5

    def start(self, session):
        self.host, self.done = session.host, 0.0

    def value(self, muscle, host_time):
        return self.AMPLITUDE[muscle] * (1.5 + np.sin(2 * np.pi * self.F_HZ * host_time))

    def drain_envelopes(self):
        start = self.host.start_monotonic_s
        if start is None:
            return np.zeros(0), {}
        now = time.monotonic() - start
        host_time = np.arange(math.floor(self.done * 2000) + 1, math.floor(now * 2000) + 1) / 2000
        self.done = max(self.done, host_time[-1]) if len(host_time) else self.done
        return host_time, {m: self.value(m, host_time) for m in self.AMPLITUDE}


def test_emg_envelopes_and_a_decimated_mcap(tmp_path, capsys):
    envelopes = _Envelopes()
    tee = EnvelopeTee(envelopes)
    live = LiveView(port=0, emg=tee.branch())
    mcap = McapLog(tmp_path / "s100.mcap", rate_hz=100.0, emg=tee.branch())
    clients = []

    class _Connect(Companion):
        name = "client"

        def start(self, session):  # the server is up: the live view started before
            clients.append(FoxgloveClient(live.port))
            clients[0].start()
            assert clients[0].subscribed.wait(10)

    segments = compile_protocol(_short_calibration(tmp_path), joints=1, rate_hz=1000.0,
                                overrides=OVERRIDES)  # fmt: skip

    with virtual_device() as (port, _, _device):
        result = run_session(
            segments, device=sagittal_device(), uri=f"udp://127.0.0.1:{port}",
            out=tmp_path / "s.parquet",
            controllers={"position": PositionLaw(nominal_compensation(AbleRobot()))},
            protocol=Protocol("calibration"), protocol_name="v-calibration",
            meta=RecordingMeta(l_m=0.1613, subject="P03"), priority=0, watchdog_periods=250,
            companions=[envelopes, live, _Connect(), mcap],
        )  # fmt: skip
        clients[0].join(timeout=30)
    assert result.reason == "completed"
    recording = read_recording(result.path)
    data = recording.data
    sidecar = recording.meta.extra["companions"]
    assert "failed" not in sidecar["live"] and "failed" not in sidecar["mcap"], sidecar
    # The EMG channel: advertised once the first envelopes came, with the muscles as fields.
    topics = clients[0].by_topic()
    assert EMG_TOPIC in topics, (sorted(topics), clients[0].error)
    emg = topics[EMG_TOPIC]
    channel = next(ch for ch in clients[0].channels.values() if ch["topic"] == EMG_TOPIC)
    schema = json.loads(channel["schema"])
    assert set(schema["required"]) == {"t", "n", *envelopes.AMPLITUDE}
    t = np.array([m["t"] for _, m in emg])
    assert len(emg) / (t[-1] - t[0]) >= 50.0
    # Values: each bin's mean of the known envelope, at the host time of t: t minus the rows'
    # offset t − host_time there (held beyond the last row, for the envelopes drained at the end).
    host_time = t - np.interp(t, data["t"], data["t"] - data["host_time"])
    for muscle, amplitude in envelopes.AMPLITUDE.items():
        got = np.array([m[muscle] for _, m in emg])
        # A bin's mean lags its last sample by half a bin (5 ms): a 0.5 Hz sine moves by at most
        # 2π·0.5·0.005 of its amplitude; allow four times that for the offset's drift.
        expected = envelopes.value(muscle, host_time)
        assert np.max(np.abs(got - expected)) < amplitude * 2 * np.pi * 0.5 * 0.02
    # Both branches of the tee saw every sample: the MCAP's EMG messages cover the same span.
    assert sidecar["mcap"]["messages"][EMG_TOPIC] >= len(emg), sidecar
    # The decimated MCAP is the recording at its decimation: windows of 10 rows, reduced as
    # the module says, recomputed here by Windows' own push over the whole table at once.
    decimated = read_recording(tmp_path / "s100.mcap")
    assert decimated.meta.sample_rate_hz == 100.0
    columns = [c for c in data.columns if c != "law"]
    expected = _windows(data[columns], 10)
    assert len(decimated.data) == len(expected)
    np.testing.assert_allclose(decimated.data[columns].to_numpy(float), expected.to_numpy(),
                               rtol=1e-12)  # fmt: skip
    # V's identification from the decimated holds stays within the full rate's intervals.
    assert main(["analyze", str(result.path), "--out", str(tmp_path / "full")]) == 0
    assert main(["analyze", str(tmp_path / "s100.mcap"), "--out", str(tmp_path / "d")]) == 0
    capsys.readouterr()
    full = pd.read_csv(tmp_path / "full" / "identification.csv").set_index("model").loc["jm"]
    low = pd.read_csv(tmp_path / "d" / "identification.csv").set_index("model").loc["jm"]
    print(
        f"\nV(10) with JM, m_eq [kg], phi [rad]: full rate {full['m_eq_kg']:.4f} "
        f"[{full['m_eq_ci95_low_kg']:.4f}, {full['m_eq_ci95_high_kg']:.4f}], "
        f"{full['phi_rad']:.4f}; 100 Hz MCAP {low['m_eq_kg']:.4f}, {low['phi_rad']:.4f}"
    )
    for name, unit in (("m_eq", "kg"), ("phi", "rad")):
        lo, hi = full[f"{name}_ci95_low_{unit}"], full[f"{name}_ci95_high_{unit}"]
        assert lo <= low[f"{name}_{unit}"] <= hi, (name, low[f"{name}_{unit}"], lo, hi)
    assert low["n_poses"] == full["n_poses"] == 4


def test_the_shipped_layout_is_a_foxglove_layout_of_these_channels(tmp_path, capsys):
    layout = json.loads(layout_path().read_text(encoding="utf-8"))
    # The shape of a layout Foxglove exports (Layouts > Export), as in Foxglove Studio's
    # defaultLayout.ts (packages/studio-base/src/providers/CurrentLayoutProvider/, read in its
    # fork DiscoveRhinOS/studio): configById, a mosaic tree of panel ids, the global state; a
    # Plot's paths of value, enabled, timestampMethod; StateTransitions' paths as in
    # Lichtblick's StateTransitionConfig (isSynced, paths of value and timestampMethod).
    assert set(layout) == {"configById", "layout", "globalVariables", "userNodes",
                           "playbackConfig"}  # fmt: skip

    def leaves(node):
        if isinstance(node, str):
            return [node]
        assert node["direction"] in ("row", "column") and 0 < node["splitPercentage"] < 100
        return leaves(node["first"]) + leaves(node["second"])

    panels = leaves(layout["layout"])
    assert sorted(panels) == sorted(layout["configById"])
    assert {p.split("!")[0] for p in panels} == {"Plot", "StateTransitions", "RawMessages"}
    # Every plotted path is a field of a channel the session publishes.
    columns = ["t", "host_time", "q", "dq", "F", "tau_cmd", "tau_motor", "reference_q",
               "F_target", "law_mode", "saturated", "segment", "pose", "movement", "target",
               "cue", "phase", "ramp"]  # fmt: skip
    fields = {
        t.name: set(t.schema["properties"]) for t in session_topics(columns, force_names=("F",))
    }
    fields[EMG_TOPIC] = {"biceps", "brachioradialis", "triceps_long", "triceps_lateral"}
    plotted = []
    for panel, config in layout["configById"].items():
        for path in config.get("paths", []):
            assert path["timestampMethod"] == "receiveTime"
            plotted.append(path["value"])
        if panel.startswith("RawMessages"):
            assert config["topicPath"] in fields
    for value in plotted:
        topic, field = value.rsplit(".", 1)
        assert field in fields[topic], value
    assert {
        "/q.q",
        "/dq.dq",
        "/force.F",
        "/force_target.F_target",
        "/torque.tau_cmd",
        "/torque.tau_motor",
        "/phase.phase_name",
        "/mode.law_mode",
    } <= set(plotted)
    # `session layout --out` writes it.
    assert main(["session", "layout", "--out", str(tmp_path / "layout.json")]) == 0
    assert json.loads((tmp_path / "layout.json").read_text()) == layout
    capsys.readouterr()


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--mcap", "x.parquet"], "must end in .mcap"),
        (["--mcap-rate", "100"], "--mcap-rate needs --mcap FILE"),
        (["--mcap", "x.mcap", "--mcap-rate", "20"], "at least 50 Hz"),
        (["--live", "70000"], "give a TCP port"),
        (["--live", "PORT_TAKEN"], "cannot listen on 127.0.0.1:"),
    ],
)
def test_live_and_mcap_options_refuse_bad_values_in_one_line(tmp_path, capsys, argv, needle,
                                                             monkeypatch):  # fmt: skip
    monkeypatch.chdir(tmp_path)
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        argv = [str(taken.getsockname()[1]) if a == "PORT_TAKEN" else a for a in argv]
        code = main(["session", "run", "v-calibration", "--device", "udp://127.0.0.1:9",
                     "--subject", "P01", "--out", "c.parquet", *argv])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, err
    assert not list(tmp_path.iterdir())


def _plain_mcap(path):
    """An MCAP of foxglove-sdk's without armweight's metadata (another tool's file)."""
    import foxglove

    context = foxglove.Context()
    with foxglove.open_mcap(path, context=context):
        foxglove.Channel("/x", context=context).log({"a": 1})


@pytest.mark.parametrize(
    ("make", "needle"),
    [
        (
            lambda p: p.write_bytes(b"not an mcap file at all"),
            "cannot be read as MCAP (not a valid",
        ),
        (_plain_mcap, "no 'armweight.recording' metadata; this MCAP was not written by"),
        (
            lambda p: p.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 4),
            "cannot be read as MCAP",
        ),
    ],
)
def test_analyze_refuses_a_bad_mcap_in_one_line(tmp_path, capsys, make, needle):
    path = tmp_path / "bad.mcap"
    make(path)
    code = main(["analyze", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "out").exists()


def test_a_port_in_use_is_refused_in_one_line(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        view = LiveView(port=taken.getsockname()[1])
        columns = ("t", "host_time", "q", "dq", "F")
        from armweight.session.companion import SessionContext

        context = SessionContext(host=None, columns=columns, rate_hz=1000.0, phases=(),
                                 segments=(), out=tmp_path / "x.parquet",
                                 device=sagittal_device(), protocol_name="p")  # fmt: skip
        with pytest.raises(ArmweightError, match="give another --live PORT"):
            view.start(context)


class _Host:
    """What the live view reads of a host: the loop's start on CLOCK_MONOTONIC [s]."""

    start_monotonic_s = time.monotonic()


def test_a_client_that_stopped_reading_cannot_hold_the_end_of_a_session(tmp_path):
    """foxglove-sdk's stop waits for a client whose socket is full as long as that client
    lives; the live view gives it 2 s, then lets the session end (and says so)."""
    from armweight.session.companion import SessionContext

    columns = ("t", "host_time", "q", "dq", "F", "tau_cmd", "F_target", "phase", "pose")
    context = SessionContext(host=_Host(), columns=columns, rate_hz=1000.0, phases=("hold",),
                             segments=(), out=tmp_path / "x.parquet", device=sagittal_device(),
                             protocol_name="test")  # fmt: skip
    view = LiveView(port=0, rate_hz=1000.0)  # every row: 7 messages a row
    view.start(context)
    silent = FoxgloveClient(view.port, read=False)
    silent.start()
    assert silent.subscribed.wait(10)
    rows = np.zeros((5000, len(columns)))
    rows[:, 1] = np.arange(5000) / 1000.0
    # 40 000 rows, 280 000 messages of 60-110 bytes (about 20 MB): far more than the server's
    # socket buffer (tcp_wmem's 4 MB at most), the client's 16 kB and the server's queue of 4500
    # messages hold (15 000 rows were not always enough).
    for k in range(8):
        rows[:, 0] = (np.arange(5000) + 5000 * k) / 1000.0
        view.rows(rows)
    began = time.monotonic()
    entries = view.stop("completed")
    took = time.monotonic() - began
    silent.closed.set()
    silent.join(timeout=30)
    print(f"\nstop with a client that stopped reading: {took:.2f} s, {entries}")
    assert entries["server_stopped"] is False
    assert took < 10.0  # the 0.5 s linger and the 2 s wait, on a loaded machine
    assert entries["messages"]["/q"] == 40000


def _docs_section_blocks(kind):
    """The ``kind`` code blocks of docs/session.md's section on the live view."""
    text = (Path(__file__).parents[1] / "docs" / "session.md").read_text(encoding="utf-8")
    start = text.index("## Watching a session live: Foxglove, MCAP")
    section = text[start : text.index("\n## ", start + 1)]
    return re.findall(rf"```{kind}\n(.*?)```", section, flags=re.S)


def test_the_docs_examples_run(cli_session, tmp_path, monkeypatch, capsys):
    """docs/session.md, "Watching a session live": its Python runs on this session's MCAP, and
    its shell example names the options session run has."""
    shutil.copy(cli_session["mcap"], tmp_path / "calib_P03.mcap")
    monkeypatch.chdir(tmp_path)
    blocks = _docs_section_blocks("python")
    assert len(blocks) == 2
    for block in blocks:
        exec(compile(block, "docs/session.md", "exec"), {})
    printed = capsys.readouterr().out.split()
    assert printed == ["1000.0", "P03", str(len(cli_session["recording"].data))]
    shell = _docs_section_blocks("sh")[0]
    for option in ("--live", "--mcap", "session layout --out", "analyze calib_P03.mcap"):
        assert option in shell
    help_text = subprocess.run([sys.executable, "-m", "armweight.cli", "session", "run", "-h"],
                               capture_output=True, text=True, check=True).stdout  # fmt: skip
    assert "--live [PORT]" in help_text and "--mcap FILE" in help_text


@pytest.mark.slow
def test_v_whole_calibration_with_a_silent_client(tmp_path):
    """V's whole calibration (20 holds of 5 s, 140 s) served live to a client that never reads,
    and kept as MCAP: the loop keeps its figures, the MCAP is the recording."""
    out, mcap = tmp_path / "calib.parquet", tmp_path / "calib.mcap"
    with virtual_device() as (port, _, _device):
        command = [sys.executable, "-m", "armweight.cli", "session", "run", "v-calibration",
                   "--device", f"udp://127.0.0.1:{port}", "--subject", "P03", "--l-m", "0.1613",
                   *TOLERANT, "--out", str(out), "--live", "0", "--mcap", str(mcap)]  # fmt: skip
        process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                   text=True)  # fmt: skip
        for line in process.stdout:
            found = re.search(r"live: ws://127\.0\.0\.1:(\d+)", line)
            if found:
                break
        silent = FoxgloveClient(int(found.group(1)), read=False)
        silent.start()
        assert silent.subscribed.wait(10)
        _rest, err = process.communicate(timeout=400)
        silent.closed.set()
        silent.join(timeout=10)
    assert process.returncode == 0, err
    recording = read_recording(out)
    result = recording.meta.extra["session_result"]
    period = result["timing"]["period"]
    overruns = result["counters"]["overruns"]
    print(f"\n140 s with a silent client: p50 {period['p50_s'] * 1e3:.3f} ms, p99.9 "
          f"{period['p999_s'] * 1e3:.3f} ms, {overruns} overruns")  # fmt: skip
    assert result["counters"]["ring_overflows"] == 0
    assert 0.9e-3 <= period["p50_s"] <= 1.1e-3
    pd.testing.assert_frame_equal(read_recording(mcap).data, recording.data)


def test_every_column_of_an_arm_session_is_on_exactly_one_channel():
    from armweight.session.host import arm_device

    device = arm_device()
    joints, forces = device.joint_names, device.force_names
    per_joint = [f"{p}_{j}" for p in ("q", "dq", "tau_motor", "tau_cmd", "reference_q")
                 for j in joints]  # fmt: skip
    columns = ["t", "host_time", "device_time", "state_sequence", "fresh", "status", *per_joint,
               *forces, "F_target", "law_mode", "saturated", "segment", "pose", "movement",
               "target", "cue", "phase", "ramp", "latency_s", "period_s", "work_s"]  # fmt: skip
    topics = {t.name: t for t in session_topics(columns, joint_names=joints, force_names=forces)}
    carried = [c for t in topics.values() for c in t.columns]
    assert sorted(carried) == sorted(set(columns) - {"t"})  # each once, t in every message
    assert set(topics["/q"].columns) == {f"q_{j}" for j in joints} | {
        f"reference_q_{j}" for j in joints}  # fmt: skip
    assert set(topics["/dq"].columns) == {f"dq_{j}" for j in joints}
    assert set(topics["/force"].columns) == set(forces) and len(forces) == 12
    assert set(topics["/torque"].columns) == {f"tau_{k}_{j}" for k in ("cmd", "motor")
                                              for j in joints}  # fmt: skip
    # A robot-excitation run keeps its force channels as sensor_<name>: still /force.
    sensed = session_topics(["t", "q", "sensor_F"], force_names=("F",))
    assert [(t.name, t.columns) for t in sensed] == [("/q", ("q",)), ("/force", ("sensor_F",))]
