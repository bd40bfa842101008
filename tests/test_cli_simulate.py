"""`armweight simulate` through the CLI, in process."""

import json

import pytest

from armweight.cli import main
from armweight.io import read_recording


def test_simulate_block_writes_the_recording_and_its_emg(tmp_path, capsys):
    out = tmp_path / "block.parquet"
    argv = ["simulate", "block", "--participant", "4", "--movements", "2", "--out", str(out)]
    assert main(argv) == 0
    rec = read_recording(out)
    emg = read_recording(tmp_path / "block_emg.parquet", required=("t",))
    assert rec.meta.protocol.emg_file == "block_emg.parquet"
    assert rec.meta.protocol.emg_rate_hz == 2000.0 and rec.meta.protocol.law == "transparent"
    assert set(rec.data["law"]) == {"transparent"}
    assert len(emg.emg_channels) == 4
    assert rec.meta.extra["truth"]["participant"]["seed"] == 4
    assert "truth m_eq" in capsys.readouterr().out


def test_simulate_robot_excitation(tmp_path):
    out = tmp_path / "robot.csv"
    assert main(["simulate", "robot-excitation", "--duration", "10", "--out", str(out)]) == 0
    rec = read_recording(out, required=("t", "q", "tau_motor"))
    assert len(rec.data) == 10000
    side = json.loads(out.with_suffix(".json").read_text())
    assert side["protocol"] == {"name": "robot-excitation"}


def test_simulated_calibration_identifies(tmp_path, capsys):
    calib = tmp_path / "calib.csv"
    assert main(["simulate", "calibration", "--participant", "6", "--out", str(calib)]) == 0
    params = tmp_path / "params.json"
    assert main(["identify", str(calib), "--out", str(params)]) == 0
    fitted = json.loads(params.read_text())
    truth = json.loads(calib.with_suffix(".json").read_text())["truth"]
    assert fitted["m_eq_kg"] == pytest.approx(truth["m_eq_kg"], abs=0.05)
    assert fitted["phi_rad"] == pytest.approx(truth["phi_rad"], abs=0.02)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["simulate", "block", "--out", "x.txt"], "must end in"),
        (["simulate", "block", "--delay", "-1", "--out", "x.csv"], "--delay"),
        (["simulate", "block", "--movements", "0", "--out", "x.csv"], "--movements"),
    ],
)
def test_simulate_user_errors(tmp_path, monkeypatch, capsys, argv, needle):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("armweight simulate: error:") and needle in err
    assert list(tmp_path.iterdir()) == []


def test_simulated_arm_calibration_feeds_identify_arm(tmp_path, capsys):
    out = tmp_path / "calib.parquet"
    argv = ["simulate", "arm-calibration", "--participant", "2", "--poses", "estimation",
            "--hold", "1.5", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    assert "2 poses" in capsys.readouterr().out
    recording = read_recording(out, required=("t",))
    # J's numbers of P1 and P2 among its 27 poses.
    assert sorted(set(recording.data["pose"])) == [-1, 14, 20]
    arm = tmp_path / "arm.json"
    argv = ["identify-arm", str(out), "--method", "full", "--out", str(arm)]
    assert main(argv) == 0
    params = json.loads(arm.read_text())
    total = sum(params["segments"][s]["mass_kg"] for s in ("upper_arm", "forearm"))
    # The simulated participant's arm weighs 2.3-6 kg (de Leva fractions of 45-115 kg).
    assert 1.5 < total < 8.0
