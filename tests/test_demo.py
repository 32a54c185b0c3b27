"""The README's main job end to end (fast settings): every promised file appears."""

import json
import subprocess
import sys


def test_demo_end_to_end(tmp_path):
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "bayeswl.cli",
            "demo",
            "--out",
            str(tmp_path),
            "--fast",
            "--workers",
            "1",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    for name in (
        "baseline_r0.h5",
        "baseline_shear.png",
        "fit_nfw_main_sub.h5",
        "fit_nfw_main.h5",
        "summary_nfw_main_sub.json",
        "compare.json",
        "report/report.html",
        "report/report.md",
        "report/report.json",
    ):
        assert (tmp_path / name).exists(), name
    s = json.loads((tmp_path / "summary_nfw_main_sub.json").read_text())
    assert set(s) >= {"logz", "logzerr", "ncall", "params", "offsets"}
    assert set(s["params"]["sub1.y"]) >= {"ml", "map", "mean", "median", "std", "truth"}
    assert set(s["offsets"]["sub1"]["ml"]) == {"radial", "tangential"}
    assert "open" in r.stdout.splitlines()[-1]
