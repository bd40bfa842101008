"""`armweight convert` on files of each lab format, checked against an independent reader.

Each file is written here with the format's own reference writer (pyedflib for EDF/BDF, ezc3d
for C3D, rosbags for ROS 2 bags) or, where a format has none in Python, from its documented
layout (XDF chunk by chunk from the specification, tests/xdf_chunks.py; Vicon Nexus and
Delsys CSV exports). The conversion is then compared with a second reader that armweight does
not use: edfio for EDF/BDF, the ``c3d`` package for C3D, the chunk parser for XDF, the
``mcap`` package for MCAP bags, and the values written for the CSV exports. Real public
recordings are checked in tests/test_lab_real.py.
"""

import json
import math

import numpy as np
import pandas as pd
import pytest
from xdf_chunks import parse_xdf, write_xdf

from armweight.cli import main


def _convert(*argv) -> int:
    return main(["convert", *map(str, argv)])


def _sidecar(path):
    return json.loads(path.with_suffix(".json").read_text())


# --- XDF ------------------------------------------------------------------------------------


def _xdf_streams():
    rng = np.random.default_rng(7)
    t_robot = 500.0 + np.arange(3000) / 1000.0  # 1 kHz, the robot's LSL clock
    t_emg = 500.2 + np.arange(5000) / 2000.0  # 2 kHz, the EMG amplifier's clock
    robot = {
        "name": "robot",
        "type": "Robot",
        "srate": 1000,
        "format": "double64",
        "labels": ["elbow", "force"],
        "units": ["rad", "N"],
        "data": np.c_[0.5 * np.sin(t_robot), 20 + np.cos(t_robot)],
        "stamps": t_robot,
        "offsets": [(500.0 + k, 0.25 + 2e-5 * (500.0 + k)) for k in range(4)],
    }
    emg = {
        "name": "Trigno",
        "type": "EMG",
        "srate": 2000,
        "format": "float32",
        "labels": ["EMG1", "EMG2"],
        "units": ["microvolts", "microvolts"],
        "data": rng.normal(0, 50, (5000, 2)).astype(np.float32),
        "stamps": t_emg,
        "offsets": [(500.0 + k, -1.5 - 1e-5 * (500.0 + k)) for k in range(4)],
    }
    return robot, emg


def test_xdf_streams_convert_with_lsl_clock_offsets_applied(tmp_path, capsys):
    robot, emg = _xdf_streams()
    path = tmp_path / "session.xdf"
    write_xdf(path, [robot, emg])
    parsed = parse_xdf(path)  # the independent reader agrees with what was written
    np.testing.assert_array_equal(parsed[2]["data"], emg["data"].astype(float))
    out = tmp_path / "block.parquet"
    assert (
        _convert(
            path,
            "--map",
            "robot.elbow=q",
            "--map",
            "force=F",
            "--map",
            "EMG2=emg_biceps",
            "--out",
            out,
        )
        == 0
    )
    rec, comp = pd.read_parquet(out), pd.read_parquet(tmp_path / "block_emg.parquet")
    side = _sidecar(out)
    t0 = side["convert"]["alignment"]["t0_reference_s"]
    # LSL times: the stamps plus the linear clock offset the file records (a + b·t).
    true_robot = robot["stamps"] + 0.25 + 2e-5 * robot["stamps"]
    true_emg = emg["stamps"] - 1.5 - 1e-5 * emg["stamps"]
    start = max(true_robot[0], true_emg[0])
    assert t0 == pytest.approx(start, abs=1e-9)
    keep = (true_robot >= start) & (true_robot <= min(true_robot[-1], true_emg[-1]))
    np.testing.assert_allclose(rec["t"] + t0, true_robot[keep], atol=1e-9)
    np.testing.assert_array_equal(rec["q"], robot["data"][keep, 0])
    keep = (true_emg >= start) & (true_emg <= min(true_robot[-1], true_emg[-1]))
    np.testing.assert_allclose(comp["t"] + t0, true_emg[keep], atol=1e-9)
    np.testing.assert_allclose(comp["emg_biceps"], parsed[2]["data"][keep, 1] * 1e-6, rtol=1e-15)
    assert side["sample_rate_hz"] == 1000.0
    assert _sidecar(tmp_path / "block_emg.parquet")["sample_rate_hz"] == 2000.0
    units = {m["destination"]: (m["unit_source"], m["scale"]) for m in side["convert"]["mapping"]}
    assert units["emg_biceps"] == ("microvolts", 1e-6)
    assert side["convert"]["alignment"]["files"][0]["method"] == "reference"
    assert side["convert"]["emg_file"] == "block_emg.parquet"
    assert "converted from microvolts to V" in capsys.readouterr().out


def test_list_prints_every_channel_with_rate_unit_and_clock(tmp_path, capsys):
    path = tmp_path / "session.xdf"
    write_xdf(path, list(_xdf_streams()))
    assert _convert("--list", path) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == [
        "file",
        "format",
        "channel",
        "stream",
        "rate_hz",
        "unit",
        "n_samples",
        "clock",
    ]
    assert len(lines) == 5
    assert lines[3].split() == [
        "session.xdf",
        "xdf",
        "Trigno.EMG1",
        "Trigno",
        "2000.0",
        "microvolts",
        "5000",
        "lsl",
    ]


# --- EDF / BDF ------------------------------------------------------------------------------


def _write_bdf(path, *, rate=2048, seconds=4, start=None):
    import datetime

    import pyedflib

    rng = np.random.default_rng(3)
    emg = rng.normal(0, 80.0, rate * seconds)  # [uV]
    force = 10 + np.sin(np.arange(500 * seconds) / 500.0)  # [mV], another rate
    writer = pyedflib.EdfWriter(str(path), 2, file_type=pyedflib.FILETYPE_BDFPLUS)
    headers = [
        {
            "label": "EMG1",
            "dimension": "uV",
            "sample_frequency": rate,
            "physical_max": 1000.0,
            "physical_min": -1000.0,
            "digital_max": 8388607,
            "digital_min": -8388608,
        },
        {
            "label": "Aux",
            "dimension": "mV",
            "sample_frequency": 500,
            "physical_max": 20.0,
            "physical_min": 0.0,
            "digital_max": 8388607,
            "digital_min": -8388608,
        },
    ]
    writer.setSignalHeaders(headers)
    writer.setStartdatetime(start or datetime.datetime(2024, 5, 6, 7, 8, 9))
    writer.writeSamples([emg, force])
    writer.close()


def test_bdf_against_edfio(tmp_path):
    import edfio

    path = tmp_path / "emg.bdf"
    _write_bdf(path)
    out = tmp_path / "emg.csv"
    assert _convert(path, "--map", "EMG1=emg_biceps", "--map", "edf.Aux=aux", "--out", out) == 0
    rec, comp = pd.read_csv(out), pd.read_csv(tmp_path / "emg_emg.csv")
    other = edfio.read_bdf(path)
    emg, aux = other.signals[0], other.signals[1]
    assert (emg.label, emg.physical_dimension, emg.sampling_frequency) == ("EMG1", "uV", 2048)
    start = pd.Timestamp.combine(other.startdate, other.starttime).tz_localize("UTC").timestamp()
    side = _sidecar(out)
    assert side["convert"]["alignment"]["t0_reference_s"] == pytest.approx(start, abs=1e-9)
    n_emg = len(comp)  # the span both channels cover: the Aux channel's last sample ends it
    assert n_emg == math.floor((len(aux.data) - 1) / 500 * 2048) + 1
    np.testing.assert_allclose(comp["emg_biceps"], emg.data[:n_emg] * 1e-6, rtol=0, atol=1e-15)
    np.testing.assert_allclose(comp["t"], np.arange(n_emg) / 2048, atol=1e-12)
    np.testing.assert_allclose(rec["aux"], aux.data * 1e-3, rtol=0, atol=1e-15)
    assert len(rec) == len(aux.data)
    assert _sidecar(tmp_path / "emg_emg.csv")["sample_rate_hz"] == 2048.0


# --- C3D ------------------------------------------------------------------------------------


def _write_c3d(path, *, analog_rate=2000.0, point_rate=100.0, frames=150, first_frame=11):
    import ezc3d

    rng = np.random.default_rng(5)
    per_frame = int(analog_rate / point_rate)
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [point_rate]
    c["parameters"]["POINT"]["LABELS"]["value"] = ["M1"]
    c["parameters"]["ANALOG"]["RATE"]["value"] = [analog_rate]
    c["parameters"]["ANALOG"]["LABELS"]["value"] = ["Delt_ant.EMG1", "Biceps.EMG2"]
    c["parameters"]["ANALOG"]["UNITS"]["value"] = ["V", "mV"]
    c["header"]["points"]["first_frame"] = first_frame - 1
    c["data"]["points"] = rng.normal(0, 100, (4, 1, frames))
    c["data"]["points"][3] = 1.0
    c["data"]["analogs"] = rng.normal(0, 1e-3, (1, 2, frames * per_frame))
    c.write(str(path))


def test_c3d_against_the_c3d_package(tmp_path):
    import c3d as c3d_package

    path = tmp_path / "trial.c3d"
    _write_c3d(path)
    out = tmp_path / "trial.parquet"
    assert (
        _convert(
            path,
            "--map",
            "Delt_ant.EMG1=emg_deltoid",
            "--map",
            "analog.Biceps.EMG2=emg_biceps",
            "--out",
            out,
        )
        == 0
    )
    got = pd.read_parquet(out)
    with open(path, "rb") as handle:
        reader = c3d_package.Reader(handle)
        rate, first, point_rate = reader.analog_rate, reader.first_frame, reader.point_rate
        analog = np.concatenate([a for _, _, a in reader.read_frames()], axis=1)
    assert rate == 2000.0 and len(got) == analog.shape[1]
    np.testing.assert_allclose(got["emg_deltoid"], analog[0], rtol=1e-6)  # float32 storage
    np.testing.assert_allclose(got["emg_biceps"], analog[1] * 1e-3, rtol=1e-6)
    side = _sidecar(out)
    # frame 1 at 0 s: this file's first frame (11) starts at 10 / point rate
    assert side["convert"]["alignment"]["t0_reference_s"] == pytest.approx((first - 1) / point_rate)
    np.testing.assert_allclose(got["t"], np.arange(len(got)) / rate, atol=1e-12)
    assert side["sample_rate_hz"] == rate


# --- Vicon Nexus and Delsys CSV exports -------------------------------------------------------


def _vicon_csv(frames=30, sub=20, rate=2000):
    rng = np.random.default_rng(11)
    emg = rng.normal(0, 1e-4, (frames * sub, 2))
    markers = rng.normal(0, 500, (frames, 3))
    lines = [
        "Devices" + "," * 4,
        f"{rate}" + "," * 4,
        ",,Imported Delsys Trigno EMG 2.0 - Sensor 1,Imported Delsys Trigno EMG 2.0 - Sensor 2,",
        "Frame,Sub Frame,EMG1,EMG2,",
        ",,mV,mV,",
    ]
    for f in range(frames):
        for s in range(sub):
            lines.append(
                f"{f + 1},{s},{float(emg[f * sub + s, 0])!r},{float(emg[f * sub + s, 1])!r},"
            )
    lines += [
        "",
        "Trajectories",
        f"{rate // sub}",
        ",,LASI,,",
        "Frame,Sub Frame,X,Y,Z",
        ",,mm,mm,mm",
    ]
    lines += [
        f"{f + 1},0,{float(markers[f, 0])!r},{float(markers[f, 1])!r},{float(markers[f, 2])!r}"
        for f in range(frames)
    ]
    return "\n".join(lines) + "\n", emg, markers


def test_vicon_devices_and_trajectories(tmp_path):
    text, emg, markers = _vicon_csv()
    path = tmp_path / "trial.csv"
    path.write_text(text)
    out = tmp_path / "trial.parquet"
    assert (
        _convert(path, "--map", "EMG2=emg_triceps_long", "--map", "LASI.Z=asis_z", "--out", out)
        == 0
    )
    rec, comp = pd.read_parquet(out), pd.read_parquet(tmp_path / "trial_emg.parquet")
    np.testing.assert_array_equal(rec["asis_z"], markers[:, 2] * 1e-3)
    np.testing.assert_allclose(rec["t"], np.arange(30) / 100.0, atol=1e-12)
    # the span ends at the last marker frame (frame 30 at 0.29 s): 29 frames of 20 sub-frames
    assert len(comp) == 29 * 20 + 1
    np.testing.assert_array_equal(comp["emg_triceps_long"], emg[: len(comp), 1] * 1e-3)
    np.testing.assert_allclose(comp["t"], np.arange(len(comp)) / 2000.0, atol=1e-12)


def _delsys_csv():
    emg_rate, acc_rate = 2148.1481, 148.1481
    n_emg, n_acc = 600, 41
    rng = np.random.default_rng(13)
    emg, acc = rng.normal(0, 0.05, n_emg), rng.normal(0, 1, n_acc)
    rows = [
        "Application:,Trigno Discover (1.5.1)",
        "Date/Time:,01/02/2024 10:00:00",
        "",
        "Biceps (81590),,,",
        "X[s],EMG 1 (mV),X[s],ACC X (G)",
    ]
    for i in range(n_emg):
        acc_cells = f"{i / acc_rate!r},{float(acc[i])!r}" if i < n_acc else ","
        rows.append(f"{i / emg_rate!r},{float(emg[i])!r},{acc_cells}")
    return "\n".join(rows) + "\n", emg, acc, emg_rate, acc_rate


def test_delsys_pairs_of_time_and_channel_columns(tmp_path, capsys):
    text, emg, acc, emg_rate, acc_rate = _delsys_csv()
    path = tmp_path / "trigno.csv"
    path.write_text(text)
    assert _convert("--list", path) == 0
    listed = capsys.readouterr().out.splitlines()
    assert "Biceps (81590).EMG 1" in listed[1] and "mV" in listed[1]
    assert f"{emg_rate:.4f}" in listed[1]
    out = tmp_path / "trigno.parquet"
    assert _convert(path, "--map", "EMG 1=emg_biceps", "--out", out) == 0
    got = pd.read_parquet(out)
    np.testing.assert_array_equal(got["emg_biceps"], emg * 1e-3)
    np.testing.assert_allclose(got["t"], np.arange(len(emg)) / emg_rate, atol=1e-12)
    assert _sidecar(out)["sample_rate_hz"] == pytest.approx(emg_rate, rel=1e-9)
    # the slower accelerometer channel keeps its own 41 samples
    out = tmp_path / "acc.parquet"
    assert _convert(path, "--map", "ACC X=acc_x", "--out", out) == 0
    got = pd.read_parquet(out)
    np.testing.assert_array_equal(got["acc_x"], acc)
    assert _sidecar(out)["sample_rate_hz"] == pytest.approx(acc_rate, rel=1e-9)


def test_degrees_are_converted_with_a_note_and_newtons_refused_as_an_angle(tmp_path, capsys):
    lines = ["Devices,,", "1000,,", ",,Robot,", "Frame,Sub Frame,Elbow,Force", ",,deg,N"]
    lines += [f"{k + 1},0,{10.0 * k},{2.0 * k}" for k in range(10)]
    path = tmp_path / "robot.csv"
    path.write_text("\n".join(lines) + "\n")
    out = tmp_path / "robot.parquet"
    assert _convert(path, "--map", "Elbow=q", "--map", "Force=F", "--out", out) == 0
    got = pd.read_parquet(out)
    np.testing.assert_allclose(got["q"], np.deg2rad(10.0 * np.arange(10)), rtol=1e-15)
    assert "Robot.Elbow → q: converted from deg to rad" in capsys.readouterr().out
    assert _convert(path, "--map", "Force=q", "--out", tmp_path / "x.parquet") == 2
    assert "the file gives 'N' (N), q is in rad" in capsys.readouterr().err
    assert not (tmp_path / "x.parquet").exists()


def test_a_vicon_export_is_read_in_bounded_memory(tmp_path):
    # 40 channels, 100 000 rows (a 50 MB file): converting one channel keeps that channel
    # (and the frame columns), not the file: reading every column as float64 would take
    # 42 · 8 bytes per row, 0.67 of the file's size; the bound asserted is half of that.
    import tracemalloc

    rows, channels = 100_000, 40
    rng = np.random.default_rng(0)
    head = [
        "Devices",
        "2000",
        ",," + ",".join(f"Sensor {k}" for k in range(channels)),
        "Frame,Sub Frame," + ",".join(f"EMG{k}" for k in range(channels)),
        ",," + ",".join("V" for _ in range(channels)),
    ]
    frames = np.c_[np.arange(rows) // 20 + 1, np.arange(rows) % 20]
    path = tmp_path / "big.csv"
    with open(path, "w") as handle:
        handle.write("\n".join(head) + "\n")
        np.savetxt(
            handle,
            np.c_[frames, rng.normal(0, 1e-4, (rows, channels))],
            delimiter=",",
            fmt=["%d", "%d", *["%.6g"] * channels],
        )
    size = path.stat().st_size
    from armweight.io.lab import convert_lab

    tracemalloc.start()
    try:
        conversion = convert_lab([path], mapping=[("EMG7", "emg_a")])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(conversion.recording) == rows
    print(f"peak {peak / 1e6:.1f} MB for a {size / 1e6:.1f} MB file")
    assert peak < 0.33 * size, (peak, size)
