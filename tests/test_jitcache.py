"""numba's cache directory follows the sources kernels are compiled from."""

from __future__ import annotations

import os

from numba.core import config as numba_config

from ctxnav import jitcache


def _package(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sim").mkdir(parents=True)
    (pkg / "models").mkdir()
    (pkg / "sim" / "lidar.py").write_text("import numba\n")
    (pkg / "sim" / "consts.py").write_text("FREE = 0\n")
    (pkg / "models" / "fit.py").write_text("x = 1\n")
    return pkg


def test_an_edit_of_a_callee_or_a_frozen_constant_changes_the_digest_an_edit_elsewhere_does_not(tmp_path):
    pkg = _package(tmp_path)
    before = jitcache.sources_digest(pkg)
    (pkg / "models" / "fit.py").write_text("x = 2\n")  # no kernel reads it
    assert jitcache.sources_digest(pkg) == before
    (pkg / "sim" / "consts.py").write_text("FREE = 1\n")  # a kernel may have frozen it in
    after_constant = jitcache.sources_digest(pkg)
    assert after_constant != before
    (pkg / "models" / "kernel.py").write_text("import numba\n")  # a kernel outside the kernel layers
    assert jitcache.sources_digest(pkg) != after_constant


def test_configure_points_numba_at_a_per_digest_directory_and_prunes_old_ones(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    # configure() points an already imported numba at the new directory: restore it afterwards
    monkeypatch.setattr(numba_config, "CACHE_DIR", numba_config.CACHE_DIR)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    pkg = _package(tmp_path)
    root = tmp_path / "cache" / "ctxnav" / "numba"
    for k in range(jitcache.KEEP_DIRS + 3):
        (root / f"old{k}").mkdir(parents=True)
        os.utime(root / f"old{k}", (k, k))
    current = jitcache.configure(pkg, "9.9")
    assert current is not None and current.parent == root and current.name.startswith("9.9-")
    assert os.environ["NUMBA_CACHE_DIR"] == str(current)
    assert os.environ["NUMBA_CACHE_DIR"] == numba_config.CACHE_DIR
    kept = sorted(p.name for p in root.iterdir() if p != current)
    assert kept == [f"old{k}" for k in range(3, jitcache.KEEP_DIRS + 3)]  # the newest ones


def test_a_cache_dir_the_user_set_wins(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    assert jitcache.configure(_package(tmp_path), "1") is None
    assert os.environ["NUMBA_CACHE_DIR"] == str(tmp_path / "mine")
