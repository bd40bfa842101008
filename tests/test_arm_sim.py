"""The multi-DoF plant (robot from the URDF, human arm, cuffs, sensors) and J's protocols."""

from dataclasses import replace

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from armweight.arm import ArmRobot, SegmentWeightModel, identify_arm, load_arm_model
from armweight.evaluate.holding import holding_torques
from armweight.sim.arm_participant import sample_arm_participant
from armweight.sim.arm_protocols import (
    HUMAN_TORQUE_COLUMNS,
    J_EFFICACY_POSES_DEG,
    J_SENSITIVITY_POSES_DEG,
    anatomical_to_joints,
    anatomical_torques,
    efficacy_emg,
    simulate_arm_calibration,
    simulate_efficacy,
)
from armweight.sim.armin import ArmPlant, CuffCompliance, ExoskeletonDrive, human_geometry
from armweight.sim.emg import ARM_MUSCLES, J_MUSCLES, muscle_activations

ROBOT = ArmRobot()
P2 = anatomical_to_joints(J_EFFICACY_POSES_DEG["P2"])


def _ideal(participant):
    """A participant the J(1)-J(4) model describes exactly: aligned, no passive torques,
    centres of mass on the segment axes."""
    return replace(
        participant,
        shoulder_offset_m=(0.0, 0.0, 0.0),
        elbow_offset_m=0.0,
        shoulder_stiffness_Nm_rad=0.0,
        elbow_stiffness_Nm_rad=0.0,
        pronation_stiffness_Nm_rad=0.0,
        tone_Nm=0.0,
        upper_arm_com_m=(participant.upper_arm_com_m[0], 0.0, 0.0),
        forearm_com_m=(participant.forearm_com_m[0], 0.0, 0.0),
    )


def _true_model(participant):
    """The participant's segments as point masses in the robot's cuff frames."""
    geo = human_geometry(ROBOT, participant, P2)
    com = {}
    for segment, key in (("upper_arm", "upper_arm_com_m"), ("forearm", "forearm_com_m")):
        position, rotation = geo[f"pad_{segment}"]
        com[segment] = rotation.T @ (np.asarray(getattr(participant, key)) - position)
    mass = {"upper_arm": participant.upper_arm_mass_kg, "forearm": participant.forearm_mass_kg}
    return SegmentWeightModel(robot=ROBOT, mass_kg=mass, com_cuff_m=com)


def test_the_j_pose_sets():
    assert len(J_SENSITIVITY_POSES_DEG) == 27
    # J Fig. 2: P1 and P2 are the sensitivity analysis' poses 14 and 20.
    assert J_SENSITIVITY_POSES_DEG[13] == J_EFFICACY_POSES_DEG["P1"]
    assert J_SENSITIVITY_POSES_DEG[19] == J_EFFICACY_POSES_DEG["P2"]
    lo, hi = ROBOT.model.lowerPositionLimit, ROBOT.model.upperPositionLimit
    for pose in J_SENSITIVITY_POSES_DEG:
        q = anatomical_to_joints(pose)
        assert np.all(q >= lo) and np.all(q <= hi)


@pytest.mark.parametrize("seed", range(3))
def test_the_generated_robot_has_the_urdfs_gravity_torques(seed):
    q = np.random.default_rng(seed).uniform(-1.0, 1.0, 5) + np.array([0, 0, 0, 1.2, 0])
    plant = ArmPlant(ROBOT, sample_arm_participant(0), strap_pose=P2)
    plant.data.qpos[plant._robot_qpos] = q
    plant.data.qvel[:] = 0.0
    mujoco.mj_forward(plant.model, plant.data)
    model = pin.Model(ROBOT.model)
    model.gravity.linear = ROBOT.gravity
    expected = pin.computeGeneralizedGravity(model, model.createData(), q)
    # The cuff bodies (1 mg each) are the only difference.
    np.testing.assert_allclose(plant.data.qfrc_bias[plant._robot_dof], expected, atol=1e-4)


def test_the_sensors_give_the_users_wrench_on_the_robot():
    """Static balance of the robot: motor torque − robot gravity = −Σ ᶜJᵀ ᶜw (J(6))."""
    from armweight.sim.arm_protocols import _Session

    participant = sample_arm_participant(4)
    session = _Session(ROBOT, participant, strap_pose=P2, rate_hz=1000.0, seed=0)
    session.plant = ArmPlant(ROBOT, participant, strap_pose=P2,
                             drive=ExoskeletonDrive(frictionloss_Nm=0.0))  # fmt: skip
    session.human.relax()
    session.run(3.0)
    q = session.plant.q
    tau_motor = session.rows[-1][2]
    wrenches = session.plant.wrenches()
    load = sum(ROBOT.jacobian(q, ROBOT.cuffs[s]).T @ wrenches[s] for s in wrenches)
    residual = tau_motor - session.gravity(q) + load
    assert np.max(np.abs(residual)) < 0.02 * np.max(np.abs(load))
    # The relaxed arm pushes the cuffs down: by the user on the robot, in the base frame.
    down = sum(ROBOT.placement(q, ROBOT.cuffs[s])[0] @ wrenches[s][:3] for s in wrenches)[2]
    assert down < -0.5 * participant.arm_mass_kg * 9.81


def _exact_support_residual(cuff):
    participant = _ideal(sample_arm_participant(2))
    model = _true_model(participant)
    rec = simulate_efficacy(participant, {"exact": model.torque},
                            poses={"P2": J_EFFICACY_POSES_DEG["P2"]}, hold_s=9.0,
                            move_s=1.0, rest_s=1.0, cuff=cuff)  # fmt: skip
    return holding_torques(rec).set_index("condition")["tau_h_norm_Nm"]


def test_an_exactly_modelled_arm_needs_no_holding_torque_in_rigid_cuffs():
    """With the participant's own segments as the model, support leaves only what the cuffs'
    compliance shifts (the arm sags in its cuffs): the residual shrinks with their stiffness."""
    soft = _exact_support_residual(CuffCompliance())
    stiff_cuff = CuffCompliance(axial_N_m=6000.0, transverse_N_m=40000.0, twist_Nm_rad=15.0,
                                bend_Nm_rad=200.0)  # fmt: skip
    stiff = _exact_support_residual(stiff_cuff)
    assert soft["active"] > 5.0 and soft["passive"] < 0.01 * soft["active"]
    assert soft["exact"] < 0.06 * soft["active"]
    # Ten times stiffer cuffs: the residual falls at least threefold, towards zero.
    assert stiff["exact"] < soft["exact"] / 3
    assert stiff["exact"] < 0.02 * stiff["active"]


def test_calibration_recording_feeds_every_method():
    participant = sample_arm_participant(1)
    poses = [J_EFFICACY_POSES_DEG["P1"], J_EFFICACY_POSES_DEG["P2"]]
    calib = simulate_arm_calibration(participant, poses=poses, hold_s=1.5, move_s=1.0)
    d = calib.data
    for cuff in ("ua_cuff", "fa_cuff"):
        assert {f"{cuff}_{a}" for a in ("fx", "fy", "fz", "tx", "ty", "tz")} <= set(d)
    assert sorted(set(d["pose"])) == [-1, 0, 1]
    held = d[d["pose"] == 1][[f"q_{j}" for j in ROBOT.joint_names]].mean().to_numpy()
    np.testing.assert_allclose(held, anatomical_to_joints(poses[1]), atol=1e-4)
    for method in ("average", "full", "equilibrium"):
        fit = identify_arm(calib, ROBOT, method=method, height_m=participant.height_m,
                           mass_kg=participant.body_mass_kg, sex=participant.sex)  # fmt: skip
        assert np.all(np.isfinite(load_arm_model(fit.to_params(), robot=ROBOT).torque(held)))


def test_anatomical_split_of_the_shoulder_torque():
    # Upper arm horizontal, forward (+x): elevation lifts it, about −y.
    R = np.eye(3)
    np.testing.assert_allclose(anatomical_torques(R, [0, -2.0, 0], 0.5, 0.1),
                               [0, 2.0, 0, 0.5, 0.1], atol=1e-12)  # fmt: skip
    # Internal rotation of a right arm is about −x (the forearm turns towards the midline).
    np.testing.assert_allclose(anatomical_torques(R, [-1.0, 0, 0], 0, 0)[:3], [0, 0, 1.0],
                               atol=1e-12)  # fmt: skip
    # Arm 40° below the horizontal: each component is the projection on its axis (Jᵀτ), so a
    # torque of vertical forces (horizontal vector) has no horizontal-adduction component.
    c, s_ = np.cos(0.7), np.sin(0.7)
    R = np.array([[c, 0, s_], [0, 1, 0], [-s_, 0, c]])  # x axis points forward and down
    parts = anatomical_torques(R, R.T @ np.array([1.0, 0.0, 0.0]), 0, 0)[:3]
    a = R[:, 0]
    elevation = np.cross(a, [0, 0, 1]) / np.linalg.norm(np.cross(a, [0, 0, 1]))
    np.testing.assert_allclose(parts, [0.0, elevation[0], -a[0]], atol=1e-12)
    # The virtual work of a small rotation about each anatomical axis is that component.
    torque = np.array([0.3, -1.2, 0.4])
    for axis, value in zip(([0, 0, 1.0], elevation, -a), anatomical_torques(R, R.T @ torque,
                           0, 0)[:3], strict=True):  # fmt: skip
        assert value == pytest.approx(float(np.dot(torque, axis)), abs=1e-12)


def test_each_pose_of_the_efficacy_protocol_is_held_where_it_is_labelled():
    """Whatever the random order of the poses (here it does not start at the first)."""
    participant = sample_arm_participant(3)
    poses = {k: J_EFFICACY_POSES_DEG[k] for k in ("P1", "P2", "P3")}
    rng = np.random.default_rng([3, 11])
    assert rng.permutation(3)[0] != 0  # the order simulate_efficacy draws for seed 3
    rec = simulate_efficacy(participant, {}, poses=poses, hold_s=1.5, move_s=1.0, rest_s=0.5,
                            seed=3)  # fmt: skip
    d = rec.data
    q_cols = [f"q_{j}" for j in ROBOT.joint_names]
    for index, name in enumerate(poses):
        held = d[(d["pose"] == index) & (d["condition"] == 0)][q_cols].mean().to_numpy()
        np.testing.assert_allclose(held, anatomical_to_joints(poses[name]), atol=3e-3)


def test_static_optimisation_produces_the_torque():
    R = np.array(list(ARM_MUSCLES.values())).T
    for torque in ([0.5, 8.0, 0.3, 3.0], [-1.0, -3.0, 0.5, -2.0], [2.0, 12.0, -1.0, 6.0]):
        a = muscle_activations(torque)
        np.testing.assert_allclose(R @ a, torque, atol=0.05)
        assert np.all(a >= 0)


def test_efficacy_emg_and_holding_torques_have_one_row_per_pose_and_condition():
    participant = sample_arm_participant(3)
    poses = {k: J_EFFICACY_POSES_DEG[k] for k in ("P1", "P4")}
    model = _true_model(participant)
    rec = simulate_efficacy(participant, {"model": model.torque}, poses=poses, hold_s=3.0,
                            move_s=1.0, rest_s=0.5)  # fmt: skip
    table = holding_torques(rec)
    assert len(table) == 2 * 3 and set(table["condition"]) == {"passive", "active", "model"}
    assert set(HUMAN_TORQUE_COLUMNS) <= set(table)
    emg = efficacy_emg(rec, participant)
    assert {f"emg_{m}" for m in J_MUSCLES} <= set(emg.data)
    active = emg.data[emg.data["condition"] == 1]["emg_anterior_deltoid"].std()
    passive = emg.data[emg.data["condition"] == 0]["emg_anterior_deltoid"].std()
    assert active > 3 * passive
