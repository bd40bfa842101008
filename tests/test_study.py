"""The virtual study: resumable stages and results independent of the workers."""

import numpy as np
import pandas as pd
import pytest

from armweight.errors import ArmweightError
from armweight.executor import LocalExecutor, SerialExecutor
from armweight.study import LawSettings, StudyConfig, run_study
from armweight.study.stages import Stages


def test_a_stage_is_skipped_for_the_same_inputs_and_rerun_for_new_ones(tmp_path):
    calls, lines = [], []
    stages = Stages(tmp_path, lines.append)

    def compute():
        calls.append(1)
        return {"value": len(calls)}

    assert stages.run("a", {"x": 1}, compute) == {"value": 1}
    assert stages.run("a", {"x": 1}, compute) == {"value": 1}
    assert len(calls) == 1 and "skipped" in lines[-1]
    assert stages.run("a", {"x": 2}, compute) == {"value": 2}
    # A torn result file is recomputed, not trusted.
    (tmp_path / "stages" / "a" / "result.pkl").write_bytes(b"\x80garbage")
    assert stages.run("a", {"x": 2}, compute) == {"value": 3}
    # A result of another stage version is not reused.
    import armweight.study.stages as module

    version = module.STAGE_VERSION
    try:
        module.STAGE_VERSION = version + 1
        assert stages.run("a", {"x": 2}, compute) == {"value": 4}
    finally:
        module.STAGE_VERSION = version


def test_participant_seeds_are_disjoint_across_sessions():
    config = StudyConfig(participants=5, seed=2)
    seeds = [s for session in (1, 2, 3, 4, 5, 6) for s in config.seeds(session)]
    assert len(seeds) == len(set(seeds))


def test_the_config_holds_every_setting_and_the_quick_preset_fills_the_rest():
    full, quick = StudyConfig(), StudyConfig(quick=True, movements=4)
    # V section 2.3.1: 30 movements a block; J: 10 arms in the sensitivity cohort.
    assert (full.movements, full.sensitivity_arms) == (30, 10)
    assert (quick.movements, quick.sensitivity_arms) == (4, 2)
    settings = full.to_dict()
    assert settings["laws"]["torque_limit"] == 20.0
    assert settings["able"]["torque_limit_Nm"] == 20.0
    assert StudyConfig(laws=LawSettings(torque_limit=12.0)).to_dict() != settings
    with pytest.raises(ArmweightError, match="between 3"):
        StudyConfig(participants=2)
    with pytest.raises(ArmweightError, match="hold_s"):
        StudyConfig(hold_s=0.0)
    assert StudyConfig(able_timestep_s=2.5e-4).to_dict() != settings
    for step in (3e-4, 0.0, float("nan"), 2e-3):
        with pytest.raises(ArmweightError, match="able_timestep_s must divide"):
            StudyConfig(able_timestep_s=step)


def test_law_settings_default_to_the_force_law_defaults():
    from armweight.control import LawSettings as ForceLawSettings

    defaults = ForceLawSettings()  # the force law's, checked against the core's in test_settings
    for name, value in LawSettings().gains().items():
        assert value == getattr(defaults, name), name


@pytest.mark.slow
def test_one_and_two_workers_give_identical_tables(tmp_path):
    config = StudyConfig(participants=3, seed=4, quick=True)
    serial = run_study(tmp_path / "a", config, SerialExecutor(progress=False), log=lambda _: None)
    pool = LocalExecutor(2, progress=False)
    try:
        parallel = run_study(tmp_path / "b", config, pool, log=lambda _: None)
    finally:
        pool.close()
    for name in ("identification", "tracking", "holding_torques", "mei", "headline"):
        pd.testing.assert_frame_equal(serial[name], parallel[name])


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--participants", "2"], "between 3"),
        (["--workers", "0"], "at least 1"),
        (["--seed", "-1"], "seed"),
        (["--extra", "offset,tared"], "unknown condition 'tared'; available: offset"),
    ],
)
def test_study_user_errors_are_one_line(tmp_path, capsys, argv, needle):
    from armweight.cli import main

    assert main(["study", "--out", str(tmp_path / "s"), *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_study_refuses_a_file_as_its_folder(tmp_path, capsys):
    from armweight.cli import main

    target = tmp_path / "taken"
    target.write_text("x")
    assert main(["study", "--out", str(target)]) == 2
    assert "is a file; give a folder" in capsys.readouterr().err


def test_study_refuses_an_empty_out_and_a_folder_under_a_file(tmp_path, capsys, monkeypatch):
    from armweight.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["study", "--out", ""]) == 2
    assert "--out is empty" in capsys.readouterr().err
    (tmp_path / "taken").write_text("x")
    assert main(["study", "--out", "taken/deeper/study"]) == 2
    err = capsys.readouterr().err
    assert "under the file taken" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken"]


def test_study_refuses_a_read_only_disk_in_one_line(tmp_path, capsys, monkeypatch):
    import errno
    import os

    from armweight.cli import main

    # A read-only mount refuses mkdir with EROFS whoever the user is (root included).
    def read_only(path, mode=0o777):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(path))

    monkeypatch.setattr(os, "mkdir", read_only)
    assert main(["study", "--out", str(tmp_path / "s"), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Read-only file system" in err
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("argv", [["--participants", "0"], ["--scheduler", "tcp://nowhere:1"]])
def test_a_failed_study_leaves_no_empty_folder(tmp_path, capsys, monkeypatch, argv):
    import armweight.executor
    from armweight.cli import main

    def unreachable(workers=None, *, scheduler=None, progress=True):
        raise ArmweightError(f"cannot reach the Dask scheduler at {scheduler!r}")

    # The real client waits 10 s for the scheduler; the refusal is the same.
    monkeypatch.setattr(armweight.executor, "make_executor", unreachable)
    out = tmp_path / "new" / "study"
    assert main(["study", "--out", str(out), *argv]) == 2
    assert "Traceback" not in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_a_study_that_fails_midway_removes_only_the_folders_it_left_empty(tmp_path, monkeypatch):
    import armweight.study
    from armweight.cli import main

    def broken(out, config, executor, *, log=print):
        raise ArmweightError("a stage failed")

    monkeypatch.setattr(armweight.study, "run_study", broken)
    assert main(["study", "--out", str(tmp_path / "a" / "b"), "--workers", "1"]) == 2
    assert list(tmp_path.iterdir()) == []
    kept = tmp_path / "kept"
    (kept / "stages").mkdir(parents=True)
    assert main(["study", "--out", str(kept), "--workers", "1"]) == 2
    assert (kept / "stages").is_dir()


def test_the_title_counts_participants_per_session_and_in_all_and_labels_are_one_kind():
    from armweight.study._common import subject_label
    from armweight.study.run import _participants_line

    config = StudyConfig(participants=3, quick=True)
    # V's sessions 1-3 and J's efficacy: 3 each; J's sensitivity cohort: 2 arms; stroke-like: 3.
    assert _participants_line(config) == "3 virtual participants per session, 17 in all"
    # The simulated recordings name their subject virtual-<seed> (armweight.sim.protocols).
    assert subject_label(6000) == "virtual-6000"


def test_when_v_fails_beside_j_the_error_is_raised_and_j_starts_no_further_stage(
    tmp_path, monkeypatch
):
    import threading

    import armweight.study.run as module

    failed = threading.Event()
    started = []

    def run_v(config, executor, stages):
        stages.run("v_first", {}, lambda: 1)
        failed.set()
        raise ArmweightError("V broke")

    def run_j(config, executor, stages):
        stages.run("j_first", {}, lambda: failed.wait(10) and 1)  # running while V fails
        started.append("j_second")
        return stages.run("j_second", {}, lambda: 2)

    monkeypatch.setattr(module, "run_v", run_v)
    monkeypatch.setattr(module, "run_j", run_j)

    class TwoWorkers:
        workers = 2

    stages = Stages(tmp_path, log=lambda _: None)
    with pytest.raises(ArmweightError, match="V broke"):
        module._run_v_and_j(StudyConfig(participants=3, quick=True), TwoWorkers(), stages)
    # J's running stage finished; its next one was refused, and V's error is the one raised.
    assert started == ["j_second"]
    assert (tmp_path / "stages" / "j_first" / "result.pkl").is_file()
    assert not (tmp_path / "stages" / "j_second").exists()


def test_the_untared_sensor_extra_finds_the_offset_and_tracks_the_true_force():
    """One participant's three calibrations and blocks (tared, untared without and with the
    offset), on a short protocol: physical facts, not just that it runs."""
    from armweight.sim.able import AbleRobot
    from armweight.study.extras import OffsetItem, offset_tables, offset_task
    from armweight.study.run import _identify_robot

    config = StudyConfig(participants=3, quick=True)
    item = OffsetItem(seed=3001, offset_N=3.0, robot=_identify_robot(config),
                      gains=config.laws.gains(), hold_s=2.0, movements=4, static_hold_s=2.0,
                      able=AbleRobot(), timestep=5e-4)  # fmt: skip
    result = offset_task(item)
    fits = {r["fit"]: r for r in result.identification}
    track = {r["fit"]: r for r in result.tracking}
    # The tared calibration finds the truth; the untared one without --offset absorbs 3 N into
    # the weight (docs/identification.md); the offset fit lands between them.
    truth = fits["tared"]["m_eq_truth_kg"]
    assert abs(fits["tared"]["m_eq_kg"] - truth) < 0.05
    assert fits["no_offset"]["m_eq_kg"] - truth > 0.2
    assert abs(fits["offset"]["m_eq_kg"] - truth) < fits["no_offset"]["m_eq_kg"] - truth
    # b: the sensor's 3 N plus what it absorbs of the passive elbow torque the V(7) truth
    # includes (tests/test_sim.py checks the 3 N exactly, against the tared calibration).
    assert 2.0 < fits["offset"]["offset_N"] < 6.0
    # A law that believes the reading holds the user's force 3 N short of F̂ at every hold.
    assert track["no_offset"]["static_mae_N"] > track["offset"]["static_mae_N"] + 1.5
    # Three or more participants make the paired tests; fewer leave them out.
    tables = offset_tables([result])
    assert tables["stats_offset"].empty and len(tables["offset_identification"]) == 3


def test_adding_an_extra_to_a_finished_study_reruns_only_the_extra():
    from armweight.study.run import _stage_inputs

    plain, extra = StudyConfig(), StudyConfig(extras=("offset",), extra_offset_N=-2.0)
    assert _stage_inputs(plain) == _stage_inputs(extra)
    assert plain.to_dict() != extra.to_dict()  # the report still says what ran
    # J's robot and arm settings leave V's stages (and the extras, on V's device) alone.
    j_only = StudyConfig(pose_readings=("neutral-0",))
    assert _stage_inputs(plain, side="V") == _stage_inputs(j_only, side="V")
    assert _stage_inputs(plain) != _stage_inputs(j_only)


def test_ffdyn_blocks_on_two_devices_and_their_statistics():
    """FFDYN's validation blocks: the same seed under FFCM and FFDYN (terms of the size the
    study learns), on the study's device and the heavier one; then its tables on known rows."""
    from armweight.sim.able import AbleRobot
    from armweight.study.ffdyn import DeviceBlockItem, device_block_task, ffdyn_device, ffdyn_tables
    from armweight.study.run import _identify_robot

    config = StudyConfig(participants=3, quick=True)
    heavier, delay = ffdyn_device("heavier", AbleRobot())
    assert heavier.rotor_inertia_kgm2 == 3 * AbleRobot().rotor_inertia_kgm2 and delay == 1
    assert ffdyn_device("slower loop", AbleRobot())[1] == 4
    params = {"kind": "sagittal_weight", "model": "jm", "m_eq_kg": 1.9, "phi_poly_rad": [0.25],
              "l_m": 0.155}  # fmt: skip
    ff = {"kind": "feedforward", "fftf": {"slope": 0.34, "intercept_N": -0.8},
          "ffcm": {"slope_N_rad": -0.9, "intercept_N": 3.0}}  # fmt: skip
    dyn = {**ff, "ffdyn": {"intercept_N": 2.1, "slope_N_rad": -0.3, "accel_Ns2_rad": 0.084,
                           "rate_s": 0.021, "cutoff_hz": 8.0, "kp": 0.3}}  # fmt: skip
    mae = {}
    for device, able in (("study", AbleRobot()), ("heavier", heavier)):
        for law, terms in (("ffcm", ff), ("ffdyn", dyn)):
            item = DeviceBlockItem(seed=3001, session=3, law=law, label=law, params=params,
                                   robot=_identify_robot(config), ff=terms,
                                   gains=config.laws.gains(), device=device, movements=4,
                                   static_hold_s=1.0, able=able, timestep=5e-4, seed_offset=8,
                                   keep_recording=law == "ffcm")  # fmt: skip
            result = device_block_task(item)
            rows = result.tracking
            assert set(rows["device"]) == {device} and set(rows["law"]) == {law}
            mae[device, law] = float(rows.loc[rows["condition"] == "dynamic", "mae_N"].iloc[0])
            if law == "ffcm":  # kept for learning, with the velocity FFDYN needs
                assert {"dq", "F_target", "law"} <= set(result.recording.data)
    # FFCM leaves most of its deficit, which FFDYN's (1 + k_p / l) times its terms removes.
    for device in ("study", "heavier"):
        assert mae[device, "ffdyn"] < 0.7 * mae[device, "ffcm"], device

    rng = np.random.default_rng(2)
    rows = []
    for k in range(6):
        for device in ("study", "heavier"):
            for law, level in (("ffcm", 2.0), ("ffdyn", 1.0), ("ffdyn_static", 1.2)):
                rows.append(
                    {
                        "participant": f"P{k}",
                        "law": law,
                        "condition": "dynamic",
                        "device": device,
                        "mae_N": level + 0.1 * rng.standard_normal(),
                    }
                )
    tracking = pd.DataFrame(rows)
    stats = ffdyn_tables(tracking, pd.DataFrame())["stats_ffdyn"]
    anova = stats[stats["test"] == "rm_anova"]
    assert set(anova["Source"]) == {"law", "device", "law * device"}
    paired = stats[(stats["device"] == "study") & (stats["A"] == "ffdyn") & (stats["B"] == "ffcm")]
    of = tracking[tracking["device"] == "study"].groupby("law")["mae_N"].mean()
    expected = 100 * (of["ffdyn"] - of["ffcm"]) / of["ffcm"]
    assert paired["change_pct"].iloc[0] == pytest.approx(expected)


def test_the_arm_feedback_tables_split_method_and_law_and_test_them():
    """The efficacy tables' condition names ``<method>_<law>`` become columns; the paired tests
    and the ANOVA are V's on the per-participant means over the poses."""
    from armweight.study.arm_feedback import ArmFeedbackResult, _split, arm_feedback_tables

    rng = np.random.default_rng(5)
    results = []
    for k in range(4):
        holding, mei = [], []
        for drive in ("study", "geared"):
            rows = []
            for method in ("average", "full", "equilibrium"):
                for law, level in (("feedforward", 2.0), ("bc", 1.5)):
                    for pose in range(5):
                        rows.append({"subject": f"P{k}", "pose": pose,
                                     "condition": f"{method}_{law}",
                                     "tau_h_norm_Nm": level + 0.1 * rng.standard_normal(),
                                     "mei": level / 3 + 0.01 * rng.standard_normal()})  # fmt: skip
            rows.append({"subject": f"P{k}", "pose": 0, "condition": "active",
                         "tau_h_norm_Nm": 9.0, "mei": 1.0})  # fmt: skip
            frame = pd.DataFrame(rows)
            holding.append(_split(frame.drop(columns="mei"), "condition", drive))
            mei.append(_split(frame.drop(columns="tau_h_norm_Nm").rename(
                columns={"condition": "method"}), "method", drive))  # fmt: skip
        results.append(ArmFeedbackResult(
            tables={"holding_torques": pd.concat(holding), "mei": pd.concat(mei)},
            refused=[], simulated_s=1.0))  # fmt: skip
    assert set(results[0].tables["holding_torques"]["law"]) == {"feedforward", "bc"}
    assert "active" not in set(results[0].tables["mei"]["method"])
    tables = arm_feedback_tables(results)
    table = tables["arm_feedback"]
    assert len(table) == 4 * 2 * 3 * 2  # participants × drives × methods × laws
    stats = tables["stats_arm_feedback"]
    paired = stats[(stats["test"] == "paired") & (stats["dv"] == "tau_h_norm_Nm")
                   & (stats["drive"] == "study") & (stats["method"] == "full")]  # fmt: skip
    of = table[(table["drive"] == "study") & (table["method"] == "full")]
    means = of.groupby("law")["tau_h_norm_Nm"].mean()
    assert paired["mean_diff"].iloc[0] == pytest.approx(means["bc"] - means["feedforward"])
    anova = stats[stats["test"] == "rm_anova"]
    assert set(anova["Source"]) == {"law", "method", "law * method"}
    assert set(anova["drive"]) == {"study", "geared"}
