"""Imports point down the pipeline: evaluate uses world, sim, nav, observe and data; nothing below uses it."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src" / "ctxnav"
ALLOWED = {"evaluate", "world", "sim", "nav", "observe", "data", "validation", "errors"}  # errors: the root CtxnavError
# the entry points above the pipeline may import it
ABOVE = {"cli.py", "errors.py"}


def _ctxnav_imports(path: Path) -> set[str]:
    """Return the ctxnav subpackages or modules a file imports (lazy imports inside functions too)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = [a.name for a in node.names] if isinstance(node, ast.Import) else (
            [node.module] if isinstance(node, ast.ImportFrom) and node.module else [])
        for name in names:
            parts = name.split(".")
            if parts[0] == "ctxnav" and len(parts) > 1:
                found.add(parts[1])
    return found


def test_evaluate_imports_only_down_the_pipeline():
    for path in (SRC / "evaluate").glob("*.py"):
        assert _ctxnav_imports(path) <= ALLOWED, path


def test_nothing_below_imports_evaluate():
    for path in SRC.rglob("*.py"):
        if path.is_relative_to(SRC / "evaluate") or path.relative_to(SRC).as_posix() in ABOVE:
            continue
        assert "evaluate" not in _ctxnav_imports(path), path
