"""The run directory: one result file per task, written atomically by the driver alone.

Layout under DIR::

    run.yaml                    the run file as given, with bayeswl version and time (manifest)
    tasks.json                  every task key ever asked for in DIR (union over invocations)
    results/<config>/<mass>/<model>/rNNNN.h5   one result file per finished task
    failed/<key>.json           error and traceback of the last failure of a task
    catalogues/<config>/<mass>/rNNNN.h5        only with --keep-catalogues

A task is done exactly when its result file exists; files appear by atomic rename, so killing
the driver or a worker at any moment leaves only complete files (stray temporaries are removed
on the next start), and rerunning the same command completes the run with each task once.
"""

from __future__ import annotations

import json
import os
import time
from datetime import UTC, datetime
from pathlib import Path

import yaml

from .. import __version__
from ..errors import BayeswlInputError

MANIFEST = "run.yaml"


def _atomic_write_text(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


class RunStore:
    def __init__(self, root: Path):
        self.root = Path(root)

    # -- paths ---------------------------------------------------------------------------------
    def result_path(self, key: str) -> Path:
        return self.root / "results" / f"{key}.h5"

    def failure_path(self, key: str) -> Path:
        return self.root / "failed" / (key.replace("/", "__") + ".json")

    def catalogue_path(self, catalogue_key: str) -> Path:
        return self.root / "catalogues" / f"{catalogue_key}.h5"

    # -- lifecycle -----------------------------------------------------------------------------
    def open(self, run_text: str, source: str) -> None:
        """Create DIR or check that it holds the same run; remove stray temporaries."""
        man = self.root / MANIFEST
        if man.exists():
            old = yaml.safe_load(man.read_text()) or {}
            if old.get("run_yaml") != run_text:
                raise BayeswlInputError(
                    "the directory holds a different run; use a new --out",
                    source=str(self.root),
                    key=MANIFEST,
                    value=source,
                )
        else:
            _atomic_write_text(
                man,
                yaml.safe_dump(
                    {
                        "run_file": source,
                        "bayeswl_version": __version__,
                        "created": datetime.now(UTC).isoformat(timespec="seconds"),
                        "run_yaml": run_text,
                    },
                    sort_keys=False,
                ),
            )
        for tmp in self.root.rglob(".*.tmp"):
            tmp.unlink(missing_ok=True)

    def register_tasks(self, keys: list[str]) -> None:
        path = self.root / "tasks.json"
        known = set(json.loads(path.read_text())) if path.exists() else set()
        _atomic_write_text(path, json.dumps(sorted(known | set(keys))))

    def all_tasks(self) -> list[str]:
        path = self.root / "tasks.json"
        return json.loads(path.read_text()) if path.exists() else []

    # -- state ---------------------------------------------------------------------------------
    def is_done(self, key: str) -> bool:
        return self.result_path(key).exists()

    def record_failure(self, key: str, error: str, tb: str) -> None:
        _atomic_write_text(
            self.failure_path(key),
            json.dumps(
                {
                    "key": key,
                    "error": error,
                    "traceback": tb,
                    "time": datetime.now(UTC).isoformat(timespec="seconds"),
                },
                indent=1,
            ),
        )

    def clear_failure(self, key: str) -> None:
        self.failure_path(key).unlink(missing_ok=True)

    def done_keys(self) -> list[str]:
        base = self.root / "results"
        return sorted(str(p.relative_to(base).with_suffix("")) for p in base.rglob("r*.h5"))

    def failed_keys(self) -> list[str]:
        base = self.root / "failed"
        if not base.exists():
            return []
        return sorted(
            p.stem.replace("__", "/")
            for p in base.glob("*.json")
            if not self.is_done(p.stem.replace("__", "/"))
        )

    def results_by_catalogue(self) -> dict[str, dict[str, Path]]:
        """{catalogue key: {model: result path}} for finished tasks."""
        out: dict[str, dict[str, Path]] = {}
        for key in self.done_keys():
            config, mass, model, real = key.split("/")
            out.setdefault(f"{config}/{mass}/{real}", {})[model] = self.result_path(key)
        return out

    def status(self) -> dict:
        total = self.all_tasks()
        done = set(self.done_keys())
        failed = self.failed_keys()
        times = sorted(self.result_path(k).stat().st_mtime for k in done)
        eta = None
        remaining = len(set(total) - done)
        if len(times) >= 2 and remaining and time.time() - times[-1] < 3600:
            recent = times[-min(len(times), 50) :]
            rate = (len(recent) - 1) / max(recent[-1] - recent[0], 1e-9)
            eta = remaining / rate
        return {
            "total": len(total),
            "done": len(done & set(total)) if total else len(done),
            "failed": len(failed),
            "remaining": remaining,
            "eta_s": eta,
            "failed_keys": failed,
        }

    def status_line(self) -> str:
        if not (self.root / MANIFEST).exists():
            raise BayeswlInputError("not a bayeswl run directory", source=str(self.root))
        s = self.status()
        eta = "" if s["eta_s"] is None else f", ETA {s['eta_s'] / 60:.1f} min"
        state = "finished" if s["remaining"] == 0 else "in progress or interrupted"
        return (
            f"{self.root}: {s['done']}/{s['total']} tasks done, {s['failed']} failed, "
            f"{s['remaining']} remaining ({state}){eta}"
        )
