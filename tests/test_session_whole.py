"""``armweight session v`` and ``session j``: whole sessions on virtual devices, for real.

Each test starts ``armweight device serve`` as a subprocess on loopback
(:func:`test_session.virtual_device`) and runs the whole-session command as another
subprocess, as a lab would. The protocols are shortened with ``--set`` (the same paths as the
papers' lengths, which the slow acceptance tests in ``test_session_acceptance.py`` run).
"""

import itertools
import json
import re
import signal
import subprocess
import sys

import numpy as np
import pytest
from test_session import PARTICIPANT, virtual_device

from armweight.io import read_params, read_recording, write_params
from armweight.sim.able import AbleRobot
from armweight.sim.protocols import nominal_compensation
from armweight.whole.steps import STATE_FILE, law_order, split_overrides

# The loop at normal priority, and a watchdog that a stall of this shared machine does not trip.
_TOLERANT = ("--priority", 0, "--watchdog-periods", 1000)

# V's protocols shortened: 4 calibration holds of 1 s (a 2-s approach to the first), blocks of
# 2 movements of 2 s with 0.2-s static holds and a 0.3-s hand-over, pauses of 0.2 s.
_V_SHORT = ("--set", "poses=4", "--set", "hold_s=1", "--set", "move_s=0.5", "--set",
            "approach_s=0.5", "--set", "v-calibration:approach_s=2", "--set", "movements=2",
            "--set", "trial_s=2", "--set", "static_hold_s=0.2", "--set", "hand_over_s=0.3",
            "--set", "pause_s=0.2", "--quick")  # fmt: skip


def _command(*argv):
    return [sys.executable, "-m", "armweight.cli", *map(str, argv)]


def _run(*argv, stdin=subprocess.DEVNULL, input=None):
    return subprocess.run(_command(*argv), capture_output=True, text=True, check=False,
                          stdin=None if input is not None else stdin, input=input)  # fmt: skip


def _lever_m():
    from armweight.sim.participant import sample_participant

    participant = sample_participant(PARTICIPANT)
    return float(participant.geometry(0.0, rail_offset_m=AbleRobot().rail_offset_m).s)


def _robot_file(tmp_path):
    path = tmp_path / "robot.json"
    write_params(path, {"schema_version": 1, "kind": "robot_dynamics", "provenance": {},
                        **nominal_compensation(AbleRobot()).to_dict()})  # fmt: skip
    return path


def _v_args(port, out, robot, *more):
    return ("session", "v", "--device", f"udp://127.0.0.1:{port}", "--participant-id", "P03",
            "--l-m", f"{_lever_m():.6f}", "--robot", robot, "--out", out, *_TOLERANT,
            *_V_SHORT, *more)  # fmt: skip


def _state(out):
    return json.loads((out / STATE_FILE).read_text())


def test_v_session_resumes_after_ctrl_c_and_completes(tmp_path):
    out, robot = tmp_path / "session", _robot_file(tmp_path)
    with virtual_device() as (port, _, _device):
        process = subprocess.Popen(_command(*_v_args(port, out, robot, "--yes")),
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                   stdin=subprocess.DEVNULL)  # fmt: skip
        seen = []
        # Ctrl-C once the first BC block is under way (its first progress line).
        for line in process.stdout:
            seen.append(line)
            if re.search(r"\[\d+/\d+ learning-bc-1\]", line):
                process.send_signal(signal.SIGINT)
                break
        rest, err = process.communicate(timeout=120)
        seen.append(rest)
        first = "".join(seen)
        assert process.returncode == 130, first + err
        assert "learning-bc-1 ended early (stop_requested)" in first, first
        state = _state(out)
        done = [name for name, entry in state["steps"].items() if entry["done"]]
        assert done == ["calibration", "identify", "robot-file"], state["steps"]
        assert state["steps"]["learning-bc-1"] == {
            **state["steps"]["learning-bc-1"],
            "done": False,
            "reason": "stop_requested",
        }
        assert state["resume_at"] == "learning-bc-1"
        # The stopped block's recording is complete up to the stop, and says so.
        stopped = read_recording(out / "recordings" / "learning_P03_1_bc.parquet")
        assert stopped.meta.extra["session_result"]["reason"] == "stop_requested"
        calibration = out / "recordings" / "calib_P03.parquet"
        written = calibration.stat().st_mtime_ns
        # Another lever arm than the done steps' is refused in one line, before anything runs.
        changed = _run(*_v_args(port, out, robot, "--yes", "--l-m", "0.2"))
        assert changed.returncode == 2, changed.stdout + changed.stderr
        assert len(changed.stderr.strip().splitlines()) == 1, changed.stderr
        assert "option l_m was" in changed.stderr and "Traceback" not in changed.stderr
        # The same command resumes at the stopped block and finishes. A block whose law fell
        # back (a stall of this shared machine tripping its period or jump checks) ends its
        # step early, and the same command again redoes it: at most twice more here.
        again = _run(*_v_args(port, out, robot, "--yes"))
        first_resume = again.stdout
        for _ in range(2):
            if again.returncode != 3 or "ended early (law_fallback" not in again.stdout:
                break
            again = _run(*_v_args(port, out, robot, "--yes"))
    assert again.returncode == 0, again.stdout + again.stderr
    again = subprocess.CompletedProcess(again.args, 0, first_resume, again.stderr)
    for k, name in enumerate(("calibration", "identify", "robot-file"), 1):
        assert re.search(rf"step {k}/\d+ {name}: done .*, skipped", again.stdout), again.stdout
    assert "step 4/" in again.stdout and "learning-bc-1: learning block 1 under BC" in again.stdout
    assert calibration.stat().st_mtime_ns == written  # not rerun
    state = _state(out)
    assert all(entry["done"] for entry in state["steps"].values())
    assert list(state["steps"]) == state["plan"]
    # V's order: transparent first, then the three laws in the seeded order, recorded.
    order = state["validation_order"]
    assert order[0] == "transparent" and sorted(order[1:]) == ["bc", "ffcm", "fftf"]
    assert order[1:] == law_order(0, ("bc", "fftf", "ffcm"))
    # The redone block is complete this time; every validation block too, under its law.
    redone = read_recording(out / "recordings" / "learning_P03_1_bc.parquet")
    assert redone.meta.extra["session_result"]["complete"]
    for k, law in enumerate(order, 1):
        block = read_recording(out / "recordings" / f"validation_P03_{k}_{law}.parquet")
        assert block.meta.extra["session_result"]["complete"]
        assert block.meta.protocol.law == law
    # The study's layout: tables/ (analyze) and index.html (report); the files between steps.
    for name in ("identification", "tracking", "static", "analysis"):
        assert any((out / "tables").glob(f"{name}.*")), name
    assert (out / "index.html").read_text().startswith("<!DOCTYPE html>")
    ident = (out / "tables" / "identification.csv").read_text()
    assert "P03" in ident
    # The learned lines went into the laws: FFCM's file holds both V(15) and V(16) terms.
    ffcm = read_params(out / "params" / "ff_ffcm.json", kind="feedforward")
    assert ffcm["fftf"] == read_params(out / "params" / "ff_fftf.json", kind="feedforward")["fftf"]
    # V(16)'s line, fitted on the session's own FFTF blocks: finite, inside its interval.
    line = ffcm["ffcm"]
    assert ffcm["stage"] == "ffcm" and line["n_samples"] > 0 and line["n_recordings"] >= 1
    for key in ("slope_N_rad", "intercept_N"):
        lo, hi = line["ci95"][key]
        assert np.isfinite(line[key]) and lo < line[key] < hi, (key, line)
    tracking = (out / "tables" / "tracking.csv").read_text()
    assert all(law in tracking for law in order)


def test_the_answer_n_moves_nothing(tmp_path):
    out = tmp_path / "session"
    with virtual_device() as (port, _, device):
        done = _run("session", "v", "--device", f"udp://127.0.0.1:{port}", "--participant-id",
                    "P03", "--l-m", "0.16", "--out", out, *_TOLERANT, input="n\n")  # fmt: skip
    assert done.returncode == 1, done.stdout + done.stderr
    assert "step 1/" in done.stdout and "calibration moves the robot" in done.stdout
    assert "nothing moved" in done.stdout
    # The device never received a command, and no recording was begun.
    assert device["commands"] == 0, device
    assert not list((out / "recordings").iterdir())
    assert not any(entry.get("done") for entry in _state(out)["steps"].values())


def test_v_plan_has_vs_counts_and_asks_for_the_arm_out_before_v14():
    from armweight.whole.v import VSessionOptions, v_steps

    steps, extra = v_steps(VSessionOptions("P03", 0.16, "udp://127.0.0.1:9"))
    plan = [s.name for s in steps]
    assert plan[:4] == ["calibration", "identify", "robot-excitation", "identify-robot"]
    assert plan[-2:] == ["analyze", "report"]
    # V section 2.3.2: a transparent block and 6 BC blocks, 6 FFTF blocks, 4 validation
    # blocks, a pause between consecutive blocks (and one while FFTF is learned).
    assert plan.index("learning-tr-1") < plan.index("learning-bc-1") < plan.index("learn-fftf")
    assert sum(n.startswith("learning-bc-") for n in plan) == 6
    assert sum(n.startswith("learning-fftf-") for n in plan) == 6
    assert sum(n.startswith("validation-") for n in plan) == 4
    assert sum(n.startswith("pause-") for n in plan) == 6 + 6 + 3
    assert extra["counts"] == {"blocks": 6, "familiarization": 1, "movements": "30",
                               "pause_s": 180.0}  # fmt: skip
    moves = {s.name for s in steps if s.moves}
    assert moves == {
        n for n in plan if n.startswith(("calibration", "robot-", "learning-", "validation-"))
    } - {"robot-file"}
    by_name = {s.name: s for s in steps}
    # The robot alone for V(14): the arm out first, and back in before the next block.
    assert "arm out" in by_name["robot-excitation"].ask
    assert "back in" in by_name["learning-tr-1"].ask
    quick, _ = v_steps(VSessionOptions("P03", 0.16, "udp://x", robot_device="udp://y",
                                       quick=True))  # fmt: skip
    names = [s.name for s in quick]
    assert [n for n in names if n.startswith("learning-")] == ["learning-bc-1", "learning-fftf-1"]
    assert all(s.ask is None for s in quick)


def test_a_closed_stdin_without_yes_is_refused_in_one_line(tmp_path):
    done = _run(
        "session",
        "v",
        "--device",
        "udp://127.0.0.1:9",
        "--participant-id",
        "P03",
        "--l-m",
        "0.16",
        "--robot",
        _robot_file(tmp_path),
        "--out",
        tmp_path / "s",
    )
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0 and "Traceback" not in done.stderr
    assert "stdin is closed" in done.stderr and "--yes" in done.stderr


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (("--yes",), "--robot ROBOT.json"),  # V(14) needs the arm out: nobody to remove it
        (("--robot", "x.json", "--set", "hold=2"), "no step of this session takes hold"),
        (("--robot", "x.json", "--set", "v-block:poses=3"), "no step of this session takes"),
        (("--robot", "missing.json"), "missing.json"),
    ],
)
def test_bad_options_are_one_line(tmp_path, extra, message):
    _robot_file(tmp_path).rename(tmp_path / "x.json")
    done = subprocess.run(_command("session", "v", "--device", "udp://127.0.0.1:9",
                                   "--participant-id", "P03", "--l-m", "0.16", "--out",
                                   tmp_path / "s", *extra), capture_output=True, text=True,
                          cwd=tmp_path, stdin=subprocess.DEVNULL, check=False)  # fmt: skip
    assert done.returncode == 2, done.stdout + done.stderr
    assert done.stderr.strip().count("\n") == 0 and message in done.stderr, done.stderr


def test_overrides_go_to_every_protocol_that_takes_them():
    per, session = split_overrides(
        ["hold_s=2", "v-block:movements=4", "pause_s=10"],
        ("v-calibration", "v-excitation", "v-block"),
        {"pause_s": float},
    )
    assert per == {"v-calibration": {"hold_s": "2"}, "v-excitation": {},
                   "v-block": {"movements": "4"}}  # fmt: skip
    assert session == {"pause_s": 10.0}


def test_the_validation_order_is_the_quick_studys_first_participants():
    # armweight.study.run.run_v draws participant k's order as the k-th permutation of
    # default_rng([seed, 3]): participant 0 of the quick study (seed 0) has this one.
    rng = np.random.default_rng([0, 3])
    assert law_order(0, ("bc", "fftf", "ffcm")) == list(rng.permutation(["bc", "fftf", "ffcm"]))


def _arm_participant():
    from armweight.sim.arm_participant import sample_arm_participant

    return sample_arm_participant(PARTICIPANT)


def _docs_first_try():
    """The ``armweight session j`` command of docs/session.md's "A first try" block."""
    import shlex
    from pathlib import Path

    text = (Path(__file__).resolve().parent.parent / "docs" / "session.md").read_text()
    block = text.split("### A first try on the virtual devices", 1)[1].split("```sh", 1)[1]
    block = block.split("```", 1)[0].replace("\\\n", " ")
    line = next(line for line in block.splitlines() if line.startswith("armweight session j"))
    return shlex.split(line)[1:]


def test_j_session_of_the_docs_first_try_writes_the_study_layout(tmp_path):
    from armweight.arm import ArmRobot
    from armweight.arm.model import ArmWeightModel

    out, person = tmp_path / "session", _arm_participant()
    argv = _docs_first_try()
    # The docs' participant is the virtual device's, its measures as the device draws them.
    given = dict(itertools.pairwise(argv))
    assert float(given["--height-m"]) == pytest.approx(person.height_m, abs=1e-4)
    assert float(given["--mass-kg"]) == pytest.approx(person.body_mass_kg, abs=0.01)
    assert given["--sex"] == person.sex
    with virtual_device("--plant", "armin", "--strap-pose", 14) as (port, _, _device):
        argv = [a.replace("udp://127.0.0.1:47001", f"udp://127.0.0.1:{port}")
                .replace("session_j_P03", str(out)) for a in argv]  # fmt: skip
        done = _run(*argv, *_TOLERANT)
    assert done.returncode == 0, done.stdout + done.stderr
    assert re.search(r"step 1/10 calibration", done.stdout)
    state = _state(out)
    order = state["efficacy_order"]
    assert order[0] == "active" and sorted(order[1:]) == ["average", "equilibrium", "full"]
    assert all(entry["done"] for entry in state["steps"].values())
    for method in ("average", "full", "equilibrium"):
        assert read_params(out / "params" / f"P03_{method}.json", kind="arm_weight")
    assert (out / "index.html").is_file() and (out / "tables" / "analysis.json").is_file()
    import pandas as pd
    import pinocchio

    torques = pd.read_csv(out / "tables" / "support_torques.csv")
    robot = ArmRobot()
    data = robot.model.createData()
    joints = robot.joint_names
    # A second reader of what the robot gave: under a method the command is the robot's own
    # gravity plus the model's support, J(2)/J(4)/J(5) (sim.hpp, ArmController, once handed
    # over), so tau_cmd - g(q) - tau_model(q) vanishes on every row of the support condition,
    # with g from pinocchio on the URDF and tau_model from the parameter file. 0.01 N·m: the
    # controller's g is ArmRobot.gravity (9.80665 m/s²), pinocchio's 9.81 (0.035 % of ~7 N·m).
    for method in order:
        run = read_recording(out / "recordings" / f"efficacy_P03_{method}.parquet",
                             required=("t",))  # fmt: skip
        phases = run.meta.extra["session"]["phases"]
        held = run.data[run.data["phase"] == phases.index("support")]
        held = held.iloc[len(held) // 6 : -len(held) // 6]  # past the 0.2-s hand-over
        q = held[[f"q_{j}" for j in joints]].to_numpy()
        tau = held[[f"tau_cmd_{j}" for j in joints]].to_numpy()
        gravity = np.array([pinocchio.computeGeneralizedGravity(robot.model, data, x) for x in q])
        support = np.zeros_like(tau)
        if method != "active":
            model = ArmWeightModel(read_params(out / "params" / f"P03_{method}.json"), robot)
            support = np.array([model.torque(x) for x in q])
        assert np.abs(tau - gravity - support).max() < 0.01, method
        if method != "active":
            rows = torques[torques["condition"] == method]
            big = rows.loc[rows["tau_model_Nm"].abs().idxmax()]
            # The session's table says the same: the support beyond the robot's gravity is the
            # model's torque at the held angles.
            print(f"\n{method}: pose {big.pose} {big.joint}: support {big.tau_support_Nm:.3f} "
                  f"N·m, model {big.tau_model_Nm:.3f} N·m; largest row residual "
                  f"{np.abs(tau - gravity - support).max():.4f} N·m")  # fmt: skip
            assert np.allclose(rows["tau_support_Nm"], rows["tau_model_Nm"], rtol=0, atol=0.01)
        else:
            rows = torques[torques["condition"] == "active"]
            assert np.abs(rows["tau_support_Nm"]).max() < 0.01  # transparent: no support
