"""MuJoCo's errors and warnings inside the native loop (issue 25), on real MuJoCo models.

An error (here a real ``mju_error``: the arena overflows when the link lands on a table and the
contact's constraint rows need more stack than ``<size memory="2000"/>`` leaves) must raise
one ArmweightError line with MuJoCo's message, leave the process running, and leave a loop
that runs again after ``start``. A warning must not stop the run and must be counted, per
``mjtWarning`` kind, in the loop and in the recording's sidecar.

The memory sizes were found on MuJoCo 4.0.1 with this model: below about 2450 bytes the
robot-and-user model does not compile; the robot alone with a table compiles from about 1300
bytes, warns mjWARN_CNSTRFULL at 1760 bytes (its constraint rows do not fit, so MuJoCo drops
them) and raises ``mj_stackAlloc: out of memory`` at 2000 bytes when the contact comes.
"""

import json
import threading

import mujoco
import numpy as np
import pytest

from armweight import ArmweightError, _core
from armweight.io import read_recording, write_recording
from armweight.sim import protocols
from armweight.sim.able import AblePlant, AbleRobot, able_mjcf
from armweight.sim.human import RelaxedUser
from armweight.sim.loop import ClosedLoop
from armweight.sim.participant import sample_participant
from armweight.sim.protocols import PositionLaw, nominal_compensation

#: MuJoCo's arena [bytes]: an overflow (an error) when the link touches the table.
OVERFLOW_BYTES = 2000
#: An arena too small for the contact's constraint rows: MuJoCo drops them and warns.
DROPPED_BYTES = 1760

_LINK = '<geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" rgba=".6 .6 .7 1"/>'


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    # MuJoCo's default handler appends the first warning of each kind to ./MUJOCO_LOG.TXT.
    monkeypatch.chdir(tmp_path)


def _table_plant(memory_bytes, robot=None, participant=None, *, timestep=2.5e-4):
    """The robot alone, its link colliding with a table 0.15 m below its axis, with a small
    MuJoCo arena. A real AblePlant whose model is recompiled from its own MJCF."""
    robot = robot or AbleRobot()
    plant = AblePlant(robot, None, timestep=timestep)
    xml = able_mjcf(robot, None, timestep=timestep)
    assert _LINK in xml
    xml = xml.replace(_LINK, _LINK.replace("/>", ' contype="1" conaffinity="1"/>'))
    xml = xml.replace("</worldbody>", '  <geom type="box" pos="0.2 0 -0.15" size="0.3 0.3 0.01" '
                      'contype="1" conaffinity="1"/>\n  </worldbody>')  # fmt: skip
    xml = xml.replace("<compiler", f'<size memory="{memory_bytes}"/>\n  <compiler', 1)
    plant.model = mujoco.MjModel.from_xml_string(xml)
    plant.data = mujoco.MjData(plant.model)
    return plant


def _falling_loop(memory_bytes):
    """The position mode driving the link down onto the table."""
    robot = AbleRobot()
    law = PositionLaw(nominal_compensation(robot))
    law.hold(-1.4)
    loop = ClosedLoop(_table_plant(memory_bytes, robot), law, RelaxedUser(sway_Nm=0.0))
    loop.start(0.0)
    return loop


def _normal_loop(seed=0):
    participant = sample_participant(seed)
    robot = AbleRobot()
    law = PositionLaw(nominal_compensation(robot))
    law.hold(0.2)
    loop = ClosedLoop(AblePlant(robot, participant), law, RelaxedUser(seed=seed), seed=seed)
    loop.start(0.2)
    return loop


def test_a_mujoco_error_raises_one_line_with_mujocos_message():
    loop = _falling_loop(OVERFLOW_BYTES)
    with pytest.raises(ArmweightError) as raised:
        loop.run(1.0)
    message = str(raised.value)
    assert "\n" not in message
    assert message.startswith("MuJoCo error at t = 0.0")
    assert "s: mj_stackAlloc: out of memory, stack overflow" in message
    assert f"narena = {OVERFLOW_BYTES} (increase <size memory" in message
    # The time is the simulated time of the failing step, within the second that was asked.
    t = float(message.split("t = ")[1].split(" s:")[0])
    assert 0.0 < t < 1.0


def test_the_process_goes_on_and_the_loop_runs_again_after_start():
    loop = _falling_loop(OVERFLOW_BYTES)
    with pytest.raises(ArmweightError, match="MuJoCo error") as first:
        loop.run(1.0)
    # Without start(), MuJoCo's data is as the error left it: the loop refuses, again.
    with pytest.raises(ArmweightError) as again:
        loop.run(0.01)
    assert str(again.value) == str(first.value)
    # The loop keeps MuJoCo's own message: the one the exception carries after the time.
    kept = loop._native.mujoco_error
    assert "out of memory" in kept and str(first.value).endswith(f" s: {kept}")
    # start() resets the plant: the same run fails the same way, at the same time.
    loop.start(0.0)
    with pytest.raises(ArmweightError) as rerun:
        loop.run(1.0)
    assert str(rerun.value) == str(first.value)
    # Up in the air, nothing touches the table: the same loop runs.
    loop.law.hold(0.3)
    loop.start(0.3)
    loop.run(0.2)
    assert loop._native.mujoco_error is None
    assert np.isfinite(loop.result().columns["q"]).all()
    # Another loop, and MuJoCo's own Python error handling, work as before.
    other = _normal_loop()
    other.run(0.1)
    assert other.mujoco_warnings == {}
    plant = other.plant
    plant.model.opt.integrator = 7  # not an integrator: mj_step raises
    with pytest.raises(mujoco.FatalError, match="invalid integrator"):
        mujoco.mj_step(plant.model, plant.data)


def test_an_invalid_option_is_a_mujoco_error_inside_the_loop():
    loop = _normal_loop()
    loop.run(0.01)
    loop.plant.model.opt.integrator = 7  # reset() only calls mj_forward, which never checks it
    with pytest.raises(ArmweightError, match=r"^MuJoCo error at t = 0\.0100 s: mj_step: invalid "
                       r"integrator$"):  # fmt: skip
        loop.run(0.01)
    assert len(loop.result().columns["t"]) == 10


def test_errors_in_worker_threads_stay_in_their_thread():
    # The study runs loops in threads; each thread's handler is its own (thread-local), and a
    # native stretch releases the GIL, so the threads overlap.
    outcomes = {}

    def work(name, make):
        try:
            loop = make()
            loop.run(0.5)
            outcomes[name] = ("ok", len(loop.result().columns["t"]))
        except ArmweightError as error:
            outcomes[name] = ("error", str(error))

    def falling():
        return _falling_loop(OVERFLOW_BYTES)

    jobs = [(f"falls{k}", falling) for k in range(2)] + [(f"holds{k}", _normal_loop)
                                                          for k in range(2)]  # fmt: skip
    threads = [threading.Thread(target=work, args=job) for job in jobs]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert outcomes["holds0"] == outcomes["holds1"] == ("ok", 500)
    assert outcomes["falls0"][0] == outcomes["falls1"][0] == "error"
    assert outcomes["falls0"] == outcomes["falls1"]
    assert "mj_stackAlloc" in outcomes["falls0"][1]


def test_a_warning_is_counted_and_the_run_finishes():
    loop = _falling_loop(DROPPED_BYTES)
    loop.run(0.5)
    assert len(loop.result().columns["t"]) == 500
    counts = loop.mujoco_warnings
    assert set(counts) == {"mjWARN_CNSTRFULL"}
    # Once per MuJoCo step from the first contact on (MuJoCo prints only the first).
    assert 100 < counts["mjWARN_CNSTRFULL"] <= 2000
    # Counts add up over stretches.
    loop.run(0.1)
    assert loop.mujoco_warnings["mjWARN_CNSTRFULL"] == counts["mjWARN_CNSTRFULL"] + 400


def test_a_bad_state_is_counted_once_across_mujocos_reset():
    # A velocity beyond mjMAXVAL (1e10): MuJoCo warns mjWARN_BADQVEL and resets its data (which
    # zeroes mjData.warning before counting this one again): it is counted once.
    loop = _normal_loop()
    loop.run(0.01)
    loop.plant.data.qvel[0] = 1e11
    loop.run(0.01)
    assert loop.mujoco_warnings == {"mjWARN_BADQVEL": 1}
    loop.run(0.01)
    assert loop.mujoco_warnings == {"mjWARN_BADQVEL": 1}


def test_the_sidecar_counts_mujocos_warnings(tmp_path, monkeypatch):
    clean = protocols.simulate_robot_excitation(duration_s=10.0, timestep=5e-4)
    assert clean.meta.extra["mujoco_warnings"] == {}
    # The same protocol on the table plant whose arena drops the contact's constraint rows.
    monkeypatch.setattr(protocols, "AblePlant",
                        lambda robot, participant, *, timestep: _table_plant(
                            DROPPED_BYTES, robot, participant, timestep=timestep))  # fmt: skip
    warned = protocols.simulate_robot_excitation(duration_s=10.0, timestep=5e-4)
    counts = warned.meta.extra["mujoco_warnings"]
    assert list(counts) == ["mjWARN_CNSTRFULL"] and counts["mjWARN_CNSTRFULL"] > 0
    path = tmp_path / "excitation.csv"
    write_recording(warned, path)
    sidecar = json.loads(path.with_suffix(".json").read_text(encoding="utf-8"))
    assert sidecar["mujoco_warnings"] == counts
    back = read_recording(path, required=("t", "q", "tau_motor"))
    assert back.meta.extra["mujoco_warnings"] == counts


def test_the_warning_names_are_mujocos():
    names = [_core.mujoco_warning_name(k) for k in range(mujoco.mjtWarning.mjNWARNING)]
    assert names == [mujoco.mjtWarning(k).name for k in range(mujoco.mjtWarning.mjNWARNING)]
