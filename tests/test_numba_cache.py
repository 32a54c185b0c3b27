"""The compiled kernels' on-disk cache follows the modules they inline (bayeswl._numba).

numba keys a cached kernel by the stamp of its own file only; a kernel that inlines a rule of
another module (likelihood.py's kernels inline noise.py's quadrature orders) would otherwise load
stale after a change of that module alone.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from bayeswl import _numba

KERNEL = """from ._numba import njit
from .rules import ORDER

@njit
def kernel(x):
    return x * ORDER
"""
RULES = "ORDER = {n}\n"  # a global a kernel freezes at compilation, as noise.ORDERS


def _package(tmp_path: Path) -> Path:
    pkg = tmp_path / "kpkg"
    pkg.mkdir()
    shutil.copy(Path(_numba.__file__), pkg / "_numba.py")
    (pkg / "__init__.py").write_text("")
    (pkg / "kernel.py").write_text(KERNEL)
    (pkg / "rules.py").write_text(RULES.format(n=2))
    (pkg / "other.py").write_text("X = 1\n")
    return pkg


def _fake_cache(pkg: Path) -> list[Path]:
    cache = pkg / "__pycache__"
    cache.mkdir(exist_ok=True)
    files = [cache / "kernel.kernel-4.py312.nbi", cache / "kernel.kernel-4.py312.1.nbc"]
    for f in files:
        f.write_bytes(b"x")
    return files


def test_cache_is_cleared_when_an_inlined_module_changes_only(tmp_path):
    pkg = _package(tmp_path)
    assert _numba.clear_stale_kernel_cache(pkg) is False  # no cache yet: a stamp is written
    files = _fake_cache(pkg)
    assert _numba.clear_stale_kernel_cache(pkg) is False
    (pkg / "other.py").write_text("X = 2\n")  # imported by no kernel module
    assert _numba.clear_stale_kernel_cache(pkg) is False
    assert all(f.exists() for f in files)
    (pkg / "rules.py").write_text(RULES.format(n=3))  # inlined by kernel.py
    assert _numba.clear_stale_kernel_cache(pkg) is True
    assert not any(f.exists() for f in files)
    assert (pkg / "__pycache__" / _numba.STAMP_NAME).read_text() == _numba.kernel_fingerprint(pkg)


def test_the_installed_package_carries_its_current_fingerprint():
    root = Path(_numba.__file__).resolve().parent
    stamp = root / "__pycache__" / _numba.STAMP_NAME
    if not stamp.is_file():
        pytest.skip("read-only install: no in-tree cache")
    assert stamp.read_text() == _numba.kernel_fingerprint(root)


@pytest.mark.skipif(not _numba.HAVE_NUMBA, reason="needs numba")
def test_a_compiled_kernel_follows_its_inlined_rule_across_processes(tmp_path):
    """Two processes, the rule changed in between: the second computes with the new rule (with
    numba's own cache key alone it would load the first process's kernel)."""
    pkg = _package(tmp_path)
    run = [sys.executable, "-c", "from kpkg.kernel import kernel; print(kernel(10))"]
    first = subprocess.run(run, cwd=tmp_path, capture_output=True, text=True, check=True)
    assert first.stdout.strip() == "20"
    assert list((pkg / "__pycache__").glob("kernel.kernel-*.nbi"))  # cached on disk
    (pkg / "rules.py").write_text(RULES.format(n=3))
    second = subprocess.run(run, cwd=tmp_path, capture_output=True, text=True, check=True)
    assert second.stdout.strip() == "30"
