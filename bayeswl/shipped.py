"""The files bayeswl ships: the paper's models, run files and fields, and the survey example.

In a source checkout (or an editable install) they are the top-level ``models/``, ``runs/``
and ``examples/``; a wheel carries copies of the same folders in ``bayeswl/_shipped/``
(``setup.py`` copies them at build time), so ``bayeswl demo`` and ``bayeswl bench`` work from
an installed package too.
"""

from __future__ import annotations

from pathlib import Path

FOLDERS = ("models", "runs", "examples")
PACKAGED = Path(__file__).resolve().parent / "_shipped"
SOURCE = Path(__file__).resolve().parents[1]


def shipped_root() -> Path:
    """The folder holding ``models/``, ``runs/`` and ``examples/``."""
    if (SOURCE / "pyproject.toml").is_file() and (SOURCE / "models").is_dir():
        return SOURCE
    return PACKAGED


def shipped(relative: str) -> Path:
    """The path of a shipped file, e.g. ``shipped("models/nfw_main_sub.yaml")``."""
    path = shipped_root() / relative
    if not path.exists():
        from .errors import BayeswlInputError

        raise BayeswlInputError(
            f"not a shipped file (looked in {shipped_root()})", key="shipped", value=relative
        )
    return path
