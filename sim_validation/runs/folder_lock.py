"""One run at a time in an output folder: an exclusive lock on `<folder>/.cruise-dash.lock`.

Two runs writing one folder mix their outputs (a validation's theta = 0 recordings beside another's
report). A run that writes a folder (`validate --out`, `sweep --out`) holds the lock from before
its first write until it ends; a second run is refused at once with one line naming the first.

The lock is `flock(2)` on the lock file, so the kernel releases it when the holder dies, however it
dies; the file says who holds it (pid, command, start time). The holder removes the file when it
is done (a run killed with SIGKILL leaves it, unlocked: the next run takes it over). Removing a
locked file races with a run that opened it just before: that run then holds a lock on a file no
longer in the folder, so a lock counts only if the path still names the locked file afterwards.
"""
from __future__ import annotations

import fcntl
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

LOCK_NAME = ".cruise-dash.lock"


class FolderBusy(RuntimeError):
    """The folder is held by another run: says which."""


@contextmanager
def folder_lock(folder: Path, what: str) -> Iterator[Path]:
    """Hold `folder`'s lock for the block (the folder exists); FolderBusy at once if another run
    holds it. `what` (e.g. "validate --theta 0") is written into the lock file for that message."""
    path = Path(folder) / LOCK_NAME
    fd = _acquire(path)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()}: {what}, started {time.strftime('%Y-%m-%d %H:%M:%S')}\n".encode())
        yield path
    finally:
        try:
            os.unlink(path)   # while still locked: a run waiting on this file then retries on a new one
        except FileNotFoundError:
            pass
        os.close(fd)


def _acquire(path: Path) -> int:
    """A file descriptor of `path` holding its exclusive lock; FolderBusy if another run holds it."""
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            os.close(fd)
            raise FolderBusy(f"is being written by another cruise-dash run ({holder}); wait for it to finish or "
                             "choose another folder") from None
        try:
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)   # the holder removed the file between our open and our lock: take the new one


def _holder(fd: int) -> str:
    try:
        text = os.pread(fd, 400, 0).decode(errors="replace").strip()
    except OSError:
        text = ""
    return text or "its lock file is still empty"

