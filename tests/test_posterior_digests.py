"""Code changes that must not move a posterior (refactors, package splits, lazy imports) leave
the posteriors of batch tasks of different run files the same to the bit: their digests equal
the ones recorded on this machine before the change (``benchmarks/posterior_digests.py
--record``). Digests are exact only on the machine and library versions that recorded them, so
the test is skipped where the record has no entry for this machine."""

import json
import sys

import pytest

from .conftest import REPO

sys.path.insert(0, str(REPO / "benchmarks"))
import posterior_digests as pd  # noqa: E402

#: the cheap tasks in the default suite (~10 CPU-s each); the noisy p(z) (~60 CPU-s) and ε
#: survey (~45 CPU-s) ones are slow
CHEAP = {"runs/sbc_nfw_paper_range.yaml", "runs/sbc_sie_main_sub.yaml"}


def _recorded() -> dict[str, str]:
    record = json.loads(pd.RECORD.read_text()) if pd.RECORD.exists() else {}
    return record.get(pd.machine_key(), {})


@pytest.mark.parametrize(
    ("run_file", "realisation"),
    [
        pytest.param(f, k, marks=() if f in CHEAP else pytest.mark.slow, id=f"{f} r{k}")
        for f, k in pd.TASKS
    ],
)
def test_posterior_is_the_recorded_one(run_file, realisation):
    recorded = _recorded()
    if not recorded:
        pytest.skip(f"no digests recorded for this machine ({pd.machine_key()})")
    assert pd.task_digest(run_file, realisation) == recorded[f"{run_file} r{realisation}"]
