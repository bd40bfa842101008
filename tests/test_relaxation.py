"""The relaxation check during calibration, the host's side (issue 27, item 2).

A short V calibration runs on the virtual device (a subprocess on loopback) with its holds
checked; the relaxation verdict comes from a real companion whose verdict follows a schedule of
host times (:class:`ScheduledRelaxation`), fed into the native host by the real gate
(:class:`RelaxationGate`). The schedule makes one hold extended, one repeated and one never
relaxed; the host's records (the sidecar) are checked against a second reader of the rule of
docs/session.md run over the recorded ``relaxed`` column, and identify is checked to use the
accepted windows only. Identification's use of the verdicts is also checked on seeded synthetic
data with known parameters, where the holds' rejected samples are corrupted.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from test_session import virtual_device

from armweight.errors import ArmweightError
from armweight.io.protocol import Protocol
from armweight.io.recording import Recording, RecordingMeta, read_recording
from armweight.session.checks import plan_checks
from armweight.session.protocols import compile_protocol, load_protocol
from armweight.session.relaxation import RelaxationGate, ScheduledRelaxation
from armweight.session.schedule import ATTEMPTS, EXTEND_S, STALE_S, Check
from armweight.sim.able import AbleRobot
from armweight.sim.protocols import PositionLaw, nominal_compensation

RATE = 1000.0
# 5 holds of 1 s, 0.5 s moves; an attempt may run 1 s beyond its hold, 2 attempts.
SHORT = {"poses": 5, "hold_s": 1.0, "move_s": 0.5, "approach_s": 2.0, "relax_extend_s": 1.0,
         "relax_attempts": 2}  # fmt: skip
# Not relaxed, from the start of a hold (segments 3, 5, 7: holds 1, 2, 3), so that the schedule
# follows the holds however far the loop's host_time runs ahead of its t (0.4 s in 10 s here,
# the virtual device's periods running late on this shared machine): 0.3 s in hold 1, an
# extension; from 0.3 s in hold 2 over its first attempt's end (1 s) and 0.75 s into its
# second, a repetition; all of hold 3, never relaxed.
TENSE = {3: ((0.3, 0.6),), 5: ((0.3, 1.75),), 7: ((0.0, 60.0),)}
VERDICTS = ["relaxed", "relaxed", "relaxed", "not_relaxed", "relaxed"]
ATTEMPTS_MADE = [1, 1, 2, 2, 1]


DOC = Path(__file__).resolve().parents[1] / "docs" / "session.md"


def _doc_example() -> str:
    """The worked example of docs/session.md's "The relaxation check", as it stands."""
    section = DOC.read_text(encoding="utf-8").split("## The relaxation check", 1)[1]
    return section.split("```python\n", 1)[1].split("```", 1)[0]


@pytest.fixture(scope="module")
def checked(tmp_path_factory):
    """The checked calibration of the docs' worked example, recorded: (recording, result).

    The example as written, but for the device's port, the output's folder and, as every test
    on this shared machine, normal priority and a watchdog of 250 periods.
    """
    out = tmp_path_factory.mktemp("relax") / "calib_checked.parquet"
    code = _doc_example()
    with virtual_device() as (port, _, _device):
        code = code.replace("udp://127.0.0.1:47000", f"udp://127.0.0.1:{port}")
        code = code.replace('"calib_checked.parquet"', repr(str(out)))
        code = code.replace("companions=[", "priority=0, watchdog_periods=250, companions=[")
        scope = {}
        exec(compile(code, str(DOC), "exec"), scope)
    # The example is the schedule these tests expect.
    assert scope["overrides"] == SHORT and scope["source"].tense_in == TENSE
    result = scope["result"]
    return read_recording(result.path), result


def _replay(gate, *, n, extend, attempts):
    """docs/session.md's rule, read again: the attempts over one checked hold's gate values.

    A period counts while the gate says relaxed (1); the hold is done once ``n`` periods in a
    row counted; an attempt fails once more than ``extend`` of its periods did not count and it
    lasted ``n``; then a new attempt starts, up to ``attempts``. Returns (first, last, outcome)
    row offsets per attempt.
    """
    out, attempt, first, counted = [], 1, 0, 0
    for k, value in enumerate(gate):
        counted = counted + 1 if value == 1 else 0
        length = k - first + 1
        if counted == n:
            return [*out, (first, k, "relaxed")]
        if length - counted > extend and length >= n:
            out.append((first, k, "not_relaxed"))
            if attempt == attempts:
                return out
            attempt, first, counted = attempt + 1, k + 1, 0
    return [*out, (first, len(gate) - 1, "interrupted")]


def test_the_holds_are_extended_repeated_and_given_up_as_scheduled(checked):
    recording, result = checked
    assert result.reason == "completed"
    entry = recording.meta.extra["relaxation"]
    assert entry["checked"] is True and entry["stale_s"] == STALE_S
    holds = entry["holds"]
    print("\n" + "; ".join(
        f"pose {h['pose']}: {h['verdict']}, {len(h['attempts'])} attempt(s), extended "
        f"{h['extended_s']:.3f} s" for h in holds))  # fmt: skip
    assert [h["verdict"] for h in holds] == VERDICTS
    assert [len(h["attempts"]) for h in holds] == ATTEMPTS_MADE
    assert [h["pose"] for h in holds] == [0, 1, 2, 3, 4]
    data = recording.data
    t, host_time = data["t"].to_numpy(), data["host_time"].to_numpy()

    def host_at(t_s):
        return host_time[np.argmin(np.abs(t - t_s))]

    began = recording.meta.extra["companions"]["scheduled_relaxation"]["segments_began_s"]
    # Hold 1: one attempt, its count restarted when the user relaxed again (0.6 s into it, give
    # or take the gate's 5 ms poll), extended by what did not count.
    one = holds[1]
    assert 0.6 <= host_at(one["accepted"]["t_start_s"]) - began["3"] <= 0.6 + 0.05
    assert one["extended_s"] == pytest.approx(one["attempts"][0]["uncounted_s"], abs=1e-9)
    assert 0.2 < one["extended_s"] < 1.0
    # Hold 2: the first attempt failed, the second was accepted once the user relaxed, 1.75 s in.
    two = holds[2]
    assert [a["outcome"] for a in two["attempts"]] == ["not_relaxed", "relaxed"]
    assert two["accepted"]["attempt"] == 2
    assert 1.75 <= host_at(two["accepted"]["t_start_s"]) - began["5"] <= 1.75 + 0.05
    # Hold 3: two attempts of 1 s each (the bound: more than 1 s did not count), then on.
    three = holds[3]
    assert three["accepted"] is None
    for a in three["attempts"]:
        assert a["t_end_s"] - a["t_start_s"] == pytest.approx(1.0, abs=2e-3)
    # Every accepted window is the last hold_s of its attempt.
    for h in holds:
        if h["accepted"]:
            window = h["accepted"]["t_end_s"] - h["accepted"]["t_start_s"] + 1 / RATE
            assert window == pytest.approx(h["hold_s"], abs=1e-9)
            assert h["accepted"]["t_end_s"] == h["attempts"][-1]["t_end_s"]
    # The schedule's minimum and the extensions: the session ran exactly their sum, then the
    # 0.5 s ramp-out.
    summary = recording.meta.extra["session_result"]
    extended = round(sum(h["extended_s"] for h in holds) * RATE)
    assert summary["extended_periods"] == extended
    assert summary["scheduled_periods"] + extended + 495 <= result.periods
    assert result.periods <= summary["scheduled_periods"] + extended + 505
    assert summary["max_periods"] == summary["scheduled_periods"] + 5 * (2 * 2000 - 1000)
    # The gate ran throughout, and the source never failed.
    gate = recording.meta.extra["companions"]["relaxation_gate"]
    assert gate["errors"] == 0 and gate["polls"]["not_relaxed"] > 0


def test_the_host_follows_the_rule_on_the_gate_it_saw(checked):
    # A second reader: the rule of docs/session.md over the recorded `relaxed` column gives the
    # host's attempts, row for row, and the `attempt` column numbers them.
    recording, _ = checked
    data = recording.data
    labelled = data[data["phase"] != -1]
    for hold in recording.meta.extra["relaxation"]["holds"]:
        rows = labelled[labelled["segment"] == hold["segment"]]
        gate = rows["relaxed"].to_numpy()
        t = rows["t"].to_numpy()
        n, extend = round(hold["hold_s"] * RATE), round(hold["extend_s"] * RATE)
        replayed = _replay(gate, n=n, extend=extend, attempts=hold["max_attempts"])
        recorded = [(a["t_start_s"], a["t_end_s"], a["outcome"]) for a in hold["attempts"]]
        assert [(round(t[a], 9), round(t[b], 9), o) for a, b, o in replayed] == recorded, hold

        for number, (a, b, _outcome) in enumerate(replayed, start=1):
            assert np.all(rows["attempt"].to_numpy()[a : b + 1] == number)
    # Outside checked holds, rows carry no attempt.
    assert set(data.loc[data["phase"] == -1, "attempt"]) == {0}


def test_the_gate_the_loop_saw_follows_the_schedule(checked):
    # Away from the windows' edges (the gate polls every 5 ms), the loop saw what the source
    # said: not relaxed in the scheduled stretches of holds 1-3, relaxed elsewhere.
    recording, _ = checked
    data = recording.data
    host_time, segment = data["host_time"].to_numpy(), data["segment"].to_numpy()
    began = recording.meta.extra["companions"]["scheduled_relaxation"]["segments_began_s"]
    expected = np.ones(len(data), dtype=int)
    near = host_time < 0.05  # the gate's first poll
    for k, windows in TENSE.items():
        since = host_time - began[str(k)]
        inside = segment == k
        edges = [began[str(k)] + e for w in windows for e in w]
        edges += [host_time[inside].min(), host_time[inside].max()]
        for a, b in windows:
            expected[inside & (since >= a) & (since < b)] = 0
        near |= np.abs(host_time[:, None] - np.array(edges)[None, :]).min(axis=1) <= 0.02
    assert np.array_equal(data["relaxed"].to_numpy()[~near], expected[~near])
    assert (~near).sum() > 0.9 * len(data)


def test_identify_uses_the_accepted_windows_and_drops_the_hold_never_relaxed(checked, tmp_path):
    from armweight.identify import identify_sagittal

    recording, result = checked
    params = tmp_path / "p.json"
    done = subprocess.run([sys.executable, "-m", "armweight.cli", "identify", str(result.path),
                           "--out", str(params)], capture_output=True, text=True)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "4 holds (labels)" in done.stdout
    assert "relaxation-checked: 4 of 5 holds relaxed" in done.stdout
    dropped = [line for line in done.stdout.splitlines() if "left out" in line]
    assert dropped == ["warning: 1 of 5 checked holds left out, the user never relaxed for a "
                       "whole hold: pose 3 (not relaxed)"]  # fmt: skip
    written = json.loads(params.read_text())["holds"]["relaxation"]
    assert written == {"checked": 5, "used": [0, 1, 2, 4],
                       "dropped": [{"pose": 3, "verdict": "not_relaxed"}]}  # fmt: skip
    # Each hold's mean force is the mean over its accepted window, trimmed as identify trims
    # (0.5 s at the start, 0.2 s at the end), computed here from the rows.
    ident = identify_sagittal(recording)
    data = recording.data
    windows = {h["pose"]: h["accepted"] for h in recording.meta.extra["relaxation"]["holds"]}
    table = ident.holds.table
    assert list(table["label"]) == [0, 1, 2, 4]
    for row in table.itertuples(index=False):
        w = windows[row.label]
        inside = (data["t"] >= w["t_start_s"] + 0.5 - 1e-9) & (
            data["t"] <= w["t_end_s"] - 0.2 + 1e-9
        )
        assert row.n_samples == inside.sum()
        assert row.F_mean_N == pytest.approx(data.loc[inside, "F"].mean(), rel=1e-12)
    assert ident.jm.n_poses == 4


def test_without_a_relaxation_source_the_checked_holds_run_unchecked_and_say_so(tmp_path):
    out = tmp_path / "plain.parquet"
    with virtual_device() as (port, _, _device):
        done = subprocess.run(
            [sys.executable, "-m", "armweight.cli", "session", "run", "v-calibration",
             "--subject", "P03", "--device", f"udp://127.0.0.1:{port}", "--set", "poses=4",
             "--set", "hold_s=0.5", "--set", "move_s=0.5", "--set", "approach_s=2.0",
             "--priority", "0", "--watchdog-periods", "250", "--out", str(out)],
            capture_output=True, text=True,
        )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    notes = [line for line in done.stdout.splitlines() if line.startswith("note: no relax")]
    assert notes == [
        "note: no relaxation source (EMG): the 4 checked hold(s) run unchecked, each for its "
        "nominal duration; give the session an EMG stream to check them"
    ]
    recording = read_recording(out)
    entry = recording.meta.extra["relaxation"]
    assert entry["checked"] is False and entry["holds_unchecked"] == 4
    summary = recording.meta.extra["session_result"]
    assert (
        summary["extended_periods"] == 0 and summary["max_periods"] == summary["scheduled_periods"]
    )
    assert set(recording.data["attempt"]) == {0}
    # identify reads it as before: every labelled hold.
    from armweight.identify import identify_sagittal

    ident = identify_sagittal(recording, hold_settings={"trim_start_s": 0.1, "trim_end_s": 0.1})
    assert ident.relaxation is None and ident.holds.n_holds == 4


# --- Without a device: the schema, the plan, identification on known parameters --------------


def test_the_shipped_calibrations_check_their_holds_with_the_documented_defaults():
    for name in ("v-calibration", "j-estimation"):
        protocol = load_protocol(name)
        defaults = protocol.defaults
        assert (defaults["relax_extend_s"], defaults["relax_attempts"],
                defaults["relax_stale_s"]) == (EXTEND_S, ATTEMPTS, STALE_S)  # fmt: skip
        joints = 1 if protocol.device == "sagittal" else 5
        segments = compile_protocol(protocol, joints=joints, rate_hz=RATE)
        holds = [s for s in segments if s.phase == "hold"]
        assert holds and all(s.check == Check() for s in holds)
        assert all(s.check is None for s in segments if s.phase != "hold")


def test_a_check_on_anything_but_a_position_hold_is_refused_in_one_line(tmp_path):
    text = load_protocol("v-calibration").source
    from importlib.resources import files

    shipped = (files("armweight") / "data" / "protocols" / text).read_text()
    bad = shipped.replace('  from = "previous"\n  duration = "move_s"\n  cue = "relax"\n',
                          '  from = "previous"\n  duration = "move_s"\n  cue = "relax"\n'
                          '  check = "relaxed"\n')  # fmt: skip
    assert bad != shipped
    path = tmp_path / "bad.toml"
    path.write_text(bad)
    with pytest.raises(ArmweightError, match=r"steps\[1\]\.do\[0\]\.check is only for a position "
                                             r"hold"):  # fmt: skip
        load_protocol(path)
    path.write_text(shipped.replace('check = "relaxed"', 'check = "calm"'))
    with pytest.raises(ArmweightError, match=r"check must be one of relaxed, got 'calm'"):
        load_protocol(path)
    with pytest.raises(ArmweightError, match="relax_attempts must be a whole number ≥ 1"):
        compile_protocol("v-calibration", joints=1, rate_hz=RATE, overrides={"relax_attempts": 0})


def test_the_plan_needs_a_gate_and_one_staleness_bound():
    segments = compile_protocol("v-calibration", joints=1, rate_hz=RATE, overrides={"poses": 4})
    plain, plan = plan_checks(segments, [])
    assert not plan.enforced and plan.holds == 4 and all(s.check is None for s in plain)
    source = ScheduledRelaxation()
    kept, plan = plan_checks(segments, [source, RelaxationGate(source)])
    assert plan.enforced and kept == segments
    mixed = list(segments)
    mixed[1] = mixed[1].__class__(**{**mixed[1].__dict__, "check": Check(stale_s=0.5)})
    with pytest.raises(ArmweightError, match="different check_stale bounds"):
        plan_checks(mixed, [RelaxationGate(source)])


def _with_verdicts(recording, holds, *, key="holds"):
    meta = recording.meta
    extra = {**meta.extra, "relaxation": {"checked": True, key: holds}}
    return Recording(data=recording.data, meta=RecordingMeta(**{**meta.__dict__, "extra": extra}))


def test_a_recovered_recording_reads_its_verdicts_from_the_rows(checked):
    # A host that died leaves the journal's sidecar: the plan, no verdicts. Read from the rows'
    # relaxed and attempt columns, the verdicts select the same samples as the host's records.
    from armweight.identify.verdicts import select_relaxed

    recording, _ = checked
    fixed = ("segment", "pose", "hold_s", "extend_s", "max_attempts")
    planned = [{k: h[k] for k in fixed} for h in recording.meta.extra["relaxation"]["holds"]]
    recovered = _with_verdicts(recording, planned, key="planned")
    (kept, selection), (read, from_rows) = select_relaxed(recording), select_relaxed(recovered)
    assert (from_rows.used, from_rows.dropped) == (selection.used, selection.dropped)
    assert selection.dropped == ((3, "not_relaxed"),)
    for pose, window in selection.windows.items():
        assert from_rows.windows[pose] == pytest.approx(window, abs=1e-9)
    assert np.array_equal(kept.data["pose"].to_numpy(), read.data["pose"].to_numpy())


def test_identify_recovers_known_parameters_from_the_relaxed_windows_only():
    # Seeded V(7) data (m_eq 1.93 kg, φ_h 0.21 rad, V Table 4) with 8 holds of 4 s. The user
    # pushed (+4 N) during the first 2 s of hold 2, whose accepted window is its last 2 s, and
    # throughout hold 5, never relaxed (+6 N). With the verdicts, the fit's 95 % intervals hold
    # the true parameters; without them, the pushes bias m_eq by ten times its error or more.
    from armweight.identify import identify_sagittal
    from armweight.sim import synthetic_calibration

    truth = {"m_eq": 1.93, "phi": 0.21}
    recording = synthetic_calibration(**truth, n_poses=8, hold_s=4.0, pose_labels=True, seed=4)
    data = recording.data.copy()
    t = data["t"].to_numpy()
    pose = data["pose"].to_numpy()
    span = {k: (t[pose == k].min(), t[pose == k].max()) for k in range(8)}
    pushed = (pose == 2) & (t < span[2][1] - 2.0 + 1e-9)
    data.loc[pushed, "F"] += 4.0
    data.loc[pose == 5, "F"] += 6.0
    holds = []
    for k in range(8):
        verdict = "not_relaxed" if k == 5 else "relaxed"
        start = span[k][1] - 2.0 + 1e-3 if k == 2 else span[k][0]
        accepted = None if k == 5 else {"t_start_s": start, "t_end_s": span[k][1]}
        holds.append({"segment": 2 * k + 1, "pose": k, "verdict": verdict, "accepted": accepted})
    corrupted = Recording(data=data, meta=recording.meta)
    checked = identify_sagittal(_with_verdicts(corrupted, holds))
    unchecked = identify_sagittal(corrupted)
    fit = checked.jm
    assert fit.ci95["m_eq_kg"][0] <= truth["m_eq"] <= fit.ci95["m_eq_kg"][1]
    assert fit.ci95["phi_c0"][0] <= truth["phi"] <= fit.ci95["phi_c0"][1]
    assert checked.holds.n_holds == 7 and checked.relaxation.dropped == ((5, "not_relaxed"),)
    print(
        f"\nm_eq: with the verdicts {fit.m_eq_kg:.4f} {fit.ci95['m_eq_kg']}, without "
        f"{unchecked.jm.m_eq_kg:.4f} {unchecked.jm.ci95['m_eq_kg']} (truth 1.93 kg)"
    )
    error, biased = abs(fit.m_eq_kg - truth["m_eq"]), abs(unchecked.jm.m_eq_kg - truth["m_eq"])
    assert biased > 10 * error and biased > 0.05
    # A recording without verdicts is left as it is.
    from armweight.identify.verdicts import select_relaxed

    same, selection = select_relaxed(recording)
    assert same is recording and selection is None


def test_identify_arm_uses_the_accepted_window_of_each_hold():
    # J's Full on a simulated P1/P2 calibration (sensitivity poses 14 and 20): the user pushed
    # during the first half of pose 14's hold, whose accepted window is its second half. With
    # the verdicts, Full fits that window alone: exactly the fit of the uncorrupted recording
    # whose pose 14 is labelled on that window only.
    from armweight.arm import ArmRobot, identify_arm
    from armweight.sim import arm_protocols as ap
    from armweight.sim.arm_participant import sample_arm_participant

    robot = ArmRobot()
    poses = [ap.J_SENSITIVITY_POSES_DEG[13], ap.J_SENSITIVITY_POSES_DEG[19]]
    participant = sample_arm_participant(3)
    clean = ap.simulate_arm_calibration(participant, robot, poses=poses, labels=[14, 20],
                                        hold_s=3.0, move_s=0.5, seed=0)  # fmt: skip
    data = clean.data
    t, pose = data["t"].to_numpy(), data["pose"].to_numpy()
    t0, t1 = t[pose == 14].min(), t[pose == 14].max()
    window = {"t_start_s": t1 - 1.5, "t_end_s": t1}
    whole = {"t_start_s": t[pose == 20].min(), "t_end_s": t[pose == 20].max()}
    holds = [{"segment": 1, "pose": 14, "verdict": "relaxed", "accepted": window},
             {"segment": 3, "pose": 20, "verdict": "relaxed", "accepted": whole}]  # fmt: skip
    pushed = data.copy()
    cuff = robot.cuffs["forearm"]
    pushed.loc[(pose == 14) & (t < t1 - 1.5), f"{cuff}_fz"] += 15.0
    checked = identify_arm(_with_verdicts(Recording(data=pushed, meta=clean.meta), holds), robot,
                           method="full", poses=[14, 20])  # fmt: skip
    relabelled = data.copy()
    relabelled.loc[(pose == 14) & (t < t1 - 1.5 - 5e-4), "pose"] = -1
    reference = identify_arm(Recording(data=relabelled, meta=clean.meta), robot, method="full",
                             poses=[14, 20])  # fmt: skip
    for segment in reference.mass_kg:
        assert checked.mass_kg[segment] == pytest.approx(reference.mass_kg[segment], rel=1e-12)
    assert checked.holds_used == (14, 20) and checked.relaxation.used == (14, 20)
    # Without the verdicts the push enters the fit.
    unchecked = identify_arm(Recording(data=pushed, meta=clean.meta), robot, method="full",
                             poses=[14, 20])  # fmt: skip
    assert unchecked.mass_kg["forearm"] != pytest.approx(reference.mass_kg["forearm"], rel=1e-3)
    assert t0 < t1 - 1.5


@pytest.mark.slow
def test_v_calibration_with_one_repeated_hold_identifies_as_the_relaxed_one(tmp_path):
    # V's whole calibration (20 holds of 5 s, the shipped check: 5 s extension, 3 attempts)
    # through the wire; the user is not relaxed during the first 7 s of pose 7's hold: its
    # first attempt fails at 5 s, its second is accepted 5 s after the user relaxed. identify
    # on it gives m_eq and φ_h inside the 95 % intervals of the all-relaxed calibration (the
    # offline simulation of the same participant, as tests/test_session.py compares).
    from armweight.identify import identify_sagittal
    from armweight.session.host import run_session, sagittal_device
    from armweight.sim.participant import sample_participant
    from armweight.sim.protocols import simulate_calibration

    participant = sample_participant(3)
    lever = participant.geometry(0.0, rail_offset_m=AbleRobot().rail_offset_m).s
    segments = compile_protocol("v-calibration", joints=1, rate_hz=RATE)
    hold7 = next(k for k, s in enumerate(segments) if s.pose == 7)
    source = ScheduledRelaxation(tense_in={hold7: [(0.0, 7.0)]})
    with virtual_device() as (port, _, _device):
        result = run_session(
            segments, device=sagittal_device(), uri=f"udp://127.0.0.1:{port}",
            out=tmp_path / "calib.parquet",
            controllers={"position": PositionLaw(nominal_compensation(AbleRobot()))},
            protocol=Protocol("calibration"), protocol_name="v-calibration",
            meta=RecordingMeta(l_m=float(lever), subject="P03"), priority=0,
            watchdog_periods=250, companions=[source, RelaxationGate(source)],
        )  # fmt: skip
    assert result.reason == "completed"
    recording = read_recording(result.path)
    holds = recording.meta.extra["relaxation"]["holds"]
    assert [len(h["attempts"]) for h in holds] == [1] * 7 + [2] + [1] * 12
    assert all(h["verdict"] == "relaxed" for h in holds)
    assert holds[7]["accepted"]["attempt"] == 2
    summary = identify_sagittal(recording).summary()
    wire = summary[summary["model"] == "jm"].iloc[0]
    offline = identify_sagittal(simulate_calibration(participant, seed=0)).summary()
    offline = offline[offline["model"] == "jm"].iloc[0]
    print(
        f"\none hold repeated: m_eq {wire['m_eq_kg']:.4f} kg, phi {wire['phi_rad']:.4f} rad; "
        f"all relaxed (offline): m_eq {offline['m_eq_kg']:.4f} [{offline['m_eq_lo']:.4f}, "
        f"{offline['m_eq_hi']:.4f}], phi {offline['phi_rad']:.4f} [{offline['phi_lo']:.4f}, "
        f"{offline['phi_hi']:.4f}]; extended {holds[7]['extended_s']:.3f} s"
    )
    assert offline["m_eq_lo"] <= wire["m_eq_kg"] <= offline["m_eq_hi"]
    assert offline["phi_lo"] <= wire["phi_rad"] <= offline["phi_hi"]


def test_the_sidecar_lists_every_checked_hold_of_a_session_stopped_midway():
    # The host's records of a session stopped during hold 1's second attempt (periods at 1 kHz):
    # hold 0 relaxed, hold 1 interrupted, holds 2 and 3 never begun. Every checked hold has its
    # entry, and identify keeps hold 0 alone.
    from armweight.session.checks import CheckPlan, verdicts_entry

    segments = compile_protocol("v-calibration", joints=1, rate_hz=RATE, overrides={"poses": 4})
    checked = [k for k, s in enumerate(segments) if s.check is not None]
    records = [
        {"segment": checked[0], "pose": 0, "attempt": 1, "first_period": 3000,
         "last_period": 8199, "outcome": "relaxed", "uncounted_periods": 200},
        {"segment": checked[1], "pose": 1, "attempt": 1, "first_period": 10200,
         "last_period": 20200, "outcome": "not_relaxed", "uncounted_periods": 5001},
        {"segment": checked[1], "pose": 1, "attempt": 2, "first_period": 20201,
         "last_period": 21000, "outcome": "interrupted", "uncounted_periods": 800},
    ]  # fmt: skip
    plan = CheckPlan(holds=4, enforced=True)
    entry = verdicts_entry(records, segments, rate_hz=RATE, plan=plan, reason="stop_requested")
    holds = entry["holds"]
    assert [h["verdict"] for h in holds] == ["relaxed", "interrupted", "not_reached", "not_reached"]
    assert holds[0]["accepted"] == {"attempt": 1, "t_start_s": 3.2, "t_end_s": 8.199}
    assert holds[0]["extended_s"] == pytest.approx(0.2)
    assert holds[1]["accepted"] is None and holds[1]["extended_s"] == pytest.approx(5.801)
    assert holds[2]["not_reached_because"] == "stop_requested" and holds[3]["attempts"] == []
    t = np.arange(22000) / RATE
    pose = np.full(t.size, -1)
    segment = np.zeros(t.size, dtype=int)
    pose[3000:8200], segment[3000:8200] = 0, checked[0]
    pose[10200:21001], segment[10200:21001] = 1, checked[1]
    data = pd.DataFrame({"t": t, "q": 0.0, "F": 1.0, "pose": pose, "segment": segment})
    recording = Recording(data=data, meta=RecordingMeta(sample_rate_hz=RATE))
    from armweight.identify.verdicts import select_relaxed

    kept, selection = select_relaxed(_with_verdicts(recording, holds))
    assert selection.used == (0,) and selection.dropped == ((1, "interrupted"),)
    labelled = kept.data.loc[kept.data["pose"] >= 0, "t"]
    assert (labelled.min(), labelled.max(), len(labelled)) == (3.2, 8.199, 5000)
