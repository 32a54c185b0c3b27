"""Build hook only (everything else is in pyproject.toml): a wheel carries copies of the
top-level models/, runs/ and examples/ in bayeswl/_shipped/ (see bayeswl/shipped.py)."""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

FOLDERS = ("models", "runs", "examples")


class BuildPyWithShipped(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return  # an editable install reads the source tree itself
        root = Path(__file__).resolve().parent
        for folder in FOLDERS:
            shutil.copytree(
                root / folder,
                Path(self.build_lib) / "bayeswl" / "_shipped" / folder,
                dirs_exist_ok=True,
                ignore=shutil.ignore_patterns("__pycache__", "*.pyc"),
            )


setup(cmdclass={"build_py": BuildPyWithShipped})
