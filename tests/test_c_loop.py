"""The 1 kHz C loop of ``make bench`` (``benchmarks/c_loop_1khz.c``, issue 25), run for 1 s.

Compiled and fed exactly as ``benchmarks/bench_c_loop.py`` does; only states and counts are
checked, never a time (the machine is shared).
"""

import importlib.util
import math
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def bench():
    path = ROOT / "benchmarks" / "bench_c_loop.py"
    spec = importlib.util.spec_from_file_location("bench_c_loop", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def program(bench, tmp_path_factory):
    return bench.build(tmp_path_factory.mktemp("c_loop"), installed=False)


@pytest.fixture(scope="module")
def measured(bench, program):
    """The program's JSON object and stderr after 1 s per loop."""
    return bench.measure(program, bench.write_files(program.parent / "files"), seconds=1.0)


def _all_stats(result):
    for loop in ("law_loop", "empty_loop"):
        yield f"{loop}.wakeup", result[loop]["wakeup"]
        for name, stats in result[loop]["calls"].items():
            yield f"{loop}.{name}", stats


def test_both_loops_record_every_period(measured):
    result, _ = measured
    assert result["periods"] == 1000 and result["seconds"] == 1.0
    law, empty = result["law_loop"], result["empty_loop"]
    for loop in (law, empty):
        assert loop["wakeup"]["n"] == 1000
        assert 0 <= loop["overruns"] <= 1000 and loop["skipped"] >= 0
    assert set(law["calls"]) == {"bc_step", "ffcm_step", "arm_torque"}
    assert all(stats["n"] == 1000 for stats in law["calls"].values())
    assert empty["calls"]["empty"]["n"] == 3000
    assert all(empty["calls"][f"empty_{k}"]["n"] == 1000 for k in (1, 2, 3))


def test_the_laws_stay_normal_and_the_torques_finite(measured):
    result, _ = measured
    assert result["final_mode"] == {"bc": 0, "ffcm": 0}
    assert result["finite_outputs"] is True
    assert result["arm_nq"] == 5


def test_the_percentiles_are_finite_and_ordered(measured):
    result, _ = measured
    for name, stats in _all_stats(result):
        values = [stats["p50_s"], stats["p999_s"], stats["max_s"]]
        assert all(math.isfinite(v) and v >= 0 for v in values), name
        assert values[0] <= values[1] <= values[2], name


def test_a_refused_real_time_request_is_one_line(measured):
    result, stderr = measured
    assert isinstance(result["sched_fifo"], bool) and isinstance(result["mlockall"], bool)
    lines = stderr.splitlines()
    for flag, word in (("sched_fifo", "SCHED_FIFO refused"), ("mlockall", "mlockall refused")):
        assert sum(word in line for line in lines) == (0 if result[flag] else 1)
    assert len(lines) == (not result["sched_fifo"]) + (not result["mlockall"])


def test_the_rows_follow_the_harness(bench, measured):
    result, _ = measured
    rows = bench.rows(result)
    cases = [row["case"] for row in rows]
    assert cases == [
        "c_loop_1khz_bc_step",
        "c_loop_1khz_ffcm_step",
        "c_loop_1khz_arm_torque",
        "c_loop_1khz_wakeup",
    ]
    for row in rows:
        for key in ("case", "seconds", "baseline", "baseline_seconds", "p999_ns", "max_ns"):
            assert key in row, (row["case"], key)
        assert row["n_steps"] == 1000


def test_a_missing_file_is_one_line_and_exit_2(program, tmp_path):
    import subprocess

    from armweight.arm import default_device

    urdf, device = default_device()
    run = subprocess.run(
        [str(program), str(tmp_path / "nothing"), str(urdf), str(device), "1"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert run.returncode == 2 and run.stdout == ""
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "bc law" in lines[0], run.stderr
