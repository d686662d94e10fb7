"""numba's caches of the inverse kernels follow every source file of the package, not only the
kernel's own (a callee edited in another file must not leave stale machine code)."""
from __future__ import annotations

import shutil
from pathlib import Path

from inverse import _jitcache, integration


def test_cache_dir_is_where_the_kernels_are_cached():
    assert _jitcache.cache_dir() == Path(integration.zhai_step._cache._cache_path).resolve()


def test_stale_cache_files_are_removed_and_current_ones_kept(tmp_path):
    for name in ("bogie.accelerations-149.py311.nbi", "bogie.accelerations-149.py311.1.nbc",
                 "keep.txt"):
        (tmp_path / name).write_text("x")
    assert _jitcache.clear_if_stale(tmp_path, "abc")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["keep.txt", _jitcache.MARKER])
    (tmp_path / "warp.nest_warp-65.py311.nbi").write_text("x")   # compiled under "abc"
    assert not _jitcache.clear_if_stale(tmp_path, "abc")
    assert (tmp_path / "warp.nest_warp-65.py311.nbi").exists()
    assert _jitcache.clear_if_stale(tmp_path, "def")                 # a source changed
    assert not (tmp_path / "warp.nest_warp-65.py311.nbi").exists()


def test_fingerprint_changes_with_any_source_file(tmp_path):
    copy = tmp_path / "inverse"
    shutil.copytree(_jitcache.PACKAGE_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    before = _jitcache.sources_fingerprint(copy)
    assert before == _jitcache.sources_fingerprint(_jitcache.PACKAGE_DIR)
    bogie = copy / "bogie.py"
    bogie.write_text(bogie.read_text() + "\n# edited\n")
    assert _jitcache.sources_fingerprint(copy) != before
