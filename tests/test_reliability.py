"""Nothing silently wrong: fingerprinted resume, safe names, locks, repair of damaged results,
dead workers, and one-line errors (exit 2) for bad input, with nothing already written lost."""

import json
import os
import re
import stat
import subprocess
import sys

import numpy as np
import pytest
import yaml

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

from .conftest import TINY_FIELD, cli, one_line_error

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
FIELD = TINY_FIELD


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("rel")
    (d / "model.yaml").write_text(MODEL)
    (d / "other.yaml").write_text(MODEL.replace("seed: 3", "seed: 4"))
    write_catalogue(simulate(field_from_dict(FIELD), 0), d / "cat.h5")
    return d


# -- fit --resume ----------------------------------------------------------------------------


def test_resume_refuses_a_checkpoint_of_another_fit_without_unpickling(files, tmp_path, capsys):
    out = tmp_path / "fit.h5"
    ckpt = tmp_path / "fit.h5.ckpt"
    ckpt.write_bytes(b"not a pickle: reading it would raise")  # proves it is never unpickled
    # no fingerprint beside it
    rc, err = cli(capsys, "fit", files / "cat.h5", "--model", files / "model.yaml", "--out", out,
                   "--resume", "--quiet")  # fmt: skip
    one_line_error(rc, err, "fit.h5.ckpt", "without a readable fingerprint")
    # a fingerprint of another model (another seed)
    other = load_model(files / "other.yaml")
    table = read_catalogue(files / "cat.h5")
    fp = fingerprint(other, build_likelihood(ModelSpace(other), table), sampler_settings(other))
    (tmp_path / "fit.h5.ckpt.json").write_text(json.dumps(fp))
    rc, err = cli(capsys, "fit", files / "cat.h5", "--model", files / "model.yaml", "--out", out,
                   "--resume", "--quiet")  # fmt: skip
    one_line_error(rc, err, "belongs to another fit", "model", "sampler settings or seed")
    assert ckpt.read_bytes().startswith(b"not a pickle")  # left as it was
    # another --nlive is another fit too
    same = load_model(files / "model.yaml")
    fp_same = fingerprint(same, build_likelihood(ModelSpace(same), table), sampler_settings(same))
    (tmp_path / "fit.h5.ckpt.json").write_text(json.dumps(fp_same))
    rc, err = cli(capsys, "fit", files / "cat.h5", "--model", files / "model.yaml", "--out", out,
                   "--resume", "--nlive", 30, "--quiet")  # fmt: skip
    one_line_error(rc, err, "sampler settings or seed")


class _Plant:
    """Unpickling this creates a marker file: what a planted checkpoint would do."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_resume_never_unpickles_a_planted_checkpoint(files, tmp_path, capsys):
    """A checkpoint beside a matching fingerprint (which anyone can compute) runs no code: the
    pickle is signed with a key outside the output folder, and verified before unpickling."""
    import pickle

    import bayeswl.signed_pickle as sp

    out = tmp_path / "fit.h5"
    same = load_model(files / "model.yaml")
    table = read_catalogue(files / "cat.h5")
    fp = fingerprint(same, build_likelihood(ModelSpace(same), table), sampler_settings(same))
    (tmp_path / "fit.h5.ckpt.json").write_text(json.dumps(fp))
    marker = tmp_path / "pwned"
    payload = pickle.dumps({"sampler": _Plant(marker)})
    cases = {
        "plain pickle": payload,
        "signed with another key": sp.MAGIC + b"\0" * 32 + payload,
        "signature of another payload": (
            sp.MAGIC
            + sp._signature(sp.user_key(), json.dumps(fp, sort_keys=True).encode(), b"x")
            + payload
        ),
        "signed with the key, for another fit": (
            sp.MAGIC + sp._signature(sp.user_key(), b"another fit", payload) + payload
        ),
    }
    for what, blob in cases.items():
        (tmp_path / "fit.h5.ckpt").write_bytes(blob)
        rc, err = cli(capsys, "fit", files / "cat.h5", "--model", files / "model.yaml",
                       "--out", out, "--resume", "--quiet")  # fmt: skip
        one_line_error(rc, err, "fit.h5.ckpt", "not unpickling it")
        assert not marker.exists(), what
        assert not out.exists()


def test_fit_without_a_usable_checkpoint_key_keeps_no_checkpoint(files, tmp_path, monkeypatch,
                                                                  capsys):  # fmt: skip
    (tmp_path / "plain").write_text("a file where the key's folder would be")
    monkeypatch.setenv("BAYESWL_KEY_FILE", str(tmp_path / "plain" / "checkpoint.key"))
    out = tmp_path / "fit.h5"
    rc, err = cli(capsys, "fit", files / "cat.h5", "--model", files / "model.yaml", "--out", out,
                   "--quiet")  # fmt: skip
    assert rc == 0 and out.exists(), err
    assert "warning:" in err and "this fit keeps no checkpoint" in err
    assert not list(tmp_path.glob("*.ckpt*"))


def test_checkpoint_key_readable_by_others_is_refused(tmp_path, monkeypatch):
    import bayeswl.signed_pickle as sp

    key = tmp_path / "k"
    monkeypatch.setenv("BAYESWL_KEY_FILE", str(key))
    first = sp.user_key()
    assert len(first) == 32 and (key.stat().st_mode & 0o777) == 0o600
    assert sp.user_key() == first  # created once
    key.chmod(0o644)
    with pytest.raises(BayeswlInputError, match=r"k: the checkpoint key must be .* mode 0600"):
        sp.user_key()


def test_out_that_is_not_a_regular_file_is_refused_before_anything_runs(files, tmp_path, capsys):
    from bayeswl.fileio import write_text_atomic

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    link = tmp_path / "link.h5"
    link.symlink_to(files / "cat.h5")
    folder = tmp_path / "folder"
    folder.mkdir()
    plain = tmp_path / "plain.txt"
    plain.write_text("keep me")
    fit = ["fit", files / "cat.h5", "--model", files / "model.yaml", "--quiet", "--out"]
    for target, says in ((fifo, "it is a FIFO"), (link, "it is a symbolic link"),
                         (folder, "it is a folder")):  # fmt: skip
        rc, err = cli(capsys, *fit, target)
        one_line_error(rc, err, "--out", "must be a regular file", says)
    rc, err = cli(capsys, *fit, plain / "fit.h5")
    one_line_error(rc, err, "--out", "plain.txt is a regular file, not a folder")
    rc, err = cli(capsys, "simulate", files / "cat.h5", "--out", plain / "c.h5")
    one_line_error(rc, err, "--out", "plain.txt is a regular file")
    rc, err = cli(capsys, "batch", files / "model.yaml", "--out", plain)
    one_line_error(rc, err, "--out", "must be a folder", "it is a regular file")
    assert plain.read_text() == "keep me" and link.resolve() == files / "cat.h5"
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    with pytest.raises(BayeswlInputError, match="must be a regular file or not exist yet .*FIFO"):
        write_text_atomic(fifo, "x")  # the writers themselves check too
    assert not list(tmp_path.glob(".*.tmp"))


def test_resume_without_checkpoint_says_so_and_fits(files, tmp_path, capsys):
    out = tmp_path / "sub" / "dir" / "fit.h5"  # --out in folders that do not exist yet
    rc, err = cli(capsys, "fit", files / "cat.h5", "--model", files / "model.yaml", "--out", out,
                   "--resume", "--quiet")  # fmt: skip
    assert rc == 0 and "no checkpoint" in err and "starting afresh" in err
    assert out.exists() and not (out.parent / "fit.h5.ckpt.json").exists()


def test_fit_out_must_not_overwrite_its_inputs(files, capsys):
    before = (files / "cat.h5").read_bytes()
    for target in ("cat.h5", "model.yaml"):
        rc, err = cli(capsys, "fit", files / "cat.h5", "--model", files / "model.yaml",
                       "--out", files / target, "--quiet")  # fmt: skip
        one_line_error(rc, err, "--out", "would overwrite")
    assert (files / "cat.h5").read_bytes() == before


@pytest.mark.parametrize("args", [["--nlive", "0"], ["--nlive", "-1"], ["--seed", "-1"]])
def test_command_line_sampler_values_are_validated(files, tmp_path, capsys, args):
    rc, err = cli(capsys, "fit", files / "cat.h5", "--model", files / "model.yaml",
                   "--out", tmp_path / "f.h5", "--quiet", *args)  # fmt: skip
    one_line_error(rc, err, "command line")


def test_model_z_lens_must_match_the_catalogue(files, tmp_path, capsys):
    (tmp_path / "m.yaml").write_text(MODEL + "z_lens: 0.3\n")
    rc, err = cli(capsys, "fit", files / "cat.h5", "--model", tmp_path / "m.yaml",
                   "--out", tmp_path / "f.h5", "--quiet")  # fmt: skip
    one_line_error(rc, err, "z_lens", "0.6")


def test_compare_refuses_fits_of_different_catalogues(files, tmp_path, capsys):
    write_catalogue(simulate(field_from_dict(FIELD), 1), tmp_path / "cat1.h5")
    for cat, out in (("cat.h5", "a.h5"), ("cat1.h5", "b.h5")):
        src = files / cat if cat == "cat.h5" else tmp_path / cat
        assert main(["fit", str(src), "--model", str(files / "model.yaml"), "--out",
                     str(tmp_path / out), "--quiet"]) == 0  # fmt: skip
    capsys.readouterr()
    rc, err = cli(capsys, "compare", tmp_path / "a.h5", tmp_path / "b.h5")
    one_line_error(rc, err, "different catalogues")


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
        ("{../../../x: {}}", "", "names a file or folder"),
        ("{/abs/path: {}}", "", "names a file or folder"),
        ("{a: {}}", "recentre_priors: 'no'", "recentre_priors"),
        ("{a: {}}", "mass_ratio: big", "mass_ratio"),
        ("{a: {}, a: {}}", "", "duplicate key 'a'"),
        ("{a: {}}", "seed: -1", "seed"),
        ("{a: {}}", "mass_ratio: 1.0", "mass_ratio: Input should be less than 1"),
        ("{a: {}}", "colour: red", "colour: unknown key (allowed: name, description"),
        ("{a: {}}", "calibration: {truths: prior}", "masses: a calibration run draws"),
        ("[a]", "", "configs: Input should be a valid dictionary"),
    ],
)
def test_bad_run_files_are_one_line_errors(files, tmp_path, configs, extra, fragment):
    with pytest.raises(BayeswlInputError, match=re.escape(fragment)) as exc:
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
    rc, err = cli(capsys, "batch", p, "--out", tmp_path / "o", "--realisations", 0)
    one_line_error(rc, err, "--realisations")
    rc, err = cli(capsys, "batch", p, "--out", tmp_path / "o", "--workers", -1)
    one_line_error(rc, err, "--workers")


# -- the run store ---------------------------------------------------------------------------

HOLD_LOCK = """
import os, sys, time
from bayeswl.batch.store import RunStore
with RunStore(sys.argv[1]).locked():
    print(os.getpid(), flush=True)
    time.sleep(600)
"""

RACE_LOCK = """
import json, os, sys, time
from bayeswl.batch.store import RunStore
from bayeswl.errors import BayeswlInputError
root, start, log = sys.argv[1], float(sys.argv[2]), sys.argv[3]
while time.time() < start:
    pass
try:
    with RunStore(root).locked():
        t0 = time.time()
        time.sleep(0.05)
        t1 = time.time()
    with open(log, "a") as fh:
        fh.write(json.dumps([t0, t1]) + "\\n")
except BayeswlInputError:
    pass
"""


def test_lock_admits_one_driver_however_they_race(tmp_path):
    """Drivers started at the same instant, 20 times over: never two inside at once, and
    always someone got in (the lock is a kernel flock, not a file read back)."""
    log = tmp_path / "log"
    for trial in range(20):
        root = tmp_path / f"run{trial % 3}"
        start = __import__("time").time() + 0.4
        args = [sys.executable, "-c", RACE_LOCK, str(root), str(start), str(log)]
        procs = [subprocess.Popen(args) for _ in range(4)]
        for p in procs:
            assert p.wait() == 0
        spans = [json.loads(ln) for ln in log.read_text().splitlines()]
        log.unlink()
        assert spans, trial
        spans.sort()
        for earlier, later in zip(spans, spans[1:], strict=False):
            assert later[0] >= earlier[1], (trial, spans)
        assert not (root / LOCK).exists()


def test_lock_damage_and_temporaries(files, tmp_path, capsys):
    run = load_run(_run_file(tmp_path, files, nreal=2))
    out = tmp_path / "out"
    run_batch(run, out, workers=1, progress=False)
    store = RunStore(out)
    keys = store.done_keys()
    assert len(keys) == 2 and not (out / LOCK).exists()
    # a live driver holds the lock: a second one is refused, naming it
    with RunStore(out).locked():
        with pytest.raises(BayeswlInputError, match=f"pid {os.getpid()}"):
            run_batch(run, out, workers=1, progress=False)
    # a driver killed while holding the lock leaves it behind, and it is taken over
    holder = subprocess.Popen([sys.executable, "-c", HOLD_LOCK, str(out)], stdout=subprocess.PIPE,
                              text=True)  # fmt: skip
    dead = holder.stdout.readline().strip()
    with pytest.raises(BayeswlInputError, match=f"pid {dead}"):
        RunStore(out).locked().__enter__()
    holder.kill()
    holder.wait()
    assert json.loads((out / LOCK).read_text())["pid"] == int(dead)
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


def test_edited_or_incomplete_results_are_refused_and_redone(files, tmp_path, capsys):
    """A value edited by hand, ``complete`` as the string 'false', a missing estimates group:
    report/summary refuse them in one line, and a batch rerun redoes those tasks."""
    import h5py

    run = load_run(_run_file(tmp_path, files, nreal=3))
    out = tmp_path / "out"
    run_batch(run, out, workers=1, progress=False)
    store = RunStore(out)
    keys = store.done_keys()
    paths = [store.result_path(k) for k in keys]
    good = [load_result(p).estimates["mean"] for p in paths]
    with h5py.File(paths[0], "r+") as f:
        f["estimates/mean"][0] += 6.0  # 0.11 -> 6.11, as a careless hand would
    with h5py.File(paths[1], "r+") as f:
        f.attrs["complete"] = "false"
    with h5py.File(paths[2], "r+") as f:
        del f["estimates"]
    for path, says in zip(paths, ("does not match its checksum", "incomplete result file",
                                  "damaged result file"), strict=True):  # fmt: skip
        rc, err = cli(capsys, "summary", path)
        one_line_error(rc, err, path.name, says)
    s = run_batch(run, out, workers=1, progress=False)
    assert s == {"total": 3, "done": 3, "failed": 0, "ran": 3}
    for path, mean in zip(paths, good, strict=True):
        assert np.array_equal(load_result(path).estimates["mean"], mean)
    assert len(list((out / "damaged").rglob("*.h5"))) == 3


def _outcome_for_another_task(payload):
    return {"key": "../../escaped/r0000", "ok": True, "result": None, "catalogue": "x",
            "catalogue_key": "../../escaped"}  # fmt: skip


def test_a_worker_cannot_name_paths(tmp_path, capsys):
    """Result keys come back from workers (a Dask worker can be anyone's): one for a task that
    was not asked for is ignored and counted as a failure, nothing is written outside OUT, and
    the batch does not report success."""
    store = RunStore(tmp_path / "run" / "out")
    store.open("x", "x")
    summary = run_tasks(store, ["c/m1/model/r0000"], _outcome_for_another_task, lambda k: {},
                        workers=1, progress=False)  # fmt: skip
    assert summary["failed"] == 1 and summary["done"] == 0
    assert "not asked for" in capsys.readouterr().err
    assert not (tmp_path / "escaped").exists() and not (tmp_path / "run" / "escaped").exists()
    with pytest.raises(BayeswlInputError, match="a name must be"):
        store.catalogue_path("../../escaped")


def _fine(payload):
    from bayeswl.results import FitResult

    return {"key": payload["key"], "ok": True, "catalogue": None,
            "result": FitResult({}, [], {}, {}, np.zeros(0), {})}  # fmt: skip


def test_disk_full_stops_the_batch_in_one_line_with_the_lock_released(tmp_path, monkeypatch):
    import errno

    import bayeswl.batch.driver as driver

    def full(path, result):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(driver, "write_result", full)
    store = RunStore(tmp_path / "out")
    store.open("x", "x")
    keys = [f"c/m1/model/r000{i}" for i in range(3)]
    with pytest.raises(BayeswlInputError, match="no space left on device .* rerun") as exc:
        run_tasks(store, keys, _fine, lambda k: {"key": k}, workers=1, progress=False)
    assert "\n" not in str(exc.value) and not (tmp_path / "out" / LOCK).exists()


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


def test_a_model_is_compared_as_validated_and_old_manifests_resume(files, tmp_path):
    """The run directory hashes each model as validated: the same model written otherwise (a
    comment, another key order, ``uniform(-5.0, 5.0)``) is the same study, a changed prior is
    not; a manifest of an earlier version (models hashed under ``models.NAME`` as read) resumes
    without its models compared, and records the new hash."""
    out = tmp_path / "out"
    run_batch(load_run(_run_file(tmp_path, files, nreal=1)), out, workers=1, progress=False)
    same = "# the same model, written otherwise\n" + MODEL.replace(
        "x: uniform(-5, 5)\n    y: fixed(0)", "y: fixed(0)\n    x: uniform(-5.0, 5.0)"
    )
    (files / "same.yaml").write_text(same)
    p = _run_file(tmp_path, files, nreal=2, model=files / "same.yaml", name="same")
    assert run_batch(load_run(p), out, workers=1, progress=False)["ran"] == 1
    man = out / "run.yaml"
    data = yaml.safe_load(man.read_text())
    new_key = "models.sis_tiny (validated)"
    data["inputs"] = {k: v for k, v in data["inputs"].items() if k != new_key}
    data["inputs"]["models.sis_tiny"] = "sha256 of the mapping as an earlier version read it"
    man.write_text(yaml.safe_dump(data))
    p3 = _run_file(tmp_path, files, nreal=3, name="run3")
    assert run_batch(load_run(p3), out, workers=1, progress=False)["ran"] == 1
    assert new_key in yaml.safe_load(man.read_text())["inputs"]
    (files / "wider.yaml").write_text(MODEL.replace("uniform(-5, 5)", "uniform(-6, 6)"))
    p4 = _run_file(tmp_path, files, nreal=3, model=files / "wider.yaml", name="wider")
    with pytest.raises(BayeswlInputError, match=r"changed: models.sis_tiny \(validated\)"):
        run_batch(load_run(p4), out, workers=1, progress=False)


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
    rc, err = cli(capsys, "fit", files / "cat.h5", "--model", tmp_path / "m.yaml",
                   "--out", tmp_path / "f.h5", "--quiet")  # fmt: skip
    one_line_error(rc, err, "statements exclude the whole prior")
    assert not (tmp_path / "f.h5.ckpt").exists()


def test_garbage_manifest_in_an_output_folder(files, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "run.yaml").write_text(": : [unbalanced\n")
    with pytest.raises(BayeswlInputError, match="not a bayeswl run manifest"):
        run_batch(load_run(_run_file(tmp_path, files)), out, workers=1, progress=False)
    assert (out / "run.yaml").read_text() == ": : [unbalanced\n"


def _pgroup(pid):
    out = subprocess.run(["pgrep", "-g", str(pid)], capture_output=True, text=True).stdout
    return out.split()


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM", "SIGKILL"])
def test_batch_signals_end_in_one_line_release_the_lock_and_leave_no_workers(files, tmp_path, sig):
    """Ctrl-C (to the whole process group, as a terminal sends it) and SIGTERM end the batch
    with one line, the lock released and the workers gone; after SIGKILL of the driver its
    workers exit by themselves, and the same command then finishes the run."""
    import signal
    import time

    run = _run_file(tmp_path, files, nreal=150)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "bayeswl.cli", "batch", str(run), "--out", str(out),
           "--workers", "2", "--quiet"]  # fmt: skip

    def default_sigint():  # a background job's SIGINT may be ignored: a terminal's is not
        signal.signal(signal.SIGINT, signal.SIG_DFL)

    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=default_sigint)  # fmt: skip
    results = out / "results"
    deadline = time.time() + 120
    while time.time() < deadline and len(list(results.rglob("r*.h5"))) < 5:
        time.sleep(0.2)
    assert len(_pgroup(proc.pid)) >= 3, "workers did not start"
    if sig == "SIGINT":
        os.killpg(proc.pid, signal.SIGINT)
    else:
        os.kill(proc.pid, getattr(signal, sig))
    rc = proc.wait(timeout=60)
    err = proc.stderr.read() if sig != "SIGKILL" else ""
    deadline = time.time() + 10
    while time.time() < deadline and _pgroup(proc.pid):
        time.sleep(0.2)
    assert not _pgroup(proc.pid), f"workers left after {sig}"
    if sig != "SIGKILL":
        assert rc == {"SIGINT": 130, "SIGTERM": 143}[sig]
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert len(lines) == 1 and "interrupted" in lines[0], err
        assert not (out / LOCK).exists()
    done = len(list(results.rglob("r*.h5")))
    assert 5 <= done < 150
    if sig == "SIGKILL":  # the hardest case: the same command finishes the run
        r = subprocess.run(cmd, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        assert "150/150 tasks done" in r.stdout
