"""Protocols as data: the compiled schedules against the offline simulators' own recordings.

The oracle of each protocol is the recording its offline simulator writes
(:mod:`armweight.sim.protocols`, :mod:`armweight.sim.arm_protocols`): its label columns give, period
by period, where each hold, movement and static hold starts and ends, and its measured angle
follows the reference the simulator's position mode tracked. The compiled schedule, walked
period by period from the end of its leading approach, must give the same labels at the same
periods. Short overrides keep the simulations to a few seconds.
"""

import math
import subprocess
import sys
from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest

from armweight.errors import ArmweightError
from armweight.session.protocols import (
    SessionProtocol,
    compile_protocol,
    list_protocols,
    load_protocol,
    parse_overrides,
    shipped_protocols,
)
from armweight.session.schedule import CUES

RATE = 1000.0
SHIPPED = ("j-efficacy", "j-estimation", "j-sensitivity", "v-block", "v-calibration",
           "v-excitation")  # fmt: skip


def _periods(segment, rate=RATE):
    return round(segment.duration_s * rate)


def _per_period(segments, attribute, rate=RATE):
    """A label of the schedule, one value per period, as the host writes it in each row."""
    return np.concatenate(
        [np.full(_periods(s, rate), getattr(s, attribute), dtype=float) for s in segments]
    )


def _after_approach(segments):
    assert segments[0].phase == "approach" and segments[0].q_from is None
    assert all(s.phase != "approach" for s in segments[1:])
    return segments[1:]


# -- The shipped files -------------------------------------------------------------------------


def test_the_shipped_protocols_are_the_papers_six():
    assert shipped_protocols() == SHIPPED
    for name in SHIPPED:
        protocol = load_protocol(name)
        assert protocol.name == name
        # One line, with its source in the papers.
        assert "\n" not in protocol.description
        assert "(V section" in protocol.description or "(J, " in protocol.description


def test_list_protocols_is_a_tidy_table():
    table = list_protocols()
    assert list(table.columns) == ["name", "device", "produces", "duration_s", "description"]
    assert tuple(table["name"]) == SHIPPED
    rows = table.set_index("name")
    assert rows.loc["v-calibration", "produces"] == "calibration"
    assert rows.loc["j-estimation", "produces"] == "arm-calibration"
    assert rows.loc["v-excitation", "device"] == "sagittal"
    assert rows.loc["j-efficacy", "device"] == "arm"
    # V section 2.1: 20 holds of 5 s, 19 moves of 2 s, after a 3 s approach.
    assert rows.loc["v-calibration", "duration_s"] == 20 * 5 + 19 * 2 + 3
    # J: 27 poses of 6 s holds, 1 s settles, 26 moves of 4 s, after a 10 s approach.
    assert rows.loc["j-sensitivity", "duration_s"] == 27 * 7 + 26 * 4 + 10


def test_session_list_runs_from_the_installed_command():
    command = Path(sys.executable).parent / "armweight"
    done = subprocess.run([str(command), "session", "list"], capture_output=True, text=True,
                          check=False, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    for name in SHIPPED:
        assert name in done.stdout
    assert "V section 2.1" in done.stdout


def test_the_session_group_runs_list_in_process(capsys):
    from armweight.cli import main

    assert main(["session", "list"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split() == ["name", "device", "produces", "duration", "description"]
    assert [line.split()[0] for line in out[1:]] == list(SHIPPED)


# -- V's calibration ---------------------------------------------------------------------------

CALIBRATION = {"poses": 4, "hold_s": 0.5, "move_s": 0.3}


@pytest.fixture(scope="module")
def calibration():
    from armweight.sim.participant import sample_participant
    from armweight.sim.protocols import simulate_calibration

    recording = simulate_calibration(sample_participant(1), n_poses=4, hold_s=0.5, move_s=0.3,
                                     rate_hz=RATE)  # fmt: skip
    segments = compile_protocol("v-calibration", joints=1, rate_hz=RATE, overrides=CALIBRATION)
    return recording, segments


def test_v_calibration_holds_start_where_the_offline_recording_labels_them(calibration):
    recording, segments = calibration
    pose = recording.data["pose"].to_numpy()
    walked = _after_approach(segments)
    assert sum(_periods(s) for s in walked) == len(pose)
    start = 0
    holds = []
    for s in walked:
        if s.phase == "hold":
            # The first period the offline recording labels with this pose, and its length.
            assert np.flatnonzero(pose == s.pose)[0] == start
            assert np.count_nonzero(pose == s.pose) == _periods(s)
            holds.append(s)
        start += _periods(s)
    assert [s.pose for s in holds] == [0, 1, 2, 3]
    np.testing.assert_array_equal(_per_period(walked, "pose"), pose)


def test_v_calibration_poses_and_moves_are_the_offline_ones(calibration):
    from armweight.sim.synthetic import V_CALIBRATION_RANGE_RAD, minimum_jerk

    recording, segments = calibration
    poses = np.linspace(*V_CALIBRATION_RANGE_RAD, 4)
    walked = _after_approach(segments)
    holds = [s for s in walked if s.phase == "hold"]
    assert [s.q_to for s in holds] == [(float(p),) for p in poses]
    assert all(s.controller == "position" and s.reference == "hold" for s in holds)
    assert all(s.cue == CUES["relax"] for s in segments)
    assert segments[0].q_to == (float(poses[0]),) and segments[0].duration_s == 3.0
    q = recording.data["q"].to_numpy()
    start = 0
    for k, s in enumerate(walked):
        n = _periods(s)
        if s.phase == "move":
            assert s.reference == "move" and s.pose == -1
            # From the hold before to the hold after: minimum jerk at the segment's two ends.
            assert s.q_from == walked[k - 1].q_to and s.q_to == walked[k + 1].q_to
            a, b = s.q_from[0], s.q_to[0]
            assert a + (b - a) * minimum_jerk(0.0) == a and a + (b - a) * minimum_jerk(1.0) == b

            # The offline robot tracked that path over these very periods: a few per cent of
            # the move (its lag), and less than against the same path a tenth earlier or later.
            def error(shift, n=n, a=a, b=b, start=start):
                path = a + (b - a) * minimum_jerk((np.arange(1, n + 1) + shift) / n)
                return np.sqrt(np.mean((q[start : start + n] - path) ** 2))

            assert error(0) < 0.03 * abs(b - a)
            assert error(0) < min(error(-n // 10), error(n // 10))
        start += n


# -- V's robot excitation ----------------------------------------------------------------------


def test_v_excitation_table_is_the_offline_reference():
    from armweight.sim.able import AbleRobot
    from armweight.sim.protocols import simulate_robot_excitation

    robot = AbleRobot()
    segments = compile_protocol("v-excitation", joints=1, rate_hz=RATE,
                                overrides={"duration_s": 10, "seed": 3})  # fmt: skip
    approach, excitation = segments
    assert excitation.reference == "table" and excitation.duration_s == 10.0
    # simulate_robot_excitation's own trajectory for seed 3 (its phases: default_rng([3, 4])).
    from armweight.sim.protocols import excitation_trajectory

    q_ref, dq_ref = excitation_trajectory(robot.q_range_rad, np.arange(0.0, 10.0, 1.0 / RATE),
                                          rng=np.random.default_rng([3, 4]))  # fmt: skip
    np.testing.assert_allclose(excitation.table[:, 0], q_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(excitation.table[:, 1], dq_ref, rtol=0, atol=1e-9)
    assert approach.q_to == (q_ref[0],)
    # The offline robot followed this very table, period by period.
    recording = simulate_robot_excitation(robot, duration_s=10.0, rate_hz=RATE, seed=3)
    q = recording.data["q"].to_numpy()
    assert len(q) == len(excitation.table)
    assert np.sqrt(np.mean((q - excitation.table[:, 0]) ** 2)) < 0.01
    # Another seed is another trajectory; the range comes from the robot given.
    other = compile_protocol("v-excitation", joints=1, rate_hz=RATE,
                             overrides={"duration_s": 10, "seed": 4})[1]  # fmt: skip
    assert not np.allclose(other.table, excitation.table)
    narrow = AbleRobot(q_range_rad=(-0.5, 0.5))
    table = compile_protocol("v-excitation", joints=1, rate_hz=RATE, robot=narrow,
                             overrides={"duration_s": 10})[1].table  # fmt: skip
    assert np.isclose(np.abs(table[:, 0]).max(), 0.4)


# -- V's block ---------------------------------------------------------------------------------


def test_v_block_cues_and_labels_follow_the_offline_block():
    from armweight.control import make_law
    from armweight.sim.able import AbleRobot
    from armweight.sim.participant import sample_participant
    from armweight.sim.protocols import V_TARGETS_RAD, nominal_compensation, simulate_block

    robot = AbleRobot()
    law = make_law("transparent", robot={"kind": "robot_dynamics",
                                         **nominal_compensation(robot).to_dict()},
                   torque_limit=robot.torque_limit_Nm)  # fmt: skip
    recording, _ = simulate_block(sample_participant(2), law, robot, law_name="transparent",
                                  n_movements=3, trial_s=0.8, static_hold_s=0.4,
                                  rate_hz=RATE)  # fmt: skip
    segments = compile_protocol("v-block", joints=1, rate_hz=RATE,
                                overrides={"movements": 3, "trial_s": 0.8,
                                           "static_hold_s": "0.4"})  # fmt: skip
    approach, walked = segments[0], _after_approach(segments)
    assert approach.controller == "position" and approach.q_to == (V_TARGETS_RAD["T_mid"],)
    assert all(s.controller == "law" for s in walked)
    assert walked[0].hand_over_s == 1.0 and all(s.hand_over_s == 0.0 for s in walked[1:])
    data = recording.data
    assert sum(_periods(s) for s in walked) == len(data)  # the total duration
    target = data["target"].to_numpy()
    np.testing.assert_array_equal(_per_period(walked, "target"), target)
    np.testing.assert_array_equal(_per_period(walked, "movement"), data["movement"].to_numpy())
    np.testing.assert_array_equal(_per_period(walked, "pose"), data["pose"].to_numpy())
    # The lit LED is the offline target's: 0 T_bot, 1 T_mid, 2 T_up (V section 2.3.1).
    led = {V_TARGETS_RAD["T_bot"]: 0, V_TARGETS_RAD["T_mid"]: 1, V_TARGETS_RAD["T_up"]: 2}
    cues = np.array([CUES["target"] + led[float(t)] for t in target])
    np.testing.assert_array_equal(_per_period(walked, "cue"), cues)


# -- J's protocols -----------------------------------------------------------------------------


@pytest.mark.parametrize("reading", ["vertical-90", "neutral-0"])
def test_j_sensitivity_holds_j_27_poses(reading):
    from armweight.sim.arm_protocols import J_SENSITIVITY_POSES_DEG, anatomical_to_joints

    segments = compile_protocol("j-sensitivity", joints=5, rate_hz=RATE, reading=reading)
    holds = [s for s in segments if s.phase == "hold"]
    assert [s.pose for s in holds] == list(range(1, 28))
    for s in holds:
        expected = anatomical_to_joints(J_SENSITIVITY_POSES_DEG[s.pose - 1], reading=reading)
        np.testing.assert_array_equal(s.q_to, expected)
    assert all(s.cue == CUES["relax"] and s.controller == "position" for s in segments)
    assert segments[1].phase == "settle"  # the approach leads to the first pose's settle
    assert compile_protocol("j-sensitivity", joints=5, rate_hz=RATE,
                            overrides={"poses": 3})[-1].pose == 3  # fmt: skip


def test_j_estimation_follows_the_offline_calibration():
    from armweight.sim.arm_participant import sample_arm_participant
    from armweight.sim.arm_protocols import J_SENSITIVITY_POSES_DEG, simulate_arm_calibration

    overrides = {"hold_s": 0.3, "move_s": 0.3, "settle_s": 0.2}
    segments = compile_protocol("j-estimation", joints=5, rate_hz=RATE, overrides=overrides)
    recording = simulate_arm_calibration(
        sample_arm_participant(0), poses=[J_SENSITIVITY_POSES_DEG[13], J_SENSITIVITY_POSES_DEG[19]],
        labels=[14, 20], rate_hz=RATE, **overrides)  # fmt: skip
    walked = _after_approach(segments)
    np.testing.assert_array_equal(_per_period(walked, "pose"), recording.data["pose"].to_numpy())
    np.testing.assert_allclose([s.q_to for s in walked if s.phase == "hold"],
                               recording.meta.extra["poses_rad"], rtol=0, atol=0)  # fmt: skip


def test_j_efficacy_visits_the_poses_in_the_offline_order():
    from armweight.sim.arm_participant import sample_arm_participant
    from armweight.sim.arm_protocols import J_EFFICACY_POSES_DEG, simulate_efficacy

    poses = dict(list(J_EFFICACY_POSES_DEG.items())[:3])
    recording = simulate_efficacy(sample_arm_participant(0), {"law": lambda q: np.zeros(5)},
                                  poses=poses, hold_s=0.2, move_s=0.2, rest_s=0.1,
                                  rate_hz=RATE, seed=5)  # fmt: skip
    segments = compile_protocol("j-efficacy", joints=5, rate_hz=RATE,
                                overrides={"poses": 3, "seed": 5, "hold_s": 0.2, "move_s": 0.2,
                                           "rest_s": 0.1, "blend_s": 0.25})  # fmt: skip
    pose = recording.data["pose"].to_numpy()
    offline_order = list(dict.fromkeys(int(p) for p in pose if p >= 0))
    passive = [s for s in segments if s.phase == "passive"]
    support = [s for s in segments if s.phase == "support"]
    assert [s.pose for s in passive] == [s.pose for s in support] == offline_order
    targets = np.array(recording.meta.extra["poses_rad"])
    for s in passive:
        assert s.controller == "position" and s.cue == CUES["relax"]
        np.testing.assert_array_equal(s.q_to, targets[s.pose])
    for s in support:
        assert s.controller == "law" and s.cue == CUES["hold"] and s.hand_over_s == 0.25
        assert s.duration_s == 0.2
    # The offline passive condition (code 0) lasts as long.
    condition = recording.data["condition"].to_numpy()
    assert np.count_nonzero(condition == 0) == sum(_periods(s) for s in passive)


# -- Overrides and errors ----------------------------------------------------------------------


def test_overrides_change_the_schedule():
    segments = compile_protocol("v-calibration", joints=1, rate_hz=500.0,
                                overrides=parse_overrides(["poses=5", "hold_s=1.5",
                                                           "approach_s=2"]))  # fmt: skip
    holds = [s for s in segments if s.phase == "hold"]
    assert len(holds) == 5 and all(s.duration_s == 1.5 for s in holds)
    assert segments[0].duration_s == 2.0
    block = compile_protocol("v-block", joints=1, rate_hz=RATE, overrides={"movements": 4})
    assert [s.movement for s in block if s.phase == "movement"] == [0, 1, 2, 3]


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"hold": 2}, "unknown override 'hold' for protocol v-calibration; it takes approach_s"),
        ({"hold_s": "abc"}, "override hold_s must be a number ≥ 0.001, got 'abc'"),
        ({"hold_s": -1.0}, "override hold_s must be a number ≥ 0.001, got -1.0"),
        ({"hold_s": math.nan}, "override hold_s must be a number"),
        ({"poses": 2.5}, "override poses must be a whole number ≥ 4, got 2.5"),
        ({"poses": "3"}, "override poses must be a whole number ≥ 4, got '3'"),
        ({"poses": True}, "override poses must be a whole number"),
    ],
)
def test_bad_overrides_are_one_line(overrides, message):
    with pytest.raises(ArmweightError) as error:
        compile_protocol("v-calibration", joints=1, rate_hz=RATE, overrides=overrides)
    assert message in str(error.value) and "\n" not in str(error.value)


def test_devices_and_durations_the_protocol_cannot_take():
    with pytest.raises(
        ArmweightError, match=r"for a sagittal \(1-joint\) device; this device has 5"
    ):
        compile_protocol("v-block", joints=5, rate_hz=RATE)
    with pytest.raises(ArmweightError, match="for the arm robot's 5 joints; this device has 1"):
        compile_protocol("j-estimation", joints=1, rate_hz=RATE)
    with pytest.raises(ArmweightError, match="override poses must be a whole number ≥ 1 and ≤ 27"):
        compile_protocol("j-sensitivity", joints=5, rate_hz=RATE, overrides={"poses": 28})
    with pytest.raises(ArmweightError, match=r"'hold' lasts 0\.001 s \(hold_s\), less than one"):
        compile_protocol("v-calibration", joints=1, rate_hz=100.0, overrides={"hold_s": 0.001})
    with pytest.raises(ArmweightError, match="KEY=VALUE"):
        parse_overrides(["hold_s"])


def test_unknown_names_and_bad_files_are_one_line(tmp_path):
    with pytest.raises(ArmweightError) as error:
        load_protocol("v-calib")
    assert str(error.value).startswith("unknown protocol 'v-calib'; the shipped protocols are ")
    assert all(name in str(error.value) for name in SHIPPED)
    broken = tmp_path / "broken.toml"
    broken.write_text('name = "x"\nschema = \n', encoding="utf-8")
    with pytest.raises(ArmweightError) as error:
        load_protocol(broken)
    assert str(error.value).startswith(f"{broken}: not valid TOML: ")
    assert "\n" not in str(error.value)
    with pytest.raises(ArmweightError, match="no such protocol file"):
        load_protocol(tmp_path / "missing.toml")


def _variant(tmp_path, old, new):
    shipped = files("armweight") / "data" / "protocols" / "v-calibration.toml"
    path = tmp_path / "variant.toml"
    source = shipped.read_text(encoding="utf-8")
    assert old in source
    path.write_text(source.replace(old, new), encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            'cue = "relax"\n  pose',
            'cue = "shout"\n  pose',
            "steps[1].do[1].cue must be one of none, relax, hold, target, got 'shout'",
        ),
        (
            'duration = "hold_s"',
            'duration = "hold"',
            "steps[1].do[1].duration names no parameter: 'hold'",
        ),
        ('produces = "calibration"', 'produces = "nap"', "produces must be one of calibration"),
        ('device = "sagittal"', 'device = "hand"', "device must be one of sagittal, arm"),
        ("schema = 1", "schema = 2", "schema must be 1, got 2"),
        ("count = ", "counts = ", "poses.counts is not a key of the schema"),
        (
            'phase = "hold"',
            'phase = "hold"\n  hand_over = 1.0',
            'steps[1].do[1].hand_over is only for controller = "law"',
        ),
        ("min = 4,", "min = 40,", "parameters.poses.default is out of its bounds"),
    ],
)
def test_schema_errors_name_the_key(tmp_path, old, new, message):
    path = _variant(tmp_path, old, new)
    with pytest.raises(ArmweightError) as error:
        load_protocol(path)
    assert str(error.value).startswith(f"{path}: ")
    assert message in str(error.value) and "\n" not in str(error.value)


def test_a_users_file_works_as_a_shipped_name(tmp_path):
    copy = _variant(tmp_path, 'name = "v-calibration"', 'name = "my-calibration"')
    mine = load_protocol(str(copy))
    assert isinstance(mine, SessionProtocol) and mine.name == "my-calibration"
    ours = compile_protocol("v-calibration", joints=1, rate_hz=RATE, overrides={"poses": 6})
    theirs = compile_protocol(copy, joints=1, rate_hz=RATE, overrides={"poses": 6})
    assert theirs == ours
    # A protocol of one's own: three angles, a law step at the last one.
    own = tmp_path / "three.toml"
    own.write_text(
        """schema = 1
name = "three-holds"
description = "three holds and a law stretch (a test)"
device = "sagittal"
produces = "calibration"

[parameters]
hold_s = { default = 1.0, min = 0.1, doc = "hold [s]" }

[poses]
angles_deg = [-40.0, 0.0, 20.0]

[[steps]]
phase = "approach"
controller = "position"
reference = "move"
from = "device"
at = "first-pose"
duration = 2.0

[[steps]]
repeat = "poses"

  [[steps.do]]
  phase = "move"
  skip_first = true
  controller = "position"
  reference = "move"
  duration = 0.5

  [[steps.do]]
  phase = "hold"
  controller = "position"
  duration = "hold_s"
  cue = "relax"
  pose = "index"

[[steps]]
phase = "free"
controller = "law"
hand_over = 0.5
duration = 3.0
""",
        encoding="utf-8",
    )
    segments = compile_protocol(own, joints=1, rate_hz=RATE, overrides={"hold_s": 0.25})
    assert [s.phase for s in segments] == ["approach", "hold", "move", "hold", "move", "hold",
                                           "free"]  # fmt: skip
    assert [s.pose for s in segments if s.phase == "hold"] == [0, 1, 2]
    assert segments[4].q_from == (0.0,) and segments[4].q_to == (float(np.deg2rad(20.0)),)
    assert segments[-1].hand_over_s == 0.5 and segments[-1].reference == "none"
