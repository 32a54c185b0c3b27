"""Nothing silently wrong: fingerprinted resume, safe names, locks, repair of damaged results,
dead workers, and one-line errors (exit 2) for bad input, with nothing already written lost."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from bayeswl.batch.driver import run_batch, run_tasks
from bayeswl.batch.runspec import load_run
from bayeswl.batch.store import LOCK, RunStore
from bayeswl.catalogue import read_catalogue, write_catalogue
from bayeswl.cli import main
from bayeswl.config import field_from_dict, load_model
from bayeswl.errors import BayeswlInputError
from bayeswl.fit import fingerprint, sampler_settings
from bayeswl.likelihood import build_likelihood
from bayeswl.model import ModelSpace
from bayeswl.results import load_result
from bayeswl.simulate import simulate

MODEL = """
name: sis_tiny
halos:
  h:
    profile: sis
    x: uniform(-5, 5)
    y: fixed(0)
    m200: fixed(8e14)
sampler: {nlive: 20, queue_size: 10, seed: 3}
"""
FIELD = {
    "name": "sis_tiny_field",
    "seed": 5,
    "z_lens": 0.6,
    "halos": {"h": {"profile": "sis", "x": 0.5, "y": 0.0, "m200": 8e14}},
    "galaxies": {"density": 10, "field_size": 100},
}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("rel")
    (d / "model.yaml").write_text(MODEL)
    (d / "other.yaml").write_text(MODEL.replace("seed: 3", "seed: 4"))
    write_catalogue(simulate(field_from_dict(FIELD), 0), d / "cat.h5")
    return d


def _cli(capsys, *args):
    rc = main([str(a) for a in args])
    err = capsys.readouterr().err
    return rc, err


def _one_line_error(rc, err, *fragments):
    assert rc == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("bayeswl: error:"), err
    for f in fragments:
        assert f in lines[0], (f, lines[0])


# -- fit --resume ----------------------------------------------------------------------------


def test_resume_refuses_a_checkpoint_of_another_fit_without_unpickling(files, tmp_path, capsys):
    out = tmp_path / "fit.h5"
    ckpt = tmp_path / "fit.h5.ckpt"
    ckpt.write_bytes(b"not a pickle: reading it would raise")  # proves it is never unpickled
    # no fingerprint beside it
    rc, err = _cli(capsys, "fit", files / "cat.h5", "--model", files / "model.yaml", "--out", out,
                   "--resume", "--quiet")  # fmt: skip
    _one_line_error(rc, err, "fit.h5.ckpt", "without a readable fingerprint")
    # a fingerprint of another model (another seed)
    other = load_model(files / "other.yaml")
    table = read_catalogue(files / "cat.h5")
    fp = fingerprint(other, build_likelihood(ModelSpace(other), table), sampler_settings(other))
    (tmp_path / "fit.h5.ckpt.json").write_text(json.dumps(fp))
    rc, err = _cli(capsys, "fit", files / "cat.h5", "--model", files / "model.yaml", "--out", out,
                   "--resume", "--quiet")  # fmt: skip
    _one_line_error(rc, err, "belongs to another fit", "model", "sampler settings or seed")
    assert ckpt.read_bytes().startswith(b"not a pickle")  # left as it was
    # another --nlive is another fit too
    same = load_model(files / "model.yaml")
    fp_same = fingerprint(same, build_likelihood(ModelSpace(same), table), sampler_settings(same))
    (tmp_path / "fit.h5.ckpt.json").write_text(json.dumps(fp_same))
    rc, err = _cli(capsys, "fit", files / "cat.h5", "--model", files / "model.yaml", "--out", out,
                   "--resume", "--nlive", 30, "--quiet")  # fmt: skip
    _one_line_error(rc, err, "sampler settings or seed")


def test_resume_without_checkpoint_says_so_and_fits(files, tmp_path, capsys):
    out = tmp_path / "sub" / "dir" / "fit.h5"  # --out in folders that do not exist yet
    rc, err = _cli(capsys, "fit", files / "cat.h5", "--model", files / "model.yaml", "--out", out,
                   "--resume", "--quiet")  # fmt: skip
    assert rc == 0 and "no checkpoint" in err and "starting afresh" in err
    assert out.exists() and not (out.parent / "fit.h5.ckpt.json").exists()


def test_fit_out_must_not_overwrite_its_inputs(files, capsys):
    before = (files / "cat.h5").read_bytes()
    for target in ("cat.h5", "model.yaml"):
        rc, err = _cli(capsys, "fit", files / "cat.h5", "--model", files / "model.yaml",
                       "--out", files / target, "--quiet")  # fmt: skip
        _one_line_error(rc, err, "--out", "would overwrite")
    assert (files / "cat.h5").read_bytes() == before


@pytest.mark.parametrize("args", [["--nlive", "0"], ["--nlive", "-1"], ["--seed", "-1"]])
def test_command_line_sampler_values_are_validated(files, tmp_path, capsys, args):
    rc, err = _cli(capsys, "fit", files / "cat.h5", "--model", files / "model.yaml",
                   "--out", tmp_path / "f.h5", "--quiet", *args)  # fmt: skip
    _one_line_error(rc, err, "command line")


def test_model_z_lens_must_match_the_catalogue(files, tmp_path, capsys):
    (tmp_path / "m.yaml").write_text(MODEL + "z_lens: 0.3\n")
    rc, err = _cli(capsys, "fit", files / "cat.h5", "--model", tmp_path / "m.yaml",
                   "--out", tmp_path / "f.h5", "--quiet")  # fmt: skip
    _one_line_error(rc, err, "z_lens", "0.6")


def test_compare_refuses_fits_of_different_catalogues(files, tmp_path, capsys):
    write_catalogue(simulate(field_from_dict(FIELD), 1), tmp_path / "cat1.h5")
    for cat, out in (("cat.h5", "a.h5"), ("cat1.h5", "b.h5")):
        src = files / cat if cat == "cat.h5" else tmp_path / cat
        assert main(["fit", str(src), "--model", str(files / "model.yaml"), "--out",
                     str(tmp_path / out), "--quiet"]) == 0  # fmt: skip
    capsys.readouterr()
    rc, err = _cli(capsys, "compare", tmp_path / "a.h5", tmp_path / "b.h5")
    _one_line_error(rc, err, "different catalogues")


# -- YAML and run files ----------------------------------------------------------------------

RUN = """
name: rel
seed: 2
field: {field}
configs: {configs}
masses: [8.0e14]
realisations: {nreal}
models: [{model}]
{extra}
"""


def _run_file(tmp_path, files, *, configs="{a: {}}", nreal=2, extra="", model=None, name="run"):
    (tmp_path / "field.yaml").write_text(json.dumps(FIELD))
    p = tmp_path / f"{name}.yaml"
    p.write_text(RUN.format(field=tmp_path / "field.yaml", configs=configs, nreal=nreal,
                            model=model or files / "model.yaml", extra=extra))  # fmt: skip
    return p


@pytest.mark.parametrize(
    "configs, extra, fragment",
    [
        ("{../../../x: {}}", "", "names a folder"),
        ("{/abs/path: {}}", "", "names a folder"),
        ("{a: {}}", "recentre_priors: 'no'", "recentre_priors"),
        ("{a: {}}", "mass_ratio: big", "mass_ratio"),
        ("{a: {}, a: {}}", "", "duplicate key 'a'"),
    ],
)
def test_bad_run_files_are_one_line_errors(files, tmp_path, configs, extra, fragment):
    with pytest.raises(BayeswlInputError, match=fragment) as exc:
        load_run(_run_file(tmp_path, files, configs=configs, extra=extra))
    assert "\n" not in str(exc.value)


def test_two_models_of_one_name_and_no_model_are_refused(files, tmp_path):
    p = _run_file(tmp_path, files)
    p.write_text(
        p.read_text().replace(
            f"models: [{files / 'model.yaml'}]",
            f"models: [{files / 'model.yaml'}, {files / 'other.yaml'}]",
        )
    )
    with pytest.raises(BayeswlInputError, match="share this name"):
        load_run(p)
    p.write_text(p.read_text().split("models:")[0] + "models: []\n")
    with pytest.raises(BayeswlInputError, match="at least one model"):
        load_run(p)


def test_empty_config_value_means_no_overrides(files, tmp_path):
    run = load_run(_run_file(tmp_path, files, configs="{x: }"))
    assert run.configs == {"x": {}}


def test_non_utf8_and_duplicate_keys_in_a_model(tmp_path, capsys):
    (tmp_path / "bad.yaml").write_bytes(b"name: \xff\xfe\n")
    with pytest.raises(BayeswlInputError, match="not UTF-8"):
        load_model(tmp_path / "bad.yaml")
    (tmp_path / "dup.yaml").write_text(MODEL + "halos: {}\n")
    with pytest.raises(BayeswlInputError, match="duplicate key 'halos'"):
        load_model(tmp_path / "dup.yaml")


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("z_lens: 0\n", "z_lens"),
        ("z_lens: 1.2\n", "sources must lie behind the lens"),
        ("sampler: {nlive: 10000000}\n", "sampler.nlive"),
    ],
)
def test_bad_model_values(tmp_path, text, fragment):
    base = MODEL.replace("sampler: {nlive: 20, queue_size: 10, seed: 3}\n", "")
    (tmp_path / "m.yaml").write_text(base + text)
    with pytest.raises(BayeswlInputError, match=fragment):
        load_model(tmp_path / "m.yaml")


def test_field_density_is_bounded():
    with pytest.raises(BayeswlInputError, match="galaxies.density"):
        field_from_dict({**FIELD, "galaxies": {"density": 1e7, "field_size": 100}})


def test_negative_or_nan_sigma_e_is_refused(files):
    t = read_catalogue(files / "cat.h5")
    space = ModelSpace(load_model(files / "model.yaml"))
    for bad in (-0.1, np.nan):
        t["sigma_e"] = np.full(len(t), 0.05)
        t["sigma_e"][3] = bad
        with pytest.raises(BayeswlInputError, match=r"sigma_e.*row 3"):
            build_likelihood(space, t, source="cat.h5")


def test_realisations_and_workers_from_the_command_line(files, tmp_path, capsys):
    p = _run_file(tmp_path, files)
    rc, err = _cli(capsys, "batch", p, "--out", tmp_path / "o", "--realisations", 0)
    _one_line_error(rc, err, "--realisations")
    rc, err = _cli(capsys, "batch", p, "--out", tmp_path / "o", "--workers", -1)
    _one_line_error(rc, err, "--workers")


# -- the run store ---------------------------------------------------------------------------


def test_lock_damage_and_temporaries(files, tmp_path, capsys):
    run = load_run(_run_file(tmp_path, files, nreal=2))
    out = tmp_path / "out"
    run_batch(run, out, workers=1, progress=False)
    store = RunStore(out)
    keys = store.done_keys()
    assert len(keys) == 2 and not (out / LOCK).exists()
    # a live driver holds the lock: a second one is refused, naming it
    (out / LOCK).write_text(json.dumps({"pid": os.getpid(), "host": os.uname().nodename,
                                        "started": "now"}))  # fmt: skip
    with pytest.raises(BayeswlInputError, match=f"pid {os.getpid()}"):
        run_batch(run, out, workers=1, progress=False)
    # a stale lock (its process is gone) is taken over
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()  # fmt: skip
    (out / LOCK).write_text(json.dumps({"pid": int(dead), "host": os.uname().nodename}))
    # a truncated result is moved aside and redone; a user's .tmp file survives, a stale
    # bayeswl temporary goes
    first = store.result_path(keys[0])
    good = load_result(first).samples["params"]
    raw = first.read_bytes()
    first.write_bytes(raw[: len(raw) // 3])
    (out / ".my-notes.tmp").write_text("mine")
    stale = store.result_path(keys[1]).with_name(f".r0001.h5.{dead}.tmp")
    stale.write_text("half")
    s = run_batch(run, out, workers=1, progress=False)
    assert s == {"total": 2, "done": 2, "failed": 0, "ran": 1}
    assert np.array_equal(load_result(first).samples["params"], good)  # same seeds, same fit
    assert len(list((out / "damaged").rglob("*.h5"))) == 1
    assert (out / ".my-notes.tmp").read_text() == "mine" and not stale.exists()


def _die_on_second(payload):
    if payload["key"].endswith("1"):
        os._exit(137)  # as the out-of-memory killer would end the worker
    return {"key": payload["key"], "ok": False, "error": "fine", "traceback": ""}


def test_a_dying_worker_does_not_stop_the_batch(tmp_path):
    store = RunStore(tmp_path / "out")
    store.open("x", "x")
    keys = [f"c/m1/model/r000{i}" for i in range(4)]
    s = run_tasks(store, keys, _die_on_second, lambda k: {"key": k}, workers=2, progress=False)
    assert s["failed"] == 4 and s["done"] == 0
    err = json.loads(store.failure_path("c/m1/model/r0001").read_text())["error"]
    assert "worker process died" in err
    assert json.loads(store.failure_path("c/m1/model/r0002").read_text())["error"] == "fine"
    line = store.status_line()
    assert "4 failed, 0 not yet run" in line and "finished with failures" in line


def test_rerun_with_other_inputs_is_refused_unless_restarted(files, tmp_path):
    p = _run_file(tmp_path, files, nreal=1)
    out = tmp_path / "out"
    run_batch(load_run(p), out, workers=1, progress=False)
    # another --nlive: the same run file, other effective inputs
    with pytest.raises(BayeswlInputError, match=r"changed: --nlive"):
        run_batch(load_run(p), out, workers=1, progress=False, nlive=30)
    # the model file changed under the run
    (files / "model2.yaml").write_text(MODEL.replace("fixed(8e14)", "fixed(7e14)"))
    p2 = _run_file(tmp_path, files, nreal=1, model=files / "model2.yaml", name="run2")
    with pytest.raises(BayeswlInputError, match=r"changed: models.sis_tiny"):
        run_batch(load_run(p2), out, workers=1, progress=False)
    # more realisations of the same inputs extend the study
    p3 = _run_file(tmp_path, files, nreal=2, name="run3")
    s = run_batch(load_run(p3), out, workers=1, progress=False)
    assert s == {"total": 2, "done": 2, "failed": 0, "ran": 1}
    # --restart sets the old results aside, then runs the new study
    s = run_batch(load_run(p2), out, workers=1, progress=False, restart=True)
    assert s["ran"] == 1 and len(list((out / "superseded").rglob("r*.h5"))) == 2


def test_catalogue_formats_and_bad_columns(files, tmp_path, capsys):
    from astropy.table import Table

    t = read_catalogue(files / "cat.h5")
    keep = Table({c: t[c] for c in ("x", "y", "e1", "e2")})
    keep.write(tmp_path / "c.csv", format="ascii.csv")
    keep.write(tmp_path / "c.ecsv")
    keep.write(tmp_path / "h5.fits", format="hdf5", path="catalogue")  # HDF5 named .fits
    for name in ("c.csv", "c.ecsv", "h5.fits"):
        assert len(read_catalogue(tmp_path / name)) == len(t)
    bad = keep.copy()
    bad["e1"] = ["a"] * len(bad)
    bad.write(tmp_path / "str.ecsv")
    with pytest.raises(BayeswlInputError, match="e1: expected one number per galaxy"):
        read_catalogue(tmp_path / "str.ecsv")
    bad = keep.copy()
    bad["x"] = np.ones((len(bad), 2))
    bad.write(tmp_path / "twod.ecsv")
    with pytest.raises(BayeswlInputError, match="x: expected one number per galaxy"):
        read_catalogue(tmp_path / "twod.ecsv")
    bad = keep.copy()
    bad.meta["truth"] = "garbage"
    bad.write(tmp_path / "truth.ecsv")
    with pytest.raises(BayeswlInputError, match="meta.truth"):
        read_catalogue(tmp_path / "truth.ecsv")
    (tmp_path / "c.txt").write_text("x y\n1 2\n")
    with pytest.raises(BayeswlInputError, match="unknown catalogue format"):
        read_catalogue(tmp_path / "c.txt")


def test_field_with_every_source_in_front_of_the_lens():
    with pytest.raises(BayeswlInputError, match="galaxies.redshift.z"):
        field_from_dict({**FIELD, "galaxies": {"redshift": {"kind": "fixed", "z": 0.5}}})


def test_statements_excluding_the_whole_prior_fail_before_sampling(files, tmp_path, capsys):
    (tmp_path / "m.yaml").write_text(
        "halos:\n"
        "  h: {profile: sis, x: 'uniform(-5, 5)', y: 'fixed(0)', m200: 'uniform(7e14, 9e14)'}\n"
        "  g: {profile: sis, x: 'fixed(30)', y: 'fixed(0)', m200: 'uniform(1e15, 2e15)'}\n"
        "statements: [h.m200 > g.m200]\n"
        "sampler: {nlive: 20, queue_size: 10}\n"
    )
    rc, err = _cli(capsys, "fit", files / "cat.h5", "--model", tmp_path / "m.yaml",
                   "--out", tmp_path / "f.h5", "--quiet")  # fmt: skip
    _one_line_error(rc, err, "statements exclude the whole prior")
    assert not (tmp_path / "f.h5.ckpt").exists()


def test_garbage_manifest_in_an_output_folder(files, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "run.yaml").write_text(": : [unbalanced\n")
    with pytest.raises(BayeswlInputError, match="not a bayeswl run manifest"):
        run_batch(load_run(_run_file(tmp_path, files)), out, workers=1, progress=False)
    assert (out / "run.yaml").read_text() == ": : [unbalanced\n"
