"""EMG as a stream: the synthesis chunk by chunk, V's causal envelope, the relaxed rule, LSL.

Checked against independent readers: the one-shot synthesis and ``scipy.signal.sosfilt`` over
the whole record (a stream must give the same samples), Parseval (the carrier's RMS is the
gain at full drive), the mean of a rectified sine (2A/π), brute-force moving means, and real
pylsl outlets on loopback for the stream's look-up and its one-line errors.
"""

import itertools

import numpy as np
import pytest
from scipy import signal

from armweight.errors import ArmweightError
from armweight.signals.live_emg import LiveEnvelope, RestingLevel, moving_mean
from armweight.sim.emg import MUSCLES, EmgSynthesizer, synthesize_emg


def _drives(n, rate_hz=1000.0):
    t = np.arange(n) / rate_hz
    return t, 0.3 + 0.2 * np.sin(2 * np.pi * 0.7 * t), 0.1 + 0.05 * np.cos(2 * np.pi * 1.3 * t)


@pytest.mark.parametrize("seed", [0, 7])
def test_the_synthesis_in_chunks_equals_the_one_shot_synthesis(seed):
    t, flexor, extensor = _drives(4001)
    t_all, channels = synthesize_emg(t, flexor, extensor, seed=seed)
    synth = EmgSynthesizer(t0=t[0], seed=seed)
    sizes = np.random.default_rng(seed).integers(1, 37, size=t.size)  # chunks of 1-36 periods
    pieces, k = [], 0
    for size in sizes:
        if k >= t.size:
            break
        pieces.append(synth.push(t[k : k + size], flexor[k : k + size], extensor[k : k + size]))
        k += size
    t_chunked = np.concatenate([p[0] for p in pieces])
    values = np.vstack([p[1] for p in pieces])
    # The same samples, bit for bit: one implementation, offline and live.
    np.testing.assert_array_equal(t_chunked, t_all)
    for j, muscle in enumerate(MUSCLES):
        np.testing.assert_array_equal(values[:, j], channels[f"emg_{muscle}"], err_msg=muscle)
    assert synth.samples == t_all.size == 8001  # [0, 4] s at 2 kHz


def test_the_carrier_rms_at_full_drive_is_the_muscles_gain():
    # Parseval: unit white noise through h has variance Σh²; the carrier is scaled by 1/‖h‖₂,
    # so at full drive, no tonic level and no noise floor, each channel's RMS is its gain.
    n = 120_000  # 60 s at 2 kHz: the RMS of a 270 Hz wide band to well under 1 %
    t = np.arange(n // 2 + 1) / 1000.0
    synth = EmgSynthesizer(t0=0.0, tonic=0.0, noise_floor_V=0.0, seed=3)
    _, values = synth.push(t, np.ones_like(t), np.ones_like(t))
    shares = np.array([share for _, share in MUSCLES.values()])
    rms = np.sqrt(np.mean(values[4000:] ** 2, axis=0))
    np.testing.assert_allclose(rms, synth.gains * shares, rtol=0.02)


def test_the_live_envelope_in_chunks_equals_sosfilt_over_the_whole_record():
    rng = np.random.default_rng(1)
    x = rng.standard_normal((6000, 3)) * 1e-5
    live = LiveEnvelope(3, rate_hz=2000.0)
    cuts = [0, 1, 17, 500, 501, 2999, 6000]
    y = np.vstack([live.push(x[a:b]) for a, b in itertools.pairwise(cuts)])
    # A second reader: V's filters designed by scipy directly, applied once, forward only.
    band = signal.butter(4, [20.0, 450.0], btype="bandpass", fs=2000.0, output="sos")
    low = signal.butter(5, 10.0, btype="lowpass", fs=2000.0, output="sos")
    expected = signal.sosfilt(low, np.abs(signal.sosfilt(band, x, axis=0)), axis=0)
    np.testing.assert_allclose(y, expected, rtol=1e-10, atol=1e-18)


def test_the_envelope_of_a_sine_is_its_rectified_mean():
    # A 100 Hz sine of amplitude A in V's band: |x| has mean 2A/π; the 10 Hz low-pass keeps it.
    t = np.arange(8000) / 2000.0
    amplitude = 40e-6
    live = LiveEnvelope(1, rate_hz=2000.0)
    y = live.push((amplitude * np.sin(2 * np.pi * 100.0 * t))[:, None])[:, 0]
    settled = y[2000:]  # after 1 s
    np.testing.assert_allclose(settled.mean(), 2 * amplitude / np.pi, rtol=0.01)
    assert np.ptp(settled) < 0.02 * settled.mean()  # the 200 Hz ripple, 5th order at 10 Hz


def test_the_moving_mean_with_carried_history_equals_brute_force():
    x = np.random.default_rng(2).standard_normal((300, 2))
    window = 25
    history = np.zeros((0, 2))
    means = []
    for a in range(0, 300, 40):
        m, history = moving_mean(history, x[a : a + 40], window)
        means.append(m)
    got = np.vstack(means)
    brute = np.array([x[max(0, i - window + 1) : i + 1].mean(axis=0) for i in range(300)])
    np.testing.assert_allclose(got, brute, rtol=1e-12, atol=1e-14)


def test_the_rule_is_hodges_and_bui_mean_plus_k_sd():
    rest = np.random.default_rng(4).normal(10e-6, 1e-6, size=(5000, 2))
    level = RestingLevel.from_envelope(rest)
    np.testing.assert_allclose(level.threshold_V, rest.mean(0) + 3 * rest.std(0, ddof=1))
    at = level.threshold_V
    verdicts = level.relaxed(np.array([at, at * [1.0, 1.001], at * [0.5, 0.5]]))
    assert verdicts.tolist() == [True, False, True]  # one muscle above: not relaxed


def test_emg_maps_are_parsed_and_bad_ones_refused_in_one_line():
    from armweight.session.emg import parse_emg_map

    assert parse_emg_map(["0=biceps", "EMG 3=triceps_long"]) == {
        0: "biceps",
        "EMG 3": "triceps_long",
    }
    with pytest.raises(ArmweightError, match=r"--emg-map 'biceps': give CH=MUSCLE"):
        parse_emg_map(["biceps"])
    with pytest.raises(ArmweightError, match="give CH=MUSCLE"):
        parse_emg_map(["1=Biceps Brachii"])


def _outlet(name, source_id, labels=("EMG1", "EMG2"), unit="microvolts"):
    import pylsl

    from armweight.session.lsl import quiet_lsl

    quiet_lsl()
    info = pylsl.StreamInfo(name, "EMG", len(labels), 2000.0, pylsl.cf_float32, source_id)
    channels = info.desc().append_child("channels")
    for label in labels:
        channel = channels.append_child("channel")
        channel.append_child_value("label", label)
        channel.append_child_value("unit", unit)
        channel.append_child_value("type", "EMG")
    return pylsl.StreamOutlet(info)


def test_no_stream_and_two_streams_are_refused_in_one_line():
    from armweight.session.lsl import resolve_emg_stream

    name = f"armweight-test-{np.random.default_rng().integers(1 << 40)}"
    with pytest.raises(ArmweightError, match=f"no LSL stream named '{name}' found within 0.5 s"):
        resolve_emg_stream(name, timeout_s=0.5)
    first, second = _outlet(name, name + "-a"), _outlet(name, name + "-b")
    with pytest.raises(ArmweightError, match=r"2 LSL EMG streams found .*pick one with --emg"):
        resolve_emg_stream(name, timeout_s=2.0)
    del first, second


def test_channels_map_by_label_or_by_the_map_and_unmapped_streams_are_refused():
    from armweight.session.emg import EmgCompanion

    name = f"armweight-test-{np.random.default_rng().integers(1 << 40)}"
    outlet = _outlet(name, name, labels=("biceps", "EMG 2", "triceps_long"), unit="mV")
    by_label = EmgCompanion(name, timeout_s=2.0)
    assert (by_label.channels, by_label.muscles) == ([0, 2], ["biceps", "triceps_long"])
    np.testing.assert_array_equal(by_label._scale, [1e-3, 1e-3])  # millivolts → volts
    mapped = EmgCompanion(name, channel_map={"EMG 2": "brachioradialis", 0: "biceps"},
                          timeout_s=2.0)  # fmt: skip
    assert (mapped.channels, mapped.muscles) == ([0, 1], ["biceps", "brachioradialis"])
    with pytest.raises(ArmweightError, match="no channel labelled 'EMG 9'; the stream's labels"):
        EmgCompanion(name, channel_map={"EMG 9": "biceps"}, timeout_s=2.0)
    with pytest.raises(ArmweightError, match="--emg-map 5=biceps: the stream has channels 0-2"):
        EmgCompanion(name, channel_map={5: "biceps"}, timeout_s=2.0)
    other = name + "-unlabelled"
    unlabelled = _outlet(other, other, labels=("EMG1", "EMG2"))
    with pytest.raises(ArmweightError, match=r"maps to a muscle .*give --emg-map CH=MUSCLE"):
        EmgCompanion(other, timeout_s=2.0)
    del outlet, unlabelled


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (
            ["--emg", "{name}", "--emg-timeout", "0.3"],
            "no LSL stream named '{name}' found within 0.3 s",
        ),
        (["--emg-map", "0=biceps"], "--emg-map maps the channels of --emg: give --emg too"),
        (["--emg", "{name}", "--emg-map", "x"], "--emg-map 'x': give CH=MUSCLE"),
    ],
)
def test_session_run_refuses_a_missing_stream_or_a_bad_map_in_one_line(tmp_path, capsys, argv,
                                                                        needle):  # fmt: skip
    from armweight.cli import main

    name = f"armweight-test-{np.random.default_rng().integers(1 << 40)}"
    argv = [a.format(name=name) for a in argv]
    out = tmp_path / "calib.parquet"
    code = main(["session", "run", "v-calibration", "--device", "udp://127.0.0.1:9",
                 "--subject", "P01", *argv, "--out", str(out)])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and needle.format(name=name) in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []  # refused before the session: nothing written


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--plant", "armin", "--tense-at", "1"], "only the ABLE-like device (--plant able)"),
        (["--no-user", "--emg"], "--emg and --tense-at need a user: drop --no-user"),
        (["--tense-at", "1", "--tense-for", "0"], "--tense-for D > 0"),
    ],
)
def test_device_serve_refuses_emg_and_tension_without_a_user_in_one_line(capsys, argv, needle):
    from armweight.cli import main

    assert main(["device", "serve", "--duration", "0.01", *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_drives_pushed_out_of_time_order_are_refused_in_one_line():
    synth = EmgSynthesizer(t0=0.0)
    synth.push([0.0, 0.001], [0.0, 0.0], [0.0, 0.0])
    with pytest.raises(ArmweightError, match="push them in time order"):
        synth.push([0.001, 0.002], [0.0, 0.0], [0.0, 0.0])


def test_an_onset_counts_only_once_it_lasts_and_the_stream_may_be_cut_anywhere():
    from armweight.signals.live_emg import OnsetFilter

    rng = np.random.default_rng(4)
    # 2 kHz verdicts: blips of 10-50 ms (20-100 samples) and one exceedance of 300 ms.
    relaxed = np.ones(20000, dtype=bool)
    for start, length in ((1000, 20), (4000, 60), (7000, 100), (9000, 199)):
        relaxed[start : start + length] = False
    relaxed[12000:12600] = False
    whole = OnsetFilter(200).push(relaxed)
    # Shorter than 200 samples (100 ms): still relaxed; the 300 ms one from its 200th sample.
    assert whole[:12000].all()
    assert whole[12000:12199].all() and not whole[12199:12600].any() and whole[12600:].all()
    cut = OnsetFilter(200)
    edges = np.sort(rng.choice(np.arange(1, relaxed.size), 60, replace=False))
    chunked = np.concatenate([cut.push(part) for part in np.split(relaxed, edges)])
    assert np.array_equal(chunked, whole)
