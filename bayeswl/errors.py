"""One exception type for every bad input, so the CLI can print it as one line; and how a
SIGTERM reaches the code that must clean up."""

import threading

#: the largest seed anywhere (field, run, sampler, command line): result files and catalogues
#: store seeds as signed 64-bit integers, so a larger one could not be saved after a fit
SEED_MAX = 2**63 - 1


class BayeswlInputError(ValueError):
    """Bad user input: a malformed file, an unknown name, a value out of range.

    The message is a single line that names the file, the key and the value.
    """

    def __init__(
        self,
        message: str,
        *,
        source: str | None = None,
        key: str | None = None,
        value: object = None,
    ):
        parts = []
        if source:
            parts.append(str(source))
        if key:
            parts.append(key)
        prefix = ": ".join(parts)
        text = f"{prefix}: {message}" if prefix else message
        if value is not None:
            text += f" (got {value!r})"
        super().__init__(" ".join(text.split()))
        self.source, self.key, self.value = source, key, value
        self.message = message


class Terminated(BaseException):
    """SIGTERM, raised where the process is (as Ctrl-C raises KeyboardInterrupt), so that
    locks and temporaries are released on the way out."""


#: set by the command line's SIGTERM handler; loops check it too, because an exception raised
#: by a signal handler inside a C extension's callback (h5py's) can be swallowed there
TERMINATION = threading.Event()


def raise_if_terminated() -> None:
    if TERMINATION.is_set():
        raise Terminated
