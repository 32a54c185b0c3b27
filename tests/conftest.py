"""Shared helpers: repository paths, seeds from one place, small fields and catalogues."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"


def seeded(name: str) -> np.random.Generator:
    """A generator whose seed is derived from the test's own name (stable across runs)."""
    return np.random.default_rng(abs(hash_str(name)) % (2**32))


def hash_str(s: str) -> int:
    h = 0
    for ch in s:
        h = (h * 131 + ord(ch)) % (2**61 - 1)
    return h


#: a tiny SIS field: seconds to simulate and fit, for tests of inputs and of the machinery
TINY_FIELD = {
    "name": "sis_tiny_field",
    "seed": 5,
    "z_lens": 0.6,
    "halos": {"h": {"profile": "sis", "x": 0.5, "y": 0.0, "m200": 8e14}},
    "galaxies": {"density": 10, "field_size": 100},
}


def cli(capsys, *args) -> tuple[int, str]:
    """``bayeswl ARGS`` in this process: its exit status and what it wrote to stderr."""
    from bayeswl.cli import main

    rc = main([str(a) for a in args])
    return rc, capsys.readouterr().err


def one_line_error(rc: int, err: str, *fragments: str) -> str:
    """Assert a refusal: exit 2 and exactly one ``bayeswl: error:`` line holding every fragment;
    return the line."""
    assert rc == 2, (rc, err)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("bayeswl: error:"), err
    for f in fragments:
        assert f in lines[0], (f, lines[0])
    return lines[0]


@pytest.fixture(scope="session", autouse=True)
def checkpoint_key(tmp_path_factory):
    """Checkpoints of the tests are signed with a key of their own, not the user's."""
    import os

    path = tmp_path_factory.mktemp("key") / "checkpoint.key"
    old = os.environ.get("BAYESWL_KEY_FILE")
    os.environ["BAYESWL_KEY_FILE"] = str(path)
    yield path
    if old is None:
        os.environ.pop("BAYESWL_KEY_FILE", None)
    else:
        os.environ["BAYESWL_KEY_FILE"] = old


@pytest.fixture
def baseline_dict() -> dict:
    return yaml.safe_load((REPO / "runs/fields/baseline.yaml").read_text())


@pytest.fixture
def make_field(baseline_dict):
    from bayeswl.config import field_from_dict

    def _make(**changes):
        d = copy.deepcopy(baseline_dict)
        for dotted, value in changes.items():
            node = d
            *path, last = dotted.split("__")
            for p in path:
                node = node.setdefault(p, {})
            if value is None:
                node.pop(last, None)
            else:
                node[last] = value
        return field_from_dict(d, source="test-field")

    return _make


def assert_screening(like, theta: np.ndarray, lowered: np.ndarray, tol: float) -> None:
    """The screened likelihood ``like`` (bayeswl.likelihood.SCREEN_MARGIN) at points ``theta``
    (K, D) whose galaxies' rules would be lowered ``lowered`` (K,) times: points kept above the
    screen equal the full-order likelihood (the last point is expected there), and
    screened points with a lowered rule differ from it by ≤ ``tol`` a lowered galaxy, lie below
    the screen, and are not all equal to it (the screen is used). Kept points agree to 1e-9:
    the compiled kernels re-add the lowered galaxies at full order rather than summing afresh."""
    import math

    from bayeswl import likelihood as lk

    assert like.screen_logl == like.no_lens_logl() - lk.SCREEN_MARGIN
    full = lk.ShearLikelihood.__new__(type(like))
    full.__dict__.update(like.__dict__, screen_logl=-math.inf)
    a, f = like.batch(theta), full.batch(theta)
    kept = a > like.screen_logl
    assert np.allclose(a[kept], f[kept], rtol=0, atol=1e-9) and kept[-1]
    screened = ~kept & (lowered > 0) & np.isfinite(f)
    assert screened.sum() >= 5 and np.any(a[screened] != f[screened])
    assert np.all(np.abs(a[screened] - f[screened]) <= tol * lowered[screened])
    assert np.all(f[screened] < like.screen_logl + tol * lowered[screened])
