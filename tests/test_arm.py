"""Multi-DoF robot model (URDF through Pinocchio) and the Average method J(1)–J(2)."""

import numpy as np
import pytest

from armweight import ArmweightError
from armweight.arm import ArmRobot, SegmentWeightModel, average_segments, default_device

ROBOT = ArmRobot()
RNG = np.random.default_rng(0)
POSES = [RNG.uniform([-1, -1, -1, 0.2, -1], [1, 1, 1, 2.0, 1]) for _ in range(6)]


def _skew_inverse(S):
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


@pytest.mark.parametrize("frame", ["ua_cuff", "fa_cuff", "fa_segment"])
@pytest.mark.parametrize("q", POSES[:3])
def test_frame_jacobians_match_finite_differences_of_the_kinematics(frame, q):
    J = ROBOT.jacobian(q, frame, local=True)
    R, _ = ROBOT.placement(q, frame)
    numeric = np.zeros_like(J)
    h = 1e-6
    for i in range(ROBOT.nq):
        dq = np.zeros(ROBOT.nq)
        dq[i] = h
        (R_p, p_p), (R_m, p_m) = ROBOT.placement(q + dq, frame), ROBOT.placement(q - dq, frame)
        numeric[:3, i] = R.T @ (p_p - p_m) / (2 * h)  # linear velocity in the frame
        numeric[3:, i] = _skew_inverse(R.T @ (R_p - R_m) / (2 * h))  # angular, in the frame
    np.testing.assert_allclose(J, numeric, atol=1e-7)
    # The world-aligned Jacobian is the same twist in base axes.
    J0 = ROBOT.jacobian(q, frame, local=False)
    np.testing.assert_allclose(J0[:3], R @ J[:3], atol=1e-12)
    np.testing.assert_allclose(J0[3:], R @ J[3:], atol=1e-12)


def test_de_leva_values_are_the_published_ones():
    seg = average_segments(1.741, 73.0, "male")
    # de Leva 1996 Table 4 (male): upper arm 2.71 % of body mass, CoM 57.72 % of its length
    # from the shoulder joint centre; mean length 281.7 mm at the mean stature 1741 mm.
    assert seg["upper_arm"].mass_kg == pytest.approx(0.0271 * 73.0)
    assert seg["upper_arm"].length_m == pytest.approx(0.2817)
    assert seg["upper_arm"].com_m == pytest.approx(0.5772 * 0.2817)
    # Forearm 1.62 %, CoM 45.74 % from the elbow; hand 0.61 %, CoM 79.00 % from the wrist
    # towards MET3 (86.2 mm), in line with the 268.9 mm forearm.
    m_fa, m_hd = 0.0162 * 73.0, 0.0061 * 73.0
    com = (m_fa * 0.4574 * 0.2689 + m_hd * (0.2689 + 0.79 * 0.0862)) / (m_fa + m_hd)
    assert seg["forearm"].mass_kg == pytest.approx(m_fa + m_hd)
    assert seg["forearm"].com_m == pytest.approx(com)


def test_measured_lengths_replace_the_scaled_ones():
    seg = average_segments(1.60, 60.0, "female", upper_arm_length_m=0.30)
    # de Leva 1996 Table 4 (female): upper arm CoM at 57.54 % from the shoulder.
    assert seg["upper_arm"].com_m == pytest.approx(0.5754 * 0.30)


@pytest.mark.parametrize("q", POSES)
def test_average_torque_is_the_gradient_of_the_modelled_arms_potential(q):
    model = SegmentWeightModel.from_segments(ROBOT, average_segments(1.76, 70.7, "male"))
    h = 1e-6
    gradient = np.array([
        (model.potential_energy(q + h * e) - model.potential_energy(q - h * e)) / (2 * h)
        for e in np.eye(ROBOT.nq)
    ])  # fmt: skip
    np.testing.assert_allclose(model.torque(q), gradient, atol=1e-6)


def test_average_places_the_centre_of_mass_on_the_segment_axis():
    seg = average_segments(1.76, 70.7, "male")
    model = SegmentWeightModel.from_segments(ROBOT, seg)
    for name, frame in ROBOT.segments.items():
        for q in POSES[:3]:
            R_s, p_s = ROBOT.placement(q, frame)
            R_c, p_c = ROBOT.placement(q, ROBOT.cuffs[name])
            point = p_c + R_c @ model.com_cuff_m[name]
            np.testing.assert_allclose(R_s.T @ (point - p_s), [seg[name].com_m, 0, 0], atol=1e-12)


def test_support_levels_scale_each_segment():
    model = SegmentWeightModel.from_segments(ROBOT, average_segments(1.76, 70.7, "male"))
    q = POSES[0]
    full = model.torque(q)
    model.support = {"upper_arm": 0.0, "forearm": 1.0}
    forearm_only = model.torque(q)
    model.support = {"upper_arm": 1.0, "forearm": 0.0}
    np.testing.assert_allclose(forearm_only + model.torque(q), full, atol=1e-12)


def test_device_file_errors_name_the_problem(tmp_path):
    urdf, _ = default_device()
    bad = tmp_path / "dev.toml"
    bad.write_text('[cuffs]\nupper_arm = "ua_cuff"\nforearm = "no_such_link"\n'
                   '[segments]\nupper_arm = "ua_segment"\nforearm = "fa_segment"\n')  # fmt: skip
    with pytest.raises(ArmweightError, match="'no_such_link' is not a frame"):
        ArmRobot(urdf, bad)
    bad.write_text("[cuffs\n")
    with pytest.raises(ArmweightError, match="not a valid TOML"):
        ArmRobot(urdf, bad)
    with pytest.raises(ArmweightError, match="no such URDF"):
        ArmRobot(tmp_path / "missing.urdf", bad)
    crossed = tmp_path / "crossed.toml"
    crossed.write_text(
        '[cuffs]\nupper_arm = "fa_cuff"\nforearm = "fa_cuff"\n'
        '[segments]\nupper_arm = "ua_segment"\nforearm = "fa_segment"\n'
    )
    with pytest.raises(ArmweightError, match="not on the same body"):
        SegmentWeightModel.from_segments(ArmRobot(urdf, crossed), average_segments(1.7, 70, "male"))


def test_the_shipped_robot_has_the_five_armin_joints():
    assert ROBOT.joint_names == [
        "shoulder_abduction", "shoulder_elevation", "shoulder_rotation", "elbow_flexion",
        "pronation",
    ]  # fmt: skip
    with pytest.raises(ArmweightError, match="5 joint angles"):
        ROBOT.placement([0.0, 0.0], "ua_cuff")
