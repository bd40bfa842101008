"""`armweight replay`: a law run open-loop over a recorded block, through the CLI in process.

The oracle is the simulator itself: a block simulated under a law logs exactly what that law
received (the encoder angle, the velocity estimate and the sensor's force of the same period,
`armweight.sim.loop`) and applies its output one period later (`--delay 1`), so replaying the
same law from the same files must give the logged `tau_motor` on every sample.
"""

import json

import numpy as np
import pandas as pd
import pytest

from armweight.cli import main
from armweight.control import make_law
from armweight.io import Protocol, RecordingMeta, read_recording, write_recording
from armweight.sim import loop
from armweight.sim.able import AbleRobot
from armweight.sim.participant import sample_participant
from armweight.sim.protocols import ground_truth, nominal_compensation, simulate_block

PARTICIPANT = 3
# The agreement the acceptance asks for [N·m]; the replay's dt (differences of the logged t)
# differs from the loop's 1/rate by rounding only, about 1e-11 N·m through the rate limit.
TOLERANCE_NM = 1e-9


@pytest.fixture
def files(tmp_path):
    """The law's files: the simulated robot's design compensation, the participant's true
    weight model, and feedforward lines of the size V's ABLE program uses."""
    robot = AbleRobot()
    truth = ground_truth(sample_participant(PARTICIPANT), robot)
    contents = {
        "robot": {"schema_version": 1, "kind": "robot_dynamics",
                  **nominal_compensation(robot).to_dict(), "provenance": {}},
        "params": {"schema_version": 1, "kind": "sagittal_weight", "model": "jm",
                   "m_eq_kg": truth["m_eq_kg"], "phi_rad": truth["phi_rad"],
                   "phi_poly_rad": [truth["phi_rad"]], "l_m": 0.2, "provenance": {}},
        "ff": {"schema_version": 1, "kind": "feedforward", "stage": "ffcm",
               "fftf": {"slope": 0.205, "intercept_N": 0.398},
               "ffcm": {"slope_N_rad": -1.71, "intercept_N": 0.81}, "provenance": {}},
    }  # fmt: skip
    paths = {}
    for name, content in contents.items():
        paths[name] = tmp_path / f"{name}.json"
        paths[name].write_text(json.dumps(content), encoding="utf-8")
    return paths


def _law_options(law, files):
    options = ["--law", law, "--params", str(files["params"]), "--robot", str(files["robot"])]
    return options + (["--ff", str(files["ff"])] if law in ("fftf", "ffcm") else [])


def _assert_reproduced(block, replayed):
    """Every sample within the tolerance, and the same modes and saturation as logged."""
    recorded = read_recording(block, required=("t", "tau_motor", "law_mode", "saturated")).data
    out = read_recording(replayed, required=("t", "tau_law_Nm", "difference_Nm")).data
    assert len(out) == len(recorded)
    np.testing.assert_array_equal(out["t"], recorded["t"])
    np.testing.assert_array_equal(out["tau_recorded_Nm"], recorded["tau_motor"])
    np.testing.assert_allclose(out["tau_law_Nm"], recorded["tau_motor"], rtol=0, atol=TOLERANCE_NM)
    assert np.abs(out["difference_Nm"]).max() <= TOLERANCE_NM
    np.testing.assert_array_equal(out["law_mode"], recorded["law_mode"])
    np.testing.assert_array_equal(out["saturated"], recorded["saturated"])
    return out


@pytest.mark.parametrize(("law", "suffix"), [("bc", ".parquet"), ("ffcm", ".csv")])
def test_replay_reproduces_the_torques_of_a_simulated_block(tmp_path, files, capsys, law, suffix):
    block = tmp_path / f"block{suffix}"
    options = _law_options(law, files)
    argv = ["simulate", "block", "--participant", str(PARTICIPANT), "--movements", "2"]
    assert main([*argv, *options, "--out", str(block)]) == 0
    capsys.readouterr()
    replayed = tmp_path / f"replay{suffix}"
    assert main(["replay", str(block), *options, "--out", str(replayed)]) == 0
    printed = capsys.readouterr().out
    out = _assert_reproduced(block, replayed)
    assert list(out.columns) == ["t", "tau_recorded_Nm", "tau_law_Nm", "difference_Nm",
                                 "law_mode", "saturated"]  # fmt: skip
    assert f"within 1e-9 N·m 100.00 % ({len(out)} of {len(out)})" in printed
    assert f"replayed law {law}" in printed and f"recorded under {law}" in printed
    assert "holding 0, fallback 0" in printed and "first fault" not in printed
    # Compared on the same sample, the recording lags by the loop delay: the command says so.
    again = tmp_path / f"replay0{suffix}"
    assert main(["replay", str(block), *options, "--delay", "0", "--out", str(again)]) == 0
    assert "--delay 1 fits this recording better" in capsys.readouterr().out


def test_replay_reproduces_a_block_with_faults(tmp_path, files, monkeypatch, capsys):
    # The force sensor reads 500 N (beyond its range) for 3 periods, then for 100: the law
    # holds its last safe torque, recovers, then falls back to zero torque for good.
    measure = loop.SensorChain.measure
    calls = iter(range(10**9))

    def faulty(self, force, noise):
        k, value = next(calls), measure(self, force, noise)
        return 500.0 if 4000 <= k < 4003 or 8000 <= k < 8100 else value

    monkeypatch.setattr(loop.SensorChain, "measure", faulty)
    law = make_law("bc", params=files["params"], robot=files["robot"])
    recording, _ = simulate_block(sample_participant(PARTICIPANT), law, law_name="bc",
                                  n_movements=2, seed=PARTICIPANT)  # fmt: skip
    block = write_recording(recording, tmp_path / "faulty.parquet")
    assert set(recording.data["law_mode"]) == {0, 1, 2}
    replayed = tmp_path / "replay.csv"
    argv = ["replay", str(block), *_law_options("bc", files), "--out", str(replayed)]
    assert main(argv) == 0
    _assert_reproduced(block, replayed)
    printed = capsys.readouterr().out
    assert "first fault      t = 4.0000 s: force at or beyond the sensor range" in printed
    counts = recording.data["law_mode"].value_counts()
    assert f"normal {counts[0]}, holding {counts[1]}, fallback {counts[2]}" in printed


def _small_block(path, *, drop=None, t=None):
    """A short block-like recording (no simulation): what the user-error tests need."""
    n = 50
    t = np.arange(n) * 1e-3 if t is None else t
    data = pd.DataFrame({"t": t, "q": np.linspace(0, 0.1, n), "dq": 0.1, "F": 10.0,
                         "tau_motor": 1.0})  # fmt: skip
    path.write_text(data.drop(columns=drop or []).to_csv(index=False), encoding="utf-8")
    return path


def _repeated_sample():
    t = np.arange(50) * 1e-3
    t[10] = t[9]
    return t


# Each case: what differs from a valid replay of `log.csv` under BC, and what the error says.
# The log's columns or time (`drop`, `t`), its sidecar's protocol, or an argument: a file
# named in `files`, a path in the folder, or text.
USER_ERRORS = {
    "no_dq": ({"drop": ["dq"]}, "missing required column(s) ['dq']"),
    "no_tau": ({"drop": ["tau_motor"]}, "missing required column(s) ['tau_motor']"),
    "time_back": ({"t": _repeated_sample()}, "not strictly increasing at row 10"),
    "calibration": ({"protocol": "calibration"}, "is a 'calibration' recording; replay needs"),
    "unknown_law": ({"--law": "pid"}, "unknown law 'pid'"),
    "no_params": ({"--params": None}, "--law bc needs --params"),
    "no_ff": ({"--law": "ffcm"}, "--law ffcm needs --ff"),
    "params_kind": ({"--params": "robot"}, "holds kind 'robot_dynamics', expected 'sagittal_"),
    "log_is_json": ({"log": "ff"}, "unknown file type '.json'"),
    "over_input": ({"--out": "log.csv"}, "would overwrite the input file"),
    "over_sidecar": ({"--out": "log.json"}, "would overwrite the input file"),
    "out_suffix": ({"--out": "out.txt"}, "must end in"),
    "delay": ({"--delay": "-1"}, "--delay must be ≥ 0"),
}


@pytest.mark.parametrize("case", USER_ERRORS)
def test_replay_user_errors(tmp_path, files, capsys, case):
    change, needle = USER_ERRORS[case]
    log = _small_block(tmp_path / "log.csv", drop=change.get("drop"), t=change.get("t"))
    if "protocol" in change:
        meta = RecordingMeta(protocol=Protocol(change["protocol"]))
        (tmp_path / "log.json").write_text(json.dumps(meta.to_dict()), encoding="utf-8")
    options = {"--law": "bc", "--params": "params", "--robot": "robot", "--out": "out.csv"}
    options.update({k: v for k, v in change.items() if k.startswith("--")})

    def path(value):
        return str(files[value]) if value in files else str(tmp_path / value)

    argv = ["replay", path(change.get("log", log.name))]
    for option, value in options.items():
        if value is not None:
            argv += [option, path(value) if option in ("--params", "--robot", "--out") else value]
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("armweight replay: error:") and needle in captured.err
    assert captured.err.count("\n") == 1
    # Nothing written, nothing replaced: no output, no temporary file, the inputs unchanged.
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
