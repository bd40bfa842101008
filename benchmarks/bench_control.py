"""Cost of one control step, as a fraction of the 1 ms control period.

10⁶ calls of ``step`` of the FFCM law (the most complete, V(17)) on a realistic stream of
inputs, each call timed alone; the median and the 99.9th percentile are reported, with the same
statistics of a function that only returns its input (the cost of the call and of the timing
itself) as the baseline. "ratio" is the law's cost over that baseline; the fraction of the
period is printed beside it.
"""

import time

import numpy as np

from armweight.control import Feedforward, ForceLaw, RobotCompensation, SupportModel

N_CALLS = 1_000_000
PERIOD_S = 1e-3


def _timed(fn, inputs):
    clock = time.perf_counter_ns
    times = np.empty(len(inputs), dtype=np.int64)
    for k, (q, dq, F) in enumerate(inputs):
        start = clock()
        fn(q=q, dq=dq, F=F, dt=PERIOD_S)
        times[k] = clock() - start
    return times


def _baseline(*, q, dq, F, dt):
    return F


def run():
    rng = np.random.default_rng(0)
    t = np.arange(N_CALLS) * PERIOD_S
    q = 0.5 * np.sin(2 * np.pi * 0.3 * t)
    dq = np.gradient(q, t)
    F = 18.0 * np.cos(q) + 0.1 * rng.standard_normal(N_CALLS)
    inputs = list(zip(q.tolist(), dq.tolist(), F.tolist(), strict=True))
    law = ForceLaw(
        RobotCompensation(0.04, 2.0, -0.17, 0.05, 0.04),
        SupportModel(1.93, (0.21,), 0.18),
        Feedforward(0.205, 0.398, -1.71, 0.81),
        name="ffcm",
    )
    law_ns = _timed(law.step, inputs)
    base_ns = _timed(_baseline, inputs)
    rows = []
    for label, quantile in (("median", 0.5), ("99.9th percentile", 0.999)):
        cost = float(np.quantile(law_ns, quantile)) * 1e-9
        base = float(np.quantile(base_ns, quantile)) * 1e-9
        rows.append(
            {
                "case": f"FFCM step, {label} ({100 * cost / PERIOD_S:.2f} % of 1 ms)",
                "seconds": cost,
                "baseline": "an empty step, same quantile",
                "baseline_seconds": base,
                "fraction_of_period": cost / PERIOD_S,
            }
        )
    return rows
