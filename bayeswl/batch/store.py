"""The run directory: one result file per task, written atomically by the driver alone.

Layout under DIR::

    run.yaml                    the run file as given, with bayeswl version and time (manifest)
    tasks.json                  every task key ever asked for in DIR (union over invocations)
    results/<config>/<mass>/<model>/rNNNN.h5   one result file per finished task
    failed/<key>.json           error and traceback of the last failure of a task
    catalogues/<config>/<mass>/rNNNN.h5        only with --keep-catalogues

A task is done exactly when its result file exists, is readable and says ``complete``; files
appear by atomic rename, so killing the driver or a worker at any moment leaves only complete
files, and rerunning the same command completes the run with each task once. A result that is
damaged later (truncated, overwritten) is moved to ``damaged/`` on the next start and its task
redone. Temporaries are removed on the next start only if they are bayeswl's own and their
writing process is gone. One driver at a time: ``run.lock`` names the holder (pid, host, start);
a second driver gets a one-line error, and a lock whose process is gone (SIGKILL) is taken over.
"""

from __future__ import annotations

import json
import os
import socket
import time
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path

import yaml

from .. import __version__
from ..errors import BayeswlInputError
from ..fileio import pid_alive, stale_temporaries, write_text_atomic

MANIFEST = "run.yaml"
LOCK = "run.lock"


def _read_lock(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def result_is_sound(path: Path) -> bool:
    """A result file that h5py opens and whose ``complete`` flag is set."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            return bool(f.attrs.get("complete", False)) and "samples" in f
    except (OSError, ValueError, KeyError):
        return False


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
    def open(
        self, run_text: str, source: str, *, inputs: dict | None = None, restart: bool = False
    ) -> None:
        """Create DIR or check that it holds the same study; remove stale temporaries.

        ``inputs`` maps each part of the study's effective inputs (the field of each
        configuration, each resolved model, the seed, --nlive, ...) to a hash. A rerun whose
        parts differ from the stored ones where both have them is refused, naming them, unless
        ``restart``, which moves the old results aside to ``superseded/TIME/`` (never deletes);
        new parts (more configurations, masses, realisations, models) extend the study. Without
        ``inputs`` (real-data runs) the run text must be the same.
        """
        man = self.root / MANIFEST
        try:
            old = (yaml.safe_load(man.read_text()) or {}) if man.exists() else None
        except (yaml.YAMLError, UnicodeDecodeError):
            old = "unreadable"
        if old is not None and not isinstance(old, dict):
            raise BayeswlInputError("not a bayeswl run manifest; use a new --out", source=str(man))
        if old is not None:
            if inputs is None or "inputs" not in old:
                changed = [] if old.get("run_yaml") == run_text else ["the run file"]
            else:
                prev = old["inputs"]
                changed = [k for k in inputs if k in prev and prev[k] != inputs[k]]
            if changed and not restart:
                raise BayeswlInputError(
                    "the directory holds a different run (changed: " + ", ".join(changed)
                    + "); use a new --out, or --restart to set the old results aside",
                    source=str(self.root),
                    key=MANIFEST,
                    value=source,
                )  # fmt: skip
            if changed:
                self._supersede()
                old = None
            else:
                inputs = {**old.get("inputs", {}), **(inputs or {})}
        if old is None or inputs is not None:
            write_text_atomic(
                man,
                yaml.safe_dump(
                    {
                        "run_file": source,
                        "bayeswl_version": __version__,
                        "created": (old or {}).get("created")
                        or datetime.now(UTC).isoformat(timespec="seconds"),
                        "run_yaml": run_text,
                        **({"inputs": inputs} if inputs is not None else {}),
                    },
                    sort_keys=False,
                ),
            )
        for tmp in stale_temporaries(self.root):
            tmp.unlink(missing_ok=True)

    def _supersede(self) -> None:
        dest = self.root / "superseded" / datetime.now(UTC).strftime("%Y%m%dT%H%M%S")
        dest.mkdir(parents=True, exist_ok=True)
        for name in (MANIFEST, "tasks.json", "results", "failed", "catalogues", "damaged"):
            if (self.root / name).exists():
                os.replace(self.root / name, dest / name)

    @contextmanager
    def locked(self):
        """Hold ``run.lock`` for the duration (see the module docstring); re-entrant."""
        if getattr(self, "_lock_depth", 0):
            self._lock_depth += 1
            try:
                yield
            finally:
                self._lock_depth -= 1
            return
        self.root.mkdir(parents=True, exist_ok=True)
        lock = self.root / LOCK
        me = {"pid": os.getpid(), "host": socket.gethostname(),
              "started": datetime.now(UTC).isoformat(timespec="seconds")}  # fmt: skip
        for _ in range(2):
            try:
                fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                holder = _read_lock(lock)
                remote = bool(holder) and holder.get("host") != me["host"]
                if holder and (remote or pid_alive(holder.get("pid"))):
                    raise BayeswlInputError(
                        f"another bayeswl driver holds this run (pid {holder.get('pid')} on "
                        f"{holder.get('host')} since {holder.get('started')})"
                        + (f"; remove {LOCK} once it is gone" if remote else ""),
                        source=str(self.root),
                        key=LOCK,
                    ) from None
                lock.unlink(missing_ok=True)  # stale: its process is gone
                continue
            with os.fdopen(fd, "w") as fh:
                json.dump(me, fh)
            break
        self._lock_depth = 1
        try:
            yield
        finally:
            self._lock_depth = 0
            if (_read_lock(lock) or {}).get("pid") == me["pid"]:
                lock.unlink(missing_ok=True)

    def register_tasks(self, keys: list[str]) -> None:
        path = self.root / "tasks.json"
        known = set(json.loads(path.read_text())) if path.exists() else set()
        write_text_atomic(path, json.dumps(sorted(known | set(keys))))

    def all_tasks(self) -> list[str]:
        path = self.root / "tasks.json"
        return json.loads(path.read_text()) if path.exists() else []

    # -- state ---------------------------------------------------------------------------------
    def is_done(self, key: str) -> bool:
        return self.result_path(key).exists()

    def verify(self, key: str) -> bool:
        """Whether ``key`` is done with a sound result; a damaged one is moved to ``damaged/``
        (kept for inspection, never deleted) so that the task is redone."""
        path = self.result_path(key)
        if not path.exists():
            return False
        if result_is_sound(path):
            return True
        dest = self.root / "damaged" / f"{key}.{int(time.time())}.h5"
        dest.parent.mkdir(parents=True, exist_ok=True)
        os.replace(path, dest)
        return False

    def record_failure(self, key: str, error: str, tb: str) -> None:
        write_text_atomic(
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
        remaining = len(set(total) - done - set(failed))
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
        if s["remaining"]:
            state = "in progress or interrupted"
        else:
            state = "finished" if not s["failed"] else "finished with failures; rerun to retry"
        return (
            f"{self.root}: {s['done']}/{s['total']} tasks done, {s['failed']} failed, "
            f"{s['remaining']} not yet run ({state}){eta}"
        )
