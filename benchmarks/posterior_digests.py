"""Digests of the posteriors of a few batch tasks, to show that a change of code that should not
move any posterior (a refactor, a package split) leaves them the same to the bit.

    python benchmarks/posterior_digests.py            # print this code's digests
    python benchmarks/posterior_digests.py --record   # store them for this machine

Each task (its run file's first, simulated, fitted as ``bayeswl batch`` fits it) gives a sha256
over its dead points, log-weights, ln Z and the catalogue it fitted. Digests are exact on one
machine and one set of library versions only (compiled kernels and BLAS may round differently
elsewhere, and a nested sampler amplifies one ulp into another walk), so a record is keyed by
the machine: ``tests/test_posterior_digests.py`` compares with the record of the machine it runs
on and is skipped where there is none. Record before a change, compare after.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import platform
import sys
from importlib import metadata
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
RECORD = REPO / "tests" / "data" / "posterior_digests.json"

#: (run file, realisation): an intrinsic-χ calibration task, an SIS/SIE one, a noisy per-galaxy
#: p(z) one and an ε survey one. (The ε task was left out on 2026-12-23 because its ln Z differed
#: in the last bit between two checkouts of one commit; on 2026-12-24 three checkouts of 2a4a38a
#: — /work/main with its numba cache, a new worktree, a fresh clone compiling from nothing — gave
#: the same samples, weights and ln Z to the bit, so the earlier difference is taken to have been
#: a stale compiled kernel, which ``bayeswl._numba`` now invalidates by source hash.)
TASKS = (
    ("runs/sbc_nfw_paper_range.yaml", 0),
    ("runs/sbc_sie_main_sub.yaml", 0),
    ("runs/sbc_nfw_noise_pz_paper_range.yaml", 1),
    ("runs/sbc_nfw_epsilon_survey_paper_range.yaml", 0),
)


def machine_key() -> str:
    """The CPU, the code numba generates for it, numpy's SIMD dispatch, the Python and the
    versions of the libraries the posterior's arithmetic uses.

    The CPU's name alone is not enough: on 2026-12-24 a Zen 3 machine (numba target znver3,
    numpy X86_V3, no AVX-512) whose key read "AMD EPYC" as the recording machine's did gave
    another digest of the SIS/SIE task, the same in two checkouts, with the same library
    versions; machines here have had AVX-512 (docs/profiles.md), where numba compiles for
    another target and numpy dispatches its transcendental loops to other SIMD code. Both are
    in the key now, so such a machine has no record and the test is skipped there."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        import llvmlite.binding

        target = llvmlite.binding.get_host_cpu_name()
    except Exception:  # numba (and llvmlite) missing: the numpy path only
        target = "none"
    simd = np.show_config(mode="dicts").get("SIMD Extensions", {}).get("found", [])
    libs = ", ".join(
        f"{p} {metadata.version(p)}" for p in ("numpy", "scipy", "numba", "dynesty", "astropy")
    )
    return (
        f"{platform.machine()} {cpu}; numba target {target}; numpy SIMD {'+'.join(simd)}; "
        f"Python {platform.python_version()}; {libs}"
    )


def _digest(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def task_digest(run_file: str, realisation: int) -> str:
    """sha256 of the fit of one batch task (samples, log-weights, ln Z) and of its catalogue."""
    from bayeswl.batch.runspec import load_run
    from bayeswl.batch.tasks import execute, make_tasks, task_payload

    run = load_run(REPO / run_file)
    task = next(t for t in make_tasks(run) if t.realisation == realisation)
    outcome = execute(task_payload(run, task, keep_catalogue=True))
    if not outcome["ok"]:
        raise RuntimeError(f"{run_file} r{realisation}: {outcome.get('error')}")
    res, table = outcome["result"], outcome["catalogue"]
    cols = [
        np.asarray(table[c]) for c in table.colnames if np.asarray(table[c]).dtype.kind in "fiub"
    ]
    return _digest(res.samples["params"], res.samples["logwt"], np.array([res.logz]), *cols)


def digests() -> dict[str, str]:
    return {f"{f} r{k}": task_digest(f, k) for f, k in TASKS}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--record", action="store_true", help="store this machine's digests")
    a = p.parse_args(argv)
    got = digests()
    key = machine_key()
    print(json.dumps({key: got}, indent=2))
    if a.record:
        record = json.loads(RECORD.read_text()) if RECORD.exists() else {}
        record[key] = got
        RECORD.write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
        print(f"recorded in {RECORD}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
