"""Files written so that nothing half-written is ever seen, and content hashes.

Every writer of bayeswl (catalogues, result files, the run store, fingerprints) writes to a
temporary sibling ``.NAME.PID.tmp`` and renames it over the target (atomic on POSIX), so a crash
at any moment leaves the old file or the new one. The PID in the name says which process owns
a temporary, so cleaning up removes only those whose process is gone.
"""

from __future__ import annotations

import hashlib
import os
import re
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

_TMP = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)\.tmp$")


def temporary_sibling(path: Path) -> Path:
    """``.NAME.PID.tmp`` beside ``path``."""
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path to write; on success it replaces ``path``, on error it goes."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_sibling(path)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text_atomic(path: str | Path, text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def write_atomic(path: str | Path, writer: Callable[[Path], None]) -> Path:
    """``writer(tmp)`` then rename: for writers that take a path (h5py, astropy)."""
    with atomic_path(path) as tmp:
        writer(tmp)
    return Path(path)


def pid_alive(pid) -> bool:
    """Whether process ``pid`` exists on this host (False for a missing or malformed pid)."""
    try:
        os.kill(int(pid), 0)
    except (ProcessLookupError, TypeError, ValueError):
        return False
    except PermissionError:  # someone else's live process
        return True
    return True


def stale_temporaries(root: Path, *, names: Callable[[str], bool] = lambda n: True) -> list[Path]:
    """bayeswl temporaries under ``root`` whose writing process is gone and whose target name
    passes ``names`` (a user's own ``.x.tmp`` files do not match the pattern)."""
    out = []
    for p in Path(root).rglob(".*.tmp"):
        m = _TMP.match(p.name)
        if m and names(m["name"]) and not pid_alive(m["pid"]):
            out.append(p)
    return out


def file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def sha256_of(*parts: bytes | str) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(p.encode() if isinstance(p, str) else p)
        h.update(b"\0")
    return h.hexdigest()
