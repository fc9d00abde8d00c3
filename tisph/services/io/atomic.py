"""Write-then-rename helpers, and telling a full disk from other write failures."""

from __future__ import annotations

import contextlib
import errno
import json
import os
from pathlib import Path

DISK_FULL = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, previous: str | os.PathLike | None = None,
                durable: bool = False):
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    ``previous``: the file at ``path`` becomes ``previous`` (a second, older copy is kept). It
    is hard-linked there before the new file replaces it, so ``path`` is never missing: a
    reader (a ``resume`` or a second run checking the folder) that looked between two renames
    found no ``path`` and fell back to the older copy (seen once in the test suite, on a
    loaded machine). Where the file system has no hard links, it is renamed as before.
    ``durable``: the new file is synced to disk before the renames, so a power cut cannot
    leave a renamed but empty file in place of a good one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        yield tmp
        if durable:
            fd = os.open(tmp, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        if previous is not None and path.exists():
            _keep_as(path, Path(previous))
        os.replace(tmp, path)
        if durable:
            _sync_dir(path.parent)
    finally:
        if tmp.exists():
            tmp.unlink()


def _keep_as(path: Path, previous: Path) -> None:
    """Make ``previous`` a copy of ``path`` while ``path`` stays in place (a hard link,
    swapped in by rename); rename ``path`` there where links are not supported."""
    link = previous.with_name(f".{previous.name}.link{os.getpid()}")
    try:
        if link.exists():
            link.unlink()
        os.link(path, link)
    except OSError:
        os.replace(path, previous)
        return
    os.replace(link, previous)


def _sync_dir(folder: Path) -> None:
    """Make the renames in ``folder`` durable (where the platform allows it)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def is_disk_full(exc: BaseException) -> bool:
    """An OSError for no space left (or over quota, or a file too large). HDF5 reports
    these without an errno, so its message is read too."""
    if isinstance(exc, OSError) and exc.errno in DISK_FULL:
        return True
    text = str(exc).lower()
    return "no space left" in text or "quota exceeded" in text


def write_json(path, data) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "w") as f:
            json.dump(data, f, indent=2, default=_jsonable)
            f.write("\n")


def write_csv(path, rows: list[dict], first: tuple | list = ()) -> None:
    """``rows`` as a CSV with a header: the columns ``first``, then every other key in the
    order the rows first use it (a row without a key leaves its cell empty)."""
    import csv

    keys = list(first)
    for r in rows:
        keys += [k for k in r if k not in keys]
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=keys)
            w.writeheader()
            w.writerows(rows)


def write_text(path, text: str) -> None:
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text)


def write_bytes(path, data: bytes) -> None:
    with atomic_path(path) as tmp:
        Path(tmp).write_bytes(data)


def _jsonable(o):
    import numpy as np

    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    return str(o)
