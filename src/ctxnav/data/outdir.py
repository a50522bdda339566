"""Output directories: ctxnav writes into new, empty or its own directories and replaces only its own.

Every output directory carries a small marker, ``.ctxnav`` (``{"kind": "run", "version": 1}``), so a later
command can tell its own outputs from a user's. Directories written before the marker existed are still
recognised by their layout: a file only ctxnav writes there, and nothing else.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from fnmatch import fnmatchcase
from pathlib import Path

from ctxnav.data.errors import OutputDirError

MARKER = ".ctxnav"
LOCK = ".ctxnav.lock"  # the writer's PID while a command writes there (ctxnav.data.lock)
MARKER_VERSION = 1
# temporary files of the atomic writers, which a killed process leaves behind
TEMPORARY = (".*.tmp", "*.tmp.png")
# kind -> (a path only ctxnav writes there, the names every entry of an unmarked directory has)
LAYOUTS: dict[str, tuple[str, tuple[str, ...]]] = {
    "run": ("summary.json", ("summary.json", "timeseries.parquet", "trajectory.png")),
    "campaign": ("manifest.json", ("manifest.json", "runs", "failures", "scenarios")),
    "experiment": ("scenarios/store_m*", ("runs", "failures", "scenarios", "results.csv", "summary.csv",
                                          "results.md", "figure.png")),
    "models": ("estimates.json", ("*.json", "scores.csv", "report.md", "validation_*.png")),
    "analysis": ("analysis.json", ("analysis.json", "correlations.csv", "correlations.md", "heatmap_*.png")),
    "evaluate": ("table.csv", ("manifest.json", "runs", "failures", "scenarios", "table.csv", "table.md",
                               "evaluate.png")),
    "reproduce": ("data/manifest.json", ("data", "analysis", "models", "experiment", "report.md")),
    "faults": ("faults.csv", ("runs.csv", "faults.csv", "faults.md", "scenarios")),
}
# directories of these kinds are replaced as a whole, so they may hold nothing but what ctxnav writes there
REPLACED_WHOLE = frozenset({"run"})
ADVICE = "choose a new or empty directory; nothing was deleted"


def marker_kind(directory: Path) -> str | None:
    """Return the kind named by a directory's marker, or None without a readable one."""
    try:
        data = json.loads((directory / MARKER).read_text())
    except (OSError, ValueError):
        return None
    kind = data.get("kind") if isinstance(data, dict) else None
    return kind if isinstance(kind, str) else None


def write_marker(directory: Path, kind: str) -> None:
    """Mark a directory as ctxnav's output of ``kind`` (written atomically)."""
    path = directory / MARKER
    tmp = directory / f"{MARKER}.{os.getpid()}.tmp"
    tmp.write_text(json.dumps({"kind": kind, "version": MARKER_VERSION}, sort_keys=True) + "\n")
    os.replace(tmp, path)


def _names(names: list[str]) -> str:
    """Return a short list of entry names for a message."""
    shown = ", ".join(names[:3])
    return shown + (f" and {len(names) - 3} more" if len(names) > 3 else "")


def _foreign(directory: Path, kind: str) -> list[str]:
    """Return the entries of a directory that ctxnav does not write into a ``kind`` directory."""
    patterns = (*LAYOUTS[kind][1], *TEMPORARY)
    return sorted(p.name for p in directory.iterdir()
                  if not (p.name in (MARKER, LOCK) and p.is_file())
                  and not any(fnmatchcase(p.name, pat) for pat in patterns))


def _protected(target: Path) -> str | None:
    """Return why a directory may never be an output directory, or None."""
    if target == Path(target.anchor):
        return "is the root directory"
    for label, place in (("current", Path.cwd), ("home", Path.home)):
        try:
            where = place().resolve()
        except (OSError, RuntimeError):  # a deleted working directory or no home: nothing to protect
            continue
        if target == where:
            return f"is the {label} directory"
        if target in where.parents:
            return f"contains the {label} directory"
    return None


def _problem(directory: Path, kind: str) -> str | None:
    """Return what stops ctxnav from writing a ``kind`` into an existing directory, or None."""
    entries = sorted(p.name for p in directory.iterdir())
    if not entries:
        return None  # an empty directory is as good as a new one
    marked = marker_kind(directory)
    if marked is not None and marked != kind:
        return f"is a ctxnav {marked} directory, not a {kind} directory (choose another directory)"
    foreign = _foreign(directory, kind)
    if foreign and (marked is None or kind in REPLACED_WHOLE):
        return f"holds files ctxnav did not write: {_names(foreign)} ({ADVICE})"
    if marked is None and not any(directory.glob(LAYOUTS[kind][0])):
        return f"is not a ctxnav {kind} directory: it holds {_names(entries)} ({ADVICE})"
    return None


def check_output_dir(path: str | os.PathLike[str], kind: str) -> Path:
    """Return the resolved output directory if ctxnav may write a ``kind`` there; change nothing on disk.

    Raises:
        OutputDirError: the path is protected (``/``, home, the working directory or a parent), a file, under
            a file, or an existing directory ctxnav did not write as a ``kind``.
    """
    if kind not in LAYOUTS:
        raise ValueError(f"unknown output directory kind {kind!r}")
    given = os.fspath(path)
    target = Path(given).expanduser().resolve()
    why = _protected(target)
    if why:
        raise OutputDirError(f"{given}: {why}; ctxnav never writes its outputs there "
                             f"(choose a new directory below it; nothing was deleted)")
    if not target.exists():
        blocker = next((p for p in target.parents if p.exists()), None)
        if blocker is not None and not blocker.is_dir():
            raise OutputDirError(f"{given}: {blocker} is a file, so no directory can be made under it "
                                 f"(choose a path outside it)")
        return target
    if not target.is_dir():
        raise OutputDirError(f"{given}: is a file, not a directory (choose a directory path; nothing was deleted)")
    try:
        problem = _problem(target, kind)
    except OSError as err:
        raise OutputDirError(f"{given}: cannot be read ({err.strerror}) (choose another directory)") from err
    if problem:
        raise OutputDirError(f"{given}: {problem}")
    return target


def prepare_output_dir(path: str | os.PathLike[str], kind: str) -> Path:
    """Check an output directory, create it if needed and mark it as ctxnav's ``kind``; return it resolved.

    Raises:
        OutputDirError: see ``check_output_dir``, or the directory cannot be created or written.
    """
    target = check_output_dir(path, kind)
    try:
        target.mkdir(parents=True, exist_ok=True)
        if marker_kind(target) != kind:
            write_marker(target, kind)
    except OSError as err:
        raise OutputDirError(f"{os.fspath(path)}: cannot create or write it ({err.strerror}) "
                             f"(choose a writable directory)") from err
    return target


def remove_own_dir(path: Path, kind: str) -> None:
    """Delete a leftover directory ctxnav made for a ``kind`` (a partial or set-aside one); refuse anything else.

    Raises:
        OutputDirError: the path exists but is not such a directory.
    """
    if not os.path.lexists(path):
        return
    if path.is_symlink() or not path.is_dir() or marker_kind(path) not in (None, kind) or _foreign(path, kind):
        raise OutputDirError(f"{path}: is in the way and was not written by ctxnav (move it away; nothing was "
                             f"deleted)")
    shutil.rmtree(path)


def discard_own_dir(path: Path, kind: str) -> None:
    """Delete a leftover ``kind`` directory if it is ctxnav's; leave anything else alone, silently."""
    with contextlib.suppress(OSError):  # OutputDirError included: what is not ours stays
        remove_own_dir(path, kind)


def replace_dir_atomically(partial: Path, final: str | os.PathLike[str], kind: str) -> Path:
    """Put a finished ``partial`` directory in place of ``final``, which must be new, empty or ctxnav's ``kind``.

    The earlier directory is renamed aside (``.NAME.old``) and deleted only once the new one is in place,
    so an interruption leaves one of the two whole. Returns the resolved final path.

    Raises:
        OutputDirError: ``final`` may not be replaced (see ``check_output_dir``) or ``partial`` is not a
            ``kind`` directory.
    """
    target = check_output_dir(final, kind)
    if marker_kind(partial) != kind:
        raise OutputDirError(f"{partial}: is not a ctxnav {kind} directory (nothing was moved)")
    if not target.exists():
        os.replace(partial, target)
        return target
    aside = target.with_name(f".{target.name}.old")
    remove_own_dir(aside, kind)  # left by a crash between the two renames below
    os.replace(target, aside)
    try:
        os.replace(partial, target)
    except BaseException:
        os.replace(aside, target)  # put the earlier directory back
        raise
    shutil.rmtree(aside, ignore_errors=True)
    return target
