"""A wheel carries the shipped models, runs and examples, and commands find them once installed."""

import os
import subprocess
import sys
import zipfile

import pytest

from .conftest import REPO

SHIPPED = ("models", "runs", "examples")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    build = tmp_path_factory.mktemp("src")
    # build from a copy of the tracked files, so the checkout gets no build/ or egg-info
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=REPO,
                           capture_output=True, text=True, check=True).stdout.split()  # fmt: skip
    for f in files:
        src = REPO / f
        if src.is_file():
            dst = build / f
            dst.parent.mkdir(parents=True, exist_ok=True)
            dst.write_bytes(src.read_bytes())
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(build), "-w",
                        str(out)], capture_output=True, text=True)  # fmt: skip
    if r.returncode != 0:
        pytest.fail(f"pip wheel failed: {r.stderr[-2000:]}")
    (path,) = out.glob("bayeswl-*.whl")
    return path, files


def test_wheel_contains_every_shipped_file(wheel):
    path, files = wheel
    names = set(zipfile.ZipFile(path).namelist())
    wanted = [f for f in files if f.split("/")[0] in SHIPPED]
    assert wanted and all(f"bayeswl/_shipped/{f}" in names for f in wanted), [
        f for f in wanted if f"bayeswl/_shipped/{f}" not in names
    ]
    assert "bayeswl/report/report.schema.json" in names


def test_installed_wheel_runs_from_its_own_data(wheel, tmp_path):
    path, _ = wheel
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target",
                    str(target), str(path)], check=True)  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(target)}
    code = (
        "import bayeswl, sys\n"
        "from bayeswl.shipped import shipped_root\n"
        "from bayeswl.cli import main\n"
        "print(bayeswl.__file__); print(shipped_root())\n"
        "sys.exit(main(['make-survey-example', '--out', 'ex']) or main(['simulate', "
        "str(shipped_root() / 'runs/fields/baseline.yaml'), '--out', 'c.h5']))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True,
                       text=True)  # fmt: skip
    assert r.returncode == 0, r.stderr[-2000:]
    module, root = r.stdout.splitlines()[:2]
    assert module.startswith(str(target)) and root == str(target / "bayeswl/_shipped")
    assert (tmp_path / "ex/survey.fits").stat().st_size > 0 and (tmp_path / "c.h5").exists()
