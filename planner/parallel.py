"""Independent pieces of one plan on forked processes (the transient sweeps of a relaxation table).

CasADi holds the GIL through an IPOPT solve, so threads do not overlap; forked processes do, and
a fork inherits the loaded model, its derivative tables and every NLP already built, which a
fresh process would have to rebuild (seconds each). Only the results travel back (pickled).

    map_forked(fn, items, processes) -> [fn(item) for item in items], in order
    with beside(fn, processes) as job: ...; job.result() -> fn(progress), computed meanwhile

Each process (the parent one of them) takes the next item not yet taken, until none is left, so
that items of unequal cost (a long F4N transient sweep beside a short one) keep every process
busy. `beside` runs one call in a forked process while this one goes on with other work (the
averaging sweep while the relaxation transients are solved); the child's progress reaches the
parent through shared counters, shown while the parent waits for its result. With `processes`
<= 1 (or a single item) both are the plain calls in this process, in the order the caller asks
for them: the same calls, the same numbers. A fork runs the same code on the same inputs, so a
plan is the same whatever the process count and whichever process solved an item.

`processes` is a budget of cores, and a `beside` child still computing holds one of it: a
`map_forked` started meanwhile forks a child for each process left (at least one), this process
only waits, forks another as each such child is done, and then takes items itself. The averaging
sweep beside the relaxation's transients thus keeps its own core rather than three processes
sharing two.

An exception in a child (a planner's named error, a programming error, a Ctrl-C) is raised in
the parent as itself, the child's traceback added as a note; on any exception the parent ends
its children before it re-raises, so that a Ctrl-C stops everything within the current solves.
Forking needs the `fork` start method (Linux) and a non-daemonic caller: the commands pass
`processes` > 1 only where they plan alone (`plan`), not inside a pool's workers (`validate`).
"""
from __future__ import annotations

import multiprocessing as mp
import os
import sys
import time
import traceback
from collections.abc import Callable, Iterable
from contextlib import contextmanager
from typing import Any

_MISSING = object()   # an item no process has returned yet
POLL_S = 0.2          # how often a waiting parent looks at its children (progress, a process freed)
_computing_beside: list["Beside"] = []   # this process's Beside jobs whose child may still compute


class PlanningProcessDied(RuntimeError):
    """A forked planning process ended without sending its results (killed, or out of memory)."""


def map_forked(fn: Callable[[Any], Any], items: Iterable, processes: int,
               progress: Callable[[int, int], None] | None = None) -> list:
    """[fn(x) for x in items] over `processes` processes (this one included); `progress(done,
    total)` after each item this process finishes (the items done so far by all, as counted when
    this process takes its next)."""
    items = list(items)
    n = len(items)
    processes = max(1, min(int(processes), n))
    if processes == 1:
        out = []
        for x in items:
            out.append(fn(x))
            if progress is not None:
                progress(len(out), n)
        return out
    ctx = mp.get_context("fork")
    taken = ctx.Value("i", 0)       # the next item's index, shared by every process
    children = []

    def fork() -> None:
        sys.stdout.flush()
        sys.stderr.flush()
        recv, send = ctx.Pipe(duplex=False)
        proc = ctx.Process(target=_child, args=(fn, items, taken, send), daemon=True)
        proc.start()
        send.close()
        children.append((proc, recv))

    try:
        _fork_while_beside(fork, children, processes, taken, n, progress)
        for _ in range(processes - 1 - len(children)):
            fork()
        out: list = [_MISSING] * n
        for i, value in _take(fn, items, taken):
            out[i] = value
            if progress is not None:
                progress(min(n - 1, taken.value), n)
        for proc, recv in children:
            for i, value in _receive(proc, recv):
                out[i] = value
        lost = [i for i, v in enumerate(out) if v is _MISSING]
        if lost:     # taken by no process: the shared counter was counted by someone else
            raise PlanningProcessDied(f"items {lost} of {n} were taken by no planning process")
    except BaseException:
        for proc, _ in children:
            if proc.is_alive():
                proc.terminate()
        for proc, _ in children:
            proc.join()
        raise
    if progress is not None:
        progress(n, n)
    return out


def _beside_computing() -> int:
    """How many of this process's `Beside` children are still computing."""
    _computing_beside[:] = [job for job in _computing_beside if job.computing()]
    return len(_computing_beside)


def _fork_while_beside(fork: Callable[[], None], children: list, processes: int, taken, n: int,
                       progress) -> None:
    """While `Beside` children of this process compute, each holds one of the `processes`: this
    process forks one child for each process left (at least one) and only waits, forking another
    as each `Beside` child is done; it returns when none computes (or every item is taken), to
    take items itself."""
    shown = -1
    while _beside_computing() and taken.value < n:
        for _ in range(max(1, processes - len(_computing_beside)) - len(children)):
            fork()
        if progress is not None and taken.value != shown:
            shown = taken.value
            progress(min(n - 1, max(0, shown - len(children))), n)
        time.sleep(POLL_S)


class Beside:
    """One call, `fn(progress)`, computed in a forked process while this one does other work
    (`beside`); `result()` waits for it. With one process it is computed by `result()` itself."""

    def __init__(self, fn: Callable[[Callable[[int, int], None]], Any], processes: int) -> None:
        self._fn = fn
        self._proc = None
        if int(processes) <= 1:
            return
        ctx = mp.get_context("fork")
        self._done, self._total = ctx.Value("i", 0), ctx.Value("i", 0)
        # held as long as the child may run: a shared value freed here would be handed to the next
        # one allocated (map_forked's counter), which the child would then count up
        self._taken = ctx.Value("i", 0)
        self._computed = ctx.Value("b", 0)   # fn has returned (or raised) in the child
        sys.stdout.flush()
        sys.stderr.flush()
        self._recv, send = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_child, args=(self._in_child, [None], self._taken, send), daemon=True)
        self._proc.start()
        send.close()
        _computing_beside.append(self)

    def _in_child(self, _item) -> Any:
        def progress(done: int, total: int) -> None:
            self._total.value, self._done.value = total, done
        try:
            return self._fn(progress)
        finally:
            self._computed.value = 1

    def computing(self) -> bool:
        """Whether the child still computes fn (not once it has its value, or has ended)."""
        return self._proc is not None and not self._computed.value and self._proc.exitcode is None

    def result(self, progress: Callable[[int, int], None] | None = None) -> Any:
        """fn's value (or its exception, raised here as map_forked raises a child's);
        `progress(done, total)` as the child reports it while this waits."""
        if self._proc is None:
            return self._fn(progress or (lambda done, total: None))
        shown = None
        while not self._recv.poll(POLL_S if progress is not None else None):
            now = (self._done.value, self._total.value)
            if progress is not None and now != shown and now[1] > 0:
                shown = now
                progress(*now)
        (_, value), = _receive(self._proc, self._recv)
        if progress is not None and self._total.value > 0:
            progress(self._total.value, self._total.value)
        return value

    def end(self) -> None:
        """End the child if it still runs (a caller leaving on an exception)."""
        if self in _computing_beside:
            _computing_beside.remove(self)
        if self._proc is not None and self._proc.is_alive():
            self._proc.terminate()
        if self._proc is not None:
            self._proc.join()


@contextmanager
def beside(fn: Callable[[Callable[[int, int], None]], Any], processes: int):
    """A `Beside` running fn(progress) in a forked process (`processes` > 1), ended on leaving
    the block: a Ctrl-C or an error in this process's own work stops the child too."""
    job = Beside(fn, processes)
    try:
        yield job
    finally:
        job.end()


def _take(fn, items: list, taken):
    """(index, fn(item)) for each item this process takes, the next free one each time."""
    while True:
        with taken.get_lock():
            i = taken.value
            taken.value = i + 1
        if i >= len(items):
            return
        yield i, fn(items[i])


def _receive(proc, recv) -> list:
    """The child's (index, result) pairs, or its exception raised here."""
    try:
        status, payload, tb = recv.recv()
    except EOFError:
        proc.join()
        raise PlanningProcessDied(f"a planning process ended (exit code {proc.exitcode}) without its results") from None
    proc.join()
    if status == "error":
        payload.add_note(f"in a forked planning process:\n{tb}")
        raise payload
    return payload


def _child(fn, items: list, taken, send) -> None:
    _computing_beside.clear()    # the parent's Beside jobs are not this process's to wait for
    try:
        try:
            message = ("ok", list(_take(fn, items, taken)), "")
        except BaseException as e:   # sent to the parent, which raises it
            message = ("error", e, traceback.format_exc())
        try:
            send.send(message)
        except Exception as e:       # an exception or result that does not pickle: say so
            send.send(("error", PlanningProcessDied(f"a planning process could not send its results: {e!r}"),
                       message[2] or traceback.format_exc()))
    finally:
        send.close()
        # no interpreter shutdown: it would flush stdio buffers copied from the parent and run
        # the parent's atexit handlers
        os._exit(0)
