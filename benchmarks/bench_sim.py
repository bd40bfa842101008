"""The simulator: closed-loop cost against bare MuJoCo, and a block's real-time factor.

- ``closed loop, trivial law``: 10 s of the robot with its user, relaxed, under a law that
  returns a constant, through :class:`armweight.sim.loop.ClosedLoop` (sensor chain, delay,
  encoder, logging) against the same 10 s as bare ``mujoco.mj_step`` calls on the same model;
  the issue's aim is a ratio of at most 1.5.
- ``30-movement block``: V's pointing block under the transparent law, in simulated seconds per
  wall second (reported as the ratio wall / simulated).
"""

import time

import mujoco

from armweight.control import make_law
from armweight.sim.able import AblePlant, AbleRobot
from armweight.sim.human import RelaxedUser
from armweight.sim.loop import ClosedLoop
from armweight.sim.participant import sample_participant
from armweight.sim.protocols import nominal_compensation, simulate_block


class _Constant:
    def step(self, *, q, dq, F, dt):
        return 1.0


def run():
    participant = sample_participant(0)
    robot = AbleRobot()
    seconds = 10.0

    plant = AblePlant(robot, participant)
    loop = ClosedLoop(plant, _Constant(), RelaxedUser(sway_Nm=0.0))
    loop.start(0.0)
    start = time.perf_counter()
    loop.run(seconds)
    closed = time.perf_counter() - start

    bare_plant = AblePlant(robot, participant)
    bare_plant.reset(0.0)
    model, data = bare_plant.model, bare_plant.data
    steps = round(seconds / bare_plant.timestep)
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    bare = time.perf_counter() - start

    start = time.perf_counter()
    design = {"kind": "robot_dynamics", **nominal_compensation(robot).to_dict()}
    law = make_law("transparent", robot=design, torque_limit=robot.torque_limit_Nm)
    recording, _ = simulate_block(participant, law, law_name="transparent", seed=0)
    block_wall = time.perf_counter() - start
    simulated = float(recording.data["t"].iloc[-1])
    return [
        {
            "case": "closed loop, trivial law, 10 s",
            "seconds": closed,
            "baseline": "bare mj_step, same 10 s",
            "baseline_seconds": bare,
        },
        {
            "case": f"30-movement block ({simulated:.0f} s simulated)",
            "seconds": block_wall,
            "baseline": "simulated time",
            "baseline_seconds": simulated,
        },
    ]
