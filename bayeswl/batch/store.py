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
writing process is gone. One driver at a time: the driver holds an exclusive ``flock`` on
``run.lock``, which names it (pid, host, start); a second driver gets a one-line error naming
the holder, and the kernel releases the lock of a process that dies (SIGKILL), so nothing stale
is ever taken over by guesswork.
"""

from __future__ import annotations

import fcntl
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
from ..fileio import safe_name, stale_temporaries, write_text_atomic

MANIFEST = "run.yaml"
LOCK = "run.lock"


def _read_lock(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def task_key(config: str, mass_label: str, model: str, realisation: int) -> str:
    """The key of a task, ``config/mass/model/rNNNN``: the one place its format is written (the
    result's path under ``results/`` and its name in tasks.json)."""
    return f"{config}/{mass_label}/{model}/r{realisation:04d}"


def catalogue_key(config: str, mass_label: str, realisation: int) -> str:
    """The key of a simulated catalogue, ``config/mass/rNNNN`` (shared by every model)."""
    return f"{config}/{mass_label}/r{realisation:04d}"


def split_task_key(key: str) -> tuple[str, str, str, str]:
    """(config, mass label, model, ``rNNNN``) of a :func:`task_key`."""
    config, mass, model, real = key.split("/")
    return config, mass, model, real


def catalogue_key_of(key: str) -> str:
    """The catalogue key of a task key: the task's less its model."""
    config, mass, _model, real = split_task_key(key)
    return f"{config}/{mass}/{real}"


def checked_key(key: object, root: Path | str = "") -> str:
    """A task or catalogue key (``a/b/c``) whose every part is a safe name
    (:func:`bayeswl.fileio.safe_name`), so that no key, from a run file or from a worker, makes
    a path outside the run directory."""
    if not isinstance(key, str) or not key:
        raise BayeswlInputError("a task key must be a non-empty string", source=str(root),
                                key="task", value=key)  # fmt: skip
    for part in key.split("/"):
        safe_name(part, source=str(root), key="task key")
    return key


def _acquire(lock: Path, *, source: str) -> int:
    """An open descriptor of ``lock`` holding an exclusive ``flock`` on it, or a one-line error
    naming the holder.

    The kernel releases a flock when its process dies (SIGKILL, segfault), so no stale lock
    needs taking over, and two drivers cannot both get in, whatever the timing. The holder
    deletes the file before releasing it; a process that opened the old file meanwhile gets a
    lock on a deleted file, which the inode check below notices (then it tries again).
    """
    for _ in range(100):
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            holder = _read_lock(lock) or {}
            raise BayeswlInputError(
                f"another bayeswl driver holds this run (pid {holder.get('pid', '?')} on "
                f"{holder.get('host', '?')} since {holder.get('started', '?')})",
                source=source,
                key=LOCK,
            ) from None
        try:
            same = os.stat(lock).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)
    raise BayeswlInputError("could not take the run lock", source=source, key=LOCK)


def result_is_sound(path: Path) -> bool:
    """A result file that reads in full, is ``complete`` (a boolean), has every dataset a
    reader needs and matches its content checksum (:func:`bayeswl.results.load_result`)."""
    from ..results import load_result

    try:
        load_result(path)
    except (BayeswlInputError, OSError, ValueError):
        return False
    return True


class RunStore:
    def __init__(self, root: Path):
        self.root = Path(root)

    # -- paths ---------------------------------------------------------------------------------
    def result_path(self, key: str) -> Path:
        return self.root / "results" / f"{checked_key(key, self.root)}.h5"

    def failure_path(self, key: str) -> Path:
        return self.root / "failed" / (checked_key(key, self.root).replace("/", "__") + ".json")

    def catalogue_path(self, catalogue_key: str) -> Path:
        return self.root / "catalogues" / f"{checked_key(catalogue_key, self.root)}.h5"

    def run_text(self) -> str:
        """The run file's text as the manifest stores it ("" when there is none yet)."""
        try:
            man = yaml.safe_load((self.root / MANIFEST).read_text()) or {}
        except (OSError, yaml.YAMLError, UnicodeDecodeError):
            return ""
        return str(man.get("run_yaml", "") or "") if isinstance(man, dict) else ""

    def run_config(self, text: str | None = None) -> dict:
        """The run file's mapping, from the manifest's copy of its text, or from ``text`` that
        :meth:`run_text` already gave ({} when unreadable)."""
        try:
            cfg = yaml.safe_load((self.run_text() if text is None else text) or "{}")
        except yaml.YAMLError:
            return {}
        return cfg if isinstance(cfg, dict) else {}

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
        fd = _acquire(lock, source=str(self.root))
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, json.dumps(me).encode(), 0)
            os.fsync(fd)
            self._lock_depth = 1
            try:
                yield
            finally:
                self._lock_depth = 0
                lock.unlink(missing_ok=True)  # while still holding it: see _acquire
        finally:
            os.close(fd)  # releases the flock

    def register_tasks(self, keys: list[str]) -> None:
        path = self.root / "tasks.json"
        write_text_atomic(path, json.dumps(sorted(set(self.all_tasks()) | set(keys))))

    def all_tasks(self) -> list[str]:
        """Every task key ever asked for in DIR; a damaged ``tasks.json`` is a one-line error."""
        path = self.root / "tasks.json"
        if not path.exists():
            return []
        try:
            keys = json.loads(path.read_text())
        except (OSError, ValueError):
            keys = None
        if not isinstance(keys, list) or not all(isinstance(k, str) for k in keys):
            raise BayeswlInputError(
                "damaged (not a JSON list of task keys); rerun the batch with --restart, or "
                "restore it",
                source=str(path),
            )
        return [checked_key(k, self.root) for k in keys]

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
            model = split_task_key(key)[2]
            out.setdefault(catalogue_key_of(key), {})[model] = self.result_path(key)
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
