"""``bayeswl bulleticity CLUSTERS.yaml --out DIR``: fit every cluster, measure and stack b.

Each cluster is one task of the batch machinery (local pool or Dask, resumable, failures
recorded); the driver reads and projects the catalogues, workers only fit. The report is written
to ``DIR/report`` (``bulleticity.md``, ``bulleticity.json``, ``bulleticity.png`` and ``.pdf``).
"""

from __future__ import annotations

import json
import os
import sys
from datetime import UTC, datetime
from pathlib import Path

import yaml

from ..analysis.bulleticity import measure, stack
from ..batch.driver import run_tasks
from ..batch.store import RunStore
from ..batch.tasks import execute_observed
from ..errors import BayeswlInputError
from ..fit import catalogue_data_sha256
from ..report.bulleticity import write_bulleticity_report
from ..results import load_result
from .clusters import Cluster, load_clusters


def _key(c: Cluster) -> str:
    return f"{c.name}/data/{c.name}_model/r0000"


def _payload(c: Cluster, nlive: int | None) -> dict:
    model = c.model_dict()
    table = c.read_catalogue()
    peaks = c.peak_positions()
    return {
        "key": _key(c),
        "table": table,
        "model": model,
        "model_text": yaml.safe_dump(model, sort_keys=False),
        "seed": c.seed,
        "nlive": nlive,
        "extra": {
            "cluster": c.name,
            "peaks_json": json.dumps(peaks),
            "z_lens": c.z_lens,
            "centre_ra": float(c.centre.ra.deg),
            "centre_dec": float(c.centre.dec.deg),
            "catalogue_path": str(c.catalogue),
        },
    }


def _set_aside_if_changed(store: RunStore, key: str, c: Cluster, nlive: int | None) -> None:
    """A cluster fitted before whose catalogue (its galaxies), model or live-point count has
    changed since: its old result moves to ``superseded/TIME/`` (kept, never deleted) and the
    cluster is fitted again, said in one line."""
    path = store.result_path(key)
    if not path.exists():
        return
    try:
        old = load_result(path)
    except BayeswlInputError:
        return  # damaged: the batch machinery moves it aside and refits it
    changed = []
    if old.attrs.get("catalogue_data_sha256") != catalogue_data_sha256(c.read_catalogue()):
        changed.append("catalogue")
    if old.provenance.get("model_yaml") != yaml.safe_dump(c.model_dict(), sort_keys=False):
        changed.append("model")
    sampler = json.loads(old.provenance.get("sampler_json") or "{}")
    if nlive is not None and sampler.get("nlive") != nlive:
        changed.append("--nlive")
    if not changed:
        return
    dest = store.root / "superseded" / datetime.now(UTC).strftime("%Y%m%dT%H%M%S") / f"{key}.h5"
    dest.parent.mkdir(parents=True, exist_ok=True)
    os.replace(path, dest)
    print(f"bayeswl: cluster {c.name}: {', '.join(changed)} changed since its fit; fitting it "
          f"again (old result in {dest})", file=sys.stderr)  # fmt: skip


def run_bulleticity(
    path: Path, out: Path, *, workers=None, dask=None, scheduler=None, nlive=None, progress=None
) -> dict:
    clusters, text = load_clusters(path)
    store = RunStore(out)
    store.open(text, str(path))
    by_key = {_key(c): c for c in clusters}
    with store.locked():
        for k, c in by_key.items():
            _set_aside_if_changed(store, k, c, nlive)
    summary = run_tasks(
        store,
        list(by_key),
        execute_observed,
        lambda k: _payload(by_key[k], nlive),
        workers=workers,
        dask=dask,
        scheduler=scheduler,
        progress=progress,
        desc="bulleticity",
    )
    rows = []
    for k in by_key:
        if store.is_done(k):
            rows += measure(load_result(store.result_path(k)))
    result = {
        "fits": summary,
        "subhalos": rows,
        "stack": {e: stack(rows, estimator=e) for e in ("ml", "mean")} if rows else {},
    }
    write_bulleticity_report(result, out / "report")
    return result
