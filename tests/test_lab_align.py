"""Acceptance: a robot's bag and an EMG file on clocks that differ by a known offset and drift,
tied by a sync pulse, come out of `armweight convert --sync` aligned within one EMG sample.

The robot logs at 1 kHz on the true clock (a ROS 2 bag written with rosbags' writer), with
the pulse it sends on ``/sync``: 100 ms high every 2 s from 1 s. The EMG amplifier samples at
2 kHz on its own clock, which starts ``OFFSET_S`` after the robot's and runs ``DRIFT`` fast (a
BDF file written with pyedflib); it records the pulse on an analog input and a sample counter, so
the true time of every EMG sample that comes out is known: ``OFFSET_S + (1 + DRIFT) · i / rate``.
Over the 20 s the drift alone moves the clocks apart by 3 ms, six EMG samples: an alignment
that corrected the offset only would fail this test, as would one that used the files' own
start times.
"""

import datetime
import json

import numpy as np
import pandas as pd
import pytest
from ros_bags import write_robot_bag

from armweight.cli import main

BASE = 1_700_000_000.0  # the robot's clock: unix time of its first sample
OFFSET_S = 0.7374  # the EMG clock's zero on the robot's clock, minus BASE
DRIFT = 150e-6  # the EMG clock runs 150 ppm fast
EMG_RATE = 2000.0
SECONDS = 20.0


def _pulse(tau):
    """The sync pulse on the true clock: high for 100 ms from 1 s, every 2 s (the first pulse
    comes after both recordings started, as the first edges must be the same pulse)."""
    return ((tau >= 1.0) & (((tau - 1.0) % 2.0) < 0.1)).astype(float)


def _write_emg(path):
    import pyedflib

    n = int(SECONDS - 1.0) * int(EMG_RATE)  # whole 1-s EDF data records: no padding
    i = np.arange(n)
    tau = OFFSET_S + i / EMG_RATE * (1.0 + DRIFT)  # true time of each EMG sample
    headers = [
        {
            "label": "Trigger",
            "dimension": "V",
            "sample_frequency": EMG_RATE,
            "physical_max": 5.0,
            "physical_min": -5.0,
            "digital_max": 8388607,
            "digital_min": -8388608,
        },
        {
            "label": "Counter",
            "dimension": "V",
            "sample_frequency": EMG_RATE,
            "physical_max": 8388607,
            "physical_min": -8388608,
            "digital_max": 8388607,
            "digital_min": -8388608,
        },
    ]
    writer = pyedflib.EdfWriter(str(path), 2, file_type=pyedflib.FILETYPE_BDFPLUS)
    writer.setSignalHeaders(headers)
    # The amplifier's own idea of the date: an hour off, as a free-running clock may be.
    writer.setStartdatetime(datetime.datetime(2023, 11, 14, 23, 13, 20))
    # The analog input sees the pulse through the amplifier's anti-aliasing: 2 samples of ramp.
    trigger = 3.3 * np.convolve(_pulse(tau), [0.25, 0.5, 0.25], mode="same")
    writer.writeSamples([trigger, i.astype(float)])
    writer.close()
    return n


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    folder = tmp_path_factory.mktemp("align")
    t = BASE + np.arange(int(SECONDS * 1000)) / 1000.0
    tau = t - BASE
    write_robot_bag(
        folder / "robot", t, q=0.5 * np.sin(tau), force_z=12 + np.cos(tau), sync=_pulse(tau)
    )
    _write_emg(folder / "emg.bdf")
    return folder


def _convert(folder, out, *extra):
    argv = [
        "convert",
        str(folder / "robot"),
        str(folder / "emg.bdf"),
        "--map",
        "/joint_states.position[elbow]=q",
        "--map",
        "/wrench.force.z=F",
        "--map",
        "Counter=emg_counter",
        "--out",
        str(out),
        *extra,
    ]
    return main(argv)


def _error_in_samples(out):
    """Each EMG sample's time out of the conversion minus its true time, in EMG samples."""
    emg = pd.read_parquet(out.with_name(out.stem + "_emg.parquet"))
    side = json.loads(out.with_suffix(".json").read_text())
    t0 = side["convert"]["alignment"]["t0_reference_s"]
    i = emg["emg_counter"].to_numpy()
    assert np.array_equal(i, np.round(i)) and np.all(np.diff(i) == 1)  # every sample, in order
    true = BASE + OFFSET_S + (1.0 + DRIFT) * i / EMG_RATE
    return (emg["t"].to_numpy() + t0 - true) * EMG_RATE, side, emg


def test_sync_pulse_aligns_offset_and_drift_within_one_emg_sample(pair, tmp_path, capsys):
    out = tmp_path / "block.parquet"
    assert _convert(pair, out, "--sync", "/sync.data", "--sync", "Trigger") == 0
    error, side, emg = _error_in_samples(out)
    print(f"alignment error: max {np.abs(error).max():.4f} EMG samples over {len(error)}")
    assert np.abs(error).max() < 1.0
    files = side["convert"]["alignment"]["files"]
    assert files[0]["method"] == "reference" and files[1]["method"] == "sync"
    assert files[0]["edges_found"] == files[1]["edges_found"] == files[1]["n_edges"] == 10
    # Each EMG edge is found within ±half an EMG sample (0.25 ms: a step sampled at an unknown
    # phase), the robot's with a constant bias; over edges 18 s apart the slope is then within
    # 2 · 0.25 ms / 18 s ≈ 28 ppm of the truth.
    assert files[1]["drift"] == pytest.approx(DRIFT, abs=28e-6)
    # the robot's recording is on its own clock: q at its times is the q it logged
    rec = pd.read_parquet(out)
    t0 = side["convert"]["alignment"]["t0_reference_s"]
    np.testing.assert_allclose(rec["q"], 0.5 * np.sin(rec["t"] + t0 - BASE), atol=1e-9)
    # both tables cover the same span of the robot's clock
    assert emg["t"].iloc[0] >= 0 and abs(emg["t"].iloc[-1] - rec["t"].iloc[-1]) < 1e-3


def test_the_drift_alone_would_misalign_by_more_than_one_sample():
    # what makes the first test discriminating: drift over the span of the pulses, in samples
    assert DRIFT * (SECONDS - 2.0) * EMG_RATE > 5.0


def test_without_sync_the_clocks_are_not_aligned(pair, tmp_path):
    # Both files claim unix time; the EMG file's start date is an hour off: never overlapping.
    out = tmp_path / "block.parquet"
    assert _convert(pair, out) == 2
    assert not out.exists()


def test_one_edge_corrects_the_offset_but_not_the_drift(pair, tmp_path):
    # A single pulse (the first 2 s of the bag only): the offset, not the drift, is aligned.
    short = tmp_path / "short"
    t = BASE + np.arange(2000) / 1000.0
    write_robot_bag(
        short, t, q=0.5 * np.sin(t - BASE), force_z=12 + np.cos(t - BASE), sync=_pulse(t - BASE)
    )
    (short.parent / "emg.bdf").symlink_to(pair / "emg.bdf")
    out = tmp_path / "one.parquet"
    argv = [
        "convert",
        str(short),
        str(short.parent / "emg.bdf"),
        "--map",
        "/joint_states.position[elbow]=q",
        "--map",
        "Counter=emg_counter",
        "--sync",
        "/sync.data",
        "--sync",
        "Trigger",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    side = json.loads(out.with_suffix(".json").read_text())
    assert side["convert"]["alignment"]["files"][1]["n_edges"] == 1
    assert any("drift not corrected" in note for note in side["convert"]["notes"])
