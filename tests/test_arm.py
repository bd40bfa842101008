"""Multi-DoF robot model (URDF through Pinocchio) and the Average method J(1)–J(2)."""

import numpy as np
import pytest

from armweight import ArmweightError, IdentificationError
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


# ------------------------------------------------------------------------------ Full, Equilibrium

from armweight.arm.calibrated import fit_equilibrium, fit_full, measured_torque  # noqa: E402

TRUE = SegmentWeightModel(
    robot=ROBOT,
    mass_kg={"upper_arm": 2.05, "forearm": 1.62},
    com_cuff_m={"upper_arm": np.array([0.02, 0.01, -0.05]),
                "forearm": np.array([0.05, -0.006, -0.04])},
)  # fmt: skip
PAIR = [np.array([0.2, 0.3, -0.4, 1.0, 0.5]), np.array([-0.3, 0.8, 0.6, 0.5, -0.4])]


def _noisy_wrenches(model, poses, rng, force_sd=0.1, torque_sd=0.01):
    return [
        {s: model.cuff_wrench(q, s)
            + np.r_[rng.normal(0, force_sd, 3), rng.normal(0, torque_sd, 3)]
         for s in ("upper_arm", "forearm")}
        for q in poses
    ]  # fmt: skip


@pytest.mark.parametrize("seed", range(5))
def test_full_recovers_mass_and_centre_of_mass_from_two_poses(seed):
    rng = np.random.default_rng(seed)
    fit = fit_full(ROBOT, PAIR, _noisy_wrenches(TRUE, PAIR, rng))
    for s in ("upper_arm", "forearm"):
        assert fit.mass_kg[s] == pytest.approx(TRUE.mass_kg[s], rel=0.01)
        assert np.linalg.norm(fit.com_cuff_m[s] - TRUE.com_cuff_m[s]) < 0.002
        assert fit.rank[s] == 4


@pytest.mark.parametrize("q", POSES)
def test_full_torque_is_the_gradient_of_the_fitted_arms_potential(q):
    # A Full model: 3-D centres of mass off the segment axes, fitted from noisy wrenches.
    fit = fit_full(ROBOT, PAIR, _noisy_wrenches(TRUE, PAIR, np.random.default_rng(9)))
    model = fit.model(ROBOT)
    h = 1e-6
    gradient = np.array([
        (model.potential_energy(q + h * e) - model.potential_energy(q - h * e)) / (2 * h)
        for e in np.eye(ROBOT.nq)
    ])  # fmt: skip
    np.testing.assert_allclose(model.torque(q), gradient, atol=1e-6)


def test_full_compensation_cancels_the_weight_it_was_fitted_on():
    fit = fit_full(ROBOT, PAIR, _noisy_wrenches(TRUE, PAIR, np.random.default_rng(0), 0, 0))
    for q in POSES:
        weight = sum(ROBOT.jacobian(q, ROBOT.cuffs[s]).T @ TRUE.cuff_wrench(q, s)
                     for s in ("upper_arm", "forearm"))  # fmt: skip
        np.testing.assert_allclose(fit.model(ROBOT).torque(q) + weight, 0.0, atol=1e-9)


def test_a_pose_pair_that_does_not_turn_gravity_is_refused():
    # Horizontal abduction turns the arm about the vertical: gravity is the same in the cuffs.
    turned = PAIR[0] + np.array([0.7, 0, 0, 0, 0])
    with pytest.raises(IdentificationError, match="do not determine"):
        fit_full(ROBOT, [PAIR[0], turned], _noisy_wrenches(TRUE, [PAIR[0], turned],
                                                           np.random.default_rng(1)))  # fmt: skip
    with pytest.raises(IdentificationError, match="at least two poses"):
        fit_full(ROBOT, PAIR[:1], _noisy_wrenches(TRUE, PAIR[:1], np.random.default_rng(1)))


def _vertical_wrenches(q, forces):
    out = {}
    for s, f in forces.items():
        R, _ = ROBOT.placement(q, ROBOT.cuffs[s])
        out[s] = np.r_[R.T @ np.array([0.0, 0.0, -f]), 0.0, 0.0, 0.0]
    return out


@pytest.mark.parametrize("seed", range(5))
def test_equilibrium_recovers_the_support_forces(seed):
    rng = np.random.default_rng(seed)
    forces = {"upper_arm": 11.0, "forearm": 8.5}
    q = np.array([0.0, -0.8, 0.0, 0.8, 0.0])  # upper arm down 46°, forearm forward: J's kind
    wrenches = _vertical_wrenches(q, forces)
    # A 6-axis sensor of the ATI Mini45 class: about 0.02 N and 0.002 N·m of noise.
    wrenches = {s: w + np.r_[rng.normal(0, 0.02, 3), rng.normal(0, 0.002, 3)]
                for s, w in wrenches.items()}  # fmt: skip
    fit = fit_equilibrium(ROBOT, q, wrenches)
    for s, f in forces.items():
        assert fit.support_N[s] == pytest.approx(f, rel=0.01)
    # J(7): at the calibration pose the compensation cancels the measured torques.
    np.testing.assert_allclose(fit.torque(ROBOT, q) + measured_torque(ROBOT, q, wrenches),
                               fit.residual_Nm, atol=1e-9)  # fmt: skip
    assert fit.weights.max() == 1.0 and fit.weights.min() >= 0.0


def test_equilibrium_refuses_cuffs_that_act_alike(tmp_path):
    # Both "cuffs" at the same frame: their support forces cannot be told apart.
    urdf, _ = default_device()
    same = tmp_path / "same.toml"
    same.write_text(
        '[cuffs]\nupper_arm = "fa_cuff"\nforearm = "fa_cuff"\n'
        '[segments]\nupper_arm = "ua_segment"\nforearm = "fa_segment"\n'
    )
    robot = ArmRobot(urdf, same)
    q = np.array([0.0, -0.8, 0.0, 0.8, 0.0])
    wrenches = {s: np.r_[0.0, 0.0, -10.0, 0.0, 0.0, 0.0] for s in ("upper_arm", "forearm")}
    with pytest.raises(IdentificationError, match="rank-deficient"):
        fit_equilibrium(robot, q, wrenches)


def test_winter_values_are_the_published_ones():
    seg = average_segments(1.80, 80.0, "male", table="winter")
    # Winter 2009 Table 4.1: upper arm 0.028 of body mass, CoM 0.436 from the shoulder; length
    # 0.186 H (Fig. 4.1). Forearm and hand 0.022, CoM 0.682 of the forearm (0.146 H) from the
    # elbow.
    assert seg["upper_arm"].mass_kg == pytest.approx(0.028 * 80.0)
    assert seg["upper_arm"].com_m == pytest.approx(0.436 * 0.186 * 1.80)
    assert seg["forearm"].mass_kg == pytest.approx(0.022 * 80.0)
    assert seg["forearm"].com_m == pytest.approx(0.682 * 0.146 * 1.80)


def test_winters_combined_forearm_and_hand_agrees_with_its_parts():
    # An independent check of the table: composing Winter's forearm (0.016 at 0.430) and hand
    # (0.006 at 0.506 of 0.108 H beyond the wrist) gives the combined entry within 1 %.
    from armweight.models.anthropometry import WINTER_2009

    fa, hd, both = (WINTER_2009[k] for k in ("forearm", "hand", "forearm_hand"))
    L_fa, L_hd = fa.mean_length_m, hd.mean_length_m
    com = (fa.mass_fraction * fa.com_fraction * L_fa
           + hd.mass_fraction * (L_fa + hd.com_fraction * L_hd)) / (fa.mass_fraction
                                                                   + hd.mass_fraction)  # fmt: skip
    assert fa.mass_fraction + hd.mass_fraction == pytest.approx(both.mass_fraction)
    assert com / L_fa == pytest.approx(both.com_fraction, rel=0.01)


def test_the_two_tables_differ_where_the_literature_says():
    # Winter 2009 Table 4.1 puts the upper-arm CoM at 43.6 % of its length from the shoulder,
    # de Leva 1996 Table 4 (male) at 57.72 %: each table keeps its own convention.
    de_leva = average_segments(1.741, 73.0, "male")
    winter = average_segments(1.741, 73.0, "male", table="winter")
    ratio_dl = de_leva["upper_arm"].com_m / de_leva["upper_arm"].length_m
    ratio_w = winter["upper_arm"].com_m / winter["upper_arm"].length_m
    assert ratio_dl - ratio_w == pytest.approx(0.5772 - 0.436)


# ------------------------------------------------------------------------------ files

import json  # noqa: E402

import pandas as pd  # noqa: E402

from armweight.arm import identify_arm, load_arm_model, wrench_columns  # noqa: E402
from armweight.io import Recording, RecordingMeta, read_params, write_params  # noqa: E402


def _multidof_calibration(model, poses, seed=0, hold_s=2.0, rate=200.0):
    rng = np.random.default_rng(seed)
    rows = []
    for label, q in enumerate(poses):
        for k in range(round(hold_s * rate)):
            row = {"t": (label * hold_s) + k / rate, "pose": label}
            row.update({f"q_{j}": v for j, v in zip(ROBOT.joint_names, q, strict=True)})
            for s in ("upper_arm", "forearm"):
                w = model.cuff_wrench(q, s) + np.r_[rng.normal(0, 0.3, 3), rng.normal(0, 0.03, 3)]
                row.update(dict(zip(wrench_columns(ROBOT.cuffs[s]), w, strict=True)))
            rows.append(row)
    data = pd.DataFrame(rows)
    data["t"] = np.arange(len(data)) / rate
    return Recording(data=data, meta=RecordingMeta(sample_rate_hz=rate))


def test_identify_arm_and_load_arm_model_round_trip(tmp_path):
    rec = _multidof_calibration(TRUE, [*PAIR, np.array([0.0, -0.8, 0.0, 0.8, 0.0])])
    full = identify_arm(rec, ROBOT, method="full").to_params()
    assert full["segments"]["forearm"]["mass_kg"] == pytest.approx(1.62, rel=0.01)
    full.update({"schema_version": 1, "provenance": {}})
    path = write_params(tmp_path / "arm.json", full)
    loaded = load_arm_model(path)
    q = POSES[1]
    fitted = SegmentWeightModel(
        robot=ROBOT,
        mass_kg={s: full["segments"][s]["mass_kg"] for s in ("upper_arm", "forearm")},
        com_cuff_m={
            s: np.array(full["segments"][s]["com_cuff_m"]) for s in ("upper_arm", "forearm")
        },
    )
    np.testing.assert_allclose(loaded.torque(q), fitted.torque(q), atol=1e-12)
    assert json.loads(path.read_text())["kind"] == "arm_weight"
    assert read_params(path, kind="arm_weight")["method"] == "full"

    average = identify_arm(
        rec, ROBOT, method="average", height_m=1.76, mass_kg=70.7, sex="male"
    ).to_params()
    assert set(average["segments"]["upper_arm"]) >= {"mass_kg", "com_m", "length_m"}
    assert average["table"] == "de Leva 1996 Table 4 (male)"
    equilibrium = identify_arm(rec, ROBOT, method="equilibrium", poses=[2]).to_params()
    assert set(equilibrium["support_N"]) == {"upper_arm", "forearm"}
    # The support forces hold the calibration pose: its residual is the smallest.
    assert np.argmin(equilibrium["residual_rms_Nm"]) == 2


@pytest.mark.parametrize(
    ("method", "options"),
    [
        ("average", {"height_m": 1.76, "mass_kg": 70.7, "sex": "female", "table": "winter"}),
        ("full", {}),
        ("equilibrium", {"poses": [2]}),
    ],
)
def test_arm_identification_round_trips_through_the_arm_weight_file(tmp_path, method, options):
    rec = _multidof_calibration(TRUE, [*PAIR, np.array([0.0, -0.8, 0.0, 0.8, 0.0])])
    fit = identify_arm(rec, ROBOT, method=method, **options)
    params = fit.to_params()
    assert fit.to_params() == params and fit.to_params() is not params  # a new dict each call
    path = write_params(tmp_path / "arm.json", {**params, "schema_version": 1, "provenance": {}})
    read = read_params(path, kind="arm_weight")
    assert {key: read[key] for key in params} == params
    # The attributes are the file's values.
    segments = ("upper_arm", "forearm")
    assert (fit.method, list(fit.joints)) == (read["method"], read["joints"])
    assert list(fit.residual_rms_Nm) == read["residual_rms_Nm"]
    assert read["support"] == dict.fromkeys(segments, 1.0)
    if method == "equilibrium":
        assert fit.support_N == read["support_N"]
        assert fit.weights.tolist() == read["weights"]
        assert list(fit.poses_used) == read["poses_used"] == [2]
        assert fit.condition_number > 1.0 and "condition_number" not in read
        assert fit.mass_kg is None and fit.com_cuff_m is None and "segments" not in read
    else:
        for s in segments:
            assert fit.mass_kg[s] == read["segments"][s]["mass_kg"]
            assert fit.com_cuff_m[s].tolist() == read["segments"][s]["com_cuff_m"]
        assert fit.support_N is None and "support_N" not in read
    if method == "full":
        assert fit.condition_number == read["condition_number"]
        assert list(fit.poses_used) == read["poses_used"] == [0, 1]
        assert fit.rank == dict.fromkeys(segments, 4)
    if method == "average":
        assert fit.table == read["table"] == "Winter 2009 Table 4.1"
        assert fit.subject == read["subject"] == {"height_m": 1.76, "mass_kg": 70.7,
                                                  "sex": "female"}  # fmt: skip
        for s, seg in fit.segments.items():
            assert (seg.mass_kg, seg.com_m, seg.length_m) == tuple(
                read["segments"][s][k] for k in ("mass_kg", "com_m", "length_m")
            )
        assert fit.poses_used is None and "poses_used" not in read
    # The file loads as the model fitted.
    q = POSES[1]
    np.testing.assert_array_equal(
        load_arm_model(path, robot=ROBOT).torque(q), load_arm_model(params, robot=ROBOT).torque(q)
    )


def test_a_multidof_calibration_without_wrench_columns_is_refused():
    rec = _multidof_calibration(TRUE, PAIR)
    broken = Recording(data=rec.data.drop(columns=["fa_cuff_tz"]), meta=rec.meta)
    with pytest.raises(ArmweightError, match="fa_cuff_tz"):
        identify_arm(broken, ROBOT, method="full")


def test_identify_arm_cli(tmp_path, capsys):
    from armweight.cli import main
    from armweight.io import write_recording

    rec = _multidof_calibration(TRUE, [*PAIR, np.array([0.0, -0.8, 0.0, 0.8, 0.0])])
    calib = write_recording(rec, tmp_path / "calib.parquet")
    out = tmp_path / "arm.json"
    assert main(["identify-arm", str(calib), "--method", "full", "--out", str(out)]) == 0
    assert "forearm" in capsys.readouterr().out
    model = load_arm_model(out)
    assert model.method == "full" and model.torque(POSES[0]).shape == (5,)
    bad = tmp_path / "bad.toml"
    bad.write_text('[cuffs]\nupper_arm = "nope"\nforearm = "fa_cuff"\n'
                   '[segments]\nupper_arm = "ua_segment"\nforearm = "fa_segment"\n')  # fmt: skip
    argv = ["identify-arm", str(calib), "--method", "full", "--device", str(bad)]
    assert main(argv) == 2
    assert "'nope' is not a frame" in capsys.readouterr().err
    assert main(["identify-arm", str(calib), "--method", "average"]) == 2
    assert "--height-m" in capsys.readouterr().err


def test_sensitivity_analysis_over_poses_and_pairs():
    from armweight.arm.sensitivity import sensitivity_analysis

    poses = [
        PAIR[0],
        PAIR[1],
        np.array([0.0, -0.8, 0.0, 0.8, 0.0]),
        np.array([0.4, 0.2, 0.3, 1.4, -0.2]),
        np.array([-0.5, 0.5, -0.2, 0.6, 0.3]),
        PAIR[0] + np.array([0.7, 0, 0, 0, 0]),
    ]  # the last only turns about the vertical
    rec = _multidof_calibration(TRUE, poses, hold_s=4.0)
    result = sensitivity_analysis(rec, ROBOT)
    table = result.estimates
    assert (table["method"] == "equilibrium").sum() == 6
    assert (table["method"] == "full").sum() == 15  # (6 choose 2), J: 351 for 27
    # The pair (0, 5) does not turn gravity in the cuffs: singular, kept and marked.
    assert bool(table.loc[table["poses"] == "0,5", "singular"].iloc[0])
    full = table[(table["method"] == "full") & ~table["singular"]]
    # Model-consistent data: every pair finds the true weight, m g, within sensor noise.
    np.testing.assert_allclose(full["f_forearm_N"], 1.62 * 9.80665, rtol=0.03)
    assert full["temporal_sd_forearm_N"].max() < 0.5
    summary = result.summary.set_index("method")
    for method, group in table.groupby("method"):
        # A best estimate exists only among those within δ_f, and then exactly one.
        within = int(group["within_delta"].sum())
        assert summary.loc[method, "n_within_delta"] == within
        assert group["best"].sum() == (1 if within else 0)
        assert not (group["best"] & ~group["within_delta"]).any()
    full_best = table[(table["method"] == "full") & table["best"]]
    assert summary.loc["full", "best_poses"] == full_best["poses"].iloc[0]
    assert summary.loc["full", "n_singular"] >= 1
    assert summary.loc["full", "spatial_sd_forearm_N"] < 0.3


def test_sensitivity_cli_writes_a_table_and_a_figure(tmp_path, capsys):
    from armweight.cli import main
    from armweight.io import write_recording

    poses = [PAIR[0], PAIR[1], np.array([0.0, -0.8, 0.0, 0.8, 0.0]),
             np.array([0.4, 0.2, 0.3, 1.4, -0.2])]  # fmt: skip
    calib = write_recording(_multidof_calibration(TRUE, poses, hold_s=3.0),
                            tmp_path / "calib.parquet")  # fmt: skip
    out, figure = tmp_path / "sens.csv", tmp_path / "sens.png"
    argv = ["sensitivity", str(calib), "--out", str(out), "--figure", str(figure)]
    assert main(argv) == 0
    table = pd.read_csv(out)
    assert len(table) == 4 + 6
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "equilibrium" in capsys.readouterr().out


def test_identify_arm_support_levels(tmp_path, capsys):
    from armweight.cli import main
    from armweight.io import write_recording

    rec = _multidof_calibration(TRUE, [*PAIR, np.array([0.0, -0.8, 0.0, 0.8, 0.0])])
    calib = write_recording(rec, tmp_path / "calib.parquet")
    full, half = tmp_path / "full.json", tmp_path / "half.json"
    base = ["identify-arm", str(calib), "--method", "full"]
    assert main([*base, "--out", str(full)]) == 0
    assert main([*base, "--support-forearm", "0.5", "--out", str(half)]) == 0
    assert json.loads(half.read_text())["support"] == {"upper_arm": 1.0, "forearm": 0.5}
    q = POSES[2]
    forearm_only = load_arm_model(full).torque(q) - load_arm_model(half).torque(q)
    # Half the forearm's torque is what the forearm level takes away (the model is linear in it).
    forearm_half = {**json.loads(full.read_text()), "support": {"upper_arm": 0.0, "forearm": 0.5}}
    np.testing.assert_allclose(forearm_only, load_arm_model(forearm_half).torque(q), atol=1e-12)
    assert main([*base, "--support-forearm", "1.5"]) == 2
    assert "support level" in capsys.readouterr().err


def test_sensitivity_refuses_what_it_cannot_analyse():
    from armweight.arm.sensitivity import sensitivity_analysis
    from armweight.sim import synthetic_calibration

    sagittal = synthetic_calibration(n_poses=4, pose_labels=True, seed=0)
    with pytest.raises(ArmweightError, match="missing column"):
        sensitivity_analysis(sagittal, ROBOT)
    same = _multidof_calibration(TRUE, [PAIR[0], PAIR[0]], hold_s=3.0)
    result = sensitivity_analysis(same, ROBOT)  # the only pair is singular: reported, no crash
    assert result.estimates.loc[result.estimates["method"] == "full", "singular"].all()
    assert result.summary.set_index("method").loc["full", "best_poses"] is None


def test_the_cohort_choice_of_estimation_poses():
    import pandas as pd

    from armweight.arm import select_estimation_poses

    def arm(eq_ok, full_ok, distance):
        rows = [{"method": "equilibrium", "poses": str(k), "singular": False,
                 "within_delta": k in eq_ok, "distance_to_mean_N": distance.get(str(k))}
                for k in range(3)]  # fmt: skip
        rows += [{"method": "full", "poses": p, "singular": p == "0,2",
                  "within_delta": p in full_ok, "distance_to_mean_N": distance.get(p)}
                 for p in ("0,1", "0,2", "1,2")]  # fmt: skip
        return pd.DataFrame(rows)

    # Pose 1 qualifies on both arms, pose 2 on one only though it is closer to the mean there.
    a = arm({1, 2}, {"0,1", "1,2"}, {"1": 2.0, "2": 0.5, "0,1": 1.0, "1,2": 3.0})
    b = arm({1}, {"0,1", "1,2"}, {"1": 1.0, "0,1": 2.5, "1,2": 0.2})
    chosen = select_estimation_poses([a, b])
    assert chosen["equilibrium"] == (1,) and chosen["n_qualified_equilibrium"] == 2
    # Both pairs qualify twice: the smaller mean distance wins (1.6 against 1.75).
    assert chosen["full"] == (1, 2)
    with pytest.raises(ArmweightError, match="no equilibrium pose qualifies"):
        select_estimation_poses([arm(set(), {"0,1"}, {"0,1": 1.0})])
    # The fallback: none within δ_f, so the estimate closest to the mean of all of them.
    lone = arm(set(), {"0,1"}, {"0,1": 1.0})
    lone["f_upper_arm_N"], lone["f_forearm_N"] = [10.0, 20.0, 31.0, 0, 0, 0], [5.0, 9.0, 14.0,
                                                                            0, 0, 0]  # fmt: skip
    chosen = select_estimation_poses([lone], fallback="non_singular")
    assert chosen["equilibrium"] == (1,) and chosen["n_qualified_equilibrium"] == 0


@pytest.mark.slow
def test_recovery_over_many_seeds():
    """Full within 1 % and 2 mm at every one of 300 seeds, at the hold-mean noise of the plant's
    sensor (WrenchSensor: residual bias 0.05 N / 0.003 N·m dominates a 6-s mean); Equilibrium
    within 1 % for 95 % of the seeds at 0.02 N / 0.002 N·m. Its joint-torque equations amplify
    the sensor noise by the ratio of the lever arms (about 4 here): that is the method's
    property, reported in the issue, not hidden by a wider tolerance."""
    mass, com, force = [], [], []
    q = np.array([0.0, -0.8, 0.0, 0.8, 0.0])
    forces = {"upper_arm": 11.0, "forearm": 8.5}
    for seed in range(300):
        rng = np.random.default_rng(seed)
        fit = fit_full(ROBOT, PAIR, _noisy_wrenches(TRUE, PAIR, rng, 0.05, 0.003))
        mass.append(max(abs(fit.mass_kg[s] / TRUE.mass_kg[s] - 1) for s in TRUE.mass_kg))
        com.append(max(np.linalg.norm(fit.com_cuff_m[s] - TRUE.com_cuff_m[s])
                       for s in TRUE.mass_kg))  # fmt: skip
        wrenches = {s: w + np.r_[rng.normal(0, 0.02, 3), rng.normal(0, 0.002, 3)]
                    for s, w in _vertical_wrenches(q, forces).items()}  # fmt: skip
        fit_eq = fit_equilibrium(ROBOT, q, wrenches)
        force.append(max(abs(fit_eq.support_N[s] / f - 1) for s, f in forces.items()))
    assert max(mass) < 0.01 and max(com) < 0.002
    assert np.percentile(force, 95) < 0.01


def test_identify_arm_chooses_holds_by_their_label_not_their_position():
    # issue 14: the study and the simulator number J's poses 1 to 27 in the ``pose`` column; a
    # hold is named by that label everywhere (``--poses``, ``poses_used``, the sensitivity table).
    poses = [*PAIR, np.array([0.0, -0.8, 0.0, 0.8, 0.0])]
    rec = _multidof_calibration(TRUE, poses)
    relabelled = Recording(data=rec.data.assign(pose=rec.data["pose"].map({0: 14, 1: 20, 2: 3})),
                           meta=rec.meta)  # fmt: skip
    by_label = identify_arm(relabelled, ROBOT, method="equilibrium", poses=[3])
    by_position = identify_arm(rec, ROBOT, method="equilibrium", poses=[2])
    assert by_label.support_N == by_position.support_N and by_label.poses_used == (3,)
    # The default is the first labels in label order: 3 (the third hold) and 14.
    full = identify_arm(relabelled, ROBOT, method="full")
    assert full.poses_used == (3, 14)
    assert full.mass_kg == identify_arm(rec, ROBOT, method="full", poses=[2, 0]).mass_kg
    with pytest.raises(ArmweightError, match="labelled 3, 14, 20; choose --poses among them"):
        identify_arm(relabelled, ROBOT, method="equilibrium", poses=[0])


def test_identify_arm_names_what_is_wrong_with_poses_and_robots(tmp_path, capfd):
    # issue 14: --poses 99 said "uses one hold (found 3; chose [99])"; a URDF that is not XML
    # also printed the C++ parser's line; a URDF without the frames blamed armin5.toml.
    from armweight.cli import main
    from armweight.io import write_recording

    rec = _multidof_calibration(TRUE, [*PAIR, np.array([0.0, -0.8, 0.0, 0.8, 0.0])])
    calib = write_recording(rec, tmp_path / "calib.parquet")
    base = ["identify-arm", str(calib), "--method", "equilibrium"]

    def error(argv):
        assert main(argv) == 2
        captured = capfd.readouterr()
        assert captured.err.count("\n") == 1, captured.err
        return captured.err

    assert "hold 99 does not exist: the recording's 3 holds are labelled 0–2" in error(
        [*base, "--poses", "99"]
    )
    assert "hold -1 does not exist" in error([*base, "--poses", "-1"])
    assert "uses one hold (chose [0, 1]); give --poses in 0–2" in error(
        [*base, "--poses", "0", "1"]
    )
    not_xml = tmp_path / "robot.urdf"
    not_xml.write_text("this is not xml\n", encoding="utf-8")
    assert "robot.urdf: not a readable URDF (not XML" in error([*base, "--robot", str(not_xml)])
    bare = tmp_path / "bare.urdf"
    bare.write_text(
        '<robot name="bare"><link name="base"/><link name="arm"/><joint name="j1" '
        'type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )
    message = error([*base, "--robot", str(bare)])
    assert "bare.urdf has no frame" in message and "pass --device" in message, message
    assert "armin5.toml" not in message
