"""`armweight replay`: a law run open-loop over a recorded block, through the CLI in process.

The oracle is the simulator itself: a block simulated under a law logs exactly what that law
received (the encoder angle, the velocity estimate and the sensor's force of the same period,
`armweight.sim.loop`) and applies its output one period later (`--delay 1`), so replaying the
same law from the same files must give the logged `tau_motor` on every sample.
"""

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest

from armweight.cli import main
from armweight.control import GAIN_NAMES, make_law, replay_law
from armweight.errors import ArmweightError, RecordingError
from armweight.io import Protocol, Recording, RecordingMeta, read_recording, write_recording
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
    start = loop.ClosedLoop.start

    def faulty_start(self, q0):
        start(self, q0)
        self.inject_force_reading(4000, 3, 500.0)
        self.inject_force_reading(8000, 100, 500.0)

    monkeypatch.setattr(loop.ClosedLoop, "start", faulty_start)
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
    "long_delay": ({"--delay": "50"}, "shorter than the recording (50 samples), got 50"),
    "gain_key": ({"--gain": "kd=0.1"}, "unknown gain 'kd'; known: lever_m, kp, ki"),
    "gain_form": ({"--gain": "kp"}, "--gain takes KEY=VALUE, e.g. kp=0.2; got 'kp'"),
    "gain_number": ({"--gain": "kp=high"}, "--gain kp takes a number, got 'high'"),
    "gain_count": ({"--gain": "hold_samples=2.5"}, "--gain hold_samples takes a whole number"),
    "gain_nan": ({"--gain": "kp=nan"}, "--gain kp must be finite, got 'nan'"),
    "gain_fallback": (
        {"--gain": "fallback=hold"},
        "settings.fallback = 'hold': must be 'zero' or 'transparent'",
    ),
    "gain_range": ({"--gain": "torque_limit=0"}, "settings.torque_limit = 0: must be a finite"),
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


def test_replay_refuses_a_gain_given_twice(tmp_path, files, capsys):
    log = _small_block(tmp_path / "log.csv")
    argv = ["replay", str(log), *_law_options("bc", files), "--gain", "kp=0.2", "--gain",
            "kp=0.3", "--out", str(tmp_path / "out.csv")]  # fmt: skip
    assert main(argv) == 2
    assert capsys.readouterr().err == "armweight replay: error: --gain kp given twice\n"
    assert not (tmp_path / "out.csv").exists()


def test_replay_takes_counts_and_the_fallback_as_gains(tmp_path, files, capsys):
    log, out = _small_block(tmp_path / "log.csv"), tmp_path / "out.csv"
    gains = ["--gain", "hold_samples=20", "--gain", " fallback = transparent", "--gain", "ki=0"]
    assert main(["replay", str(log), *_law_options("bc", files), *gains, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "(alpha 1, hold_samples 20, fallback transparent, ki 0; params" in printed
    assert {"hold_samples", "fallback", "ki"} <= set(GAIN_NAMES)


# Gains other than make_law's defaults (kp 0.3, torque_limit 20 N·m). The torque limit must be
# one the block reaches: under BC with kp 0.2 this block peaks at 6 N·m (the rate limit at its
# start), and 4.5 N·m saturates it on 240 samples, so a replay without the limit differs there.
OTHER_GAINS = {"kp": 0.2, "torque_limit": 4.5}


def test_replay_needs_the_gains_the_block_ran_under(tmp_path, files, capsys):
    law = make_law("bc", params=files["params"], robot=files["robot"], **OTHER_GAINS)
    recording, _ = simulate_block(sample_participant(PARTICIPANT), law, law_name="bc",
                                  n_movements=2, seed=PARTICIPANT)  # fmt: skip
    assert recording.data["saturated"].sum() > 100
    block = write_recording(recording, tmp_path / "gains.parquet")
    replayed = tmp_path / "replay.parquet"
    argv = ["replay", str(block), *_law_options("bc", files), "--out", str(replayed)]
    gains = [a for k, v in OTHER_GAINS.items() for a in ("--gain", f"{k}={v}")]
    assert main([*argv, *gains]) == 0
    _assert_reproduced(block, replayed)
    assert "replayed law bc (alpha 1, kp 0.2, torque_limit 4.5; params" in capsys.readouterr().out
    # With the default gains, or with only one of the two, the largest difference is 2.65, 1.50
    # (kp alone) and 0.93 N·m (torque_limit alone), measured when this test was written.
    assert main(argv) == 0
    assert "within 1e-9 N·m 100.00 %" not in capsys.readouterr().out
    difference = read_recording(replayed, required=("difference_Nm",)).data["difference_Nm"]
    assert difference.abs().max() > 0.5
    for key, value in OTHER_GAINS.items():
        alone = make_law("bc", params=files["params"], robot=files["robot"], **{key: value})
        result = replay_law(recording, alone)
        assert result.max_abs_Nm > 0.5 and result.within_share < 0.01


def _logged_block(law, *, delay, fault=()):
    """A synthetic block whose tau_motor is ``law``'s own output, stepped here at the exact
    period and applied ``delay`` samples later; F reads 500 N on the ``fault`` samples."""
    n, dt = 400, 1e-3
    t = np.arange(n) * dt
    q = 0.3 + 0.4 * np.sin(2 * np.pi * 0.5 * t)
    dq = 0.4 * 2 * np.pi * 0.5 * np.cos(2 * np.pi * 0.5 * t)
    F = 12.0 + 2.0 * np.sin(2 * np.pi * 1.3 * t)
    F[list(fault)] = 500.0
    law.reset()
    tau, mode = np.empty(n), np.empty(n, dtype=np.int64)
    for k in range(n):
        tau[k] = law.step(q=q[k], dq=dq[k], F=F[k], dt=dt)
        mode[k] = law.mode_code
    applied = np.concatenate([np.zeros(delay), tau[: n - delay]])
    return pd.DataFrame({"t": t, "q": q, "dq": dq, "F": F, "tau_motor": applied}), mode


def test_replay_law_gives_the_torques_a_law_logged(files):
    law = make_law("bc", params=files["params"], robot=files["robot"])
    data, mode = _logged_block(law, delay=2, fault=(100, 101, 102))
    result = replay_law(Recording(data), law, delay=2)
    frame = result.frame
    assert list(frame.columns) == ["t", "tau_recorded_Nm", "tau_law_Nm", "difference_Nm",
                                   "law_mode", "saturated"]  # fmt: skip
    np.testing.assert_array_equal(frame["tau_recorded_Nm"], data["tau_motor"])
    # The replay's dt (differences of t) differs from the exact period by rounding only.
    np.testing.assert_allclose(frame["tau_law_Nm"], data["tau_motor"], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(frame["law_mode"], mode)
    assert result.delay == 2 and result.within_share == 1.0
    assert result.mae_Nm == pytest.approx(frame["difference_Nm"].abs().mean(), rel=1e-12)
    assert result.max_abs_Nm == frame["difference_Nm"].abs().max() <= 1e-12
    assert result.t_of_max_s == frame["t"].iloc[frame["difference_Nm"].abs().argmax()]
    # 500 N at samples 100-102: the law holds for those 3 periods, then recovers.
    assert result.mode_counts == {"normal": 397, "holding": 3, "fallback": 0}
    assert result.first_fault == (data["t"][100], "force at or beyond the sensor range")
    assert result.best_delay() is None
    # A DataFrame is taken as it is, and gives the same.
    again = replay_law(data, law, delay=2)
    np.testing.assert_array_equal(again.frame["tau_law_Nm"], frame["tau_law_Nm"])


def test_replay_law_finds_the_delay_of_the_recording(files):
    law = make_law("bc", params=files["params"], robot=files["robot"])
    data, _ = _logged_block(law, delay=3)
    result = replay_law(data, law, delay=1)
    assert result.within_share < 0.5 and result.first_fault is None
    assert result.best_delay() == 3 and result.best_delay(max_delay=2) is None
    assert result.mae_at(3) <= 1e-12 < result.mae_at(1) == result.mae_Nm
    # tau_law_Nm is the computed torque shifted by the delay, 0 before the first.
    np.testing.assert_array_equal(result.frame["tau_law_Nm"][1:], result.tau_computed_Nm[:-1])
    assert result.frame["tau_law_Nm"][0] == 0.0


# Each case: a change to a valid call of replay_law (the recording's table or sidecar, or the
# delay), the error class and what its one line says.
LIBRARY_ERRORS = {
    "no_dq": ({"drop": "dq"}, RecordingError, "<memory>: missing required column(s) ['dq']"),
    "no_tau": ({"drop": "tau_motor"}, RecordingError, "missing required column(s) ['tau_motor']"),
    "time_back": ({"t_back": 10}, RecordingError, "'t' is not strictly increasing at row 10"),
    "protocol": ({"protocol": "calibration"}, ArmweightError, "'calibration' recording; replay"),
    "delay_long": ({"delay": 400}, ArmweightError, "shorter than the recording (400 samples)"),
    "delay_negative": ({"delay": -1}, ArmweightError, "delay must be ≥ 0"),
    "delay_float": ({"delay": 1.5}, ArmweightError, "delay must be an integer number of samples"),
    "not_a_table": ({"table": [1, 2]}, ArmweightError, "must be a Recording or a pandas DataFrame"),
}


@pytest.mark.parametrize("case", LIBRARY_ERRORS)
def test_replay_law_errors(files, case):
    change, error, needle = LIBRARY_ERRORS[case]
    law = make_law("bc", params=files["params"], robot=files["robot"])
    data, _ = _logged_block(law, delay=1)
    data = data.drop(columns=change.get("drop", []))
    if "t_back" in change:
        data.loc[change["t_back"], "t"] = data["t"][change["t_back"] - 1]
    meta = RecordingMeta(protocol=Protocol(change["protocol"])) if "protocol" in change else None
    recording = change.get("table", Recording(data, meta=meta or RecordingMeta()))
    with pytest.raises(error) as raised:
        replay_law(recording, law, delay=change.get("delay", 1))
    assert needle in str(raised.value) and "\n" not in str(raised.value)


def test_replay_takes_its_period_from_the_recording(tmp_path, files, capsys):
    # A block logged at 125 Hz (every 8th sample of a 1 kHz one): the law's nominal period is
    # the recording's, so no 8-ms period counts as a fault; a law told 1 ms (with its default
    # ratio of 4: 0.25 to 4 ms) refuses every one.
    block = tmp_path / "block.csv"
    options = _law_options("bc", files)
    argv = ["simulate", "block", "--participant", str(PARTICIPANT), "--movements", "1"]
    assert main([*argv, *options, "--out", str(block)]) == 0
    recording = read_recording(block)
    slow = tmp_path / "slow.csv"
    write_recording(recording.data.iloc[::8].reset_index(drop=True), slow,
                    meta=dataclasses.replace(recording.meta, sample_rate_hz=125.0))  # fmt: skip
    capsys.readouterr()
    out = tmp_path / "replay.csv"
    assert main(["replay", str(slow), *options, "--out", str(out)]) == 0
    replayed = read_recording(out, required=("t", "law_mode")).data
    assert len(replayed) == len(recording.data.iloc[::8]) and (replayed["law_mode"] == 0).all()
    forced = tmp_path / "forced.csv"
    gain = ["--gain", "period_s=0.001"]
    assert main(["replay", str(slow), *options, *gain, "--out", str(forced)]) == 0
    assert (read_recording(forced, required=("t", "law_mode")).data["law_mode"] != 0).all()
