"""The `armweight convert` and `armweight emg` commands of docs/formats.md ("Lab recordings
in") and of the README run as written, in document order, on files of each format written by
the tests' writers under the names the documents use."""

import datetime
import re
import shlex
from pathlib import Path

import numpy as np
import pytest
from ros_bags import write_robot_bag
from test_lab_formats import _delsys_csv, _vicon_csv, _write_c3d, _xdf_streams
from xdf_chunks import write_xdf

from armweight.cli import main

ROOT = Path(__file__).resolve().parents[1]
BASE = 1_700_000_000.0


def _commands(text: str) -> list[str]:
    """Every ``$ armweight convert|emg ...`` line, continuation lines joined."""
    text = text.replace("\\\n", " ")
    return [m.group(1) for m in re.finditer(r"^\$ armweight ((?:convert|emg) .*)$", text, re.M)]


def _section(text: str) -> str:
    start = text.index("## Lab recordings in")
    return text[start : text.index("\n## ", start + 1)]


def _pulse(tau):
    return ((tau >= 1.0) & (((tau - 1.0) % 2.0) < 0.1)).astype(float)


def _emg_bdf(path):
    import pyedflib

    i = np.arange(8000)
    tau = 0.3 + i / 2000.0  # the amplifier's clock starts 0.3 s after the robot's
    header = {
        "dimension": "uV",
        "sample_frequency": 2000,
        "physical_max": 1000,
        "physical_min": -1000,
        "digital_max": 8388607,
        "digital_min": -8388608,
    }
    writer = pyedflib.EdfWriter(str(path), 2, file_type=pyedflib.FILETYPE_BDFPLUS)
    writer.setSignalHeaders([{"label": "EMG1", **header}, {"label": "Trigger", **header}])
    writer.setStartdatetime(datetime.datetime(2024, 1, 1))
    rng = np.random.default_rng(1)
    writer.writeSamples([rng.normal(0, 50, i.size), 500 * _pulse(tau)])
    writer.close()


@pytest.fixture
def lab_files(tmp_path, monkeypatch):
    _write_c3d(tmp_path / "trial.c3d")
    (tmp_path / "vicon_trial.csv").write_text(_vicon_csv()[0])
    (tmp_path / "trigno.csv").write_text(_delsys_csv()[0])
    write_xdf(tmp_path / "session.xdf", list(_xdf_streams()))
    _emg_bdf(tmp_path / "emg.bdf")
    t = BASE + np.arange(5000) / 1000.0
    write_robot_bag(
        tmp_path / "robot_bag",
        t,
        q=0.3 * np.sin(t - BASE),
        force_z=10 + np.cos(t - BASE),
        sync=_pulse(t - BASE),
    )
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_every_documented_command_runs(lab_files):
    docs = _commands(_section((ROOT / "docs" / "formats.md").read_text(encoding="utf-8")))
    readme = _commands((ROOT / "README.md").read_text(encoding="utf-8"))
    assert len(docs) >= 9 and len(readme) == 1
    for command in [*docs, *readme]:
        argv = shlex.split(command, comments=True)
        assert main(argv) == 0, command
    assert (lab_files / "block_P01_emg.parquet").is_file()
    assert (lab_files / "emg_envelopes.parquet").is_file()
