"""What holds a run folder while a run writes there: its lock and its signal handlers.

``RunGuard`` takes ``RUN/tisph.lock`` (creating the folder when asked), turns SIGTERM/SIGINT
into a stop request, and on leaving (a normal end, an error, a stop) restores the handlers
and releases the lock. A second signal releases the lock itself before exiting at once.
"""

from __future__ import annotations

from pathlib import Path

from tisph.base.errors import OutputFolderError
from tisph.services.reliability.lock import RunLock
from tisph.services.reliability.signals import SignalStop


class RunGuard:
    """``with RunGuard(run_dir, create=True) as guard: ... guard.stop.bind(sim)``."""

    def __init__(self, run_dir, create: bool = False):
        self.run_dir = Path(run_dir)
        self.create = create
        self.lock = RunLock(self.run_dir)
        self.stop = SignalStop(on_exit_now=self.lock.release)

    def __enter__(self) -> RunGuard:
        if self.create:
            try:
                self.run_dir.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise OutputFolderError(f"--out {self.run_dir}: cannot create it "
                                        f"({exc.strerror or exc}); choose a writable folder"
                                        ) from None
        try:
            self.lock.acquire()
        except OSError as exc:  # read-only folder or file system: no lock file can be made
            raise OutputFolderError(f"{self.run_dir} is not writable ({exc.strerror or exc}); "
                                    "choose a writable folder") from None
        self.stop.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self.stop.__exit__(*exc)
        self.lock.release()

