"""Tests for wisar_env._jit: the kernels' cache stamp, thread count and argument helper."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

import wisar_env._jit as jit
from wisar_env.core.sensing import _move

JIT_ON = os.environ.get("NUMBA_DISABLE_JIT", "0") == "0"


@pytest.mark.skipif(not JIT_ON, reason="no cache without the JIT")
def test_kernels_are_stamped_with_every_kernel_module() -> None:
    """A kernel's cache entry is stamped with the hash of all the project's kernel modules
    (numba's default is its own file: a changed helper in another file would go unseen)."""
    locator = _move.serial._cache._impl.locator  # type: ignore[attr-defined]
    assert type(locator).__module__ == "wisar_env._jit"
    assert locator.get_source_stamp() == jit._kernel_sources_stamp()


def test_the_stamp_changes_with_any_kernel_module(tmp_path: Path, monkeypatch) -> None:
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "a.py").write_text("from wisar_env._jit import kernel\n")
    (pkg / "b.py").write_text("from wisar_env._jit import kernel\nx = 1\n")
    (pkg / "c.py").write_text("y = 1\n")  # defines no kernel: not part of the stamp
    monkeypatch.setattr(jit, "_ROOTS", (pkg,))
    stamps = []
    for edit in (None, ("c.py", "y = 2\n"), ("b.py", "from wisar_env._jit import kernel\nx = 2\n")):
        if edit:
            (pkg / edit[0]).write_text(edit[1])
        jit._kernel_sources_stamp.cache_clear()
        stamps.append(jit._kernel_sources_stamp())
    jit._kernel_sources_stamp.cache_clear()
    assert stamps[0] == stamps[1] != stamps[2]


def test_set_threads_validates_and_arg_copies_only_when_needed() -> None:
    before = jit.get_threads()
    try:
        assert jit.set_threads(1) == 1
        for bad in (0, -1, True, 1.5, 10**6):
            with pytest.raises(ValueError, match="num_threads"):
                jit.set_threads(bad)  # type: ignore[arg-type]
    finally:
        jit.set_threads(before)
    a = np.zeros((3, 2))
    assert jit.arg(a) is a
    ro = a.copy()
    ro.flags.writeable = False
    for x in (ro, a[:, 0], a.astype(np.float32), [[1, 2]]):
        y = jit.arg(x)
        assert y.flags.c_contiguous and y.flags.writeable and y.dtype == np.float64
        np.testing.assert_array_equal(y, np.asarray(x, dtype=np.float64))
