"""One writer per output directory: a lock file holding the writer's PID.

``collect``, ``experiment`` (and whatever else resumes into a directory) hold ``.ctxnav.lock`` while they
write; a second process on the same directory exits naming the holder. A lock left by a process that no
longer exists (killed with ``kill -9``) is taken over.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

from ctxnav.data.errors import OutputDirError
from ctxnav.data.outdir import LOCK


def _holder(path: Path) -> int | None:
    """Return the PID written in a lock file, or None if unreadable."""
    try:
        return int(path.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return None


def _alive(pid: int) -> bool:
    """Return whether a process with this PID exists."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


def acquire(directory: Path) -> Path:
    """Create the lock file of ``directory`` for this process and return its path.

    Raises:
        OutputDirError: another live process holds the lock (naming its PID), or the lock cannot be written.
    """
    path = directory / LOCK
    for _ in range(3):  # a stale lock is replaced, then the exclusive create is tried again
        try:
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            pid = _holder(path)
            if pid is not None and pid != os.getpid() and _alive(pid):
                raise OutputDirError(f"{directory}: in use by another ctxnav process (PID {pid}) (wait for it to "
                                     f"finish or stop it, then rerun)") from None
            with contextlib.suppress(FileNotFoundError):
                path.unlink()  # stale: its process is gone
            continue
        except OSError as err:
            raise OutputDirError(f"{directory}: cannot create its lock file ({err.strerror}) "
                                 f"(choose a writable directory)") from err
        with os.fdopen(fd, "w") as fh:
            fh.write(f"{os.getpid()}\n")
        return path
    raise OutputDirError(f"{directory}: its lock file keeps changing hands (another process is starting there; "
                         f"rerun when it has)")


def release(path: Path) -> None:
    """Delete a lock file if this process holds it."""
    if _holder(path) == os.getpid():
        with contextlib.suppress(OSError):
            path.unlink()


@contextlib.contextmanager
def output_lock(directory: Path) -> Iterator[Path]:
    """Hold ``directory``'s lock for the block (see ``acquire``)."""
    path = acquire(directory)
    try:
        yield path
    finally:
        release(path)
