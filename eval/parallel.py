"""Run independent tasks (rollouts, per-arm evaluations) on a local process pool or on Ray.

Every task is a pure function of its arguments, so the results do not depend on the backend or on
the number of workers. ``backend="local"`` uses a ``ProcessPoolExecutor`` (or no pool at all for a
single worker) whose workers die with the process that started them (Linux: ``PR_SET_PDEATHSIG``;
elsewhere a watchdog thread) and ignore Ctrl-C: on an interrupt or an error the caller cancels what
has not started, terminates the workers and re-raises at once, without waiting for running tasks.
``backend="ray"`` runs the tasks as Ray tasks, at most ``jobs`` at a time; it starts a local Ray
(``ray.init(num_cpus=jobs)``, its workers at normal priority) unless Ray is already initialised,
e.g. connected to a cluster, whose workers must then see the same cache directory. Ray starts its
workers with one BLAS thread, which changes nothing: the computations whose last bits depended on the number of
BLAS threads (the excitation's optimisation, the Fourier references, ID-f's fit) run on a fixed number
(``gmmcd_env.utils.blas``).
"""

from __future__ import annotations

import ctypes
import itertools
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any

BACKENDS = ("local", "ray")
PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _die_with(parent: int) -> None:
    """A pool worker's initializer: leave Ctrl-C to the parent, and exit when the parent is gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)  # on the death of the
        try:  # direct parent: the pool's creator, or (start method forkserver) a server that exits with it
            os.kill(parent, 0)
        except ProcessLookupError:  # the creator died before the death signal was armed
            os._exit(1)
    else:
        def watch() -> None:
            while os.getppid() == parent:
                time.sleep(1.0)
            os._exit(1)

        threading.Thread(target=watch, daemon=True).start()


def _ray_map(fn: Callable[..., Any], tasks: Sequence[tuple], jobs: int, workers: int,
             progress: Callable[[int], None] | None) -> list[Any]:
    try:
        import ray
    except ImportError as err:
        raise ImportError("backend 'ray' needs Ray: pip install 'gmmcd[ray]'") from err
    if not ray.is_initialized():  # Ray nices its workers (15); run them at the caller's priority, as the pool's
        ray.init(num_cpus=jobs or None, include_dashboard=False, log_to_driver=False,
                 _system_config={"worker_niceness": 0})
    remote = ray.remote(fn)
    results: list[Any] = [None] * len(tasks)
    queue = iter(enumerate(tasks))
    pending = {remote.remote(*task): i for i, task in itertools.islice(queue, workers)}
    try:
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            results[pending.pop(done[0])] = ray.get(done[0])
            if progress:
                progress(1)
            pending.update({remote.remote(*task): i for i, task in itertools.islice(queue, 1)})
    except BaseException:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
    return results


def _pool_map(fn: Callable[..., Any], tasks: Sequence[tuple], workers: int,
              progress: Callable[[int], None] | None) -> list[Any]:
    pool = ProcessPoolExecutor(workers, initializer=_die_with, initargs=(os.getpid(),))
    try:
        futures = [pool.submit(fn, *task) for task in tasks]
        pending = set(futures)
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                future.result()  # a task's error, raised here
            if progress:
                progress(len(done))
    except BaseException:
        processes = list((pool._processes or {}).values())  # no public way to stop running workers before 3.14
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.terminate()
        raise
    pool.shutdown()
    return [future.result() for future in futures]


def parallel_map(fn: Callable[..., Any], tasks: Sequence[tuple], jobs: int = 0, backend: str = "local",
                 progress: Callable[[int], None] | None = None) -> list[Any]:
    """``[fn(*task) for task in tasks]``, computed by up to ``jobs`` workers (0 = one per core) of
    ``backend`` ("local" or "ray"); ``progress(n)`` is called as n more tasks finish. ``fn`` must be
    importable by the workers (a module-level function)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend: expected one of {BACKENDS}, got {backend!r}")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 0:
        raise ValueError(f"jobs: expected a whole number >= 0 (0 = one per core), got {jobs!r}")
    if not tasks:
        return []
    workers = min(len(tasks), jobs or os.cpu_count() or 1)
    if backend == "ray":
        return _ray_map(fn, tasks, jobs, workers, progress)
    if workers > 1:
        return _pool_map(fn, tasks, workers, progress)
    results = []
    for task in tasks:
        results.append(fn(*task))
        if progress:
            progress(1)
    return results
