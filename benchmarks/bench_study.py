"""J's protocols and the whole virtual study against bare MuJoCo, in one process.

- ``armin_efficacy_loop``: J's efficacy protocol on the ARMin-like plant with support
  (``simulate_efficacy``, two poses, Average and Equilibrium models, 5-s conditions: the native
  loop with gravity compensation, the hand-over, the user holding, logging, then the recording)
  against ``mujoco.mj_step`` alone on the same model for the same simulated time, in one call.
  Aim (issue 13): at most 1.5.
- ``study_quick_serial``: the whole main job (``armweight study --quick``: V and J, 3
  participants per session, serial, into a temporary folder) against bare ``mj_step`` over the
  study's simulated seconds, each plant's at its own bare speed and the study's time step (V's
  on the ABLE-like plant with a user, J's on the ARMin-like one): the cost of everything that
  is not MuJoCo stepping (the laws, the users, identification, statistics, figures, the
  report). Aim (issue 13): at most 1.5.
  The simulated seconds per wall second are printed.
"""

import tempfile
import time

import mujoco

from armweight.arm import ArmRobot, load_arm_model
from armweight.executor import SerialExecutor
from armweight.sim.able import AblePlant, AbleRobot
from armweight.sim.arm_participant import sample_arm_participant
from armweight.sim.arm_protocols import (
    J_EFFICACY_POSES_DEG,
    anatomical_to_joints,
    simulate_efficacy,
)
from armweight.sim.armin import ArmPlant
from armweight.sim.participant import sample_participant
from armweight.study import StudyConfig, run_study


def _bare_per_simulated_second(model, data, seconds=5.0) -> float:
    steps = round(seconds / model.opt.timestep)
    start = time.perf_counter()
    mujoco.mj_step(model, data, nstep=steps)
    return (time.perf_counter() - start) / seconds


def _armin_bare(robot, participant) -> float:
    plant = ArmPlant(
        robot, participant, strap_pose=anatomical_to_joints(J_EFFICACY_POSES_DEG["P1"])
    )
    return _bare_per_simulated_second(plant.model, plant.data)


def _able_bare(timestep) -> float:
    plant = AblePlant(AbleRobot(), sample_participant(0), timestep=timestep)
    plant.reset(0.0)
    return _bare_per_simulated_second(plant.model, plant.data)


def run():
    robot = ArmRobot()
    participant = sample_arm_participant(0)
    arms = {
        "average": {"kind": "arm_weight", "method": "average", "segments": {
            "upper_arm": {"mass_kg": 2.0, "com_cuff_m": [-0.05, 0.0, 0.04]},
            "forearm": {"mass_kg": 1.6, "com_cuff_m": [0.02, 0.0, 0.03]}}},
        "equilibrium": {"kind": "arm_weight", "method": "equilibrium",
                        "support_N": {"upper_arm": 25.0, "forearm": 12.0}},
    }  # fmt: skip
    methods = {name: load_arm_model(params, robot=robot).torque for name, params in arms.items()}
    poses = {k: J_EFFICACY_POSES_DEG[k] for k in ("P1", "P2")}
    start = time.perf_counter()
    recording = simulate_efficacy(participant, methods, robot, poses=poses, hold_s=5.0,
                                  move_s=2.0, rest_s=1.0, seed=0)  # fmt: skip
    efficacy = time.perf_counter() - start
    # The plant's clock includes the unlogged first rest.
    simulated = float(recording.data["t"].iloc[-1]) + 1.0
    armin_bare = _armin_bare(robot, participant)

    config = StudyConfig(participants=3, seed=0, quick=True)
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        tables = run_study(folder, config, SerialExecutor(progress=False), log=lambda _: None)
        wall = time.perf_counter() - start
    by_plant = tables["simulated_s_by_plant"]
    # Each plant at the study's own time step (the ABLE-like one: StudyConfig.able_timestep_s).
    able_bare = _able_bare(config.able_timestep_s)
    study_bare = by_plant["able"] * able_bare + by_plant["armin"] * armin_bare
    total = by_plant["able"] + by_plant["armin"]
    print(f"  study --quick: {total:.0f} s simulated ({by_plant['able']:.0f} ABLE, "
          f"{by_plant['armin']:.0f} ARMin) in {wall:.0f} s wall, {total / wall:.1f} simulated "
          "s per wall s (serial)")  # fmt: skip
    efficacy_ratio = efficacy / (simulated * armin_bare)
    study_ratio = wall / study_bare
    return [
        {
            "case": f"armin_efficacy_loop (2 poses, 2 methods, {simulated:.0f} s simulated)",
            "seconds": efficacy,
            "baseline": "bare mj_step, same model and simulated time",
            "baseline_seconds": simulated * armin_bare,
            "aim": "ratio <= 1.5",
            "meets_aim": efficacy_ratio <= 1.5,
        },
        {
            "case": f"study_quick_serial ({config.participants} per session, {total:.0f} s "
            "simulated)",
            "seconds": wall,
            "baseline": "bare mj_step of its simulated s, per plant",
            "baseline_seconds": study_bare,
            "aim": "ratio <= 1.5",
            "meets_aim": study_ratio <= 1.5,
        },
    ]
