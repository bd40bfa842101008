"""`armweight convert` and `armweight emg` on real public recordings, each against a second,
independent reader of the same file.

The recordings are not committed (tests/data/README.md lists each one: its repository,
commit, path and licence, and how to take it out of that repository); put them in a folder
and name it in ``ARMWEIGHT_LAB_DATA``. Without it these tests are skipped, and say so.

=========================  ==================================  ============================
file                       what it is                          second reader
=========================  ==================================  ============================
``markers_analogs.c3d``    Vicon Nexus trial, 38 analogs at    the ``c3d`` package
                           2 kHz (Delsys Trigno EMG)
``analogs.csv``            the same trial's Nexus CSV export   pandas on the raw columns,
                           (Devices section)                   and the C3D through ``c3d``
``minimal.xdf``            LabRecorder file, int16 stream      the chunk parser of
                           with clock offsets                  tests/xdf_chunks.py (values,
                                                               stamps + offsets)
``clock_resets.xdf``       LabRecorder file, 8-channel float   the chunk parser
                           stream at 100 Hz, clock resets
``test_generator.bdf``     pyedflib's BDF+ test file, 5        edfio
                           signals at 200–1000 Hz, in uV
``test_subsecond.edf``     EDF+ with a sub-second start time   edfio
=========================  ==================================  ============================
"""

import datetime
import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from emg_reference import j_sre, v_envelope
from xdf_chunks import parse_xdf

from armweight.cli import main

DATA = Path(os.environ.get("ARMWEIGHT_LAB_DATA", "/nonexistent"))
pytestmark = pytest.mark.skipif(
    not DATA.is_dir(), reason="real recordings: set ARMWEIGHT_LAB_DATA (tests/data/README.md)"
)


def _file(name) -> Path:
    path = DATA / name
    if not path.is_file():
        pytest.skip(f"{name} is not in ARMWEIGHT_LAB_DATA")
    return path


def _convert(tmp_path, source, *maps, name="out.parquet"):
    out = tmp_path / name
    argv = ["convert", str(source), *[a for m in maps for a in ("--map", m)], "--out", str(out)]
    assert main(argv) == 0
    side = json.loads(out.with_suffix(".json").read_text())
    return pd.read_parquet(out), side


def _c3d_analogs(path):
    import c3d

    with open(path, "rb") as handle:
        reader = c3d.Reader(handle)
        labels = [label.strip() for label in reader.analog_labels]
        data = np.concatenate([a for _, _, a in reader.read_frames()], axis=1)
        return labels, data, reader.analog_rate, reader.first_frame, reader.point_rate


def test_c3d_analog_emg_against_the_c3d_package(tmp_path):
    path = _file("markers_analogs.c3d")
    labels, data, rate, first, point_rate = _c3d_analogs(path)
    got, side = _convert(tmp_path, path, "Delt_ant.EMG1=emg_deltoid", "Infra.EMG10=emg_infra")
    assert rate == 2000.0 and len(got) == data.shape[1] == 11600
    np.testing.assert_array_equal(got["emg_deltoid"], data[labels.index("Delt_ant.EMG1")])
    np.testing.assert_array_equal(got["emg_infra"], data[labels.index("Infra.EMG10")])
    assert side["sample_rate_hz"] == 2000.0
    assert side["convert"]["alignment"]["t0_reference_s"] == (first - 1) / point_rate
    np.testing.assert_allclose(got["t"], np.arange(len(got)) / rate, atol=1e-12)


def test_vicon_csv_against_pandas_and_the_same_trials_c3d(tmp_path):
    path = _file("analogs.csv")
    got, side = _convert(tmp_path, path, "EMG1=emg_deltoid", "EMG10=emg_infra")
    raw = pd.read_csv(path, skiprows=5, nrows=11600, header=None)  # the Devices section
    header = pd.read_csv(path, skiprows=3, nrows=0).columns
    columns = {name: k for k, name in enumerate(header)}
    np.testing.assert_array_equal(got["emg_deltoid"], raw[columns["EMG1"]])
    np.testing.assert_allclose(got["t"], ((raw[0] - 1) * 20 + raw[1]) / 2000.0, atol=1e-12)
    assert side["sample_rate_hz"] == 2000.0 and len(got) == 11600
    # The C3D of the same trial, read by the c3d package: the CSV prints 3 significant digits
    # (-2.61E-05), so they agree within half a unit of the third digit.
    labels, data, *_ = _c3d_analogs(_file("markers_analogs.c3d"))
    for column, label in (("emg_deltoid", "Delt_ant.EMG1"), ("emg_infra", "Infra.EMG10")):
        reference = data[labels.index(label)]
        assert np.all(np.abs(got[column] - reference) <= 0.5e-2 * np.abs(reference) + 1e-12)


@pytest.mark.parametrize(
    ("name", "stream", "labels"),
    [
        ("minimal.xdf", "SendDataC", ("ch1", "ch2", "ch3")),
        ("clock_resets.xdf", "BioSemi", ("ch1", "ch8")),
    ],
)
def test_xdf_against_the_chunk_parser(tmp_path, name, stream, labels):
    path = _file(name)
    parsed = next(s for s in parse_xdf(path).values() if s["name"] == stream)
    maps = [f"{stream}.{label}=emg_{label}" for label in labels]
    got, side = _convert(tmp_path, path, *maps)
    n = parsed["data"].shape[0]
    assert len(got) == n
    for label in labels:
        k = int(label[2:]) - 1
        np.testing.assert_array_equal(got[f"emg_{label}"], parsed["data"][:, k])
    if name == "minimal.xdf":
        # One clock segment: the LSL times are the stamps plus the line through the file's
        # (collection time, offset) pairs, here (6.1 s, -0.1 s) and (7.1 s, -0.1 s).
        # (clock_resets.xdf's resets are pyxdf's to split: its values and counts are checked.)
        times, offsets = np.array(parsed["offsets"]).T
        line = np.polyfit(times, offsets, 1)
        expected = parsed["stamps"] + np.polyval(line, parsed["stamps"])
        t0 = side["convert"]["alignment"]["t0_reference_s"]
        np.testing.assert_allclose(got["t"] + t0, expected, atol=1e-9)
        assert side["sample_rate_hz"] == parsed["srate"]
    assert np.all(np.diff(got["t"]) > 0)


@pytest.mark.parametrize(
    ("name", "labels"),
    [
        ("test_generator.bdf", ("sine 5Hz", "ramp 7Hz")),
        ("test_subsecond.edf", ("Fp1",)),
    ],
)
def test_edf_bdf_against_edfio(tmp_path, name, labels):
    import edfio

    path = _file(name)
    other = edfio.read_bdf(path) if name.endswith(".bdf") else edfio.read_edf(path)
    signals = {s.label: s for s in other.signals}
    got, side = _convert(tmp_path, path, f"{labels[0]}=emg_a")
    reference = signals[labels[0]]
    assert len(got) == len(reference.data)
    np.testing.assert_allclose(got["emg_a"], reference.data * 1e-6, rtol=1e-12, atol=1e-18)
    assert side["sample_rate_hz"] == reference.sampling_frequency
    start = datetime.datetime.combine(other.startdate, other.starttime)
    start = start.replace(tzinfo=datetime.UTC).timestamp()
    assert side["convert"]["alignment"]["t0_reference_s"] == pytest.approx(start, abs=1e-6)
    np.testing.assert_allclose(
        got["t"], np.arange(len(got)) / reference.sampling_frequency, atol=1e-9
    )


def test_emg_pipelines_on_real_emg_against_scipy(tmp_path):
    path = _file("markers_analogs.c3d")
    recording = tmp_path / "emg.parquet"
    assert (
        main(
            [
                "convert",
                str(path),
                "--map",
                "Delt_ant.EMG1=emg_deltoid",
                "--map",
                "Infra.EMG10=emg_infra",
                "--out",
                str(recording),
            ]
        )
        == 0
    )
    out = tmp_path / "env.parquet"
    assert main(["emg", str(recording), "--out", str(out)]) == 0
    labels, data, *_ = _c3d_analogs(path)
    x = np.c_[data[labels.index("Delt_ant.EMG1")], data[labels.index("Infra.EMG10")]]
    expected, peak = v_envelope(x, 2000.0)
    sre, sre_mean = j_sre(x, 2000.0)
    got = pd.read_parquet(out)
    np.testing.assert_allclose(
        got[["v_env_deltoid", "v_env_infra"]], expected, rtol=1e-9, atol=1e-12
    )
    np.testing.assert_allclose(got[["sre_deltoid", "sre_infra"]], sre, rtol=1e-9, atol=1e-15)
    summary = pd.DataFrame(json.loads(out.with_suffix(".json").read_text())["summary"])
    np.testing.assert_allclose(summary["max_rectified_V"], peak, rtol=1e-12)
    np.testing.assert_allclose(summary["sre_mean_V"], sre_mean, rtol=1e-9)
