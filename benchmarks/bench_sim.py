"""The simulator's native loops against bare MuJoCo: V's block on the ABLE-like plant.

- ``able_block_loop``: a whole 30-movement block of V's pointing task under BC
  (``simulate_block``: the native closed loop with the pointing user, the sensor chain, the
  delay, logging, then the recording and the EMG) against ``mujoco.mj_step`` alone on the same
  model for the same simulated time, in one call (``nstep``: no Python between the steps).
  Aim (issue 13): at most 1.3.
- ``able_python_law_loop``: the same loop for 10 s under a law written in Python (called back
  once per period, the slow path for a user's own law), against the same bare stepping.
"""

import json
import time
from pathlib import Path

import mujoco

from armweight.control import make_law
from armweight.sim.able import AblePlant, AbleRobot
from armweight.sim.human import RelaxedUser
from armweight.sim.loop import ClosedLoop
from armweight.sim.participant import sample_participant
from armweight.sim.protocols import nominal_compensation, simulate_block

ROOT = Path(__file__).resolve().parent.parent


class _Constant:
    def step(self, *, q, dq, F, dt):
        return 1.0


def _bare(robot, participant, seconds) -> float:
    """Wall time of ``seconds`` of bare MuJoCo stepping of the plant with its user [s]."""
    plant = AblePlant(robot, participant)
    plant.reset(0.0)
    steps = round(seconds / plant.timestep)
    start = time.perf_counter()
    mujoco.mj_step(plant.model, plant.data, nstep=steps)
    return time.perf_counter() - start


def run():
    participant = sample_participant(0)
    robot = AbleRobot()
    design = {"kind": "robot_dynamics", **nominal_compensation(robot).to_dict()}
    fixture = json.loads((ROOT / "tests/data/law_vectors/bc.json").read_text(encoding="utf-8"))
    law = make_law("bc", params=fixture["params"], robot=design,
                   torque_limit=robot.torque_limit_Nm)  # fmt: skip
    simulate_block(participant, law, law_name="bc", n_movements=2, seed=0)  # warm-up
    start = time.perf_counter()
    recording, _ = simulate_block(participant, law, law_name="bc", seed=0)
    block = time.perf_counter() - start
    simulated = float(recording.data["t"].iloc[-1]) + 1e-3
    bare_block = _bare(robot, participant, simulated)

    seconds = 10.0
    loop = ClosedLoop(AblePlant(robot, participant), _Constant(), RelaxedUser(sway_Nm=0.0))
    loop.start(0.0)
    start = time.perf_counter()
    loop.run(seconds)
    python_law = time.perf_counter() - start
    bare = _bare(robot, participant, seconds)
    ratio = block / bare_block
    return [
        {
            "case": f"able_block_loop (BC block, {simulated:.0f} s simulated)",
            "seconds": block,
            "baseline": "bare mj_step, same model and simulated time",
            "baseline_seconds": bare_block,
            "aim": "ratio <= 1.3",
            "meets_aim": ratio <= 1.3,
        },
        {
            "case": "able_python_law_loop (a Python law called back, 10 s)",
            "seconds": python_law,
            "baseline": "bare mj_step, same model, 10 s",
            "baseline_seconds": bare,
        },
    ]
