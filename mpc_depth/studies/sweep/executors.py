"""Where a sweep's chunks run: in this process, in local worker processes, or on a Dask cluster."""

from __future__ import annotations

import os
from collections.abc import Callable

from mpc_depth.errors import ArgumentError
from mpc_depth.studies.sweep.definition import Sweep
from mpc_depth.studies.sweep.tasks import Digest, batch_reason, chunk_output, run_chunk

BLAS_THREAD_VARS = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "BLIS_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS",
)


def _pin_blas_threads() -> None:
    for var in BLAS_THREAD_VARS:
        os.environ[var] = "1"


def _worker_init(parent: int) -> None:
    """A sweep worker: one BLAS thread, and it ends itself when the main process is gone (killed
    with SIGKILL, say), so that no orphan keeps computing.

    A forked worker would inherit the command's signal handlers, under which SIGTERM raises in
    Python code: the pool, terminating its workers when one has died, sends SIGTERM, and a worker
    in the middle of a chunk would report the exception and wait for the next chunk for ever. So
    SIGTERM ends a worker. Ctrl-C (sent to the whole process group) is the main process's: it stops
    taking rows and ends the workers at once (a worker's own KeyboardInterrupt, idle, would print
    a traceback)."""
    import signal
    import threading
    import time

    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _pin_blas_threads()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="mpc-depth-parent-watch").start()


def _chunks(tasks: list[tuple[int, int]], size: int) -> list[list[tuple[int, int]]]:
    return [tasks[i : i + size] for i in range(0, len(tasks), size)]


def execute(
    sweep: Sweep,
    tasks: list[tuple[int, int]],
    on_chunk: Callable[[str, int, dict[str, int], Digest], None],
    *,
    workers: int = 1,
    scheduler: str | None = None,
    chunk_size: int | None = None,
    timing: bool = False,
) -> None:
    """Run `tasks` and hand each finished chunk (chunk_output: CSV text, row count, one-run
    reasons, digest) to `on_chunk`, in completion order. A chunk holds whole cells (every seed of
    a cell, when `tasks` has them together) unless a cell has more seeds than a chunk holds."""
    if not tasks:
        return
    workers = useful_workers(sweep, len(tasks), workers)
    if chunk_size is None:  # a few chunks per worker; the batch path wants them large
        cap = 256 if sweep.fast else 16
        chunk_size = max(1, min(cap, len(tasks) // (4 * max(1, workers)) or 1))
        seeds = len(sweep.seeds)
        if seeds <= chunk_size:  # whole cells, which a worker summarises itself (tasks.digest)
            chunk_size = chunk_size // seeds * seeds
    if scheduler is not None:
        _execute_dask(sweep, tasks, on_chunk, scheduler, chunk_size, timing)
    elif workers <= 1:
        for chunk in _chunks(tasks, chunk_size):
            on_chunk(*chunk_output(sweep, chunk, timing))
    else:
        _execute_processes(sweep, tasks, on_chunk, workers, chunk_size, timing)


FAST_ROWS_PER_WORKER = 2000  # a spawned worker costs ~1 s to start; the batch path runs thousands of rows/s


def useful_workers(sweep: Sweep, n_tasks: int, workers: int) -> int:
    """Local workers worth starting: all of them, except for a sweep the batch path can run whole,
    where a worker only pays for its start-up past about FAST_ROWS_PER_WORKER rows."""
    if workers <= 1 or not sweep.fast:
        return workers
    if any(batch_reason(sweep, cell) for cell in {0, len(sweep.cells) - 1}):
        return workers
    return max(1, min(workers, n_tasks // FAST_ROWS_PER_WORKER))


# what forked workers find in their copy of the main process: each sweep being run, with its
# tasks, by a key (the work items then carry only the key and a range of tasks, and the workers
# start with the main process's validated base scenario and caches)
_INHERITED: dict[int, tuple[Sweep, list[tuple[int, int]]]] = {}


def _inherited_chunk(key: int, start: int, stop: int, timing: bool):
    sweep, tasks = _INHERITED[key]
    return chunk_output(sweep, tasks[start:stop], timing)


def _execute_processes(sweep, tasks, on_chunk, workers, chunk_size, timing) -> None:
    import concurrent.futures as cf
    import multiprocessing as mp

    saved = {v: os.environ.get(v) for v in BLAS_THREAD_VARS}
    _pin_blas_threads()  # inherited by the spawned workers: one BLAS thread each
    key = id(sweep)
    try:
        ctx = mp.get_context(START_METHOD)
        with cf.ProcessPoolExecutor(
            max_workers=workers, mp_context=ctx, initializer=_worker_init, initargs=(os.getpid(),)
        ) as pool:
            if START_METHOD == "fork":  # set before the first submit, which forks the workers
                _INHERITED[key] = (sweep, tasks)
                if batch_reason(sweep, tasks[0][0]) is None:
                    # the first task's runs here, discarded: the workers inherit the compiled loop
                    # loaded and warm (each would load it from numba's cache, about 0.3 s, at once)
                    run_chunk(sweep, tasks[:1])
                futures = [
                    pool.submit(_inherited_chunk, key, i, i + chunk_size, timing)
                    for i in range(0, len(tasks), chunk_size)
                ]
            else:
                futures = [pool.submit(chunk_output, sweep, chunk, timing) for chunk in _chunks(tasks, chunk_size)]
            try:
                for fut in cf.as_completed(futures):
                    on_chunk(*fut.result())
            except cf.process.BrokenProcessPool:
                from mpc_depth.errors import WorkerLostError

                raise WorkerLostError(
                    "a sweep worker process died (killed, or out of memory); the rows it had finished are in sweep.csv"
                ) from None
            except BaseException:  # Ctrl-C, a failed write: no more rows are taken
                # the workers are stopped: the chunks already queued would otherwise run to their
                # end (seconds each on a slow back-end) before the pool could shut down, and what
                # they compute is not written; the pool then fails the futures left (cancelling
                # them first would trip Python 3.11's pool, which sets an exception on each)
                processes = list((getattr(pool, "_processes", None) or {}).values())
                for process in processes:
                    process.terminate()
                if not processes:
                    for f in futures:
                        f.cancel()
                raise
    finally:
        _INHERITED.pop(key, None)
        for v, old in saved.items():
            if old is None:
                os.environ.pop(v, None)
            else:
                os.environ[v] = old


# local workers are forked where the platform can (Linux): they start at once with this process's
# modules, its validated sweep and its compiled kernel, where a spawned one re-imports them all
# (about a second each, which a sweep of a few seconds would feel); elsewhere they are spawned
START_METHOD = "fork" if "fork" in __import__("multiprocessing").get_all_start_methods() else "spawn"
SCHEDULER_TIMEOUT = 15.0  # s for a Dask scheduler to answer, handshake included


def _connect(Client, address: str):
    """A Dask client of the scheduler at `address`, or ArgumentError within SCHEDULER_TIMEOUT: a
    listener that is not Dask (which never completes the handshake) must not hang the sweep."""
    import threading

    box: dict = {}

    def connect() -> None:
        try:
            box["client"] = Client(address, timeout=SCHEDULER_TIMEOUT)
        except BaseException as exc:  # handed to the caller below, which reports it
            box["error"] = exc

    thread = threading.Thread(target=connect, daemon=True, name="mpc-depth-dask-connect")
    thread.start()
    thread.join(SCHEDULER_TIMEOUT + 2.0)
    if "client" in box:
        return box["client"]
    why = (
        f"{type(box['error']).__name__}: {box['error']}"
        if "error" in box
        else f"no answer within {SCHEDULER_TIMEOUT:g} s"
    )
    raise ArgumentError(
        f"--scheduler {address}: cannot reach a Dask scheduler there ({' '.join(why.split())}); "
        "give the address of a running dask scheduler as tcp://HOST:PORT"
    )


def _execute_dask(sweep, tasks, on_chunk, scheduler, chunk_size, timing) -> None:
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        from mpc_depth.errors import OptionalDependencyError

        raise OptionalDependencyError("--scheduler needs dask.distributed: pip install 'mpc-depth[dask]'") from None
    if isinstance(scheduler, str):
        client = _connect(Client, scheduler)
    else:
        client = scheduler
    try:
        [remote_sweep] = client.scatter([sweep], broadcast=True)
        futures = [
            client.submit(chunk_output, remote_sweep, chunk, timing, pure=False) for chunk in _chunks(tasks, chunk_size)
        ]
        try:
            for fut in as_completed(futures):
                on_chunk(*fut.result())
        except BaseException:
            client.cancel(futures)
            raise
    finally:
        if isinstance(scheduler, str):
            client.close()
