"""`armweight analyze` (and `report` on its output) over small simulated studies, in process.

Inputs come from the simulators: V calibrations and pointing blocks of three virtual
participants, J efficacy recordings (one pose, 3-s conditions) and hand paths drawn by hand.
The checks compare with independent values: the simulator's truth in the sidecars, hand
computations from the recordings themselves, and closed-form circle areas.
"""

import dataclasses
import json
import pathlib
import re

import numpy as np
import pandas as pd
import pytest

from armweight.analysis import TABLE_COLUMNS, analyze_efficacy
from armweight.cli import main
from armweight.io import (
    Protocol,
    Recording,
    RecordingMeta,
    file_sha256,
    read_recording,
    write_recording,
)

SUBJECTS = (1, 2, 3)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """Calibrations and transparent, BC and FFTF blocks of three participants, with EMG."""
    from armweight.sim.participant import sample_participant
    from armweight.sim.protocols import simulate_calibration

    folder = tmp_path_factory.mktemp("study")
    files = []
    for p in SUBJECTS:
        calib = folder / f"calib_P{p}.csv"
        rec = simulate_calibration(sample_participant(p), n_poses=8, hold_s=2.0, move_s=1.0, seed=p)
        write_recording(rec, calib)
        params = folder / f"params_P{p}.json"
        assert main(["identify", str(calib), "--out", str(params)]) == 0
        files.append(calib)
        for law in ("transparent", "bc"):
            block = folder / f"block_P{p}_{law}.parquet"
            argv = [
                "simulate",
                "block",
                "--participant",
                str(p),
                "--movements",
                "2",
                "--law",
                law,
                "--out",
                str(block),
            ]
            if law == "bc":
                argv += ["--params", str(params)]
            assert main(argv) == 0
            files.append(block)
    ff = folder / "ff.json"
    bc = [str(f) for f in files if f.name.endswith("_bc.parquet")]
    assert main(["learn-ff", *bc, "--stage", "fftf", "--out", str(ff)]) == 0
    for p in SUBJECTS:
        block = folder / f"block_P{p}_fftf.parquet"
        assert (
            main(
                [
                    "simulate",
                    "block",
                    "--participant",
                    str(p),
                    "--movements",
                    "2",
                    "--law",
                    "fftf",
                    "--params",
                    str(folder / f"params_P{p}.json"),
                    "--ff",
                    str(ff),
                    "--out",
                    str(block),
                ]
            )
            == 0
        )
        files.append(block)
    return folder, files


@pytest.fixture(scope="module")
def analyzed(study, tmp_path_factory):
    folder, files = study
    out = tmp_path_factory.mktemp("results")
    # The EMG companions are listed too (as a shell glob would): they are recognised and skipped.
    emg = sorted(folder.glob("*_emg.parquet"))
    assert main(["analyze", *map(str, files + emg), "--out", str(out)]) == 0
    return out


def _table(out, name):
    table = pd.read_csv(out / f"{name}.csv")
    assert list(table.columns) == list(TABLE_COLUMNS[name])
    return table


def test_identification_recovers_the_simulated_mass(study, analyzed):
    folder, _ = study
    ident = _table(analyzed, "identification")
    assert set(ident["model"]) == {"jm", "no_jm"}
    for p in SUBJECTS:
        truth = json.loads((folder / f"calib_P{p}.json").read_text())["truth"]
        row = ident[(ident["subject"] == f"virtual-{p}") & (ident["model"] == "jm")].iloc[0]
        assert row["m_eq_kg"] == pytest.approx(truth["m_eq_kg"], rel=0.05)
        nojm = ident[(ident["subject"] == f"virtual-{p}") & (ident["model"] == "no_jm")].iloc[0]
        assert nojm["phi_rad"] == 0.0 and nojm["mae_N"] > row["mae_N"]  # V Table 3
    holds = _table(analyzed, "calibration_holds")
    assert len(holds) == 8 * len(SUBJECTS)
    fits = _table(analyzed, "calibration_fits")
    assert set(fits["model"]) == {"jm", "no_jm"}


def test_tracking_errors_equal_a_hand_computation(study, analyzed):
    folder, _ = study
    tracking = _table(analyzed, "tracking")
    assert len(tracking) == 3 * len(SUBJECTS)
    d = read_recording(folder / "block_P2_bc.parquet", required=("t",)).data
    keep = (d["movement"] >= 0) & (d["law_mode"] == 0)
    expected = float(np.mean(np.abs(d["F"][keep] - d["F_target"][keep])))
    row = tracking[(tracking["subject"] == "virtual-2") & (tracking["law"] == "bc")].iloc[0]
    assert row["mae_N"] == pytest.approx(expected, rel=1e-12)
    static = _table(analyzed, "static")
    assert set(static["target"]) == {"T_up", "T_bot", "T_mid"}
    hold = (d["pose"] == 0) & (d["law_mode"] == 0)
    lever = json.loads((folder / "block_P2_bc.json").read_text())["l_m"]
    up = static[
        (static["subject"] == "virtual-2") & (static["law"] == "bc") & (static["target"] == "T_up")
    ].iloc[0]
    assert up["mae_Nm"] == pytest.approx(lever * np.mean(np.abs(d["F"] - d["F_target"])[hold]))
    samples = _table(analyzed, "tracking_samples")
    bc = samples[samples["law"] == "bc"]
    assert (bc["F_theory_N"] > 0).all() and np.isfinite(bc["error_N"]).all()


def test_movements_traces_and_emg(analyzed):
    movements = _table(analyzed, "movements")
    # 2 movements per block, alternately up (T_bot → T_up) and down.
    assert len(movements) == 3 * 2 * len(SUBJECTS)
    assert list(movements.sort_values("movement")["direction"][:2]) == ["up", "up"]
    amplitude = np.deg2rad(60.0)  # V: pointing between −30° and +30°
    assert movements["amplitude_rad"].median() == pytest.approx(amplitude, rel=0.15)
    traces = _table(analyzed, "traces")
    assert traces["time_norm"].between(-0.25, 1.5).all()
    static = _table(analyzed, "emg_static")
    assert {"flexors", "extensors"} <= set(static["muscle"])
    # Normalised by the maximum of the rectified signal over the whole experiment: below 1.
    assert (static["peak"] <= 1.0).all()
    dynamic = _table(analyzed, "emg_dynamic")
    agonist = dynamic[(dynamic["role"] == "agonist") & (dynamic["muscle"] == "flexors")]
    assert set(agonist["direction"]) == {"up"}


def test_statistics_and_provenance(study, analyzed):
    folder, files = study
    stats = _table(analyzed, "stats_tracking")
    dynamic = stats[stats["condition"] == "dynamic"]
    anova = dynamic[dynamic["test"] == "rm_anova"].iloc[0]
    post = dynamic[dynamic["test"] == "posthoc_paired"]
    # Transparent has no target force: the laws compared are the weight-support ones, BC and
    # FFTF. With two levels the rm-ANOVA F is the square of the paired t statistic.
    assert list(zip(post["A"], post["B"], strict=True)) == [("bc", "fftf")]
    assert anova["F"] == pytest.approx(post["T"].iloc[0] ** 2, rel=1e-9)
    assert post["p_adj"].iloc[0] == pytest.approx(post["p_val"].iloc[0])  # one comparison
    static = stats[(stats["condition"] == "static") & (stats["test"] == "rm_anova")]
    assert list(static["Source"]) == ["law", "target", "law * target"]
    summary = json.loads((analyzed / "analysis.json").read_text())
    assert summary["kind"] == "analysis"
    hashes = {e["path"]: e["sha256"] for e in summary["provenance"]["inputs"]}
    assert hashes[str(files[0].resolve())] == file_sha256(files[0])
    emg = folder / "block_P1_bc_emg.parquet"
    assert hashes[str(emg.resolve())] == file_sha256(emg)
    assert list(summary["tables"]) == [n for n in TABLE_COLUMNS if n in summary["tables"]]


def test_report_of_the_analysis_is_self_contained(analyzed):
    assert main(["report", str(analyzed)]) == 0
    page = (analyzed / "index.html").read_text()
    assert 'src="http' not in page and "<script" not in page
    sources = re.findall(r'src="([^"]*)"', page)
    assert sources and all(s.startswith("data:image/png;base64,") for s in sources)
    assert all(h.startswith("#") for h in re.findall(r'href="([^"]*)"', page))
    for ident in ("fig-v6", "fig-v3", "fig-v7-8", "fig-v9", "fig-v10-11"):
        assert f'id="{ident}"' in page
    assert "Missing" in page and "workspace" in page  # no J recordings here


@pytest.fixture(scope="module")
def efficacy(tmp_path_factory):
    """J efficacy recordings of three participants: one pose, 3-s conditions, EMG beside."""
    from armweight.arm import ArmRobot, identify_arm, load_arm_model
    from armweight.sim.arm_participant import sample_arm_participant
    from armweight.sim.arm_protocols import (
        J_EFFICACY_POSES_DEG,
        efficacy_emg,
        simulate_arm_calibration,
        simulate_efficacy,
    )

    folder = tmp_path_factory.mktemp("efficacy")
    robot = ArmRobot()
    files = []
    for seed in (0, 1, 3):
        p = sample_arm_participant(seed)
        poses = [J_EFFICACY_POSES_DEG["P1"], J_EFFICACY_POSES_DEG["P2"]]
        calib = simulate_arm_calibration(p, robot, poses=poses, hold_s=2.0, seed=seed)
        fit = identify_arm(
            calib, robot, method="average", height_m=p.height_m, mass_kg=p.body_mass_kg, sex=p.sex
        )
        average = load_arm_model(fit.to_params(), robot=robot).torque

        def half(q, average=average):
            return 0.5 * average(q)

        rec = simulate_efficacy(
            p,
            {"average": average, "half": half},
            robot,
            poses={"P1": J_EFFICACY_POSES_DEG["P1"]},
            hold_s=3.0,
            seed=seed,
        )
        emg = efficacy_emg(rec, p, seed=seed)
        path = folder / f"eff_{seed}.parquet"
        protocol = dataclasses.replace(rec.meta.protocol, emg_file=f"eff_{seed}_emg.parquet")
        write_recording(
            Recording(
                rec.data,
                RecordingMeta(
                    sample_rate_hz=rec.meta.sample_rate_hz,
                    subject=rec.meta.subject,
                    protocol=protocol,
                    extra=rec.meta.extra,
                ),
            ),
            path,
        )
        write_recording(emg, folder / f"eff_{seed}_emg.parquet")
        files.append(path)
    return folder, files


def test_efficacy_tables(efficacy, tmp_path):
    _, files = efficacy
    out = tmp_path / "j"
    argv = ["analyze", *map(str, files), "--out", str(out), "--mei-reference", "average"]
    assert main(argv) == 0
    torques = _table(out, "holding_torques")
    mean = torques.groupby("condition")["tau_h_norm_Nm"].mean()
    # Carrying the arm's weight leaves less to hold than half of it, which leaves less than none.
    assert mean["average"] < mean["half"] < mean["active"]
    assert mean["passive"] < mean["average"]  # relaxed: the robot holds the pose
    mei = _table(out, "mei")
    assert len(mei) == 3 * 2 and set(mei["method"]) == {"average", "half"}
    stats = _table(out, "stats_mei")
    dunnett = stats[stats["test"] == "dunnett"]
    assert list(zip(dunnett["A"], dunnett["B"], strict=True)) == [("half", "average")]


def test_the_library_gives_the_tables_of_the_command(efficacy, tmp_path):
    _, files = efficacy
    rec = read_recording(files[0], required=("t",))
    emg = read_recording(files[0].with_name("eff_0_emg.parquet"), required=("t",))
    tables = analyze_efficacy(rec, emg)
    assert main(["analyze", str(files[0]), "--out", str(tmp_path)]) == 0
    for name in ("mei", "holding_torques"):
        pd.testing.assert_frame_equal(
            tables[name], pd.read_csv(tmp_path / f"{name}.csv"), check_dtype=False
        )


def test_holding_torque_columns_are_the_ones_the_simulator_writes():
    # The evaluation cannot import the simulator (a layer above it): the two spell the efficacy
    # recording's torque columns separately, and must agree.
    from armweight.evaluate import holding
    from armweight.sim import arm_protocols

    assert holding.HUMAN_TORQUE_COLUMNS == arm_protocols.HUMAN_TORQUE_COLUMNS
    assert holding.SHOULDER_TORQUE_COLUMNS == arm_protocols.SHOULDER_TORQUE_COLUMNS


def _circle(folder, subject, height, condition, radius):
    t = np.linspace(0.0, 2 * np.pi, 720, endpoint=False)
    data = pd.DataFrame({"t": t, "x": radius * np.cos(t), "y": 0.4 + radius * np.sin(t)})
    meta = RecordingMeta(
        subject=subject, protocol=Protocol("workspace", height=height, condition=condition)
    )
    path = folder / f"ws_{subject}_{height}_{condition}.csv"
    write_recording(Recording(data, meta), path)
    return path


def test_workspace_areas_against_the_circle(tmp_path):
    files = [
        _circle(tmp_path, "S1", "chest", c, r)
        for c, r in (("haptic_table", 0.2), ("equilibrium", 0.1))
    ]
    out = tmp_path / "ws"
    assert main(["analyze", *map(str, files), "--out", str(out)]) == 0
    table = _table(out, "workspace").set_index("condition")
    # A regular 720-gon inscribed in the circle: (n/2) r² sin(2π/n), 0.001 % below π r².
    assert table.loc["haptic_table", "area_m2"] == pytest.approx(np.pi * 0.2**2, rel=1e-3)
    assert table.loc["equilibrium", "percent_of_reference"] == pytest.approx(25.0, rel=1e-3)
    outlines = _table(out, "workspace_outlines")
    assert set(outlines["condition"]) == {"haptic_table", "equilibrium"}


def test_workspace_tables_count_a_missing_or_short_path_as_area_zero():
    from armweight.analysis import analyze_workspace, workspace_tables

    # The corners and centre of a unit square enclose 1 m² (MATLAB boundary keeps the square).
    square = pd.DataFrame({"x": [0.0, 1.0, 1.0, 0.0, 0.5], "y": [0.0, 0.0, 1.0, 1.0, 0.5]})
    given = {
        ("chest", "haptic_table"): square,
        ("chest", "equilibrium"): square / 2,  # 0.25 m²
        ("shoulder", "haptic_table"): square,
        ("shoulder", "transparent"): square.iloc[:2],  # cut short: the start was not held
    }  # and no transparent path at the chest, no equilibrium at the shoulder
    paths = pd.concat(
        [p.assign(subject="S1", height=h, condition=c) for (h, c), p in given.items()],
        ignore_index=True,
    )
    notes = []
    tables = workspace_tables(paths, notes=notes)
    table = tables["workspace"]
    assert list(table.columns) == list(TABLE_COLUMNS["workspace"])
    assert table[["height", "condition", "n_points"]].values.tolist() == [
        ["chest", "equilibrium", 5],
        ["chest", "haptic_table", 5],
        ["chest", "transparent", 0],
        ["shoulder", "equilibrium", 0],
        ["shoulder", "haptic_table", 5],
        ["shoulder", "transparent", 2],
    ]
    np.testing.assert_allclose(table["area_m2"], [0.25, 1.0, 0.0, 0.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(table["percent_of_reference"], [25.0, 100.0, 0, 0, 100.0, 0])
    assert sum("counted as area 0" in n for n in notes) == 3
    outlines = tables["workspace_outlines"]
    assert list(outlines.columns) == list(TABLE_COLUMNS["workspace_outlines"])
    drawn = outlines.groupby(["height", "condition"])
    assert sorted(drawn.groups) == sorted(k for k, p in given.items() if len(p) >= 3)
    corners = {(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)}
    chest = drawn.get_group(("chest", "haptic_table"))
    assert set(zip(chest["x_m"], chest["y_m"], strict=True)) == corners
    assert chest["vertex"].tolist() == [0, 1, 2, 3, 4]  # a closed ring
    # analyze_workspace reads recordings into the same paths frame and gives the same tables.
    recordings = [
        Recording(
            p.assign(t=np.arange(len(p)) * 0.01)[["t", "x", "y"]],
            RecordingMeta(subject="S1", protocol=Protocol("workspace", height=h, condition=c)),
        )
        for (h, c), p in given.items()
    ]
    result = analyze_workspace(recordings)
    for name in ("workspace", "workspace_outlines"):
        pd.testing.assert_frame_equal(result[name], tables[name])
    assert result["notes"] == notes


def test_unknown_protocol_is_one_clear_line(tmp_path, capsys):
    path = _circle(tmp_path, "S1", "chest", "haptic_table", 0.2)
    side = json.loads(path.with_suffix(".json").read_text())
    side["protocol"] = "treadmill"
    path.with_suffix(".json").write_text(json.dumps(side))
    assert main(["analyze", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown protocol 'treadmill'" in err


@pytest.mark.parametrize("problem", ["file", "no_parent", "overwrites_input", "no_subject"])
def test_output_and_input_problems(tmp_path, capsys, problem):
    path = _circle(tmp_path, "S1", "chest", "haptic_table", 0.2)
    out = tmp_path / "o"
    if problem == "file":
        out.write_text("")
        needle = "is a file"
    elif problem == "no_parent":
        out = tmp_path / "missing" / "o"
        needle = "does not exist"
    elif problem == "overwrites_input":
        path = path.rename(tmp_path / "workspace.csv")
        path.with_suffix(".json").write_text(
            json.dumps({"subject": "S1", "protocol": "workspace", "height": "h", "condition": "c"})
        )
        out = tmp_path
        needle = "would overwrite the input"
    else:
        side = json.loads(path.with_suffix(".json").read_text())
        del side["subject"]
        path.with_suffix(".json").write_text(json.dumps(side))
        needle = "names no 'subject'"
    assert main(["analyze", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("armweight analyze: error:") and needle in err


def test_too_few_subjects_skip_the_statistics_with_a_note(study, tmp_path):
    _, files = study
    two = [f for f in files if "_P3" not in f.name and "block" in f.name]
    assert len(two) == 6
    out = tmp_path / "two"
    assert main(["analyze", *map(str, two), "--out", str(out)]) == 0
    assert not (out / "stats_tracking.csv").exists()
    notes = json.loads((out / "analysis.json").read_text())["notes"]
    assert any("stats_tracking" in n and "skipped" in n for n in notes)


# ------------------------------------------------------- what analyze removes (issue 14)


@pytest.fixture
def one_calibration(tmp_path):
    """A small calibration, the cheapest input analyze accepts."""
    from armweight.sim.participant import sample_participant
    from armweight.sim.protocols import simulate_calibration

    path = tmp_path / "calib_P1.csv"
    rec = simulate_calibration(sample_participant(1), n_poses=8, hold_s=2.0, move_s=1.0, seed=1)
    write_recording(rec, path)
    return path


def test_analyze_keeps_a_file_it_did_not_write(tmp_path, one_calibration, capsys):
    out = tmp_path / "results"
    out.mkdir()
    mine = out / "tracking.csv"  # a table's name, but the user's own file
    mine.write_text("my notes\n", encoding="utf-8")
    assert main(["analyze", str(one_calibration), "--out", str(out)]) == 0
    assert mine.read_text(encoding="utf-8") == "my notes\n"
    assert "tracking" not in json.loads((out / "analysis.json").read_text())["tables"]


def test_analyze_removes_the_tables_its_previous_run_listed(tmp_path, one_calibration, capsys):
    out = tmp_path / "results"
    assert main(["analyze", str(one_calibration), "--out", str(out)]) == 0
    summary = json.loads((out / "analysis.json").read_text())
    summary["tables"]["tracking"] = {"file": "tracking.csv", "rows": 1, "columns": []}
    (out / "analysis.json").write_text(json.dumps(summary), encoding="utf-8")
    (out / "tracking.csv").write_text("subject\n1\n", encoding="utf-8")
    assert main(["analyze", str(one_calibration), "--out", str(out)]) == 0
    assert not (out / "tracking.csv").exists()


def test_analyze_on_a_full_disk_leaves_the_folder_as_it_was(tmp_path, one_calibration,
                                                            capsys, monkeypatch):  # fmt: skip
    # Issue 31: a full disk during analyze left 5 of the 11 tables and no analysis.json. The
    # disk fills at the second table of the second run: the first run's files stay, bit for
    # bit, and no temporary file is left.
    out = tmp_path / "results"
    assert main(["analyze", str(one_calibration), "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert "analysis.json" in before and len(before) >= 3
    real, calls = pd.DataFrame.to_csv, []

    def fills_up(self, path, *args, **kwargs):
        calls.append(path)
        if len(calls) == 2:
            pathlib.Path(path).write_bytes(b"subject,m_eq")
            raise OSError(28, "No space left on device")
        return real(self, path, *args, **kwargs)

    # Another participant's calibration: every table of the second run differs from the first.
    from armweight.sim.participant import sample_participant
    from armweight.sim.protocols import simulate_calibration

    other = tmp_path / "calib_P2.csv"
    write_recording(simulate_calibration(sample_participant(2), n_poses=8, hold_s=2.0,
                                         move_s=1.0, seed=2), other)  # fmt: skip
    monkeypatch.setattr(pd.DataFrame, "to_csv", fills_up)
    assert main(["analyze", str(other), "--out", str(out)]) == 2
    assert "No space left" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_analyze_that_fails_leaves_no_empty_folder(tmp_path, capsys):
    empty = tmp_path / "empty.csv"
    empty.write_bytes(b"")
    out = tmp_path / "results"
    assert main(["analyze", str(empty), "--out", str(out)]) == 2
    assert "empty" in capsys.readouterr().err
    assert not out.exists()


def test_mei_statistics_per_protocol_recover_each_protocols_own_contrasts():
    from armweight.analysis import statistics_tables
    from armweight.study.j_tasks import PROTOCOLS

    # Seeded MEI with known method offsets: each protocol's Dunnett contrasts are estimated on
    # its own methods only, against its own Equilibrium.
    offsets = {"average": 0.05, "full": 0.10, "equilibrium": 0.0, "full_j": -0.04,
               "equilibrium_j": 0.02}  # fmt: skip
    rng = np.random.default_rng(4)
    rows = [
        {"subject": f"s{k}", "method": m, "pose": f"P{p}",
         "mei": 0.6 + 0.03 * k + 0.01 * p + offset + rng.normal(0.0, 0.005)}
        for k in range(8) for p in range(1, 6) for m, offset in offsets.items()
    ]  # fmt: skip
    stats, _ = statistics_tables({"mei": pd.DataFrame(rows)}, mei_protocols=PROTOCOLS)
    dunnett = stats["stats_mei"][stats["stats_mei"]["test"] == "dunnett"]
    assert set(dunnett["protocol"]) == {"cohort", "J"}
    for protocol, (methods, reference) in PROTOCOLS.items():
        rows = dunnett[dunnett["protocol"] == protocol]
        assert set(rows["A"]) | set(rows["B"]) == set(methods)
        for _, r in rows.iterrows():
            method = r["A"] if r["B"] == reference else r["B"]
            sign = 1.0 if r["B"] == reference else -1.0
            # 40 observations per method, noise 0.005: the estimate is within 0.005 of truth.
            expected = offsets[method] - offsets[reference]
            assert sign * r["estimate"] == pytest.approx(expected, abs=0.005)
