"""Where batch tasks run: Ray (a local instance started for the batch, or an existing cluster), or a local
process pool (when Ray is not installed, or asked for). Both run each job on one single-threaded worker (one CPU), retry a
job once when its worker dies, and report every job as it finishes: done(index, record, None), or
done(index, None, message) when its worker died twice. Jobs are functions of previo.batch.tasks, which
never raise."""

from __future__ import annotations

import contextlib
import logging
import multiprocessing as mp
import os
import signal
import threading
import time
from collections.abc import Callable
from multiprocessing.connection import wait
from typing import Any

from previo.batch.tasks import SINGLE_THREAD_ENV

Done = Callable[[int, "dict | None", "str | None"], None]
POOL_NOTE = "Ray is not installed (pip install 'previo[cluster]'): running the tasks in a local process pool"


def make_executor(kind: str, address: str | None, workers: int | None, say: Callable[[str], None]):
    """kind: auto (Ray when installed, else the pool, said once), ray or pool."""
    if kind == "pool":
        if address:
            raise ValueError("--address needs Ray; it cannot be used with --executor pool")
        return ProcessPool(workers)
    try:
        import ray  # noqa: F401
    except ImportError:
        if kind == "ray" or address:
            raise RuntimeError("Ray is not installed: pip install 'previo[cluster]'") from None
        say(POOL_NOTE)
        return ProcessPool(workers)
    return RayExecutor(address, workers, say)


class RayExecutor:
    def __init__(self, address: str | None, workers: int | None, say: Callable[[str], None] = print):
        import ray

        self.ray = ray
        self.owned = not ray.is_initialized()
        if self.owned:
            if address is None:  # a local instance for this batch
                cpus = workers or os.cpu_count() or 1
                say(f"starting a local Ray instance with {cpus} CPUs")
                ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=False,
                         logging_level=logging.WARNING)
            else:  # "auto" or "ray://HOST:PORT"
                if workers:
                    raise ValueError("--workers sets the size of a local instance; with --address the cluster's "
                                     "CPUs are used")
                try:
                    ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING)
                except Exception as e:
                    raise RuntimeError(f"cannot connect to the Ray cluster at {address}: {e}") from e
        self.workers = int(ray.cluster_resources().get("CPU", 1))
        where = "local instance" if address is None else f"cluster {address}"
        self.name = f"Ray ({where}, {self.workers} CPUs)"

    def map(self, fn, jobs: list[dict], done: Done) -> None:
        ray = self.ray
        remote = ray.remote(num_cpus=1, max_retries=1, retry_exceptions=False,
                            runtime_env={"env_vars": SINGLE_THREAD_ENV})(fn)
        index = {remote.remote(job): i for i, job in enumerate(jobs)}
        pending = list(index)
        try:
            while pending:
                # all that finished within 0.5 s (one wait per finished task would be quadratic in the tasks)
                ready, pending = ray.wait(pending, num_returns=len(pending), timeout=0.5)
                for ref in ready:
                    try:
                        rec = ray.get(ref)
                    except ray.exceptions.RayError as e:
                        died = isinstance(e, (ray.exceptions.WorkerCrashedError, ray.exceptions.NodeDiedError,
                                              ray.exceptions.OutOfMemoryError))  # on both attempts
                        first = (str(e).splitlines() or [""])[0]
                        done(index[ref], None, f"worker died twice ({type(e).__name__}: {first})" if died
                             else f"Ray could not run the task: {type(e).__name__}: {first}")
                    else:
                        done(index[ref], rec, None)
        finally:
            for ref in pending:  # interrupted: nothing left running for this batch
                ray.cancel(ref, force=True)

    def close(self) -> None:
        if self.owned:
            self.ray.shutdown()


def _orphaned(parent: int) -> None:
    """Ends the worker (mid-task too) once the batch that started it is gone."""
    while os.getppid() == parent:
        time.sleep(0.5)
    os._exit(1)


def _serve(conn, parent: int) -> None:
    """A pool worker: runs (fn, job) messages until None. Ctrl-C is the batch's to handle: it kills us."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_orphaned, args=(parent,), daemon=True).start()
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            return
        if msg is None:
            return
        fn, job = msg
        conn.send(fn(job))


@contextlib.contextmanager
def _environment(values: dict):
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class ProcessPool:
    """`workers` spawned processes (default: one per core), each started with the single-thread
    environment so that numpy's BLAS reads it at import."""

    def __init__(self, workers: int | None):
        self.workers = workers or os.cpu_count() or 1
        self.name = f"local process pool ({self.workers} workers)"
        self.ctx = mp.get_context("spawn")
        self.procs: list[dict[str, Any]] = []

    def _start(self):
        parent, child = self.ctx.Pipe()
        with _environment(SINGLE_THREAD_ENV):
            p = self.ctx.Process(target=_serve, args=(child, os.getpid()), daemon=True)
            p.start()
        child.close()
        w: dict[str, Any] = {"proc": p, "conn": parent, "job": None}
        self.procs.append(w)
        return w

    def _stop(self, w) -> None:
        self.procs.remove(w)
        w["conn"].close()
        if w["proc"].is_alive():
            w["proc"].kill()
        w["proc"].join()

    def map(self, fn, jobs: list[dict], done: Done) -> None:
        queue = list(range(len(jobs)))[::-1]  # pop() takes the first
        deaths = [0] * len(jobs)
        while len(self.procs) < min(self.workers, len(jobs)):
            self._start()
        busy = 0
        while queue or busy:
            for w in self.procs:
                if w["job"] is None and queue:
                    i = w["job"] = queue.pop()
                    w["conn"].send((fn, jobs[i]))
                    busy += 1
            ready = wait([w["conn"] for w in self.procs if w["job"] is not None]
                         + [w["proc"].sentinel for w in self.procs if w["job"] is not None])
            for w in list(self.procs):
                i = w["job"]
                if i is None or (w["conn"] not in ready and w["proc"].sentinel not in ready):
                    continue
                try:
                    rec = w["conn"].recv() if w["conn"].poll() else None
                except (EOFError, OSError):
                    rec = None
                if rec is None and w["proc"].is_alive():
                    continue
                w["job"] = None
                busy -= 1
                if rec is not None:
                    done(i, rec, None)
                    continue
                code = w["proc"].exitcode
                self._stop(w)
                deaths[i] += 1
                if deaths[i] == 1:
                    queue.append(i)  # retried once, next
                else:
                    done(i, None, f"worker died twice (exit code {code})")
                if queue:
                    self._start()

    def close(self) -> None:
        for w in list(self.procs):
            if w["job"] is None:  # idle: asked to end; busy (interrupted batch): killed
                with contextlib.suppress(OSError):
                    w["conn"].send(None)
                w["proc"].join(timeout=5)
            self._stop(w)
