"""EMG over Lab Streaming Layer, for real: the virtual device's outlet, the host's companion.

The device is ``armweight device serve`` in another process on loopback; the streams are real
pylsl outlets and inlets. Checked: the device streams exactly the offline synthesis (found
sample for sample in it), the companion's file holds exactly what an outlet pushed with its
time base on the recording's (a pulse pushed at a known host time lands there), the live
verdict follows a known burst and goes None when the stream stops, and a participant who does
not relax turns the verdict False, then True again, within bounds. The machine is a shared
2-core box: bounds, states and counts, never tight timings.
"""

import json
import re
import signal
import subprocess
import sys
import threading
import time
from contextlib import contextmanager

import numpy as np
import pandas as pd
import pytest

from armweight.io.protocol import Protocol
from armweight.io.recording import RecordingMeta, read_recording
from armweight.session.companion import Companion
from armweight.session.host import run_session, sagittal_device
from armweight.session.schedule import CUES, Segment
from armweight.sim.able import AbleRobot
from armweight.sim.protocols import PositionLaw, nominal_compensation

PARTICIPANT = 5
#: As tests/test_session.py: normal priority, and a watchdog that a stall of this shared machine
#: does not fire.
_TOLERANT = ("--priority", 0, "--watchdog-periods", 250)


@contextmanager
def device(*options):
    """``armweight device serve`` in another process: yields (port, EMG source_id or None)."""
    command = [sys.executable, "-m", "armweight.cli", "device", "serve", "--participant",
               str(PARTICIPANT), "--port", "0", *map(str, options)]  # fmt: skip
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = process.stdout.readline()
        found = re.search(r"udp://127\.0\.0\.1:(\d+)", line)
        assert found, line + process.stderr.read()
        source = None
        if "--no-emg" not in options and "--no-user" not in options:
            second = process.stdout.readline()
            source = re.search(r"source_id (\S+),", second)
            assert source, second + process.stderr.read()
            source = source.group(1)
        yield int(found.group(1)), source
    finally:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
        process.communicate(timeout=20)


def _inlet(source_id):
    import pylsl

    from armweight.session.lsl import quiet_lsl

    quiet_lsl()
    found = pylsl.resolve_bypred(f"source_id='{source_id}'", 1, 10.0)
    assert len(found) == 1
    return pylsl.StreamInlet(found[0])


#: The tense participant's device: tense 3.5 s after the first enabled command, for 1.5 s.
TENSE_AT_S, TENSE_FOR_S = 3.5, 1.5


@pytest.fixture(scope="module")
def tense_device():
    """One device for the outlet's test and the tense participant's (its startup, once)."""
    with device("--tense-at", TENSE_AT_S, "--tense-for", TENSE_FOR_S) as found:
        yield found


def test_the_virtual_device_streams_the_offline_synthesis_with_its_description(tense_device):
    import pylsl

    from armweight.session.lsl import channel_meta
    from armweight.sim.emg import MUSCLES, EmgSynthesizer

    port, source_id = tense_device
    inlet = _inlet(source_id)
    info = inlet.info(timeout=5.0)
    inlet.open_stream(timeout=5.0)
    samples, stamps = [], []
    while sum(len(s) for s in samples) < 2000:  # 1 s of EMG
        chunk, times = inlet.pull_chunk(timeout=1.0)
        samples.append(np.asarray(chunk, dtype=np.float32).reshape(-1, 4))
        stamps += times
    now = pylsl.local_clock()
    kind = (info.type(), info.nominal_srate(), info.channel_format())
    assert kind == ("EMG", 2000.0, pylsl.cf_float32)
    assert f"participant-{PARTICIPANT}" in info.name() and str(port) in info.source_id()
    assert channel_meta(info) == [(m, "microvolts", "EMG") for m in MUSCLES]
    pulled = np.vstack(samples)
    # Nobody drives the device: the participant is relaxed, their drives zero. The offline
    # synthesis of zero drives (the device's seed 0) must contain the pulled samples, in order,
    # none lost or repeated: found by the first one, then compared sample for sample. (The
    # carriers and the noise floor do not depend on the drives: a zero drive gives the same
    # samples whatever the drives before.)
    t = np.arange(60_001) / 1000.0
    _, offline = EmgSynthesizer(t0=0.0, seed=0).push(t, 0 * t, 0 * t)
    offline = (offline * 1e6).astype(np.float32)
    start = np.flatnonzero(offline[:, 0] == pulled[0, 0])
    assert start.size == 1, "the device's first sample is not in the offline synthesis"
    np.testing.assert_array_equal(pulled, offline[start[0] : start[0] + len(pulled)])
    # Time stamps on LSL's clock at the samples' times: 2 kHz, the newest within the last second.
    assert np.median(np.diff(stamps)) == pytest.approx(5e-4, rel=1e-6)
    assert 0.0 <= now - stamps[-1] < 1.0


def _hold(*, approach_s, hold_s):
    return [
        Segment("position", approach_s, reference="move", q_to=(0.0,), cue=CUES["relax"],
                phase="approach"),
        Segment("position", hold_s, reference="hold", q_to=(0.0,), cue=CUES["relax"], pose=0,
                phase="hold"),
    ]  # fmt: skip


class _Pusher(Companion):
    """An EMG app of the test's own: pushes known samples at 2 kHz once the loop runs, and
    asks the EMG companion for its verdict and envelopes every drain cycle."""

    name = "pusher"

    def __init__(self, outlet, emg, *, pulse_at_s, burst_s, stop_at_s):
        self.outlet, self.emg = outlet, emg
        self.pulse_at_s, self.burst_s, self.stop_at_s = pulse_at_s, burst_s, stop_at_s
        self.pushed, self.pulse_stamp = [], None
        self.verdicts, self.envelopes = [], []
        self._done = threading.Event()

    def start(self, session):
        self.host = session.host
        self._thread = threading.Thread(target=self._push)
        self._thread.start()

    def _push(self):
        import pylsl

        rng = np.random.default_rng(11)
        while self.host.start_monotonic_s is None and not self._done.is_set():
            time.sleep(0.001)
        start = self.host.start_monotonic_s
        sent = 0
        while not self._done.is_set():
            host_now = pylsl.local_clock() - start
            if host_now >= self.stop_at_s:
                break
            due = int((host_now - 0.2) * 2000.0)  # from host_time 0.2 s on
            if due - sent < 20:
                time.sleep(0.002)
                continue
            n = due - sent
            chunk = rng.normal(0.0, 10.0, size=(n, 2)).astype(np.float32)  # µV
            # The newest sample's time on its sample clock, as an EMG app with its own clock
            # stamps it: 2 kHz from host_time 0.2 s.
            t_last = 0.2 + (due - 1) / 2000.0
            stamp = start + t_last
            if self.burst_s[0] <= t_last < self.burst_s[1]:
                chunk *= 20.0  # a contraction: 20 × the resting amplitude
            if self.pulse_stamp is None and t_last >= self.pulse_at_s:
                chunk[-1] = 5000.0
                self.pulse_stamp = stamp
            self.outlet.push_chunk(chunk, stamp)
            self.pushed.append(chunk)
            sent = due

    def poll(self):
        start = self.host.start_monotonic_s
        if start is not None:
            self.verdicts.append((time.monotonic() - start, self.emg.relaxed_now()))
        self.envelopes.append(self.emg.drain_envelopes())

    def stop(self, reason):
        self._done.set()
        self._thread.join()
        return None


def test_the_companion_records_an_outlet_on_the_recordings_clock_and_judges_it(tmp_path):
    import pylsl

    from armweight.session.emg import EmgCompanion
    from armweight.session.lsl import quiet_lsl

    quiet_lsl()
    name = f"armweight-test-{np.random.default_rng().integers(1 << 40)}"
    info = pylsl.StreamInfo(name, "EMG", 2, 2000.0, pylsl.cf_float32, name)
    channels = info.desc().append_child("channels")
    for label in ("EMG 1", "EMG 2"):  # a Trigno-like app: labels that are not muscles
        channel = channels.append_child("channel")
        channel.append_child_value("label", label)
        channel.append_child_value("unit", "microvolts")
    outlet = pylsl.StreamOutlet(info)
    emg = EmgCompanion(name, channel_map={"EMG 2": "triceps_long", 0: "biceps"}, timeout_s=5.0)
    pusher = _Pusher(outlet, emg, pulse_at_s=1.6, burst_s=(2.2, 2.7), stop_at_s=3.3)
    robot = AbleRobot()
    with device("--no-user") as (port, _):
        result = run_session(
            _hold(approach_s=1.5, hold_s=2.5), device=sagittal_device(),
            uri=f"udp://127.0.0.1:{port}", out=tmp_path / "rec.parquet",
            controllers={"position": PositionLaw(nominal_compensation(robot))},
            protocol=Protocol("calibration"), protocol_name="test-emg",
            meta=RecordingMeta(l_m=0.16), priority=0, watchdog_periods=250,
            companions=[emg, pusher],
        )  # fmt: skip
    assert result.reason == "completed"
    sidecar = json.loads(result.path.with_suffix(".json").read_text())
    entry = sidecar["companions"]["emg"]
    assert "failed" not in entry, entry
    emg_file = read_recording(tmp_path / "rec_emg.parquet", required=("t",))  # the format
    assert emg_file.emg_channels == ["emg_biceps", "emg_triceps_long"]
    data = emg_file.data
    pushed = np.vstack(pusher.pushed).astype(np.float64) * 1e-6  # µV → V
    # Every pushed sample, in volts, in the mapped columns, nothing more.
    assert entry["samples_received"] == len(pushed) == len(data)
    assert entry["channel_map"] == {"0": "biceps", "1": "triceps_long"}
    np.testing.assert_allclose(data["emg_biceps"], pushed[:, 0], rtol=1e-12, atol=0)
    np.testing.assert_allclose(data["emg_triceps_long"], pushed[:, 1], rtol=1e-12, atol=0)
    assert entry["gaps"] == 0 and entry["stream"]["source_id"] == name
    # The pulse lands at the host time it was stamped at (one machine: offset ~0, spread tiny)
    start = sidecar["companions"]["emg"]["clock_offset_s"]
    assert abs(start["median"]) < 1e-3 and start["spread"] < 1e-3
    pulse = data["t"].to_numpy()[np.argmax(data["emg_biceps"].to_numpy())]
    recording = pd.read_parquet(result.path)
    host_time = recording["host_time"].to_numpy()
    pulse_host = data["host_time"].to_numpy()[np.argmax(data["emg_biceps"].to_numpy())]
    assert pusher.pulse_stamp is not None
    assert pulse_host == pytest.approx(pusher.pulse_stamp - _start(pusher), abs=2e-3)
    # ... and its t is the recording's t of the period the host woke for then (within a
    # period): what the robot did at that instant, even where host_time ran ahead of t.
    row = np.argmin(np.abs(host_time - pulse_host))
    assert abs(recording["t"].iloc[row] - pulse) <= 2e-3
    # The verdict: None until the resting level ([0.5, 1.5] s: the approach), relaxed at rest,
    # not relaxed in the burst, None once the stream stopped (stale after 0.2 s).
    verdicts = pusher.verdicts
    assert all(v is None for t, v in verdicts if t < 1.45)
    assert [v for t, v in verdicts if 1.9 <= t < 2.15].count(True) >= 3  # after the pulse
    in_burst = [v for t, v in verdicts if 2.35 <= t < 2.7]
    assert in_burst and all(v is False for v in in_burst)
    assert [v for t, v in verdicts if 3.05 <= t < 3.3].count(True) >= 3
    assert verdicts[-1][0] > 3.6 and all(v is None for t, v in verdicts if t > 3.6)
    # The envelopes for the live view: 100 Hz, normalised to the resting level (≈ 1 at rest).
    t_env = np.concatenate([e[0] for e in pusher.envelopes])
    biceps = np.concatenate([e[1]["biceps"] for e in pusher.envelopes])
    assert np.median(np.diff(t_env)) == pytest.approx(0.01, abs=1e-3)
    assert np.all(np.isnan(biceps[t_env < 1.45]))  # before the resting level
    rest = biceps[(t_env > 1.95) & (t_env < 2.15)]
    assert rest.size > 10 and np.all(np.isfinite(rest)) and abs(np.median(rest) - 1.0) < 0.2
    assert np.median(biceps[(t_env > 2.4) & (t_env < 2.7)]) > 10.0


def _start(pusher):
    return pusher.host.start_monotonic_s


def _changes_to_states(changes, ticks):
    """The verdict at each tick from the sidecar's list of changes ([t, state], in order)."""
    times = np.array([c[0] for c in changes])
    states = np.array([c[1] for c in changes])
    index = np.searchsorted(times, ticks, side="right") - 1
    return np.where(index >= 0, states[np.maximum(index, 0)], "unknown")


def test_a_participant_who_does_not_relax_is_seen_not_relaxed_then_relaxed(tmp_path, tense_device):
    # V's calibration, shortened: 3 s approach (the resting level), four holds of 1.5 s (its least).
    # The participant tenses 3.5 s after the first enabled command, for 1.5 s.
    tense_at, tense_for = TENSE_AT_S, TENSE_FOR_S
    out = tmp_path / "calib.parquet"
    port, source_id = tense_device
    done = subprocess.run(
        [sys.executable, "-m", "armweight.cli", "session", "run", "v-calibration",
         "--device", f"udp://127.0.0.1:{port}", "--subject", "P05", "--l-m", "0.16",
         "--set", "poses=4", "--set", "hold_s=1.5", "--set", "move_s=0.5",
         *map(str, _TOLERANT), "--emg", source_id, "--out", str(out)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stderr == ""  # liblsl is quiet
    assert "EMG: LSL stream armweight-able-participant-5-emg (2000 Hz), channels 0=" in done.stdout
    recording = pd.read_parquet(out)
    entry = json.loads(out.with_suffix(".json").read_text())["companions"]["emg"]
    emg = read_recording(tmp_path / "calib_emg.parquet", required=("t",)).data
    assert entry["file"] == "calib_emg.parquet"
    assert len(emg) == entry["samples_received"] - entry["samples_before_start"]
    assert emg["t"].iloc[0] >= 0.0 and emg["t"].iloc[-1] <= recording["host_time"].iloc[-1] + 0.5
    assert entry["rest_window_s"] == [0.5, 3.0]
    # When the participant tensed, on the host's clock: the device counts from its first
    # enabled command, which its state reports (status bit 0, AW_STATUS_ENABLED).
    enabled = recording[(recording["status"].astype(int) & 1) == 1]
    device_start = enabled["device_time"].iloc[0] + tense_at
    begin, end = np.interp([device_start, device_start + tense_for],
                           recording["device_time"], recording["host_time"])  # fmt: skip
    ticks = np.arange(3.2, recording["host_time"].iloc[-1], 0.01)
    states = _changes_to_states(entry["verdict_changes"], ticks)
    # Bounds: V's envelope (10 Hz, 5th order) rises and falls within ~0.2 s, the 50 ms window,
    # the device's and LSL's 10 ms chunks; 0.5 s allows for a stall of this machine.
    went_false = ticks[(ticks >= begin - 0.02) & (states == "not_relaxed")]
    assert went_false.size and went_false[0] - begin < 0.5, (begin, entry["verdict_changes"])
    tense = (ticks >= begin + 0.5) & (ticks < end)
    assert np.mean(states[tense] == "not_relaxed") > 0.9
    back = ticks[(ticks >= end) & (states == "relaxed")]
    assert back.size and back[0] - end < 0.5, (end, entry["verdict_changes"])
    # Relaxed everywhere else: the false-onset rate of mean + 3 SD over 50 ms.
    relaxed = (ticks < begin - 0.05) | (ticks > end + 0.5)
    fraction = np.mean(states[relaxed] == "relaxed")
    print(f"relaxed fraction outside the tension: {fraction:.3f}; onset after "
          f"{went_false[0] - begin:.3f} s, release after {back[0] - end:.3f} s")  # fmt: skip
    assert fraction > 0.95
    # The cuff shows it too: within the hold during which the tension starts (pose 0, from
    # 3 s), the force departs from its relaxed value before the tension.
    pose = recording["pose"].to_numpy()
    host_time = recording["host_time"].to_numpy()
    force = recording["F"].to_numpy()
    held = pose[np.argmin(np.abs(host_time - (begin + 0.3)))]
    assert held >= 0
    before = (pose == held) & (host_time > 3.1) & (host_time < begin - 0.05)
    during = (pose == held) & (host_time > begin + 0.3) & (host_time < end)
    assert before.sum() >= 100 and during.sum() >= 100
    change = force[during].mean() - force[before].mean()
    print(f"cuff force {force[before].mean():.2f} N relaxed, {force[during].mean():.2f} N tense")
    assert abs(change) > 2.0
    # The control: the last hold, relaxed throughout, changes by far less between its halves.
    last = (pose == pose.max()) & (host_time > end + 0.5)
    first_half = last & (host_time < np.median(host_time[last]))
    control = force[first_half].mean() - force[last & ~first_half].mean()
    print(f"the last relaxed hold's halves differ by {control:.2f} N")
    assert last.sum() >= 500 and abs(control) < 0.5 * abs(change)


@pytest.mark.slow
def test_a_relaxed_participant_is_relaxed_through_v_calibration(tmp_path):
    # V's whole calibration (20 holds of 5 s, 140 s), the participant relaxed throughout: the
    # false-onset rate of Hodges & Bui's mean + 3 SD over 50 ms, counted at 100 Hz.
    out = tmp_path / "calib.parquet"
    with device() as (port, source_id):
        done = subprocess.run(
            [sys.executable, "-m", "armweight.cli", "session", "run", "v-calibration",
             "--device", f"udp://127.0.0.1:{port}", "--subject", "P05", "--l-m", "0.16",
             *map(str, _TOLERANT), "--emg", source_id, "--out", str(out)],
            capture_output=True, text=True, check=False,
        )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    entry = json.loads(out.with_suffix(".json").read_text())["companions"]["emg"]
    counts = entry["verdicts_100hz"]
    fraction = counts["relaxed"] / (counts["relaxed"] + counts["not_relaxed"])
    print(f"relaxed at {fraction:.4f} of {counts['relaxed'] + counts['not_relaxed']} instants")
    assert fraction > 0.98
    assert counts["unknown"] < 400  # the first 3 s (the approach) and the ramp-out
