"""Cost of one control step of the FFCM law, from Python and in C++ alone.

The FFCM law (V(17) with V(7), V(14), V(15) and V(16): the most complete) runs 10⁶ steps at
1 kHz on a realistic stream of inputs (q a slow sine, q̇ its derivative, F near the target plus
noise), each step timed alone; the median and the 99.9th percentile are reported, each against
the same statistic of a baseline timed in the same run:

- ``law_step_python``: ``ForceLaw.step(q=, dq=, F=, dt=)`` (the native law called from Python,
  as a Python controller or the simulator calls it) against a Python function that takes the
  same keyword arguments and does nothing. Aim: a median ratio of at most 4.
- ``law_step_native``: ``armweight::ForceLaw::step`` alone in C++ (``cpp/bench/bench_law.cpp``,
  built here with the venv's CMake and Ninja into ``out/bench/build``) against an empty function
  that the compiler may not inline: the cost of the timing itself. Aim: at most 100 ns median
  and 1 µs at the 99.9th percentile.
- ``law_step_native_ffdyn``: the same for FFDYN (FFCM with its two smoothed derivatives), on
  the same stream. Same aims.
- ``arm_law_step_native``: ``armweight::ArmLaw::step`` (bc on the shipped ARMin-like robot: J's
  Full torque and J(6) of the cuff wrenches, two passes of Pinocchio's kinematics) on a slow
  movement of every joint, 2·10⁵ steps. Aim: at most 1 % of the 1 ms period (10 µs) at the
  99.9th percentile.

Every row carries its quantiles in ns (``median_ns``, ``p999_ns``: the law's, ``baseline_*``:
the baseline's) and its fraction of the 1 ms control period.
"""

import json
import time

import _native  # benchmarks/_native.py: run.py runs from benchmarks/
import numpy as np

from armweight.control import Feedforward, ForceLaw, RobotCompensation, SupportModel

N_STEPS = 1_000_000
ARM_STEPS = 200_000  # bench_law.cpp times the arm law over at most this many steps
PERIOD_S = 1e-3
# The quantiles reported, as (row label, quantile).
QUANTILES = (("median", 0.5), ("p99.9", 0.999))


def _ffcm_law():
    # The same law as ffcm_law() of cpp/bench/bench_law.cpp.
    return ForceLaw(
        RobotCompensation(0.04, 2.0, -0.17, 0.05, 0.04),
        SupportModel(1.93, (0.21,), 0.18),
        Feedforward(0.205, 0.398, -1.71, 0.81),
        name="ffcm",
    )


def _timed(fn, inputs):
    clock = time.perf_counter_ns
    times = np.empty(len(inputs), dtype=np.int64)
    for k, (q, dq, F) in enumerate(inputs):
        start = clock()
        fn(q=q, dq=dq, F=F, dt=PERIOD_S)
        times[k] = clock() - start
    return times


def _no_op(*, q, dq, F, dt):
    pass


def _rows(case, law_ns, baseline, baseline_ns, aims, steps=N_STEPS):
    """One row per quantile from the quantiles [ns] of the law and of its baseline.

    ``aims`` maps a row label to ``(text, met)`` for the rows the issue sets an aim on.
    """
    rows = []
    for label, _ in QUANTILES:
        seconds = law_ns[label] * 1e-9
        row = {
            "case": f"{case}, {label}",
            "seconds": seconds,
            "baseline": baseline,
            "baseline_seconds": baseline_ns[label] * 1e-9,
            "median_ns": law_ns["median"],
            "p999_ns": law_ns["p99.9"],
            "baseline_median_ns": baseline_ns["median"],
            "baseline_p999_ns": baseline_ns["p99.9"],
            "fraction_of_period": seconds / PERIOD_S,
            "n_steps": steps,
        }
        if label in aims:
            row["aim"], row["meets_aim"] = aims[label]
        rows.append(row)
    return rows


def _python_rows():
    rng = np.random.default_rng(0)
    t = np.arange(N_STEPS) * PERIOD_S
    q = 0.5 * np.sin(2 * np.pi * 0.3 * t)
    dq = np.gradient(q, t)
    law = _ffcm_law()
    F = np.array([law.target_force(x) for x in q]) + 0.1 * rng.standard_normal(N_STEPS)
    inputs = list(zip(q.tolist(), dq.tolist(), F.tolist(), strict=True))
    _timed(law.step, inputs[:10_000])  # warm-up
    law.reset()
    law_times = _timed(law.step, inputs)
    if law.mode != "normal":
        raise RuntimeError(f"the law left its normal mode: {law.reason}")
    base_times = _timed(_no_op, inputs)
    law_ns = {label: float(np.quantile(law_times, p)) for label, p in QUANTILES}
    base_ns = {label: float(np.quantile(base_times, p)) for label, p in QUANTILES}
    ratio = law_ns["median"] / base_ns["median"]
    aims = {"median": ("ratio <= 4", ratio <= 4.0)}
    return _rows("law_step_python", law_ns, "no-op Python function, same kwargs", base_ns, aims)


def _native_rows():
    from armweight.arm import ArmRobot

    robot = ArmRobot()
    cuffs = [robot.cuffs["upper_arm"], robot.cuffs["forearm"]]
    command = [_native.build_target("bench_law"), str(N_STEPS), str(robot.urdf), *cuffs]
    measured = json.loads(_native.run(command))

    def quantiles(key):
        return {"median": measured[key]["median_ns"], "p99.9": measured[key]["p999_ns"]}

    empty, baseline = quantiles("empty"), "empty noinline C++ call, same timing"
    rows = []
    for case, key in (("law_step_native", "law"), ("law_step_native_ffdyn", "ffdyn")):
        law = quantiles(key)
        aims = {
            "median": ("median_ns <= 100", law["median"] <= 100.0),
            "p99.9": ("p999_ns <= 1000", law["p99.9"] <= 1000.0),
        }
        rows += _rows(case, law, baseline, empty, aims)
    arm = quantiles("arm")
    aims = {"p99.9": ("p999_ns <= 10000", arm["p99.9"] <= 10_000.0)}
    return rows + _rows("arm_law_step_native", arm, baseline, empty, aims, steps=ARM_STEPS)


def run():
    rows = _python_rows() + _native_rows()
    for row in rows:
        print(f"  {row['case']}: {100 * row['fraction_of_period']:.3f} % of the 1 ms period")
    return rows
