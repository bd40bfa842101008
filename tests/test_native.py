"""The native core from outside Python: the sanitizer build and the C ABI a device would call.

- The core's own test (``cpp/tests/test_law.cpp``) is built with the address and
  undefined-behaviour sanitizers and replays every stored reference vector
  (``tests/data/law_vectors``), then 100 000 random inputs (NaN, ±inf, huge values, bad periods)
  against the law's invariants: a finite torque within the torque and rate limits.
- ``examples/law_example.c`` is compiled against :func:`armweight.get_include` and
  :func:`armweight.get_library` and must command exactly the Python binding's torques; the arm
  half of the ABI (``get_library("arm")``) must give the arm model's and arm law's torques.
"""

import io
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import armweight
from armweight.control import make_law

ROOT = Path(__file__).resolve().parent.parent
VECTORS = ROOT / "tests" / "data" / "law_vectors"
BIN = Path(sys.executable).parent


def _tool(name):
    found = shutil.which(name, path=str(BIN)) or shutil.which(name)
    if found is None:
        pytest.fail(f"{name} is missing: `make test` installs the dev tools (uv sync)")
    return found


def _run(command, **options):
    return subprocess.run(command, capture_output=True, text=True, check=False, **options)


@pytest.fixture(scope="module")
def sanitized(tmp_path_factory):
    """The core and its C++ test built with -fsanitize=address,undefined."""
    build = tmp_path_factory.mktemp("sanitized")
    configure = _run([
        _tool("cmake"), "-S", str(ROOT), "-B", str(build), "-G", "Ninja",
        f"-DCMAKE_MAKE_PROGRAM={_tool('ninja')}", f"-DPython_EXECUTABLE={sys.executable}",
        "-DCMAKE_BUILD_TYPE=Debug", "-DARMWEIGHT_PYTHON=OFF", "-DARMWEIGHT_TESTS=ON",
        "-DARMWEIGHT_SANITIZE=ON",
    ])  # fmt: skip
    assert configure.returncode == 0, configure.stdout + configure.stderr
    compiled = _run([_tool("cmake"), "--build", str(build)])
    assert compiled.returncode == 0, compiled.stdout + compiled.stderr
    return build


def test_the_session_host_under_the_sanitizers(sanitized):
    # cpp/tests/test_host.cpp: the host's real-time thread over an in-process pendulum (a
    # protocol to its end, the watchdog, the emergency stop, a restarted device, the joint
    # range, a NaN torque, a stop request), each run counted by the allocator; the ring across
    # two threads; the UDP codec against the CRC-32 check value and every kind of bad datagram.
    result = _run([str(sanitized / "test_host")])
    assert result.returncode == 0, result.stdout + result.stderr
    assert " 0 failures" in result.stdout
    assert "runtime error" not in result.stderr


def test_the_core_replays_the_reference_under_the_sanitizers(sanitized):
    urdf = ROOT / "src" / "armweight" / "data" / "armin5.urdf"
    result = _run([str(sanitized / "test_law"), str(VECTORS), str(urdf), "ua_cuff", "fa_cuff"])
    assert result.returncode == 0, result.stdout + result.stderr
    cases = len(list(VECTORS.glob("*.json")))
    assert f"{cases} cases" in result.stdout and "0 failures" in result.stdout
    assert "runtime error" not in result.stderr  # UBSan reports without stopping otherwise


def test_the_supervisor_holds_every_law_safe_under_the_sanitizers(sanitized):
    # cpp/tests/test_safety.cpp: issue 25's rows on the C++ laws (settings, periods, the joint
    # range, run-time control, NULL inputs, files) and no allocation on any step path, counted
    # at malloc and by Eigen's EIGEN_RUNTIME_NO_MALLOC.
    urdf = ROOT / "src" / "armweight" / "data" / "armin5.urdf"
    result = _run([str(sanitized / "test_safety"), str(urdf), "ua_cuff", "fa_cuff"])
    assert result.returncode == 0, result.stdout + result.stderr
    assert " 0 failures" in result.stdout
    assert "runtime error" not in result.stderr


def test_the_c_abi_meets_a_controllers_program_safely(sanitized, tmp_path):
    # cpp/tests/test_abi.c, a C99 program: the same rows through armweight.h, and the ABI's
    # versioning (struct_size, AW_VERSION_*). Nothing on stderr: urdfdom's own lines about the
    # broken URDF it is given are kept inside armweight's one-line error.
    data = ROOT / "src" / "armweight" / "data"
    result = _run([str(sanitized / "test_abi"), str(tmp_path), str(data / "armin5.urdf"),
                   str(data / "armin5.toml")])  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr
    assert " 0 failures" in result.stdout
    assert result.stderr == ""


def test_the_simulator_loops_run_without_allocating_under_the_sanitizers(sanitized, tmp_path):
    # The MuJoCo models the simulator writes: the ABLE-like plant and the ARMin-like one, each
    # with a virtual user.
    from armweight.arm import ArmRobot
    from armweight.sim.able import AblePlant, AbleRobot, able_mjcf
    from armweight.sim.arm_participant import sample_arm_participant
    from armweight.sim.arm_protocols import J_EFFICACY_POSES_DEG, anatomical_to_joints
    from armweight.sim.armin import ArmPlant, arm_mjcf
    from armweight.sim.participant import sample_participant

    def with_start(xml, plant):
        """The MJCF with the plant's reset state as its first keyframe."""
        qpos = " ".join(repr(float(v)) for v in plant.data.qpos)
        return xml.replace("</mujoco>", f'  <keyframe><key qpos="{qpos}"/></keyframe>\n</mujoco>')

    participant = sample_participant(1)
    plant = AblePlant(AbleRobot(), participant)
    plant.reset(0.0)
    able = tmp_path / "able.xml"
    able.write_text(with_start(able_mjcf(AbleRobot(), participant), plant), encoding="utf-8")
    robot = ArmRobot()
    pose = anatomical_to_joints(J_EFFICACY_POSES_DEG["P2"])
    arm_participant = sample_arm_participant(1)
    plant = ArmPlant(robot, arm_participant, strap_pose=pose)
    arm = tmp_path / "arm.xml"
    arm.write_text(with_start(arm_mjcf(robot, arm_participant, strap_pose=pose), plant),
                   encoding="utf-8")  # fmt: skip
    result = _run([str(sanitized / "test_sim"), str(able), str(arm), str(robot.urdf)])
    assert result.returncode == 0, result.stdout + result.stderr
    assert "0 failures" in result.stdout
    assert "runtime error" not in result.stderr


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    """examples/law_example.c compiled as a user would, against the installed library."""
    out = tmp_path_factory.mktemp("example") / "law_example"
    library = Path(armweight.get_library())
    compiled = _run([
        _tool("cc"), "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror",
        str(ROOT / "examples" / "law_example.c"), "-I", armweight.get_include(), str(library),
        f"-Wl,-rpath,{library.parent}", "-lm", "-o", str(out),
    ])  # fmt: skip
    assert compiled.returncode == 0, compiled.stderr
    return out


def test_the_session_control_example_ramps_limits_and_resets(tmp_path):
    # examples/session_control.c, compiled as a user would: alpha ramps linearly (0.8 halfway
    # through 1 -> 0.6 over 0.5 s), a lowered limit holds at once, the reset is bumpless, a bad
    # period holds and then ends at zero torque.
    library = Path(armweight.get_library())
    program = tmp_path / "session_control"
    compiled = _run([
        _tool("cc"), "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror",
        str(ROOT / "examples" / "session_control.c"), "-I", armweight.get_include(),
        str(library), f"-Wl,-rpath,{library.parent}", "-lm", "-o", str(program),
    ])  # fmt: skip
    assert compiled.returncode == 0, compiled.stderr
    case = json.loads((VECTORS / "ffcm.json").read_text())
    run = _run([str(program), *_files(case, tmp_path)])
    assert run.returncode == 0, run.stderr
    rows = pd.read_csv(io.StringIO(run.stdout), keep_default_na=False).set_index("phase")
    assert rows.loc["ramp_half", "alpha"] == pytest.approx(0.8, abs=1e-12)
    assert rows.loc["ramp_done", "alpha"] == 0.6
    assert abs(rows.loc["limited", "tau_Nm"]) <= 1.0 and rows.loc["limited", "saturated"] == 1
    before, after = rows.loc["before_reset", "tau_Nm"], rows.loc["after_reset", "tau_Nm"]
    assert abs(after - before) < 0.1  # no restart from zero
    assert rows.loc["bad_period", "mode"] == 1 and rows.loc["bad_period", "tau_Nm"] == after
    assert rows.loc["fallback", "mode"] == 2 and rows.loc["fallback", "tau_Nm"] == 0.0


def _read(case) -> dict:
    """The case's parameter files the law reads (a case may carry one it ignored when it was
    frozen: ff for bc, params for transparent, which the law now refuses)."""
    law = case["law"]
    return {
        "params": None if law == "transparent" else case.get("params"),
        "robot": case.get("robot"),
        "ff": None if law in ("transparent", "bc") else case.get("ff"),
    }


def _files(case, folder):
    """The case's parameter files the law reads, written as the commands write them; '-' where
    none."""
    paths = []
    case = _read(case)
    for key in ("params", "robot", "ff"):
        if case.get(key) is None:
            paths.append("-")
            continue
        path = folder / f"{key}.json"
        path.write_text(json.dumps(case[key]))
        paths.append(str(path))
    return paths


CASES = sorted(p.stem for p in VECTORS.glob("*.json"))


@pytest.mark.parametrize("name", CASES)
def test_the_c_example_commands_the_bindings_torques_exactly(example, tmp_path, name):
    case = json.loads((VECTORS / f"{name}.json").read_text())
    data = pd.read_csv(VECTORS / f"{name}.csv")
    inputs = data[["q", "dq", "F", "dt"]].to_csv(index=False, float_format="%.17g", na_rep="nan")
    settings = [f"{k}={v}" for k, v in case["gains"].items()]
    command = [str(example), case["law"], *_files(case, tmp_path), repr(case["alpha"])]
    run = _run([*command, *settings], input=inputs)
    assert run.returncode == 0, run.stderr
    out = np.loadtxt(run.stdout.splitlines(), delimiter=",", ndmin=2)
    law = make_law(case["law"], **_read(case), alpha=case["alpha"], **case["gains"])
    expected = []
    for q, dq, F, dt in data[["q", "dq", "F", "dt"]].itertuples(index=False):
        expected.append((law.step(q=q, dq=dq, F=F, dt=dt), law.mode_code))
    expected = np.array(expected)
    np.testing.assert_array_equal(out[:, 0], expected[:, 0])  # bit for bit
    np.testing.assert_array_equal(out[:, 1], expected[:, 1])


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        ({"robot": "missing.json"}, "cannot read"),
        ({"robot_text": "{not json"}, "not a JSON 'robot_dynamics' file"),
        ({"robot_text": '{"kind": "feedforward"}'}, "expected a 'robot_dynamics'"),
        ({"robot_text": '{"kind": "robot_dynamics", "inertia_kgm2": 0.1}'}, "missing"),
        ({"law": "pid"}, "unknown law 'pid'"),
        ({"params": "-"}, "needs the weight parameters"),
        ({"alpha": "1.5"}, "settings.alpha = 1.5: must be in [0, 1]"),
    ],
)
def test_a_bad_file_gives_null_and_one_line(example, tmp_path, change, needle):
    case = json.loads((VECTORS / "bc.json").read_text())
    params, robot, _ = _files(case, tmp_path)
    if "robot_text" in change:
        robot = str(tmp_path / "bad_robot.json")
        Path(robot).write_text(change["robot_text"])
    args = [change.get("law", "bc"), change.get("params", params), change.get("robot", robot),
            "-", change.get("alpha", "1.0")]  # fmt: skip
    run = _run([str(example), *args], input="")
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], run.stderr


def test_the_library_reports_its_version():
    import ctypes

    library = ctypes.CDLL(armweight.get_library())
    library.aw_version.restype = ctypes.c_char_p
    # The core carries the project's version (CMake's project(VERSION), pyproject's version).
    assert library.aw_version().decode() == armweight._core.version() == armweight.__version__


def _arm_library():
    import ctypes

    library = ctypes.CDLL(armweight.get_library("arm"))
    library.aw_arm_create.restype = ctypes.c_void_p
    library.aw_arm_create.argtypes = [ctypes.c_char_p] * 3 + [ctypes.c_char_p, ctypes.c_size_t]
    library.aw_arm_nq.argtypes = [ctypes.c_void_p]
    library.aw_arm_torque.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    library.aw_arm_destroy.argtypes = [ctypes.c_void_p]
    return library


def test_the_arm_abi_gives_load_arm_models_torques(tmp_path):
    import ctypes

    from armweight.arm import ArmRobot, load_arm_model

    robot = ArmRobot()
    arm = {"kind": "arm_weight", "method": "equilibrium", "support": {"forearm": 0.5},
           "support_N": {"upper_arm": 11.0, "forearm": 7.5}}  # fmt: skip
    path = tmp_path / "arm.json"
    path.write_text(json.dumps(arm))
    library = _arm_library()
    err = ctypes.create_string_buffer(256)
    handle = library.aw_arm_create(str(path).encode(), str(robot.urdf).encode(),
                                   str(robot.device).encode(), err, 256)  # fmt: skip
    assert handle, err.value.decode()
    try:
        assert library.aw_arm_nq(handle) == robot.nq
        model = load_arm_model(arm, robot=robot)
        for q in np.random.default_rng(2).uniform(-1.2, 1.2, (20, robot.nq)):
            tau = np.zeros(robot.nq)
            library.aw_arm_torque(handle, q.ctypes.data, tau.ctypes.data)
            np.testing.assert_array_equal(tau, model.torque(q))
    finally:
        library.aw_arm_destroy(handle)


def test_the_arm_law_abi_commands_make_arm_laws_torques(tmp_path):
    import ctypes

    from armweight.arm import ArmRobot
    from armweight.control import make_arm_law

    robot = ArmRobot()
    arm = {"kind": "arm_weight", "method": "full",
           "segments": {"upper_arm": {"mass_kg": 2.0, "com_cuff_m": [0.02, 0.0, -0.05]},
                        "forearm": {"mass_kg": 1.5, "com_cuff_m": [0.05, 0.0, -0.04]}}}  # fmt: skip
    path = tmp_path / "arm.json"
    path.write_text(json.dumps(arm))
    library = ctypes.CDLL(armweight.get_library("arm"))
    library.aw_arm_law_create.restype = ctypes.c_void_p
    library.aw_arm_law_create.argtypes = [ctypes.c_char_p] * 4 + [
        ctypes.c_double, ctypes.c_char_p, ctypes.c_size_t]  # fmt: skip
    library.aw_arm_law_step.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_double, ctypes.c_void_p]
    library.aw_arm_law_mode.argtypes = [ctypes.c_void_p]
    library.aw_arm_law_nq.argtypes = [ctypes.c_void_p]
    library.aw_arm_law_destroy.argtypes = [ctypes.c_void_p]
    err = ctypes.create_string_buffer(256)
    paths = [str(p).encode() for p in (path, robot.urdf, robot.device)]
    assert not library.aw_arm_law_create(b"pid", *paths, 1.0, err, 256)
    assert "unknown arm law 'pid'" in err.value.decode()
    handle = library.aw_arm_law_create(b"bc", *paths, 0.8, err, 256)
    assert handle, err.value.decode()
    try:
        assert library.aw_arm_law_nq(handle) == robot.nq
        law = make_arm_law("bc", arm=arm, robot=robot, alpha=0.8)
        rng = np.random.default_rng(3)
        start, rate = rng.uniform(-1.0, 1.0, robot.nq), rng.uniform(-0.5, 0.5, robot.nq)
        for k in range(50):  # a smooth movement (a jump would be a fault), noisy wrenches
            q, dq = start + rate * k * 1e-3, rate
            w = rng.uniform(-15.0, 15.0, 12)
            tau = np.zeros(robot.nq)
            library.aw_arm_law_step(handle, q.ctypes.data, dq.ctypes.data, w.ctypes.data, 1e-3,
                                    tau.ctypes.data)  # fmt: skip
            wrenches = {"upper_arm": w[:6], "forearm": w[6:]}
            np.testing.assert_array_equal(tau, law.step(q=q, dq=dq, wrenches=wrenches, dt=1e-3))
        assert library.aw_arm_law_mode(handle) == 0
    finally:
        library.aw_arm_law_destroy(handle)


@pytest.mark.parametrize(
    ("arm", "needle"),
    [
        (None, "cannot read the arm_weight file"),
        ('{"kind": "arm_weight", "method": "guess"}', "unknown arm_weight method 'guess'"),
        ('{"kind": "arm_weight", "method": "equilibrium", "support_N": {}}', "no support_N"),
        ('{"kind": "sagittal_weight"}', "not an 'arm_weight' parameter file"),
    ],
)
def test_a_bad_arm_file_gives_null_and_one_line(tmp_path, arm, needle):
    import ctypes

    from armweight.arm import ArmRobot

    robot = ArmRobot()
    path = tmp_path / "arm.json"
    if arm is not None:
        path.write_text(arm)
    err = ctypes.create_string_buffer(256)
    handle = _arm_library().aw_arm_create(str(path).encode(), str(robot.urdf).encode(),
                                          str(robot.device).encode(), err, 256)  # fmt: skip
    message = err.value.decode()
    assert not handle and needle in message and "\n" not in message
