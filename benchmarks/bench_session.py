"""The session host in real time (``cpp/bench/bench_host.cpp``), each as a ratio to a baseline
measured in the same run on the same machine:

- ``host_wakeup_jitter``: the host's real-time thread's wake-up latency (p99.9, median) over
  an in-process device at 1 kHz, against an empty ``clock_nanosleep`` loop to the same
  absolute deadlines: what the host adds to the machine's own jitter.
- ``host_work_per_period``: the host's work per period (read the device, the controller, the
  supervision, write the command, push the row), against the controller's step alone.
- ``udp_round_trip``: a command and a state through the UDP codec and loopback sockets to an
  echoing device thread and back, against a one-byte ping-pong through two pipes.

The host asks for SCHED_FIFO; where the system refuses it (a container, no rtprio) both loops
run at normal priority, as the ``note`` of each row says.
"""

import json
import os

import _native  # benchmarks/_native.py: run.py runs from benchmarks/

PERIODS = 5000  # 5 s at 1 kHz for each of the three measurements


def _rows(case, measured, baseline_name, baseline, note):
    rows = []
    for label, key in (("median", "median_ns"), ("p99.9", "p999_ns")):
        rows.append({
            "case": f"{case}_{label}", "seconds": measured[key] * 1e-9,
            "baseline": f"{baseline_name} ({label})", "baseline_seconds": baseline[key] * 1e-9,
            "max_seconds": measured["max_ns"] * 1e-9, "periods": PERIODS, "note": note,
        })  # fmt: skip
    return rows


def run():
    measured = json.loads(_native.run([_native.build_target("bench_host"), str(PERIODS)]))
    fifo = {True: "SCHED_FIFO 80", False: "normal priority (SCHED_FIFO refused)"}
    note = (f"{os.cpu_count()} cores; host {fifo[measured['host_fifo']]}, empty loop "
            f"{fifo[measured['empty_fifo']]}")  # fmt: skip
    rows = _rows(
        "host_wakeup_jitter",
        measured["host_wakeup"],
        "empty clock_nanosleep loop, same deadlines",
        measured["empty_wakeup"],
        note,
    )
    rows += _rows(
        "host_work_per_period",
        measured["host_work"],
        "the controller's step alone",
        measured["step"],
        note,
    )
    rows += _rows("udp_round_trip", measured["udp_rtt"], "one-byte ping-pong through two pipes",
                  measured["pipe_rtt"], note)  # fmt: skip
    for row in rows:
        print(
            f"  {row['case']}: {row['seconds'] * 1e6:.1f} µs (max {row['max_seconds'] * 1e6:.1f})"
        )
    return rows
