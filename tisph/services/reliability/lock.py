"""One writer per run folder: ``RUN/tisph.lock`` names the pid and host of the run that
writes there.

The lock is an exclusive ``flock`` on that file, held for the life of the run: the kernel
drops it when the process ends however it ends, so a lock whose holder died is recognised
as stale without trusting a pid (pids are reused). A second run or resume into a held folder
is refused with one line (exit 2); a stale lock is taken over with a one-line warning. On a
file system without ``flock`` the pid is checked instead (on this host: is that process
alive; on another host: the lock is taken as held).
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import socket
import sys
import time
from pathlib import Path

from tisph.base.errors import UserError

LOCK = "tisph.lock"


def _read(path: Path) -> dict:
    try:
        return json.loads(path.read_text() or "{}")
    except (OSError, ValueError):
        return {}


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


def _holder(info: dict) -> str:
    return f"pid {info.get('pid', '?')} on {info.get('host', '?')}"


def _refuse(run_dir: Path, info: dict) -> UserError:
    return UserError(f"{run_dir} is in use by tisph {_holder(info)} (started "
                     f"{info.get('started', '?')}); wait for that run to end or choose "
                     "another --out")


def _pid_says_held(info: dict) -> bool:
    """Fallback where flock is unavailable: held unless a pid on this host is gone."""
    if not info:
        return False
    if info.get("host") != socket.gethostname():
        return True
    pid = info.get("pid")
    return isinstance(pid, int) and pid != os.getpid() and _alive(pid)


def check_free(run_dir) -> None:
    """Refuse (UserError) when a live run holds ``run_dir``; writes nothing."""
    path = Path(run_dir) / LOCK
    if not path.exists():
        return
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        raise _refuse(Path(run_dir), _read(path)) from None
    except OSError as exc:
        if exc.errno in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS) and \
                _pid_says_held(_read(path)):
            raise _refuse(Path(run_dir), _read(path)) from None
    finally:
        os.close(fd)


class RunLock:
    """``acquire()`` takes ``RUN/tisph.lock`` (or refuses); ``release()`` removes it."""

    def __init__(self, run_dir):
        self.run_dir = Path(run_dir)
        self.path = self.run_dir / LOCK
        self.fd: int | None = None

    def acquire(self) -> RunLock:
        for _ in range(20):  # another process may swap the file between open and flock
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise _refuse(self.run_dir, _read(self.path)) from None
            except OSError as exc:
                if exc.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS):
                    os.close(fd)
                    raise
                if _pid_says_held(_read(self.path)):
                    os.close(fd)
                    raise _refuse(self.run_dir, _read(self.path)) from None
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if not same:  # the holder released (unlinked) it meanwhile: lock the new file
                os.close(fd)
                continue
            old = _read(self.path)
            if old.get("pid") not in (None, os.getpid()):
                print(f"tisph: warning: taking over the stale lock of {self.run_dir} left by "
                      f"{_holder(old)} (that process is gone)", file=sys.stderr)
            info = {"pid": os.getpid(), "host": socket.gethostname(),
                    "started": time.strftime("%Y-%m-%dT%H:%M:%S"),
                    "command": " ".join(sys.argv)}
            os.ftruncate(fd, 0)
            os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
            self.fd = fd
            return self
        raise UserError(f"could not lock {self.path}: it keeps changing; is another run "
                        "starting there?")

    def release(self) -> None:
        """Remove the lock file and drop the lock (idempotent)."""
        if self.fd is None:
            return
        try:
            if os.fstat(self.fd).st_ino == os.stat(self.path).st_ino:
                self.path.unlink()
        except OSError:
            pass
        os.close(self.fd)
        self.fd = None

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
