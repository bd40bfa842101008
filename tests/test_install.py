"""The native core installed on a controller PC without Python (``cpp/CMakeLists.txt``).

``cpp/`` is configured on its own (Pinocchio from this environment's cmeel prefixes, so the arm
library is built too), built once and installed into a temporary prefix. Then programs are built
against that prefix the two ways a user would, a CMake project (``find_package(armweight)``)
and ``pkg-config``, and run with no virtual environment on PATH, LD_LIBRARY_PATH or PYTHONPATH:
their torques must be the Python binding's, bit for bit. The installed libraries must export
only ``aw_*``, carry a SONAME with the major version, and libarmweight must not need Pinocchio.
"""

import importlib.metadata
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from armweight.control import make_law

ROOT = Path(__file__).resolve().parent.parent
VECTORS = ROOT / "tests" / "data" / "law_vectors"
DATA = ROOT / "src" / "armweight" / "data"
BIN = Path(sys.executable).parent
VENV = Path(sys.prefix).resolve()


def _tool(name):
    found = shutil.which(name, path=str(BIN)) or shutil.which(name)
    if found is None:
        pytest.fail(f"{name} is missing: `make test` installs the dev tools (uv sync)")
    return found


def _run(command, **options):
    return subprocess.run(command, capture_output=True, text=True, check=False, **options)


def _outside_venv(value):
    """A PATH-like value without the folders of this (or any) virtual environment."""
    kept = []
    for entry in (value or "").split(os.pathsep):
        path = Path(entry).resolve() if entry else None
        if path is None or path == VENV or VENV in path.parents or "site-packages" in entry:
            continue
        if (path / "pyvenv.cfg").exists() or (path.parent / "pyvenv.cfg").exists():
            continue
        kept.append(entry)
    return os.pathsep.join(kept)


def _clean_env(**extra):
    """This process's environment with no virtual environment in it."""
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONHOME")}
    env["PATH"] = _outside_venv(env.get("PATH")) or os.defpath
    for key in ("LD_LIBRARY_PATH", "PYTHONPATH"):
        cleaned = _outside_venv(env.pop(key, None))
        if cleaned:
            env[key] = cleaned
    env.update(extra)
    for key in ("PATH", "LD_LIBRARY_PATH", "PYTHONPATH"):
        assert str(VENV) not in env.get(key, ""), f"{key} still names {VENV}"
    return env


def _cmeel_prefixes():
    """The cmeel.prefix folders of pin, cmeel-eigen and cmeel-urdfdom-headers (Pinocchio)."""
    prefixes = []
    for name in ("pin", "cmeel-eigen", "cmeel-urdfdom-headers"):
        prefix = Path(importlib.metadata.distribution(name).locate_file("cmeel.prefix"))
        if prefix.is_dir() and prefix not in prefixes:
            prefixes.append(prefix)
    return prefixes


@pytest.fixture(scope="module")
def prefix(tmp_path_factory):
    """cpp/ configured alone, built once and installed: the full prefix and a law-only one."""
    work = tmp_path_factory.mktemp("install")
    build = work / "build"
    configure = _run([
        _tool("cmake"), "-S", str(ROOT / "cpp"), "-B", str(build), "-G", "Ninja",
        f"-DCMAKE_MAKE_PROGRAM={_tool('ninja')}", f"-DPython_EXECUTABLE={sys.executable}",
        "-DCMAKE_BUILD_TYPE=Release",
        "-DCMAKE_PREFIX_PATH=" + ";".join(str(p) for p in _cmeel_prefixes()),
    ])  # fmt: skip
    assert configure.returncode == 0, configure.stdout + configure.stderr
    compiled = _run([_tool("cmake"), "--build", str(build)])
    assert compiled.returncode == 0, compiled.stdout + compiled.stderr
    full, law_only = work / "prefix", work / "law_only"
    for target, extra in ((full, []), (law_only, ["--component", "law"])):
        installed = _run([_tool("cmake"), "--install", str(build), "--prefix", str(target), *extra])
        assert installed.returncode == 0, installed.stdout + installed.stderr
    return {"full": full, "law_only": law_only, "build": build, "work": work}


def _cmake_consumer(folder, prefix, cmakelists, sources):
    """A CMake project written here, configured with only CMAKE_PREFIX_PATH, then built."""
    folder.mkdir(parents=True)
    (folder / "CMakeLists.txt").write_text(cmakelists)
    for name, text in sources.items():
        (folder / name).write_text(text)
    configure = _run([
        _tool("cmake"), "-S", str(folder), "-B", str(folder / "build"), "-G", "Ninja",
        f"-DCMAKE_MAKE_PROGRAM={_tool('ninja')}", f"-DCMAKE_PREFIX_PATH={prefix}",
    ], env=_clean_env())  # fmt: skip
    if configure.returncode != 0:
        return configure
    return _run([_tool("cmake"), "--build", str(folder / "build")], env=_clean_env())


LAW_CONSUMER = """cmake_minimum_required(VERSION 3.18)
project(law_consumer C)
find_package(armweight 0.1 REQUIRED)
add_executable(law_example law_example.c)
target_compile_options(law_example PRIVATE -std=c99 -Wall -Wextra -Wpedantic -Werror)
target_link_libraries(law_example PRIVATE armweight::armweight m)
"""

ARM_CONSUMER = """cmake_minimum_required(VERSION 3.18)
project(arm_consumer C)
find_package(armweight 0.1 REQUIRED COMPONENTS arm)
add_executable(arm_example arm_example.c)
target_compile_options(arm_example PRIVATE -std=c99 -Wall -Wextra -Wpedantic -Werror)
target_link_libraries(arm_example PRIVATE armweight::arm)
"""

# J's compensation torque from C: ARM.json URDF DEVICE.toml, then one line of nq angles [rad]
# per pose on stdin, one line of nq torques [N m] out.
ARM_EXAMPLE = r"""#include <stdio.h>
#include "armweight/armweight.h"

int main(int argc, char **argv) {
    if (argc != 4) return 2;
    char err[256];
    aw_arm *arm = aw_arm_create(argv[1], argv[2], argv[3], err, sizeof err);
    if (arm == NULL) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    int nq = aw_arm_nq(arm);
    double q[16], tau[16];
    if (nq > 16) return 3;
    for (;;) {
        for (int i = 0; i < nq; ++i) {
            if (scanf("%lf", &q[i]) != 1) {
                aw_arm_destroy(arm);
                return 0;
            }
        }
        aw_arm_torque(arm, q, tau);
        for (int i = 0; i < nq; ++i) printf(i + 1 < nq ? "%.17g," : "%.17g\n", tau[i]);
    }
}
"""


@pytest.fixture(scope="module")
def law_programs(prefix):
    """examples/law_example.c built against the installed prefix by CMake and by pkg-config."""
    example = (ROOT / "examples" / "law_example.c").read_text()
    folder = prefix["work"] / "law_cmake"
    built = _cmake_consumer(folder, prefix["full"], LAW_CONSUMER, {"law_example.c": example})
    assert built.returncode == 0, built.stdout + built.stderr
    env = _clean_env(PKG_CONFIG_PATH=str(prefix["full"] / "lib" / "pkgconfig"))
    flags = _run([_tool("pkg-config"), "--cflags", "--libs", "armweight"], env=env)
    libdir = _run([_tool("pkg-config"), "--variable=libdir", "armweight"], env=env)
    assert flags.returncode == 0 and libdir.returncode == 0, flags.stderr + libdir.stderr
    out = prefix["work"] / "law_pkgconfig"
    compiled = _run([
        _tool("cc"), "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror",
        str(ROOT / "examples" / "law_example.c"), *shlex.split(flags.stdout),
        f"-Wl,-rpath,{libdir.stdout.strip()}", "-lm", "-o", str(out),
    ], env=env)  # fmt: skip
    assert compiled.returncode == 0, compiled.stderr
    return {"cmake": folder / "build" / "law_example", "pkg-config": out}


def _case_files(case, folder):
    """The case's parameter files, written as the commands write them; '-' where none."""
    paths = []
    for key in ("params", "robot", "ff"):
        if case.get(key) is None:
            paths.append("-")
            continue
        path = folder / f"{key}.json"
        path.write_text(json.dumps(case[key]))
        paths.append(str(path))
    return paths


@pytest.mark.parametrize("how", ["cmake", "pkg-config"])
def test_an_installed_consumer_commands_the_bindings_torques_exactly(law_programs, tmp_path, how):
    # FFCM: the law that reads all three files.
    case = json.loads((VECTORS / "ffcm.json").read_text())
    data = pd.read_csv(VECTORS / "ffcm.csv")
    inputs = data[["q", "dq", "F", "dt"]].to_csv(index=False, float_format="%.17g", na_rep="nan")
    settings = [f"{k}={v}" for k, v in case["gains"].items()]
    command = [str(law_programs[how]), case["law"], *_case_files(case, tmp_path)]
    run = _run([*command, repr(case["alpha"]), *settings], input=inputs, env=_clean_env())
    assert run.returncode == 0, run.stderr
    out = np.loadtxt(run.stdout.splitlines(), delimiter=",", ndmin=2)
    law = make_law(case["law"], params=case["params"], robot=case["robot"], ff=case["ff"],
                   alpha=case["alpha"], **case["gains"])  # fmt: skip
    expected = np.array([
        (law.step(q=q, dq=dq, F=F, dt=dt), law.mode_code)
        for q, dq, F, dt in data[["q", "dq", "F", "dt"]].itertuples(index=False)
    ])  # fmt: skip
    assert len(out) == len(data) > 0
    np.testing.assert_array_equal(out[:, 0], expected[:, 0])  # bit for bit
    np.testing.assert_array_equal(out[:, 1], expected[:, 1])


def test_an_installed_arm_consumer_gives_load_arm_models_torques(prefix, tmp_path):
    from armweight.arm import ArmRobot, load_arm_model

    folder = tmp_path / "arm_cmake"
    built = _cmake_consumer(folder, prefix["full"], ARM_CONSUMER, {"arm_example.c": ARM_EXAMPLE})
    assert built.returncode == 0, built.stdout + built.stderr
    arm = {"kind": "arm_weight", "method": "equilibrium", "support": {"forearm": 0.5},
           "support_N": {"upper_arm": 11.0, "forearm": 7.5}}  # fmt: skip
    path = tmp_path / "arm.json"
    path.write_text(json.dumps(arm))
    urdf, device = DATA / "armin5.urdf", DATA / "armin5.toml"
    robot = ArmRobot(urdf=urdf, device=device)
    poses = np.random.default_rng(4).uniform(-1.2, 1.2, (20, robot.nq))
    stdin = "\n".join(" ".join(repr(float(v)) for v in q) for q in poses) + "\n"
    run = _run([str(folder / "build" / "arm_example"), str(path), str(urdf), str(device)],
               input=stdin, env=_clean_env())  # fmt: skip
    assert run.returncode == 0, run.stderr
    out = np.loadtxt(run.stdout.splitlines(), delimiter=",", ndmin=2)
    model = load_arm_model(arm, robot=robot)
    np.testing.assert_array_equal(out, np.array([model.torque(q) for q in poses]))


def test_an_install_without_the_arm_library_refuses_the_arm_component(prefix, tmp_path):
    law_only = prefix["law_only"]
    assert (law_only / "lib" / "libarmweight.so.0").exists()
    assert not list((law_only / "lib").glob("libarmweight_arm*"))
    built = _cmake_consumer(tmp_path / "arm", law_only, ARM_CONSUMER, {"arm_example.c": ""})
    assert built.returncode != 0
    assert "this armweight has no libarmweight_arm" in built.stdout + built.stderr


def _elf(tool, library, *options):
    result = _run([_tool(tool), *options, str(library)])
    assert result.returncode == 0, result.stderr
    return result.stdout


def _declared():
    """The functions armweight.h declares (AW_API ... aw_name(...))."""
    header = (ROOT / "cpp" / "include" / "armweight" / "armweight.h").read_text()
    return set(re.findall(r"^AW_API[^;(]*?\b(aw_\w+)\s*\(", header, flags=re.MULTILINE))


@pytest.mark.parametrize("name", ["armweight", "armweight_arm"])
def test_the_installed_libraries_export_only_their_half_of_the_abi(prefix, name):
    lib = prefix["full"] / "lib"
    library = lib / f"lib{name}.so"
    assert library.is_symlink() and (lib / f"lib{name}.so.0").is_symlink()
    assert (lib / f"lib{name}.so.0.1.0").is_file()
    exported = _elf("nm", library, "-D", "--defined-only").splitlines()
    symbols = {line.split()[-1] for line in exported}
    # libarmweight: aw_law_*, aw_settings_*, aw_version; libarmweight_arm: aw_arm_*, aw_arm_law_*.
    arm = {f for f in _declared() if f.startswith("aw_arm_")}
    assert symbols == (arm if name == "armweight_arm" else _declared() - arm)
    assert f"Library soname: [lib{name}.so.0]" in _elf("readelf", library, "-d")
    # It loads with no virtual environment in the environment: nothing is missing.
    linked = _run([_tool("ldd"), str(library)], env=_clean_env())
    assert linked.returncode == 0 and "not found" not in linked.stdout, linked.stdout


def test_the_law_library_needs_only_the_cpp_runtime(prefix):
    linked = _elf("ldd", prefix["full"] / "lib" / "libarmweight.so").lower()
    for heavy in ("pinocchio", "boost", "coal", "assimp", "urdf", "octomap"):
        assert heavy not in linked, linked


def test_the_installed_package_is_relocatable(prefix):
    # No build or source folder is written into what is installed, but the arm library's
    # RUNPATH (Pinocchio's folder, found at configure time).
    for path in prefix["full"].rglob("*"):
        if path.is_file() and path.suffix in (".cmake", ".pc", ".h"):
            text = path.read_text()
            assert str(prefix["build"]) not in text and str(ROOT) not in text, path
            assert str(prefix["full"]) not in text, path
