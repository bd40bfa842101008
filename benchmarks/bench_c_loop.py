"""The C ABI in a 1 kHz loop to absolute deadlines, from a C program linked against the library.

``benchmarks/c_loop_1khz.c`` (issue 25), compiled here against the installed library into
``out/bench/``, runs two loops of 20 s each, woken every 1 ms by
``clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)``: one calls, every period, ``aw_law_step`` of a
BC law and of an FFCM law (both built with ``aw_law_create`` from the files of the stored
vector cases ``tests/data/law_vectors/bc.json`` and ``ffcm.json``) and ``aw_arm_torque`` of a
Full arm model on the shipped ARMin-like robot, each call timed alone; the other calls an empty
function through a volatile function pointer in place of each (the cost of the call and of the
timing). The program asks for SCHED_FIFO and ``mlockall`` and says so when refused.

Rows, one per call and one for the wake-ups, each against the empty loop's same statistic:

- ``c_loop_1khz_bc_step``, ``c_loop_1khz_ffcm_step``, ``c_loop_1khz_arm_torque`` (called in this
  order every period): seconds = the call's median, baseline = the median of the empty call in
  the same place of the period (the first call after the wake-up pays for refilling the caches);
  ``p999_ns``, ``max_ns``, their ``baseline_*`` and ratios. Aims (issue 25, today's): the 1-DoF
  steps' median at most 100 ns on an idle core (the median here includes the timing, which the
  empty call's median is), the arm at most 10 µs at the 99.9th percentile (the aim of
  ``arm_law_step_native``, whose step does two passes of the kinematics where
  ``aw_arm_torque`` does one).
- ``c_loop_1khz_wakeup``: seconds = the law loop's wake-up latency (wake time minus deadline) at
  the 99.9th percentile, baseline = the empty loop's; medians, maxima, overruns (wake-ups later
  than one period) and whether SCHED_FIFO and ``mlockall`` were granted.

Timing is never asserted: the machine may be shared; the ratios are what to compare.
"""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import armweight
from armweight.arm import default_device

ROOT = Path(__file__).resolve().parent.parent
SOURCE = ROOT / "benchmarks" / "c_loop_1khz.c"
VECTORS = ROOT / "tests" / "data" / "law_vectors"
OUT = ROOT / "out" / "bench"
SECONDS = 20.0
PERIOD_S = 1e-3
# A Full arm_weight file (J(2)'s Full compensation: the dearer method), as in tests/test_native.py.
ARM = {
    "kind": "arm_weight",
    "method": "full",
    "segments": {
        "upper_arm": {"mass_kg": 2.0, "com_cuff_m": [0.02, 0.0, -0.05]},
        "forearm": {"mass_kg": 1.5, "com_cuff_m": [0.05, 0.0, -0.04]},
    },
}
# The statistics, as (row label, the program's key).
STATISTICS = (("median", "p50_s"), ("p99.9", "p999_s"), ("max", "max_s"))
# The calls of the law loop, as (row case, the program's key).
CALLS = (
    ("c_loop_1khz_bc_step", "bc_step"),
    ("c_loop_1khz_ffcm_step", "ffcm_step"),
    ("c_loop_1khz_arm_torque", "arm_torque"),
)


def install_core(out: Path = OUT) -> Path:
    """``cpp/`` built on its own (Release) and installed into ``out/prefix`` as on a controller
    PC (``docs/native.md``): the prefix. Pinocchio for ``libarmweight_arm`` comes from this
    environment's cmeel prefixes."""
    import importlib.metadata

    tools = Path(sys.executable).parent
    cmake = shutil.which("cmake", path=str(tools)) or shutil.which("cmake")
    ninja = shutil.which("ninja", path=str(tools)) or shutil.which("ninja")
    if cmake is None or ninja is None:
        raise RuntimeError("c_loop_1khz installs the core with cmake and ninja: run `make bench`")
    prefixes = [
        Path(importlib.metadata.distribution(name).locate_file("cmeel.prefix"))
        for name in ("pin", "cmeel-eigen", "cmeel-urdfdom-headers")
    ]
    build, prefix = out / "cpp-build", out / "prefix"
    _run([cmake, "-S", ROOT / "cpp", "-B", build, "-G", "Ninja", f"-DCMAKE_MAKE_PROGRAM={ninja}",
          "-DCMAKE_BUILD_TYPE=Release", f"-DPython_EXECUTABLE={sys.executable}",
          "-DCMAKE_PREFIX_PATH=" + ";".join(str(p) for p in prefixes)])  # fmt: skip
    _run([cmake, "--build", build])
    _run([cmake, "--install", build, "--prefix", prefix])
    return prefix


def link_flags(prefix: Path) -> tuple[list[str], list[str]]:
    """The compiler's flags for ``armweight/armweight.h`` and the linker's for the installed
    libraries: ``libarmweight`` (the 1-DoF laws, ``aw_law_*``) and ``libarmweight_arm``
    (``aw_arm_*``). ``-Wl,-z,now`` binds every symbol at load time, so that no call in the loop
    resolves one."""
    lib = prefix / "lib"
    return ["-I", str(prefix / "include")], [
        f"-L{lib}",
        "-larmweight_arm",
        "-larmweight",
        f"-Wl,-rpath,{lib}",
        "-Wl,-z,now",
    ]


def _run(command, **options):
    result = subprocess.run(
        [str(c) for c in command], capture_output=True, text=True, check=False, **options
    )
    if result.returncode != 0:
        raise RuntimeError(
            f"{' '.join(map(str, command))} failed ({result.returncode}):\n"
            f"{result.stdout[-4000:]}{result.stderr[-4000:]}"
        )
    return result


def wheel_flags() -> tuple[list[str], list[str]]:
    """:func:`link_flags` for the Python package's own copies of the two libraries (the test's
    quick build; the benchmark links the installed ones)."""
    law, arm = Path(armweight.get_library("law")), Path(armweight.get_library("arm"))
    return ["-I", armweight.get_include()], [
        str(arm), str(law), f"-Wl,-rpath,{law.parent}", "-Wl,-z,now",
    ]  # fmt: skip


def build(out: Path = OUT, *, installed: bool = True) -> Path:
    """Compile ``c_loop_1khz.c`` into ``out`` (C11, warnings are errors) against the core
    installed from ``cpp/`` (``installed``) or the Python package's libraries; the program's
    path."""
    compiler = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if compiler is None:
        raise RuntimeError("c_loop_1khz needs a C compiler: install gcc or clang")
    out.mkdir(parents=True, exist_ok=True)
    program = out / "c_loop_1khz"
    cflags, ldflags = link_flags(install_core(out)) if installed else wheel_flags()
    _run([
        compiler, "-std=c11", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror", *cflags,
        SOURCE, *ldflags, "-lm", "-o", program,
    ])  # fmt: skip
    return program


def write_files(folder: Path) -> Path:
    """The parameter files the program reads from ``folder``: BC's and FFCM's (from the stored
    vector cases, alpha 1 and default gains as there) and the arm file."""
    folder.mkdir(parents=True, exist_ok=True)
    for law, keys in (("bc", ("params", "robot")), ("ffcm", ("params", "robot", "ff"))):
        case = json.loads((VECTORS / f"{law}.json").read_text(encoding="utf-8"))
        if case["alpha"] != 1.0 or case["gains"]:
            raise RuntimeError(f"{law}.json: the program builds alpha 1 with default gains")
        for key in keys:
            (folder / f"{law}_{key}.json").write_text(json.dumps(case[key]), encoding="utf-8")
    (folder / "arm.json").write_text(json.dumps(ARM), encoding="utf-8")
    return folder


def measure(program: Path, folder: Path, seconds: float = SECONDS) -> tuple[dict, str]:
    """Run the program for ``seconds`` per loop; its JSON object and its stderr."""
    urdf, device = default_device()
    result = _run([program, folder, urdf, device, repr(float(seconds))])
    return json.loads(result.stdout), result.stderr


def _ns(stats: dict) -> dict:
    """The program's statistics [s] in ns, by row label."""
    return {label: stats[key] * 1e9 for label, key in STATISTICS}


def _row(case, measured, baseline, base, at="median", **extra):
    """One row from the statistics [ns] of a measurement and of its baseline; ``seconds`` and
    ``baseline_seconds`` are their statistic ``at``."""
    return {
        "case": case,
        "seconds": measured[at] * 1e-9,
        "baseline": baseline,
        "baseline_seconds": base[at] * 1e-9,
        "median_ns": measured["median"],
        "p999_ns": measured["p99.9"],
        "max_ns": measured["max"],
        "baseline_median_ns": base["median"],
        "baseline_p999_ns": base["p99.9"],
        "baseline_max_ns": base["max"],
        "median_ratio": measured["median"] / base["median"],
        "p999_ratio": measured["p99.9"] / base["p99.9"],
        "max_ratio": measured["max"] / base["max"],
        **extra,
    }


def rows(result: dict) -> list[dict]:
    """The benchmark's rows from the program's JSON object."""
    law, empty = result["law_loop"], result["empty_loop"]
    flags = {"sched_fifo": result["sched_fifo"], "mlockall": result["mlockall"]}
    out = []
    for place, (case, key) in enumerate(CALLS, start=1):
        # Against the empty call in the same place of the period: the first after the wake-up
        # pays for refilling the caches, in both loops.
        call, base = _ns(law["calls"][key]), _ns(empty["calls"][f"empty_{place}"])
        if key == "arm_torque":
            aim = ("p999_ns <= 10000", call["p99.9"] <= 10_000.0)
        else:
            aim = ("median_ns <= 100 (idle core)", call["median"] <= 100.0)
        out.append(
            _row(case, call, "empty call in its place, same loop", base,
                 fraction_of_period=call["median"] * 1e-9 / PERIOD_S,
                 n_steps=law["calls"][key]["n"], aim=aim[0], meets_aim=aim[1], **flags)
        )  # fmt: skip
    wake, base_wake = _ns(law["wakeup"]), _ns(empty["wakeup"])
    # The wake-ups are read at the 99.9th percentile: seconds and baseline are the p99.9s.
    out.append(
        _row("c_loop_1khz_wakeup", wake, "the empty loop's wake-up latency, p99.9", base_wake,
             at="p99.9", fraction_of_period=wake["p99.9"] * 1e-9 / PERIOD_S,
             n_steps=law["wakeup"]["n"], overruns=law["overruns"],
             baseline_overruns=empty["overruns"], skipped=law["skipped"],
             baseline_skipped=empty["skipped"], **flags)
    )  # fmt: skip
    return out


def run():
    program = build()
    result, stderr = measure(program, write_files(OUT / "c_loop_1khz_files"))
    for line in stderr.splitlines():
        print(f"  {line}")
    if result["final_mode"] != {"bc": 0, "ffcm": 0}:
        raise RuntimeError(f"a law left its normal mode: {result['final_mode']}")
    out = rows(result)
    for row in out:
        print(
            f"  {row['case']}: p50 {row['median_ns']:.0f} ns, p99.9 {row['p999_ns']:.0f} ns, "
            f"max {row['max_ns']:.0f} ns (empty: {row['baseline_median_ns']:.0f}, "
            f"{row['baseline_p999_ns']:.0f}, {row['baseline_max_ns']:.0f} ns)"
        )
    return out
