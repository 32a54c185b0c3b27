"""One exception type for every bad input, so the CLI can print it as one line."""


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
