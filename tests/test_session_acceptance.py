"""Acceptance of the whole sessions against the offline quick study (issue 27, item 5).

One V session and one J session in real time on the virtual devices, with participants and
seeds of ``armweight study --quick`` (master seed 0: V session 2's participant 0 has seed 2000,
J efficacy's participant 0 seed 5000, ``StudyConfig.seeds``), at the quick study's counts, are
compared with that offline study's tables: the identification inside its 95 % intervals, the
laws' tracking in the same order, the methods' parameters and holding torques within 5 %.

The offline study is run once (about 8 minutes of CPU here) unless ``ARMWEIGHT_QUICK_STUDY``
names a folder that ``armweight study --quick`` wrote. Slow: about 7 minutes of real time for
J's session and 20 for V's (its 3-minute pauses included).
"""

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from test_session import virtual_device

from armweight.io import read_params, read_recording

pytestmark = pytest.mark.slow

#: V session 2's first participant of the quick study (seed 0 · 10⁴ + 2 · 10³ + 0): the virtual
#: device draws from V session 2's population, so it is the same person.
V_SEED = 2000
#: J efficacy's first participant of the quick study (seed 0 · 10⁴ + 5 · 10³ + 0).
J_SEED = 5000
_TOLERANT = ("--priority", 0, "--watchdog-periods", 250)


@pytest.fixture(scope="module")
def quick_study(tmp_path_factory):
    given = os.environ.get("ARMWEIGHT_QUICK_STUDY")
    if given:
        return Path(given)
    out = tmp_path_factory.mktemp("quick") / "study"
    done = subprocess.run([sys.executable, "-m", "armweight.cli", "study", "--quick", "--out",
                           str(out)], capture_output=True, text=True, check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    return out


def _session(*argv):
    start = time.monotonic()
    command = [sys.executable, "-m", "armweight.cli", "session", *argv, *_TOLERANT, "--yes",
               "--quick"]  # fmt: skip
    done = subprocess.run([str(c) for c in command], capture_output=True, text=True,
                          stdin=subprocess.DEVNULL, check=False)  # fmt: skip
    wall = time.monotonic() - start
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr
    return wall


def test_a_v_session_matches_the_quick_study(tmp_path, quick_study):
    from armweight.sim.able import AbleRobot
    from armweight.sim.participant import V_SESSION_2, sample_participant

    person = sample_participant(V_SEED)
    assert person == sample_participant(V_SEED, V_SESSION_2)  # the study's session-2 person
    lever = float(person.geometry(0.0, rail_offset_m=AbleRobot().rail_offset_m).s)
    subject = f"virtual-{V_SEED}"
    out = tmp_path / "v"
    with (
        virtual_device("--participant", V_SEED, "--seed", V_SEED) as (port, _, _d),
        virtual_device("--no-user") as (robot_port, _, _r),
    ):
        wall = _session("v", "--device", f"udp://127.0.0.1:{port}", "--robot-device",
                        f"udp://127.0.0.1:{robot_port}", "--participant-id", subject, "--l-m",
                        f"{lever:.6f}", "--out", out)  # fmt: skip
    offline = pd.read_csv(quick_study / "tables" / "identification.csv")
    wire = pd.read_csv(out / "tables" / "identification.csv")
    mine = wire[wire["model"] == "jm"].iloc[0]
    ref = offline[(offline["subject"] == subject) & (offline["model"] == "jm")].iloc[0]
    print(f"\nV session, wall time {wall:.0f} s (quick counts, V's 3-min pauses)")
    print(
        f"identification: wire m_eq {mine.m_eq_kg:.4f} kg, phi {mine.phi_rad:.4f} rad; offline "
        f"{ref.m_eq_kg:.4f} [{ref.m_eq_ci95_low_kg:.4f}, {ref.m_eq_ci95_high_kg:.4f}] kg, "
        f"{ref.phi_rad:.4f} [{ref.phi_ci95_low_rad:.4f}, {ref.phi_ci95_high_rad:.4f}] rad"
    )
    assert ref.m_eq_ci95_low_kg <= mine.m_eq_kg <= ref.m_eq_ci95_high_kg
    assert ref.phi_ci95_low_rad <= mine.phi_rad <= ref.phi_ci95_high_rad
    # The laws' dynamic tracking (MAE per block, V Fig. 7): the session's participant against
    # the mean of the quick study's validation participants, in the same order.
    ours = pd.read_csv(out / "tables" / "tracking.csv").groupby("law")["mae_N"].mean()
    theirs = pd.read_csv(quick_study / "tables" / "tracking.csv").groupby("law")["mae_N"].mean()
    laws = ["bc", "fftf", "ffcm"]
    print(
        "tracking MAE [N]: "
        + ", ".join(f"{law} wire {ours[law]:.3f} / offline {theirs[law]:.3f}" for law in ours.index)
    )
    assert list(ours[laws].sort_values().index) == list(theirs[laws].sort_values().index)


def _torques_at_j_poses(params, robot):
    from armweight.arm.model import ArmWeightModel
    from armweight.sim import arm_protocols as ap

    model = ArmWeightModel(params, robot)
    return np.array([model.torque(ap.anatomical_to_joints(p))
                     for p in ap.J_EFFICACY_POSES_DEG.values()])  # fmt: skip


def test_a_j_session_matches_the_quick_study(tmp_path, quick_study):
    from armweight.arm import ArmRobot, identify_arm
    from armweight.sim import arm_protocols as ap
    from armweight.sim.arm_participant import sample_arm_participant

    person = sample_arm_participant(J_SEED)
    subject = f"virtual-{J_SEED}"
    out = tmp_path / "j"
    with virtual_device("--plant", "armin", "--participant", J_SEED, "--strap-pose", 14,
                        "--seed", J_SEED) as (port, _, _d):  # fmt: skip
        wall = _session("j", "--device", f"udp://127.0.0.1:{port}", "--participant-id", subject,
                        "--height-m", person.height_m, "--mass-kg", person.body_mass_kg,
                        "--sex", person.sex, "--out", out)  # fmt: skip
    print(f"\nJ session, wall time {wall:.0f} s (quick lengths)")
    # The methods' parameters against the study's J-protocol ones (Full at P1 and P2,
    # Equilibrium at P1: full_j, equilibrium_j), same participant, same reading. Equilibrium's
    # are the cuffs' holding forces themselves, Average's the tables': within 5 %. Full's
    # split of the mass between the segments is ill-conditioned from two poses (J's
    # sensitivity analysis; the torques it gives are not): printed, and its torques checked
    # below.
    study = pd.read_csv(quick_study / "tables" / "arm_parameters.csv")
    study = study[(study["subject"] == subject) & (study["reading"] == "vertical-90")]
    ours = pd.read_csv(out / "tables" / "session_arm_parameters.csv")
    names = {"average": "average", "full": "full_j", "equilibrium": "equilibrium_j"}
    for row in ours.itertuples(index=False):
        ref = study[(study["method"] == names[row.method]) & (study["segment"] == row.segment)]
        value = float(ref[row.quantity].iloc[0])
        print(
            f"{row.method} {row.segment} {row.quantity}: wire {row.value:.4f}, offline "
            f"{value:.4f} ({(row.value - value) / value:+.2%})"
        )
        if row.method != "full":
            assert abs(row.value - value) <= 0.05 * abs(value), (row, value)
    # The holding torques each method's model gives at J's five efficacy poses: the wire's
    # files against the same participant's offline calibration at P1 and P2 (the study's
    # efficacy task's J-protocol fits), within 5 % of each pose's largest torque.
    robot = ArmRobot()
    poses = [ap.J_SENSITIVITY_POSES_DEG[13], ap.J_SENSITIVITY_POSES_DEG[19]]
    offline = ap.simulate_arm_calibration(person, robot, poses=poses, labels=[14, 20],
                                          seed=J_SEED)  # fmt: skip
    fits = {"average": None, "full": [14, 20], "equilibrium": [14]}
    for method, chosen in fits.items():
        fit = identify_arm(offline, robot, method=method, height_m=person.height_m,
                           mass_kg=person.body_mass_kg, sex=person.sex, poses=chosen)  # fmt: skip
        reference = _torques_at_j_poses(fit.to_params(), robot)
        wire = _torques_at_j_poses(read_params(out / "params" / f"{subject}_{method}.json"),
                                   robot)  # fmt: skip
        scale = np.abs(reference).max(axis=1, keepdims=True)
        worst = float(np.max(np.abs(wire - reference) / scale))
        print(
            f"{method}: holding torques at J's five poses within {worst:.2%} of each pose's largest"
        )
        assert worst <= 0.05, (method, wire, reference)
    # What the robot gave beyond its own gravity in the support conditions: each method's
    # model torque at the held angles (0.01 N·m: ArmController's blend is over, nothing clamps).
    torques = pd.read_csv(out / "tables" / "support_torques.csv")
    support = torques[torques["condition"] != "active"]
    worst = float((support["tau_support_Nm"] - support["tau_model_Nm"]).abs().max())
    print(f"support given vs the models' torques: largest difference {worst:.4f} N·m")
    assert worst < 0.01
    calibration = read_recording(out / "recordings" / f"arm_calib_{subject}.parquet",
                                 required=("t",))  # fmt: skip
    assert calibration.meta.extra["session_result"]["complete"]
    assert re.match(r"<!DOCTYPE html>", (out / "index.html").read_text())
