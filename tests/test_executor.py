"""Every executor returns the same results in the same order."""

import sys

import numpy as np
import pytest

from armweight.errors import ArmweightError
from armweight.executor import DaskExecutor, LocalExecutor, SerialExecutor, make_executor


def _seeded_task(item):
    """Depends only on its item, as study tasks must."""
    index, seed = item
    return index, float(np.random.default_rng([seed, index]).standard_normal())


ITEMS = [(k, 7) for k in range(6)]


def test_local_processes_match_the_serial_run():
    expected = SerialExecutor(progress=False).map(_seeded_task, ITEMS)
    pool = LocalExecutor(2, progress=False)
    try:
        assert pool.map(_seeded_task, ITEMS) == expected
    finally:
        pool.close()


def test_a_local_dask_cluster_matches_the_serial_run():
    distributed = pytest.importorskip("distributed")
    expected = SerialExecutor(progress=False).map(_seeded_task, ITEMS)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:  # fmt: skip
        executor = DaskExecutor(cluster.scheduler_address, progress=False)
        try:
            assert executor.workers == 2
            assert executor.map(_seeded_task, ITEMS) == expected
        finally:
            executor.close()


def test_bad_executor_options_are_clear_errors():
    with pytest.raises(ArmweightError, match="at least 1"):
        make_executor(-2)
    with pytest.raises(ArmweightError, match="cannot reach the Dask scheduler"):
        DaskExecutor("tcp://127.0.0.1:9", timeout_s=1.0)


class _Simulated:
    """A result that says how long it simulated, as the study's results do."""

    def __init__(self, index, simulated_s):
        self.index, self.simulated_s = index, simulated_s

    def __eq__(self, other):
        return (self.index, self.simulated_s) == (other.index, other.simulated_s)


def _two_part_task(index):
    """Simulates 1 s, reports it, then 2 s more: the bar moves within the task."""
    import time

    from armweight.executor import report_progress

    report_progress(1.0)
    time.sleep(1.2)  # longer than the parent's polling interval (0.5 s)
    report_progress(2.0)
    return _Simulated(index, 3.0)


@pytest.fixture
def bars(monkeypatch):
    """Every progress bar's reports and its final count and total."""
    import armweight.executor as module

    seen = {"reports": [], "final": []}
    report, leave = module._Progress.report, module._Progress.__exit__

    def spy_report(self, k, s):
        seen["reports"].append((k, s, len(self.finished)))
        report(self, k, s)

    def spy_exit(self, *exc):
        seen["final"].append((self.count, self.total, self.unit))
        return leave(self, *exc)

    monkeypatch.setattr(module._Progress, "report", spy_report)
    monkeypatch.setattr(module._Progress, "__exit__", spy_exit)
    return seen


@pytest.mark.parametrize("kind", ["serial", "local"])
def test_progress_counts_simulated_seconds_within_a_task(bars, kind):
    executor = SerialExecutor(progress=False) if kind == "serial" else LocalExecutor(2)
    executor.progress = False
    try:
        out = executor.map(_two_part_task, [0, 1], seconds=lambda r: r.simulated_s)
    finally:
        executor.close()
    # The results do not depend on the progress side channel.
    assert out == [_Simulated(0, 3.0), _Simulated(1, 3.0)]
    # A report of 1 s arrived before any task finished: the bar moved within the tasks.
    assert any(s == 1.0 and finished == 0 for _, s, finished in bars["reports"])
    # The bar ends at the tasks' simulated time, its unit seconds, its total re-estimated.
    assert bars["final"] == [(6.0, 6.0, "s")]


def test_without_seconds_the_bar_counts_tasks(bars):
    assert SerialExecutor(progress=False).map(abs, [-1, 2]) == [1, 2]
    assert bars["final"] == [(2, 2, "task")]


def test_maps_from_two_threads_share_one_pool_and_keep_their_own_results_and_bars(bars):
    # A study runs V's and J's stages side by side on one LocalExecutor: each map gets its own
    # results in its own order, and each bar only its own tasks' simulated seconds.
    from concurrent.futures import ThreadPoolExecutor

    expected = SerialExecutor(progress=False).map(_seeded_task, ITEMS)
    bars["final"].clear()
    pool = LocalExecutor(2, progress=False)
    pool.start()  # fork the workers before the threads exist
    try:
        with ThreadPoolExecutor(2) as threads:
            a = threads.submit(pool.map, _two_part_task, [0, 1], seconds=lambda r: r.simulated_s)
            b = threads.submit(pool.map, _seeded_task, ITEMS)
            c = threads.submit(pool.map, _two_part_task, [2], seconds=lambda r: r.simulated_s)
            results = a.result(), b.result(), c.result()
    finally:
        pool.close()
    assert results[0] == [_Simulated(0, 3.0), _Simulated(1, 3.0)]
    assert results[1] == expected
    assert results[2] == [_Simulated(2, 3.0)]
    # Each seconds bar ends at its own tasks' total: 6 s and 3 s; the task bar at 6 tasks.
    assert sorted(bars["final"], key=str) == sorted(
        [(6.0, 6.0, "s"), (3.0, 3.0, "s"), (6, 6, "task")], key=str
    )


def _import_slow_module(_):
    import slow_module_for_fork

    return slow_module_for_fork.VALUE


def test_workers_started_before_the_threads_do_not_inherit_a_held_import_lock(
    tmp_path, monkeypatch
):
    # A study's first N = 19 run hung: the pool forked its workers while the other thread was
    # importing a module, so each worker inherited that import lock held and waited forever.
    import importlib
    import time
    from concurrent.futures import ThreadPoolExecutor

    (tmp_path / "slow_module_for_fork.py").write_text(
        "import time\ntime.sleep(1.5)\nVALUE = 3\n", encoding="utf-8"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    pool = LocalExecutor(2, progress=False)
    pool.start()
    try:
        with ThreadPoolExecutor(2) as threads:
            importing = threads.submit(importlib.import_module, "slow_module_for_fork")
            time.sleep(0.3)  # the other thread holds the module's import lock now
            mapped = threads.submit(pool.map, _import_slow_module, [0, 1])
            assert mapped.result(timeout=60) == [3, 3]
            importing.result()
    finally:
        for process in list(getattr(pool._pool, "_processes", {}).values()):
            process.terminate()
        pool.close()
        sys.modules.pop("slow_module_for_fork", None)


def test_without_a_terminal_progress_is_plain_lines_not_redraws(capsys, monkeypatch):
    # Issue 31: with stderr a log file, the bars wrote 33 KB of carriage returns and escape
    # codes per study. Without a terminal: a plain line at most every PLAIN_EVERY_S, and one
    # at the end with the count.
    import armweight.executor as module

    monkeypatch.setattr(module._Progress, "PLAIN_EVERY_S", 0.5)
    out = SerialExecutor(progress=True).map(_two_part_task, [0, 1], desc="sessions",
                                            seconds=lambda r: r.simulated_s)  # fmt: skip
    assert out == [_Simulated(0, 3.0), _Simulated(1, 3.0)]
    err = capsys.readouterr().err
    assert "\r" not in err and "\x1b" not in err
    lines = err.splitlines()
    # Each task sleeps 1.2 s between its reports: a line or two per task, and the last one.
    assert 2 <= len(lines) <= 6, lines
    assert lines[-1] == "sessions: 6/6 s, 2/2 tasks"
