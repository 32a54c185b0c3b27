"""Checkpoints that cannot carry someone else's code: pickles signed with a key of this user.

dynesty saves and restores its sampler with ``pickle``, and unpickling runs whatever code the
file names. So bayeswl signs every checkpoint it writes with an HMAC-SHA256 under a per-user
key kept *outside* the output folder, and verifies the signature before a single byte is
unpickled: anyone who can write to the output folder but cannot read the key cannot make
bayeswl run code on resume.

The key is 32 random bytes in ``$BAYESWL_KEY_FILE``, or else
``$XDG_CONFIG_HOME/bayeswl/checkpoint.key`` (``~/.config/bayeswl/checkpoint.key``), created
on first use readable by its owner only (mode 0600); a key file that others can read or write
is refused. The signature also covers a *tag* (the fit's fingerprint), so a signed checkpoint
of one fit does not verify as the checkpoint of another.

File layout: ``MAGIC`` (16 bytes), the 32-byte signature, the pickle.
"""

from __future__ import annotations

import contextlib
import contextvars
import hashlib
import hmac
import os
import pickle
import secrets
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from .errors import BayeswlInputError

MAGIC = b"bayeswl-ckpt-v1\n"
_SIG = hashlib.sha256().digest_size

#: the tag of the checkpoint being written or read in this thread (see :func:`signing`)
_TAG: contextvars.ContextVar[bytes | None] = contextvars.ContextVar("ckpt_tag", default=None)


def key_path() -> Path:
    """Where this user's checkpoint key lives (not created here)."""
    explicit = os.environ.get("BAYESWL_KEY_FILE")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config"
    return Path(base) / "bayeswl" / "checkpoint.key"


def user_key() -> bytes:
    """This user's checkpoint key, created (0600, atomically) if there is none yet."""
    path = key_path()
    try:
        path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        pass
    except OSError as exc:
        raise BayeswlInputError(
            f"cannot create the checkpoint key ({exc.strerror}); set BAYESWL_KEY_FILE to a "
            "writable path outside the output folder",
            source=str(path),
        ) from None
    else:
        with os.fdopen(fd, "wb") as fh:
            fh.write(secrets.token_bytes(32))
    try:
        st = os.stat(path)
        if not stat.S_ISREG(st.st_mode) or st.st_mode & 0o077 or st.st_uid != os.getuid():
            raise BayeswlInputError(
                "the checkpoint key must be a regular file of this user, mode 0600 "
                f"(it is {stat.filemode(st.st_mode)})",
                source=str(path),
            )
        key = path.read_bytes()
    except OSError as exc:
        raise BayeswlInputError(
            f"checkpoint key unreadable ({exc.strerror})", source=str(path)
        ) from None
    if len(key) < 32:
        raise BayeswlInputError("checkpoint key shorter than 32 bytes", source=str(path))
    return key


def _signature(key: bytes, tag: bytes, payload: bytes) -> bytes:
    return hmac.new(key, len(tag).to_bytes(8, "big") + tag + payload, hashlib.sha256).digest()


class SignedPickle:
    """A stand-in for the ``pickle`` module (``dump``, ``load``, ``PickleError``): inside
    :func:`signing` it signs what it writes and unpickles only what verifies; outside (dynesty
    used directly by someone else in this process) it is plain ``pickle``."""

    PickleError = pickle.PickleError

    @staticmethod
    def dump(obj: Any, fh: IO[bytes]) -> None:
        tag = _TAG.get()
        if tag is None:
            pickle.dump(obj, fh)
            return
        payload = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
        fh.write(MAGIC + _signature(user_key(), tag, payload) + payload)

    @staticmethod
    def load(fh: IO[bytes]) -> Any:
        tag = _TAG.get()
        if tag is None:
            return pickle.load(fh)
        name = getattr(fh, "name", "<checkpoint>")
        data = fh.read()
        n = len(MAGIC)
        head, sig, payload = data[:n], data[n : n + _SIG], data[n + _SIG :]
        if head != MAGIC:
            raise BayeswlInputError(
                "not a signed bayeswl checkpoint; not unpickling it: rerun without --resume",
                source=str(name),
            )
        if not hmac.compare_digest(sig, _signature(user_key(), tag, payload)):
            raise BayeswlInputError(
                "checkpoint signature does not verify with this user's key (written by someone "
                "else, edited, or of another fit); not unpickling it: rerun without --resume",
                source=str(name),
            )
        return pickle.loads(payload)


@contextlib.contextmanager
def signing(module: Any, tag: str) -> Iterator[None]:
    """Checkpoints that ``module`` (``dynesty.utils``: its ``pickle_module`` is the documented
    place to replace its pickler) writes or reads in this block are signed with ``tag``.

    :class:`SignedPickle` stays installed afterwards (it is plain pickle outside a block), so
    blocks in several threads cannot undo each other's.
    """
    if not hasattr(module, "pickle_module"):  # a dynesty that no longer reads it
        raise RuntimeError(f"{module.__name__} has no pickle_module: checkpoints cannot be signed")
    module.pickle_module = SignedPickle
    token = _TAG.set(tag.encode())
    try:
        yield
    finally:
        _TAG.reset(token)
