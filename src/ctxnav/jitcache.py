"""Where numba keeps ctxnav's compiled kernels: one directory per version of the package's sources.

numba's own cache sits next to each source file and is invalidated only when *that* file changes; a kernel
that calls a jitted function of another module keeps its stale machine code when only the callee's file
was edited, and silently computes with the old callee. Keying the cache directory by a digest of the
sources kernels are compiled from (every file of the layers that hold kernels and the constants they freeze
in, and any other file that uses numba) makes such an edit start a fresh cache while edits elsewhere keep it,
and keeps the cache out of a read-only ``site-packages``. ``NUMBA_CACHE_DIR``, when set, wins.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
from pathlib import Path

KERNEL_LAYERS = ("world", "sim", "nav", "observe")
KEEP_DIRS = 4  # cache directories of earlier sources kept beside the current one (switching branches)


def sources_digest(package_dir: Path) -> str:
    """Return a short digest of the sources kernels are compiled from (names and contents)."""
    digest = hashlib.sha256()
    for path in sorted(package_dir.rglob("*.py")):
        text = path.read_bytes()
        layer = path.relative_to(package_dir).parts[0]
        if layer not in KERNEL_LAYERS and b"numba" not in text:  # cannot change compiled code
            continue
        digest.update(path.relative_to(package_dir).as_posix().encode())
        digest.update(b"\0")
        digest.update(text)
        digest.update(b"\0")
    return digest.hexdigest()[:16]


def cache_root() -> Path:
    """Return the user cache directory ctxnav's numba caches live under (``$XDG_CACHE_HOME/ctxnav/numba``)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "ctxnav" / "numba"


def _prune(root: Path, current: Path) -> None:
    """Remove all but the newest ``KEEP_DIRS`` cache directories other than ``current``."""
    try:
        others = sorted((p for p in root.iterdir() if p.is_dir() and p != current),
                        key=lambda p: p.stat().st_mtime, reverse=True)
    except OSError:
        return
    for old in others[KEEP_DIRS:]:
        shutil.rmtree(old, ignore_errors=True)


def configure(package_dir: Path, version: str) -> Path | None:
    """Point numba's cache at the directory of these sources (unless ``NUMBA_CACHE_DIR`` is set); return it."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    try:
        current = cache_root() / f"{version}-{sources_digest(package_dir)}"
        current.mkdir(parents=True, exist_ok=True)
        os.utime(current)  # newest first when pruning
    except OSError:  # no writable home: numba's own per-file cache still works
        return None
    _prune(current.parent, current)
    os.environ["NUMBA_CACHE_DIR"] = str(current)
    config = sys.modules.get("numba.core.config")
    if config is not None:  # numba was imported before ctxnav: its config has read the environment already
        config.CACHE_DIR = str(current)
    return current
