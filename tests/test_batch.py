"""Batch runs: identical results on every engine, SIGKILL and rerun, recorded failures."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from bayeswl.batch.driver import run_batch
from bayeswl.batch.runspec import load_run, mass_label
from bayeswl.batch.store import RunStore, catalogue_key_of, split_task_key
from bayeswl.batch.tasks import make_tasks
from bayeswl.config import model_from_dict
from bayeswl.errors import BayeswlInputError
from bayeswl.model import ModelSpace
from bayeswl.results import load_result

from .conftest import REPO

TINY = f"""
name: tiny
seed: 11
field: {REPO}/runs/fields/baseline.yaml
field_overrides:
  galaxies: {{field_size: 120}}
configs:
  circular: {{}}
  e45: {{halos: {{main: {{profile: pe_nfw, ellipticity: 0.2, angle: 45}}}}}}
masses: [4.0e14, 8.0e14]
mass_ratio: 0.1
realisations: 2
models: [{REPO}/models/nfw_main_sub.yaml]
sampler: {{nlive: 25, walks: 25}}  # plumbing, not calibration: the cheap walk
"""


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    p = d / "tiny.yaml"
    p.write_text(TINY)
    return p


@pytest.fixture(scope="module")
def serial_dir(tiny_run, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    s = run_batch(load_run(tiny_run), out, workers=1, progress=False)
    assert s == {"total": 8, "done": 8, "failed": 0, "ran": 8}
    return out


def _samples(out):
    store = RunStore(out)
    return {k: load_result(store.result_path(k)).samples["params"] for k in store.done_keys()}


def _assert_same(a, b):
    assert a.keys() == b.keys() and len(a) == 8
    for k in a:
        assert np.array_equal(a[k], b[k]), k


def test_task_grid_and_seeds(tiny_run):
    run = load_run(tiny_run)
    tasks = make_tasks(run)
    assert len(tasks) == 8 and len({t.key for t in tasks}) == 8
    # seeds depend on coordinates only, not on the grid they sit in
    small = make_tasks(run.shrink(masses=[8.0e14], configs=["e45"], realisations=2))
    by_key = {t.key: t for t in tasks}
    for t in small:
        assert by_key[t.key] == t
    # a task key maps back to its catalogue's key (the key less the model)
    for t in tasks:
        assert catalogue_key_of(t.key) == t.catalogue_key
        assert split_task_key(t.key) == (t.config, mass_label(t.mass), t.model,
                                         f"r{t.realisation:04d}")  # fmt: skip


def test_run_nlive_takes_a_queue_that_fits(tiny_run, tmp_path):
    """`sampler: {nlive: 25}` over a model with queue_size 40 gives it a queue of a third of
    its live set, 8 (as --nlive does); a queue the run sets beyond nlive is an error naming it."""
    (model,) = load_run(tiny_run).models.values()
    assert model.sampler.nlive == 25 and model.sampler.queue_size == 8
    bad = tmp_path / "bad.yaml"
    bad.write_text(TINY.replace("nlive: 25, walks: 25}", "nlive: 25, queue_size: 30}"))
    with pytest.raises(BayeswlInputError, match="queue_size 30 exceeds nlive 25"):
        load_run(bad)


def test_recentred_priors_are_the_model_file_written_at_the_truth():
    """A run that re-centres priors (Fig. 8: the sub-halo 10" from the main halo) fits the model
    whose YAML has its position priors written at the true positions: the typed copy
    (``ModelConfig.recentred``) transforms the unit cube exactly as that file, parsed, does;
    ``--form`` is a typed copy too, and an unknown form is a one-line error naming the key."""
    run = load_run(REPO / "runs" / "fig8_distance.yaml")
    truth = run.field_config("d010", run.masses[0]).truth()
    (name,) = run.models
    model = run.model_config(name, truth)
    text = (REPO / "models" / "enfw_main_sub.yaml").read_text()
    assert "circle(0, 49, 25)" in text and "gaussian(0, 30)" in text
    written = model_from_dict(
        yaml.safe_load(
            text.replace("circle(0, 49, 25)", "circle(0.0, 10.0, 25)")
            .replace("x: gaussian(0, 30)", "x: gaussian(0.0, 30)")
            .replace("y: gaussian(0, 30)", "y: gaussian(0.0, 30)")
        )
    )
    u = np.random.default_rng(3).uniform(size=(500, ModelSpace(model).ndim))
    assert np.array_equal(ModelSpace(model).transform(u), ModelSpace(written).transform(u))
    assert model_from_dict(yaml.safe_load(model.text)).halos == model.halos  # its own text
    assert run.model_config(name, {}) is run.models[name]  # nothing to centre on: the run's
    option7 = run.with_likelihood_form("option7")
    assert option7.models[name].likelihood.form == "option7"
    assert option7.models[name].halos == run.models[name].halos
    with pytest.raises(BayeswlInputError, match=r"\(--form\): likelihood.form: .*'chi2'"):
        run.with_likelihood_form("chi2")


def test_two_workers_equal_serial(tiny_run, serial_dir, tmp_path):
    s = run_batch(load_run(tiny_run), tmp_path, workers=2, progress=False)
    assert s["done"] == 8
    _assert_same(_samples(serial_dir), _samples(tmp_path))


def test_dask_local_cluster_equals_serial(tiny_run, serial_dir, tmp_path):
    pytest.importorskip("dask.distributed")
    s = run_batch(load_run(tiny_run), tmp_path, workers=2, dask="local", progress=False)
    assert s["done"] == 8
    _assert_same(_samples(serial_dir), _samples(tmp_path))


def test_sigkill_and_rerun(tiny_run, serial_dir, tmp_path):
    cmd = [
        sys.executable,
        "-m",
        "bayeswl.cli",
        "batch",
        str(tiny_run),
        "--out",
        str(tmp_path),
        "--workers",
        "2",
        "--quiet",
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    deadline = time.time() + 120
    results = tmp_path / "results"
    while time.time() < deadline and proc.poll() is None:
        if results.exists() and len(list(results.rglob("*.h5"))) >= 2:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "batch ended before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)  # the driver and its workers
    proc.wait()
    partial = RunStore(tmp_path).done_keys()
    assert 2 <= len(partial) < 8
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "tasks done" in r.stdout
    assert not list(tmp_path.rglob(".*.tmp"))
    _assert_same(_samples(serial_dir), _samples(tmp_path))
    status = subprocess.run(
        [sys.executable, "-m", "bayeswl.cli", "status", str(tmp_path)],
        capture_output=True,
        text=True,
    ).stdout
    assert "8/8 tasks done, 0 failed" in status


def test_failing_task_is_recorded_and_retried(tiny_run, tmp_path, monkeypatch):
    import bayeswl.fit as fit_mod

    real_fit = fit_mod.fit_catalogue
    calls = {"n": 0}

    def flaky(table, model, **kw):
        calls["n"] += 1
        if (
            table.meta["realisation"] == 1
            and model.halos[0].profile == "nfw"
            and table.meta["truth"]["main"]["profile"] == "pe_nfw"
            and table.meta["truth"]["main"]["m200"] == 4e14
        ):
            raise RuntimeError("injected failure")
        return real_fit(table, model, **kw)

    monkeypatch.setattr(fit_mod, "fit_catalogue", flaky)
    run = load_run(tiny_run)
    s = run_batch(run, tmp_path, workers=1, progress=False)
    assert s["done"] == 7 and s["failed"] == 1 and calls["n"] == 8
    store = RunStore(tmp_path)
    (failed,) = store.failed_keys()
    assert failed == "e45/m4e14/nfw_main_sub/r0001"
    text = store.failure_path(failed).read_text()
    assert "injected failure" in text and "Traceback" in text
    monkeypatch.setattr(fit_mod, "fit_catalogue", real_fit)
    s = run_batch(run, tmp_path, workers=1, progress=False)
    assert s == {"total": 8, "done": 8, "failed": 0, "ran": 1}
    assert store.failed_keys() == []


def test_other_run_in_same_directory_refused(tiny_run, serial_dir, tmp_path):
    other = tmp_path / "other.yaml"
    other.write_text(TINY.replace("seed: 11", "seed: 12"))
    with pytest.raises(BayeswlInputError, match="different run"):
        run_batch(load_run(other), serial_dir, workers=1, progress=False)


def test_run_rejects_prior_excluding_truth(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(TINY.replace("masses: [4.0e14, 8.0e14]", "masses: [4.0e14, 6.0e15]"))
    with pytest.raises(BayeswlInputError, match="prior excludes the true value"):
        load_run(bad)


def test_shipped_runs_load():
    for p in sorted((REPO / "runs").glob("*.yaml")):
        run = load_run(p)
        assert make_tasks(run)
    fig3 = load_run(REPO / "runs/fig3_intrinsic.yaml")
    assert len(fig3.masses) == 15 and fig3.realisations == 100 and len(fig3.configs) == 4
    assert len(make_tasks(fig3)) == 6000


def test_keep_catalogues(tiny_run, tmp_path):
    run = load_run(tiny_run).shrink(masses=[8.0e14], configs=["circular"], realisations=1)
    run_batch(run, tmp_path, workers=1, progress=False, keep_catalogues=True)
    cats = list((tmp_path / "catalogues").rglob("*.h5"))
    assert [c.relative_to(tmp_path / "catalogues").as_posix() for c in cats] == [
        "circular/m8e14/r0000.h5"
    ]
