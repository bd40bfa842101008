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
"""

import os
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed

from armweight.errors import ArmweightError

__all__ = ["DaskExecutor", "LocalExecutor", "SerialExecutor", "make_executor"]


def _progress(total, desc, enabled):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="task", file=sys.stderr, disable=not enabled,
                leave=True, dynamic_ncols=True)  # fmt: skip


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

    def map(self, fn, items, *, desc="tasks"):
        """``[fn(item) for item in items]``, with a progress bar."""
        items = list(items)
        out = []
        with _progress(len(items), desc, self.progress) as bar:
            for item in items:
                out.append(fn(item))
                bar.update()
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
        self._pool = None

    def map(self, fn, items, *, desc="tasks"):
        """``[fn(item) for item in items]`` on the pool, in the order of ``items``."""
        items = list(items)
        if self._pool is None:
            self._pool = ProcessPoolExecutor(max_workers=self.workers)
        futures = {self._pool.submit(fn, item): k for k, item in enumerate(items)}
        out = [None] * len(items)
        with _progress(len(items), desc, self.progress) as bar:
            for future in as_completed(futures):
                out[futures[future]] = future.result()
                bar.update()
        return out

    def close(self):
        """Shut the pool down."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None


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

    def map(self, fn, items, *, desc="tasks"):
        """``[fn(item) for item in items]`` on the cluster, in the order of ``items``."""
        from distributed import as_completed as dask_completed

        items = list(items)
        futures = self.client.map(fn, items, pure=False)
        index = {f.key: k for k, f in enumerate(futures)}
        out = [None] * len(items)
        with _progress(len(items), desc, self.progress) as bar:
            for future in dask_completed(futures):
                out[index[future.key]] = future.result()
                bar.update()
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
