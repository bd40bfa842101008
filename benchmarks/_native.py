"""Build a native benchmark of ``cpp/bench/`` with the environment's cmake and ninja.

Shared by the benchmarks that time C++ directly (bench_control's law step, bench_session's
host loop): one build folder, configured once, each target built on demand.
"""

import subprocess
import sys
from pathlib import Path

__all__ = ["BUILD", "ROOT", "build_target", "run"]

ROOT = Path(__file__).resolve().parent.parent
BUILD = ROOT / "out" / "bench" / "build"


def run(command) -> str:
    """Run ``command``; its stdout, or a RuntimeError with the end of its output."""
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    if result.returncode != 0:
        raise RuntimeError(
            f"{' '.join(map(str, command))} failed ({result.returncode}):\n"
            f"{result.stdout[-4000:]}{result.stderr[-4000:]}"
        )
    return result.stdout


def build_target(target: str) -> Path:
    """Configure :data:`BUILD` (once; later runs reuse it) and build ``target`` (Release)."""
    tools = Path(sys.executable).parent
    cmake, ninja = tools / "cmake", tools / "ninja"
    for tool in (cmake, ninja):
        if not tool.exists():
            raise RuntimeError(f"{tool} is missing: `uv sync` installs the dev tools")
    run([
        cmake, "-S", ROOT, "-B", BUILD, "-G", "Ninja", f"-DCMAKE_MAKE_PROGRAM={ninja}",
        "-DARMWEIGHT_PYTHON=OFF", "-DARMWEIGHT_BENCH=ON", "-DCMAKE_BUILD_TYPE=Release",
        f"-DPython_EXECUTABLE={sys.executable}",
    ])  # fmt: skip
    run([cmake, "--build", BUILD, "--target", target])
    return BUILD / target
