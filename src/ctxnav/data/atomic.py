"""Writes that cannot be half-done: every output goes to a temporary sibling and is renamed into place.

A write that fails (a full disk, a read-only or vanished directory) removes its temporary file and
raises ``WriteError`` naming the final path, so a rerun of the same command finds either the earlier
file or none, never a truncated one.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any

from ctxnav.errors import WriteError

ADVICE = "free space or choose a writable location; the partial file was removed, so a rerun resumes"


def temporary_sibling(path: Path, suffix: str = "") -> Path:
    """Return the temporary name a file is written under (hidden, per process; ``suffix`` keeps a type)."""
    return path.with_name(f".{path.name}.{os.getpid()}.tmp{suffix}")


@contextmanager
def atomic_path(path: str | os.PathLike[str], *, suffix: str = "") -> Iterator[Path]:
    """Yield a temporary sibling of ``path`` to write; rename it to ``path`` when the block succeeds.

    Raises:
        WriteError: an OSError while writing or renaming (the temporary file is removed).
    """
    final = Path(path)
    tmp = temporary_sibling(final, suffix)
    try:
        yield tmp
        os.replace(tmp, final)
    except OSError as err:
        _remove(tmp)
        raise WriteError(f"{final}: cannot write it ({err.strerror or err}) ({ADVICE})") from err
    except BaseException:
        _remove(tmp)
        raise


def _remove(tmp: Path) -> None:
    """Delete a temporary file if it exists (a failing disk may refuse that too; nothing more to do then)."""
    with suppress(OSError):
        tmp.unlink(missing_ok=True)


def write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    write_bytes(path, text.encode("utf-8"))


def write_json(path: str | os.PathLike[str], data: Any, *, indent: int = 2, allow_nan: bool = True) -> None:
    """Write ``data`` as JSON (sorted keys) to ``path`` atomically."""
    write_text(path, json.dumps(data, indent=indent, sort_keys=True, allow_nan=allow_nan) + "\n")
