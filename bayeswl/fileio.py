"""Files written so that nothing half-written is ever seen, and content hashes.

Every writer of bayeswl (catalogues, result files, the run store, fingerprints) writes to a
temporary sibling ``.NAME.PID.tmp`` and renames it over the target (atomic on POSIX), so a crash
at any moment leaves the old file or the new one. The PID in the name says which process owns
a temporary, so cleaning up removes only those whose process is gone.
"""

from __future__ import annotations

import errno
import hashlib
import os
import re
import shutil
import stat
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from .errors import BayeswlInputError

_TMP = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)\.tmp$")


def temporary_sibling(path: Path) -> Path:
    """``.NAME.PID.tmp`` beside ``path``."""
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


_SAFE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+-]{0,99}")


def safe_name(name: object, *, source: str | None, key: str) -> str:
    """A name that becomes a file or folder name (a configuration, model, cluster, task):
    letters, digits and ``. _ + -``, at most 100, not starting with a dot (no ``..``, no ``/``,
    no absolute path, no trailing newline)."""
    if not isinstance(name, str) or not _SAFE.fullmatch(name):
        raise BayeswlInputError(
            "a name must be letters, digits and . _ + -, not starting with . (it names a file "
            "or folder)",
            source=source,
            key=key,
            value=name,
        )
    return name


def check_output(
    path: str | Path, *, folder: bool = False, key: str = "--out", source: str = "command line"
) -> Path:
    """Refuse, in one line, an output that bayeswl must not write: ``path`` must be a regular
    file (``folder``: a directory) or not exist yet, and no folder above it may be a file.

    Everything bayeswl writes goes through :func:`atomic_path`, which checks the target again,
    so a device, a FIFO or a symlink is never renamed over (``--out /dev/null`` as root would
    otherwise replace the device)."""
    path = Path(path)
    try:
        st = os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):  # NotADirectory: a file above it, below
        st = None
    except OSError as exc:
        raise BayeswlInputError(f"cannot inspect ({exc.strerror})", source=source, key=key,
                                value=str(path)) from None  # fmt: skip
    if st is not None:
        ok = stat.S_ISDIR(st.st_mode) if folder else stat.S_ISREG(st.st_mode)
        if not ok:
            wanted = "a folder" if folder else "a regular file"
            raise BayeswlInputError(
                f"must be {wanted} or not exist yet (it is {_kind(st.st_mode)})",
                source=source, key=key, value=str(path),
            )  # fmt: skip
        return path
    for parent in path.absolute().parents:
        try:
            pst = os.stat(parent)
        except (FileNotFoundError, NotADirectoryError):
            continue
        if not stat.S_ISDIR(pst.st_mode):
            raise BayeswlInputError(
                f"{parent} is {_kind(pst.st_mode)}, not a folder", source=source, key=key,
                value=str(path),
            )  # fmt: skip
        break
    return path


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISLNK, "a symbolic link"), (stat.S_ISDIR, "a folder"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket"),
                       (stat.S_ISREG, "a regular file")):  # fmt: skip
        if test(mode):
            return name
    return "not a regular file"


#: free space kept beyond a writer's own estimate [bytes]
SPACE_MARGIN = 1 << 20


@contextmanager
def atomic_path(path: str | Path, *, size: int = 0) -> Iterator[Path]:
    """Yield a temporary path to write; on success it replaces ``path``, on error it goes.

    ``path`` must be a regular file or absent (:func:`check_output`), checked before and again
    just before the rename. ``size`` [bytes], a writer's estimate of the file: if the disk has
    less free space than that plus :data:`SPACE_MARGIN`, ENOSPC is raised before anything is
    written (h5py that runs into a full disk floods stderr and can crash the process)."""
    path = Path(path)
    check_output(path, key="output", source=str(path.parent))
    path.parent.mkdir(parents=True, exist_ok=True)
    if size:
        free = shutil.disk_usage(path.parent).free
        if free < size + SPACE_MARGIN:
            raise OSError(errno.ENOSPC, f"No space left on device ({free} bytes free, "
                          f"{size + SPACE_MARGIN} needed)", str(path))  # fmt: skip
    tmp = temporary_sibling(path)
    try:
        yield tmp
        check_output(path, key="output", source=str(path.parent))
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


#: nodes (mappings, lists, scalars) that data read from YAML or metadata may expand to
MAX_NODES = 200_000


def check_expanded_size(data: object, *, source: str, limit: int = MAX_NODES) -> None:
    """Refuse data whose full expansion exceeds ``limit`` nodes. YAML aliases share one object
    many times ("billion laughs": 9 aliases of 9 aliases ... of a short list); anything that
    later copies, dumps or walks it would build all of it. Sizes are counted per shared object
    once, without expanding anything."""
    sizes: dict[int, int] = {}

    def size(obj: object, depth: int) -> int:
        if depth > 100:
            raise BayeswlInputError("nested more than 100 levels deep", source=source)
        if not isinstance(obj, dict | list | tuple):
            return 1
        known = sizes.get(id(obj))
        if known is not None:
            return known
        items = [*obj.keys(), *obj.values()] if isinstance(obj, dict) else obj
        total = 1
        for item in items:
            total += size(item, depth + 1)
            if total > limit:
                raise BayeswlInputError(
                    f"expands to more than {limit} values (YAML aliases repeated within aliases?)",
                    source=source,
                )
        sizes[id(obj)] = total
        return total

    size(data, 0)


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
