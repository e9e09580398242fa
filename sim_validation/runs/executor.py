"""The one interface through which work is distributed (docs/design.md §12): Dask `distributed` or local processes.

`open_pool(workers=..., scheduler=..., engine=...)` gives a `Pool`:
- `DaskPool`: a `distributed.LocalCluster` on this machine (`workers` processes, one thread each,
  the default: os.cpu_count()) or, with `scheduler="tcp://host:8786"`, an existing Dask cluster
  (`dask scheduler` / `dask worker ADDRESS`, dask-jobqueue, ...). Dask reruns the task of a worker
  that dies elsewhere; the tasks given here are deterministic, so the rerun's result is the same.
- `ProcessPool`: a concurrent.futures process pool, where Dask is not wanted (`validate`'s default).
- `SerialPool`: everything in this process, one task after the other (reference runs, debugging).

Every pool has `submit(fn, *args, key=None)` (a future with `.result()`), `wait_first(futures,
timeout_s)` (the finished ones, possibly none) and `close(cancel=...)`; used as a context manager it
closes itself, and on an exception (Ctrl-C included) it cancels what is queued and stops its
workers within seconds, so that no process of ours outlives the run.

Workers are quiet: a LocalCluster's worker processes send their stdout (where JSBSim prints) to
/dev/null and Dask's own logs below ERROR are silenced.
"""
from __future__ import annotations

import concurrent.futures as cf
import logging
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable
from contextlib import contextmanager, nullcontext

import psutil

ENGINES = ("dask", "processes", "serial")
CLOSE_TIMEOUT_S = 5.0
# The same when cancelling (Ctrl-C, an error): the processes left are stopped right after anyway
CANCEL_CLOSE_TIMEOUT_S = 1.5
# Longest wait for finished tasks during which a Ctrl-C is held back (`DaskPool.wait_first`)
MAX_DEFERRED_WAIT_S = 2.0


def default_workers() -> int:
    """This machine's cores (at least 1)."""
    return max(1, os.cpu_count() or 1)


class Pool:
    """The interface (module docstring); subclasses implement it for one engine."""

    engine = "?"
    workers = 1
    dashboard_link: str | None = None
    address: str | None = None

    def submit(self, fn: Callable, *args, key: str | None = None):
        raise NotImplementedError

    def wait_first(self, futures: Iterable, timeout_s: float | None = None) -> set:
        raise NotImplementedError

    def close(self, cancel: bool = False) -> None:
        raise NotImplementedError

    def describe(self, dashboard: bool = True) -> str:
        """One line: the engine and its workers, with `dashboard` the dashboard when there is one
        (for the terminal; a report outlives the cluster and its dashboard)."""
        where = f" at {self.address}" if self.address else ""
        dash = f"; dashboard {self.dashboard_link}" if dashboard and self.dashboard_link else ""
        return f"{self.engine}{where}: {self.workers} worker{'s' if self.workers != 1 else ''}{dash}"

    def __enter__(self) -> Pool:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(cancel=exc_type is not None)


class SerialPool(Pool):
    """Runs each task when it is submitted, in this process."""

    engine = "serial"

    def submit(self, fn: Callable, *args, key: str | None = None):
        f: cf.Future = cf.Future()
        try:
            f.set_result(fn(*args))
        except Exception as e:   # delivered by .result(), as the other pools do
            f.set_exception(e)
        return f

    def wait_first(self, futures: Iterable, timeout_s: float | None = None) -> set:
        return {f for f in futures if f.done()}

    def close(self, cancel: bool = False) -> None:
        pass


def _stop_children(procs: list[psutil.Process], timeout_s: float) -> None:
    """Terminate, then kill, the given processes of ours that are still alive after `timeout_s`."""
    _, alive = psutil.wait_procs(procs, timeout=timeout_s)
    for p in alive:
        p.terminate()
    _, alive = psutil.wait_procs(alive, timeout=1.0)
    for p in alive:
        p.kill()
    psutil.wait_procs(alive, timeout=1.0)


def _children() -> list[psutil.Process]:
    """Our worker processes: every descendant but multiprocessing's resource tracker (it ends
    with this process and must not be killed before: it cleans up shared resources)."""
    out = []
    for p in psutil.Process().children(recursive=True):
        try:
            if "resource_tracker" not in " ".join(p.cmdline()):
                out.append(p)
        except psutil.NoSuchProcess:
            pass
    return out


class ProcessPool(Pool):
    """A concurrent.futures process pool of `workers` processes."""

    engine = "processes"

    def __init__(self, workers: int) -> None:
        self.workers = max(1, int(workers))
        self._ex = cf.ProcessPoolExecutor(max_workers=self.workers)

    def submit(self, fn: Callable, *args, key: str | None = None):
        return self._ex.submit(fn, *args)

    def wait_first(self, futures: Iterable, timeout_s: float | None = None) -> set:
        done, _ = cf.wait(list(futures), timeout=timeout_s, return_when=cf.FIRST_COMPLETED)
        return done

    def close(self, cancel: bool = False) -> None:
        if not cancel:
            self._ex.shutdown(wait=True)
            return
        # Ctrl-C reaches the workers too (same process group); each unwinds its recording's
        # temporary file. Give them a moment, then terminate what is left.
        procs = [psutil.Process(p.pid) for p in (getattr(self._ex, "_processes", None) or {}).values()
                 if p.is_alive()]
        self._ex.shutdown(wait=False, cancel_futures=True)
        _stop_children(procs, 10.0)


def _quiet_worker() -> None:
    """In a worker process: stdout (JSBSim's prints) to /dev/null, Dask's logs to errors only, and
    the terminal's Ctrl-C ignored: it reaches the whole process group, and a worker it interrupts
    mid-task prints tracebacks while the driver is already stopping every worker in order."""
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    os.close(null)
    for name in ("distributed", "distributed.worker", "distributed.nanny", "distributed.core"):
        logging.getLogger(name).setLevel(logging.ERROR)
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _quiet_plugin():
    """A worker plugin that makes every worker quiet, those Dask restarts after a death included
    (a class made here so that importing this module does not import Dask; cloudpickle ships it)."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class Quiet(WorkerPlugin):
        name = "cruise-dash-quiet-worker"

        def setup(self, worker) -> None:
            _quiet_worker()

    return Quiet()


class DaskPool(Pool):
    """Dask `distributed`: a LocalCluster of `workers` single-threaded processes, or the cluster
    whose scheduler is at `scheduler`."""

    engine = "dask"

    def __init__(self, workers: int | None = None, scheduler: str | None = None,
                 connect_timeout_s: float = 10.0) -> None:
        from distributed import Client, LocalCluster

        self._cluster = None
        self._client = None
        if scheduler:
            self._client = Client(scheduler, timeout=connect_timeout_s, set_as_default=False)
            self.address = scheduler
        else:
            n = workers or default_workers()
            try:
                with _ctrl_c_deferred() as interrupted:
                    # no memory limit: the machine is shared, and Dask would pause or restart workers
                    # on other people's memory use; dashboard on a free port (":0")
                    self._cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                                 memory_limit=0, dashboard_address=":0",
                                                 silence_logs=logging.ERROR, host="127.0.0.1")
                    self._client = Client(self._cluster, set_as_default=False)
                    self._client.register_plugin(_quiet_plugin())
                if interrupted:
                    raise KeyboardInterrupt
            except BaseException as e:   # Ctrl-C while the cluster starts: none of its processes outlives us
                self.close(cancel=True)
                _forget_unclosed_clusters()
                if interrupted:   # the workers got the terminal's Ctrl-C too: their failure is the interrupt
                    raise KeyboardInterrupt from None
                raise e
        info = self._client.scheduler_info(n_workers=-1)
        self.workers = len(info["workers"])
        link = self._client.dashboard_link
        # a scheduler started with --no-dashboard still lists one: only a link that answers is given
        self.dashboard_link = link if link and _answers(link) else None

    def submit(self, fn: Callable, *args, key: str | None = None):
        # pure=False: the tasks write files; a key names the task on the dashboard
        return self._client.submit(fn, *args, key=key, pure=False)

    def wait_first(self, futures: Iterable, timeout_s: float | None = None) -> set:
        from distributed import wait
        from distributed.utils import TimeoutError as DaskTimeout

        futures = list(futures)
        # a Ctrl-C is then at most timeout_s late (0.5 s in the sweeps); a long wait is not deferred
        held = timeout_s is not None and timeout_s <= MAX_DEFERRED_WAIT_S
        with _ctrl_c_deferred() if held else nullcontext(_Flag()) as interrupted:
            try:
                with self._client.as_current():
                    done = set(wait(futures, timeout=timeout_s, return_when="FIRST_COMPLETED")[0])
            except (DaskTimeout, TimeoutError):
                done = {f for f in futures if f.done()}
        if interrupted:
            raise KeyboardInterrupt
        return done

    def close(self, cancel: bool = False) -> None:
        """Close the client (and the LocalCluster); with `cancel` (an exception is unwinding, Ctrl-C
        included) the tasks in flight are cancelled first and a shutdown that fails is passed
        over, so that the exception unwinding stays the one reported. A shutdown that times out
        (CLOSE_TIMEOUT_S, CANCEL_CLOSE_TIMEOUT_S when cancelling; a loaded machine) is passed over
        either way: what is left of our processes is stopped after it."""
        procs = _children() if self._cluster is not None else []
        t0 = time.monotonic()
        timeout_s = CANCEL_CLOSE_TIMEOUT_S if cancel else CLOSE_TIMEOUT_S
        steps = []
        if self._client is not None:
            if cancel:
                steps.append(lambda: self._client.cancel(list(self._client.futures.values()), force=True))
            steps.append(lambda: self._client.close(timeout=timeout_s))
        if self._cluster is not None:
            steps.append(lambda: self._cluster.close(timeout=timeout_s))
        try:
            for step in steps:
                try:
                    step()
                except TimeoutError:   # a loaded machine: the processes are stopped below all the same
                    pass
                except Exception:
                    if not cancel:
                        raise
        finally:
            # a worker busy in a JSBSim flight or an IPOPT solve does not answer the nanny at
            # once: whatever of our processes is left after the cluster's own shutdown is stopped
            _stop_children([p for p in procs if p.is_running()],
                           max(0.5, timeout_s - (time.monotonic() - t0)))
            if self._cluster is not None:
                _forget_unclosed_clusters()


class _Flag:
    """Whether a deferred Ctrl-C came (truthy once it did)."""

    def __init__(self) -> None:
        self.set = False

    def __bool__(self) -> bool:
        return self.set


@contextmanager
def _ctrl_c_deferred():
    """Ctrl-C held back for the block: it finishes, and the flag says whether Ctrl-C came. Dask's
    blocking calls must not be interrupted inside: a LocalCluster interrupted half-built leaves
    Dask's exit handler a cluster it cannot close (an AssertionError on stderr), and a wait
    interrupted before its coroutine started makes Dask's cancel callback fail (a NameError
    traceback on stderr). Outside the main thread signals cannot be handled: no-op."""
    flag = _Flag()
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def note(_sig, _frame) -> None:
        flag.set = True
    previous = signal.signal(signal.SIGINT, note)
    try:
        yield flag
    finally:
        signal.signal(signal.SIGINT, previous)


def _forget_unclosed_clusters() -> None:
    """A LocalCluster whose start or close failed or timed out, its processes stopped by `close`:
    Dask's exit handler would try to close it again (for up to 10 s, or printing an
    AssertionError for one half-built); tell it not to."""
    from distributed.core import Status
    from distributed.deploy.spec import SpecCluster

    for cluster in list(SpecCluster._instances):
        if getattr(cluster, "status", None) not in (Status.running, Status.closed):
            cluster.shutdown_on_close = False


def _answers(url: str, timeout_s: float = 1.0) -> bool:
    """True when the dashboard page answers (a scheduler without a dashboard still serves its
    HTTP routes on the dashboard's port, so a listening port is not enough)."""
    from urllib.error import URLError
    from urllib.request import urlopen

    try:
        with urlopen(url, timeout=timeout_s) as r:
            return r.status == 200
    except (URLError, OSError):
        return False


def open_pool(workers: int | None = None, scheduler: str | None = None, engine: str = "dask") -> Pool:
    """The pool of `engine` (ENGINES): Dask (a LocalCluster of `workers`, or `scheduler`'s
    cluster), local processes, or serial."""
    if engine not in ENGINES:
        raise ValueError(f"engine {engine!r}; allowed: {', '.join(ENGINES)}")
    if scheduler and engine != "dask":
        raise ValueError("a scheduler address needs the dask engine")
    if engine == "dask":
        return DaskPool(workers, scheduler)
    if engine == "processes":
        return ProcessPool(workers or default_workers())
    return SerialPool()
