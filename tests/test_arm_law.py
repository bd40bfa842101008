"""V's laws on J's robot (issue 16, part 4): make_arm_law, its feedback and its safety.

References independent of the native core: the model's weight wrenches computed here from the
cuff placements (Pinocchio's Python kinematics), V(13) per joint written out, and, in closed
loop, the physical fact that feedback on the cuffs' wrenches removes the drive's friction.
"""

import json

import numpy as np
import pytest

from armweight import ArmweightError
from armweight.arm import ArmRobot, load_arm_model
from armweight.control.arm import ARM_GAIN_NAMES, make_arm_law

FULL = {"kind": "arm_weight", "method": "full",
        "segments": {"upper_arm": {"mass_kg": 2.1, "com_cuff_m": [0.02, 0.01, -0.05]},
                     "forearm": {"mass_kg": 1.6, "com_cuff_m": [0.05, -0.006, -0.04]}}}  # fmt: skip
Q = np.array([-0.4, 0.9, 0.2, 0.8, 0.1])
DT = 1e-3


def _weight_wrenches(robot, q, share):
    """The Full model's wrenches at the cuffs, by the arm on the robot, times ``share``."""
    out = {}
    for segment, spec in FULL["segments"].items():
        R, _ = robot.placement(q, robot.cuffs[segment])
        force = R.T @ robot.gravity * spec["mass_kg"] * share
        out[segment] = np.r_[force, np.cross(spec["com_cuff_m"], force)]
    return out


def test_feedforward_is_js_compensation_scaled_by_alpha():
    robot = ArmRobot()
    law = make_arm_law("feedforward", arm=FULL, robot=robot, alpha=0.7, rate_limit=1e9)
    tau = law.step(q=Q, dq=np.zeros(5), wrenches=_weight_wrenches(robot, Q, 1.0), dt=DT)
    np.testing.assert_allclose(tau, 0.7 * load_arm_model(FULL, robot=robot).torque(Q), atol=1e-12)
    assert not law.feedback and law.alpha == 0.7


def test_bc_is_v13_per_joint_towards_the_model():
    robot = ArmRobot()
    gains = {"kp": 1.5, "ki": 0.04, "rate_limit": 1e9, "torque_limit": 1e3}
    law = make_arm_law("bc", arm=FULL, robot=robot, **gains)
    target = load_arm_model(FULL, robot=robot).torque(Q)
    # The user holds 40 % of the arm: the cuffs carry 60 % of the model's wrenches.
    wrenches = _weight_wrenches(robot, Q, 0.6)
    integral = np.zeros(5)
    for _ in range(3):
        tau = law.step(q=Q, dq=np.zeros(5), wrenches=wrenches, dt=DT)
        error = target - 0.6 * target  # e = τ̂ − τ_c
        integral += error * DT
        np.testing.assert_allclose(tau, target + 1.5 * error + 0.04 * integral, atol=1e-9)
    np.testing.assert_allclose(law.carried, 0.6 * target, atol=1e-9)
    # The model's wrenches carried in full: no error, the torque is J's alone.
    law.reset()
    tau = law.step(q=Q, dq=np.zeros(5), wrenches=_weight_wrenches(robot, Q, 1.0), dt=DT)
    np.testing.assert_allclose(tau, target, atol=1e-9)


def test_a_bad_reading_holds_then_falls_back_to_zero_and_reset_clears_it():
    law = make_arm_law("bc", arm=FULL, hold_samples=5)
    good = _weight_wrenches(ArmRobot(), Q, 1.0)
    for _ in range(50):
        held = law.step(q=Q, dq=np.zeros(5), wrenches=good, dt=DT)
    bad = {**good, "forearm": np.r_[np.nan, good["forearm"][1:]]}
    for _ in range(5):
        np.testing.assert_array_equal(law.step(q=Q, dq=np.zeros(5), wrenches=bad, dt=DT), held)
        assert law.mode == "holding" and law.reason == "non-finite input"
    law.step(q=Q, dq=np.zeros(5), wrenches=bad, dt=DT)  # a sixth: the fallback, kept
    for _ in range(200):  # to zero, within the rate limit, good readings or not
        tau = law.step(q=Q, dq=np.zeros(5), wrenches=good, dt=DT)
        assert law.mode == "fallback"
    np.testing.assert_array_equal(tau, np.zeros(5))
    law.reset()
    assert law.mode == "normal"
    over = {**good, "upper_arm": np.r_[200.0, good["upper_arm"][1:]]}
    law.step(q=Q, dq=np.zeros(5), wrenches=over, dt=DT)
    assert law.reason == "force at or beyond the sensor range"


def test_feedforward_runs_without_live_cuff_sensors():
    """J's compensation does not read the wrenches: zeros forever (no sensor) are no fault."""
    law = make_arm_law("feedforward", arm=FULL)
    zero = {"upper_arm": np.zeros(6), "forearm": np.zeros(6)}
    for _ in range(600):  # beyond stuck_samples = 250
        tau = law.step(q=Q, dq=np.zeros(5), wrenches=zero, dt=DT)
    assert law.mode == "normal"
    np.testing.assert_allclose(tau, load_arm_model(FULL).torque(Q), atol=1e-12)
    glitch = make_arm_law("bc", arm=FULL)
    glitch.step(q=Q, dq=np.r_[1e300, np.zeros(4)], wrenches=zero, dt=DT)
    assert glitch.reason == "velocity beyond the joint's speed"


def test_make_arm_law_refuses_what_cannot_work():
    with pytest.raises(
        ArmweightError, match="unknown arm law 'pid'; choose one of feedforward, bc"
    ):
        make_arm_law("pid", arm=FULL)
    with pytest.raises(ArmweightError, match=r"unknown option\(s\) \['gain'\]"):
        make_arm_law("bc", arm=FULL, gain=1.0)
    with pytest.raises(ArmweightError, match="arm_weight"):
        make_arm_law("bc", arm={"kind": "feedforward"})
    with pytest.raises(ArmweightError, match=r"^arm settings\.alpha = 1\.5: must be in"):
        make_arm_law("bc", arm=FULL, alpha=1.5)
    with pytest.raises(ArmweightError, match=r"^arm settings\.kp = -1: must be a finite gain"):
        make_arm_law("bc", arm=FULL, kp=-1.0)
    law = make_arm_law("bc", arm=FULL)
    with pytest.raises(ArmweightError, match="wrenches must map 'upper_arm' and 'forearm'"):
        law.step(q=Q, dq=np.zeros(5), wrenches={"upper_arm": np.zeros(6)}, dt=DT)
    with pytest.raises(ArmweightError, match="5 angles"):
        law.step(q=Q[:3], dq=np.zeros(5), wrenches=_weight_wrenches(ArmRobot(), Q, 1.0), dt=DT)
    assert set(ARM_GAIN_NAMES) >= {"kp", "ki", "torque_limit", "rate_limit"}


def test_feedback_removes_the_drives_friction_in_closed_loop():
    """J's efficacy protocol on one pose, a drive with 1.5 N·m of Coulomb friction per joint
    against the study's 0.03 N·m: under J's feedforward, friction takes or gives part of the
    load the user holds; V's feedback on the measured wrenches leaves at most 1 / (1 + k_p) of
    it (a third at k_p = 2, less once the integral acts)."""
    from armweight.analysis import analyze_efficacy
    from armweight.sim.arm_participant import sample_arm_participant
    from armweight.sim.arm_protocols import (
        J_EFFICACY_POSES_DEG,
        efficacy_emg,
        simulate_efficacy,
    )
    from armweight.sim.armin import ExoskeletonDrive

    robot = ArmRobot()
    participant = sample_arm_participant(5001)
    arm = FULL  # a plausible model; what is compared is the drive, not the model
    laws = {name: make_arm_law(name, arm=arm, robot=robot) for name in ("feedforward", "bc")}
    holding = {}
    for friction in (0.03, 1.5):
        rec = simulate_efficacy(participant, laws, robot, poses={"P4": J_EFFICACY_POSES_DEG["P4"]},
                                hold_s=4.0, move_s=1.5, rest_s=1.0, seed=5001,
                                drive=ExoskeletonDrive(frictionloss_Nm=friction))  # fmt: skip
        tables = analyze_efficacy(rec, efficacy_emg(rec, participant, seed=5001), subject="x")
        torques = tables["holding_torques"].set_index("condition")["tau_h_norm_Nm"]
        holding[friction] = torques
    changed = {law: abs(holding[1.5][law] - holding[0.03][law]) for law in laws}
    assert changed["feedforward"] > 0.1  # N·m: the sticky drive matters under feedforward
    assert changed["bc"] < changed["feedforward"] / 3


def test_a_bad_arm_file_is_named_in_its_one_line(tmp_path):
    # Issue 25: "a negative mass: the mass message names no file". The core's message names the
    # field; the Python face puts the file at fault in front of it.
    segments = {"upper_arm": {"mass_kg": -2.1, "com_cuff_m": [0.02, 0.01, -0.05]},
                "forearm": {"mass_kg": 1.6, "com_cuff_m": [0.05, -0.006, -0.04]}}  # fmt: skip
    bad = {"schema_version": 1, "kind": "arm_weight", "method": "full", "provenance": {},
           "segments": segments}  # fmt: skip
    path = tmp_path / "arm.json"
    path.write_text(json.dumps(bad))
    for build in (lambda: make_arm_law("bc", arm=path), lambda: load_arm_model(path)):
        with pytest.raises(ArmweightError) as raised:
            build()
        message = str(raised.value)
        assert message.startswith(f"{path}: ") and "mass_kg = -2.1" in message
        assert "\n" not in message
