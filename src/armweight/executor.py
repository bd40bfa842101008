"""One interface to run independent tasks: in this process, on local processes, or on Dask.

A study runs the same function for every participant. :func:`make_executor` returns an object
with one method, ``map(fn, items, *, desc)``, that returns the results in the order of
``items`` and shows a progress bar on stderr:

- :class:`SerialExecutor`: in this process (``workers=1``);
- :class:`LocalExecutor`: a pool of local processes (default: all cores);
- :class:`DaskExecutor`: a Dask distributed cluster given by its scheduler address, for
  population studies beyond one machine.

Results never depend on which executor ran them: every task gets everything it needs (its
seed included) in its item, and nothing is shared between tasks.

Progress in simulated seconds: given ``seconds`` (the simulated time of a task's result), the bar
counts simulated seconds instead of tasks, its total the mean of the finished tasks times their
number (updated as tasks finish). A task may also call :func:`report_progress` after each part it
simulated (the simulator's loops do, after every stretch they run): the bar then moves within a
task, on this process and on local processes (through a queue, a side channel that never touches
the results); on Dask it moves as tasks finish.
"""

import os
import queue
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextvars import ContextVar
from itertools import count

from armweight.errors import ArmweightError

__all__ = ["DaskExecutor", "LocalExecutor", "SerialExecutor", "make_executor", "report_progress"]

# Where report_progress sends (call, task, seconds), and the task running now. Context
# variables set by the executor for the length of a map or a task (a pool worker's for its
# life), not module state: nothing outlives the call that set it.
_SINK = ContextVar("armweight_progress_sink", default=None)
_TASK = ContextVar("armweight_progress_task", default=None)


def report_progress(seconds) -> None:
    """Tell the progress bar that the running task has simulated ``seconds`` more.

    A no-op outside an executor's task (and on Dask workers); it never changes a result.

    Parameters
    ----------
    seconds : float
        Simulated time of the part of the task just done [s].

    Examples
    --------
    >>> report_progress(12.5)  # outside a task: nothing happens
    """
    sink, task = _SINK.get(), _TASK.get()
    if sink is not None and task is not None:
        sink((*task, float(seconds)))


def _install_sink(channel):
    """Pool initializer: this worker's reports go to ``channel`` (a multiprocessing queue)."""
    _SINK.set(channel.put)


def _tracked(fn, task, item):
    """``fn(item)`` with :func:`report_progress` labelled ``task`` (call id, item index)."""
    token = _TASK.set(task)
    try:
        return fn(item)
    finally:
        _TASK.reset(token)


class _Progress:
    """A tqdm bar over tasks or, with ``seconds``, over simulated seconds.

    ``report(k, s)`` adds ``s`` simulated seconds of the running task ``k``; ``done(k, result)``
    completes it (its ``seconds(result)`` less what it reported) and re-estimates the total.
    """

    #: Without a terminal (a log file, CI), a plain line at most this often [s], no bar.
    PLAIN_EVERY_S = 10.0

    def __init__(self, n, desc, enabled, seconds):
        from tqdm import tqdm

        # A bar redraws with carriage returns and escape codes: on a terminal only. A log
        # gets a plain line now and then instead (33 KB of redraws per study before).
        self.plain = enabled and not _is_terminal(sys.stderr)
        self.desc, self.last_line = desc, time.monotonic()
        enabled = enabled and not self.plain
        self.n, self.seconds, self.finished = n, seconds, []
        self.reported = [0.0] * n
        # The bar's own count and total (a disabled tqdm keeps neither).
        self.count, self.total = 0.0, (n if seconds is None else None)
        self.unit = "task" if seconds is None else "s"
        self.bar = tqdm(total=self.total, desc=desc, unit=self.unit,
                        file=sys.stderr, disable=not enabled, leave=True,
                        dynamic_ncols=True)  # fmt: skip
        if seconds is not None:
            self.bar.set_postfix_str(f"simulated, 0/{n} tasks", refresh=False)

    def report(self, k, s):
        if self.seconds is not None and self.reported[k] is not None and s > 0:
            self.reported[k] += s
            self._add(s)

    def done(self, k, result):
        if self.seconds is None:
            self._add(1)
            return
        actual = float(self.seconds(result))
        self._add(max(0.0, actual - self.reported[k]))
        self.reported[k] = None  # later reports of this task are stale
        self.finished.append(actual)
        self.total = max(sum(self.finished) / len(self.finished) * self.n, self.count)
        self.bar.total = round(self.total)
        self.bar.set_postfix_str(f"simulated, {len(self.finished)}/{self.n} tasks")

    def _add(self, amount):
        self.count += amount
        self.bar.update(round(self.count) - self.bar.n)  # whole seconds on the bar
        if self.plain and time.monotonic() - self.last_line >= self.PLAIN_EVERY_S:
            self._line()

    def _line(self):
        self.last_line = time.monotonic()
        total = "" if self.total is None else f"/{round(self.total)}"
        tasks = f", {len(self.finished)}/{self.n} tasks" if self.seconds is not None else ""
        print(f"{self.desc}: {round(self.count)}{total} {self.unit}{tasks}", file=sys.stderr,
              flush=True)  # fmt: skip

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.bar.close()
        if self.plain and exc[0] is None:
            self._line()


def _is_terminal(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


class SerialExecutor:
    """Run the tasks one after the other in this process.

    Parameters
    ----------
    progress : bool, optional
        Show a progress bar on stderr.
    """

    workers = 1

    def __init__(self, *, progress=True):
        self.progress = progress
        self._calls = count()  # labels each map's progress reports

    def map(self, fn, items, *, desc="tasks", seconds=None):
        """``[fn(item) for item in items]``, with a progress bar.

        Parameters
        ----------
        fn : callable
            The task: ``fn(item)``; it may call :func:`report_progress`.
        items : iterable
        desc : str, optional
            The bar's label.
        seconds : callable, optional
            ``seconds(result)``: a task's simulated time [s]; the bar then counts simulated
            seconds.

        Returns
        -------
        list
            The results, in the order of ``items``.
        """
        items = list(items)
        out, call = [], next(self._calls)
        with _Progress(len(items), desc, self.progress, seconds) as bar:
            token = _SINK.set(lambda report: bar.report(report[1], report[2]))
            try:
                for k, item in enumerate(items):
                    out.append(_tracked(fn, (call, k), item))
                    bar.done(k, out[-1])
            finally:
                _SINK.reset(token)
        return out

    def close(self):
        """Nothing to release."""


class LocalExecutor:
    """A pool of local worker processes.

    Parameters
    ----------
    workers : int, optional
        Number of processes (default: the CPUs this process may use).
    progress : bool, optional
    """

    def __init__(self, workers=None, *, progress=True):
        if workers is not None and int(workers) < 1:
            raise ArmweightError(f"--workers must be at least 1, got {workers}")
        available = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
        self.workers = int(workers or available or os.cpu_count() or 1)
        self.progress = progress
        self._pool = self._reports = None
        self._calls = count()  # labels each map's progress reports (a pool serves several maps)
        # Maps may run concurrently from several threads (a study runs V's and J's stages side
        # by side): one pool, and every worker report goes to the bar of its own map.
        self._lock = threading.Lock()
        self._bars = {}

    def map(self, fn, items, *, desc="tasks", seconds=None):
        """``[fn(item) for item in items]`` on the pool, in the order of ``items``.

        Parameters
        ----------
        fn : callable
            The task (picklable): ``fn(item)``; it may call :func:`report_progress`.
        items : iterable
        desc : str, optional
            The bar's label.
        seconds : callable, optional
            ``seconds(result)``: a task's simulated time [s]; the bar then counts simulated
            seconds, and moves within a task as it reports them.

        Returns
        -------
        list
            The results, in the order of ``items``.
        """
        items = list(items)
        with self._lock:
            self._open()
            call = next(self._calls)
            futures = {
                self._pool.submit(_tracked, fn, (call, k), item): k for k, item in enumerate(items)
            }
        out = [None] * len(items)
        with _Progress(len(items), desc, self.progress, seconds) as bar:
            with self._lock:
                self._bars[call] = bar
            try:
                pending = set(futures)
                while pending:
                    done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
                    with self._lock:
                        self._drain()
                        for future in done:
                            out[futures[future]] = future.result()
                            bar.done(futures[future], out[futures[future]])
            finally:
                with self._lock:
                    del self._bars[call]
        return out

    def start(self) -> None:
        """Start the worker processes now.

        Workers are forked from this process. A process forked while another of its threads
        holds a lock (the import lock, an allocator's) inherits that lock held, forever: call
        this before starting threads that will call :meth:`map` concurrently (a study's V and J
        side by side). Without it the first :meth:`map` starts them.
        """
        with self._lock:
            self._open()
        self._pool.submit(int).result()  # the first task forks every worker

    def _open(self) -> None:
        """The pool and its report queue (called with the lock held)."""
        import multiprocessing

        if self._pool is None:
            context = multiprocessing.get_context()
            self._reports = context.Queue()
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=context,
                                             initializer=_install_sink,
                                             initargs=(self._reports,))  # fmt: skip

    def _drain(self):
        """Pass the workers' reports to the bars of their maps (a finished map's are stale).

        Called with the lock held.
        """
        while True:
            try:
                report_call, k, s = self._reports.get_nowait()
            except queue.Empty:
                return
            bar = self._bars.get(report_call)
            if bar is not None:
                bar.report(k, s)

    def close(self):
        """Shut the pool down."""
        if self._pool is not None:
            self._pool.shutdown()
            self._reports.close()
            self._pool = self._reports = None


class DaskExecutor:
    """Tasks on a Dask distributed cluster.

    Parameters
    ----------
    scheduler : str or distributed.Client
        Address of a running scheduler (``tcp://host:8786``) or a client.
    progress : bool, optional
    timeout_s : float, optional
        How long to try to reach the scheduler [s].
    """

    def __init__(self, scheduler, *, progress=True, timeout_s=10.0):
        try:
            from distributed import Client
        except ImportError:  # pragma: no cover - a declared dependency
            raise ArmweightError("--scheduler needs the 'distributed' package") from None
        if isinstance(scheduler, Client):
            self.client, self._owned = scheduler, False
        else:
            try:
                self.client, self._owned = Client(scheduler, timeout=f"{timeout_s}s"), True
            except (OSError, TimeoutError, ValueError) as error:
                raise ArmweightError(
                    f"cannot reach the Dask scheduler at {scheduler!r} ({error}); start one with "
                    "`dask scheduler` and workers with `dask worker ADDRESS`"
                ) from None
        self.workers = max(1, sum(self.client.nthreads().values()))
        self.progress = progress

    def map(self, fn, items, *, desc="tasks", seconds=None):
        """``[fn(item) for item in items]`` on the cluster, in the order of ``items``.

        Parameters
        ----------
        fn : callable
            The task (picklable); its :func:`report_progress` calls are no-ops on the workers.
        items : iterable
        desc : str, optional
            The bar's label.
        seconds : callable, optional
            ``seconds(result)``: a task's simulated time [s]; the bar then counts simulated
            seconds, as tasks finish.

        Returns
        -------
        list
            The results, in the order of ``items``.
        """
        from distributed import as_completed as dask_completed

        items = list(items)
        futures = self.client.map(fn, items, pure=False)
        index = {f.key: k for k, f in enumerate(futures)}
        out = [None] * len(items)
        with _Progress(len(items), desc, self.progress, seconds) as bar:
            for future in dask_completed(futures):
                out[index[future.key]] = future.result()
                bar.done(index[future.key], out[index[future.key]])
        return out

    def close(self):
        """Close the client if this executor opened it."""
        if self._owned:
            self.client.close()


def make_executor(workers=None, *, scheduler=None, progress=True):
    """The executor for ``--workers`` and ``--scheduler``.

    Parameters
    ----------
    workers : int, optional
        Local worker processes: 1 runs in this process (:class:`SerialExecutor`), more a
        :class:`LocalExecutor`; default all the CPUs this process may use.
    scheduler : str or distributed.Client, optional
        A Dask scheduler's address (``tcp://host:8786``) or a client: a :class:`DaskExecutor`,
        whatever ``workers``.
    progress : bool, optional
        Show a progress bar on stderr.

    Returns
    -------
    SerialExecutor or LocalExecutor or DaskExecutor

    Examples
    --------
    >>> ex = make_executor(1, progress=False)
    >>> ex.map(abs, [-1, 2, -3])
    [1, 2, 3]
    """
    if scheduler is not None:
        return DaskExecutor(scheduler, progress=progress)
    if workers == 1:
        return SerialExecutor(progress=progress)
    return LocalExecutor(workers, progress=progress)
