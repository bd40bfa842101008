"""Odd paths end in one line (issue 31): a symbolic link loop or a name too long as --out, an
input path longer than the system allows. Each case failed with a traceback (or a misleading
"File exists") before; each command here checks its output before reading its input, so the
inputs may be absent.
"""

import os

import pytest

from armweight.cli import main

#: A name of 300 bytes: Linux file systems allow 255 a name (NAME_MAX).
LONG = "n" * 300


def _one_line(capsys, argv, *, command):
    code = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert code != 0 and "Traceback" not in err, err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"armweight {command}: error: "), err
    return lines[0]


@pytest.fixture
def loop(tmp_path):
    """``loopA`` → ``loopB`` → ``loopA``: a link that never reaches a file."""
    os.symlink(tmp_path / "loopB.json", tmp_path / "loopA.json")
    os.symlink(tmp_path / "loopA.json", tmp_path / "loopB.json")
    os.symlink(tmp_path / "dirB", tmp_path / "dirA")
    os.symlink(tmp_path / "dirA", tmp_path / "dirB")
    return tmp_path


@pytest.mark.parametrize(
    ("command", "argv"),
    [
        ("identify", ["identify", "calib.csv", "--out", "loopA.json"]),
        ("identify-robot", ["identify-robot", "robot.csv", "--out", "loopA.json"]),
        ("sensitivity", ["sensitivity", "calib27.csv", "--out", "loopA.csv"]),
    ],
)
def test_a_symlink_loop_as_an_output_file_is_refused_in_one_line(capsys, loop, command, argv):
    if command == "sensitivity":
        os.symlink(loop / "loopB.csv", loop / "loopA.csv")
        os.symlink(loop / "loopA.csv", loop / "loopB.csv")
    argv = [str(loop / a) if a.startswith(("loop", "calib", "robot")) else a for a in argv]
    line = _one_line(capsys, argv, command=command)
    assert "loop of symbolic links" in line, line


@pytest.mark.parametrize("command", ["analyze", "study"])
def test_a_symlink_loop_as_an_output_folder_is_refused_in_one_line(capsys, loop, command):
    argv = [command, "--out", loop / "dirA"]
    if command == "analyze":
        argv.insert(1, loop / "calib.csv")
    line = _one_line(capsys, argv, command=command)
    # Not "cannot create dirA: File exists", which sent users looking for a folder.
    assert "loop of symbolic links" in line and "File exists" not in line, line


@pytest.mark.parametrize(
    ("command", "argv"),
    [
        ("identify", ["identify", "calib.csv", "--out", f"{LONG}.json"]),
        ("synth-calibration", ["synth-calibration", f"{LONG}.csv"]),
        ("analyze", ["analyze", "calib.csv", "--out", LONG]),
        ("study", ["study", "--quick", "--out", LONG]),
    ],
)
def test_an_over_long_output_name_is_refused_in_one_line(capsys, tmp_path, command, argv):
    argv = [str(tmp_path / a) if a.startswith(("calib", LONG)) else a for a in argv]
    line = _one_line(capsys, argv, command=command)
    assert "too long for the file system" in line, line
    # The path is cut in the middle: the line stays readable.
    assert len(line) < 300
    assert not any(p.name.startswith("n" * 20) for p in tmp_path.iterdir())


def test_an_over_long_report_folder_is_refused_in_one_line(capsys, tmp_path):
    line = _one_line(capsys, ["report", tmp_path / LONG], command="report")
    assert "too long" in line, line


def test_an_input_path_longer_than_path_max_is_refused_in_one_line(capsys, tmp_path):
    # 20 nested names of 250 bytes: 5000 bytes, over Linux's PATH_MAX of 4096.
    deep = tmp_path.joinpath(*["d" * 250] * 20) / "calib.csv"
    line = _one_line(capsys, ["identify", deep], command="identify")
    assert "too long" in line, line
