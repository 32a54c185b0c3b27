"""Reading YAML files for bayeswl: size and file-type checks, duplicate keys refused, prior
calls split over lines joined, deep merge of overrides, and pydantic errors translated into
one-line :class:`~bayeswl.errors.BayeswlInputError` messages naming the file, key and value."""

from __future__ import annotations

import copy
import os
import stat
from pathlib import Path
from typing import Any

import yaml
from pydantic import (
    BaseModel,
    TypeAdapter,
    ValidationError,
)

from ..errors import BayeswlInputError
from ..fileio import check_expanded_size

#: the largest YAML file read (models, fields, runs, cluster files are a few kB)
MAX_YAML_BYTES = 1 << 20

# --------------------------------------------------------------------------------------------
# reading
# --------------------------------------------------------------------------------------------


def read_yaml(path: str | Path) -> dict:
    """A YAML mapping from ``path``; a missing file, bad syntax or non-mapping is one error line."""
    p = Path(path)
    try:
        st = os.stat(p)
    except OSError as exc:
        raise BayeswlInputError(f"cannot read: {exc.strerror}", source=str(p)) from None
    if not stat.S_ISREG(st.st_mode):
        raise BayeswlInputError("not a regular file", source=str(p))
    if st.st_size > MAX_YAML_BYTES:
        raise BayeswlInputError(
            f"{st.st_size} bytes: a YAML input is at most {MAX_YAML_BYTES}", source=str(p)
        )
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise BayeswlInputError(
            f"not UTF-8 text (byte {exc.start}: {exc.object[exc.start : exc.start + 1]!r})",
            source=str(p),
        ) from None
    except OSError as exc:
        raise BayeswlInputError(f"cannot read: {exc.strerror}", source=str(p)) from None
    return parse_yaml_text(text, source=str(p))


class _UniqueKeyLoader(yaml.SafeLoader):
    """yaml's safe loader, refusing a mapping that repeats a key (YAML says keys are unique;
    PyYAML would silently keep the last, e.g. drop the first of two halos of one name), and
    reading flow-style priors: in ``{x: gaussian(0, 30)}`` YAML splits the value at the comma
    into ``x: "gaussian(0"`` and a key ``"30)"`` without a value; such pieces are joined again."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode) and node.flow_style:
            node.value = _join_split_calls(node.value)
        seen = set()
        for key_node, _ in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                raise yaml.constructor.ConstructorError(
                    None, None, "a key must be a plain value, not a list or a mapping",
                    key_node.start_mark,
                )  # fmt: skip
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def _join_split_calls(pairs):
    """(key, value) nodes of a flow mapping with ``f(a, b)`` values re-joined (see above)."""
    out = []
    for k, v in pairs:
        prev = out[-1][1] if out else None
        if (
            isinstance(k, yaml.ScalarNode)
            and isinstance(v, yaml.ScalarNode)
            and v.tag.endswith(":null")
            and isinstance(prev, yaml.ScalarNode)
            and isinstance(prev.value, str)
            and prev.value.count("(") > prev.value.count(")")
        ):
            prev.value = f"{prev.value}, {k.value}"
            prev.tag = "tag:yaml.org,2002:str"
            continue
        out.append((k, v))
    return out


def parse_yaml_text(text: str, *, source: str) -> dict:
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise BayeswlInputError(f"malformed YAML: {where}{problem}", source=source) from None
    except RecursionError:
        raise BayeswlInputError("malformed YAML: nested too deeply", source=source) from None
    check_expanded_size(data, source=source)
    if not isinstance(data, dict):
        raise BayeswlInputError(
            "expected a YAML mapping at the top level", source=source, value=type(data).__name__
        )
    return data


def deep_merge(base: dict, over: dict) -> dict:
    """``base`` updated by ``over`` recursively; a ``None`` value in ``over`` deletes the key,
    and a mapping with ``replace: true`` replaces the mapping it meets instead of merging."""
    out = copy.deepcopy(base)
    for k, v in (over or {}).items():
        if v is None:
            out.pop(k, None)
        elif isinstance(v, dict) and isinstance(out.get(k), dict) and not v.get("replace"):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(
                {a: b for a, b in v.items() if a != "replace"} if isinstance(v, dict) else v
            )
    return out


def pydantic_validate(cls: type[BaseModel], data: Any, *, source: str, prefix: str):
    """``cls`` validated from ``data``; the first error as one :class:`BayeswlInputError` line."""
    try:
        return cls.model_validate(data if data is not None else {})
    except ValidationError as exc:
        raise _one_line(exc, cls, source=source, prefix=prefix) from None


def validate_value(type_: Any, value: Any, *, source: str, key: str):
    """``value`` validated as the (annotated) type ``type_``, e.g. a command-line value checked
    by the same rule as its key in a file; the first error as one line naming ``key``."""
    try:
        return TypeAdapter(type_).validate_python(value)
    except ValidationError as exc:
        raise _one_line(exc, None, source=source, prefix=key) from None


def _one_line(exc: ValidationError, cls: type[BaseModel] | None, *, source: str, prefix: str):
    err = exc.errors()[0]
    loc = ".".join(str(p) for p in (prefix, *err["loc"]) if p != "")
    msg = err["msg"].replace("Value error, ", "")
    if err["type"] == "extra_forbidden" and cls is not None:
        msg = f"unknown key (allowed: {', '.join(_fields_at(cls, err['loc'][:-1]))})"
    return BayeswlInputError(
        msg,
        source=source,
        key=loc,
        value=err.get("input") if err["type"] != "missing" else None,
    )


def _fields_at(cls: type[BaseModel], loc: tuple) -> list[str]:
    """The field names of the (nested) model at ``loc`` inside ``cls``, for error messages."""
    for part in loc:
        field = cls.model_fields.get(str(part))
        sub = getattr(field, "annotation", None) if field else None
        if not (isinstance(sub, type) and issubclass(sub, BaseModel)):
            break
        cls = sub
    return list(cls.model_fields)


def require_mapping(data: Any, *, source: str, key: str) -> dict:
    if not isinstance(data, dict):
        raise BayeswlInputError(
            "expected a mapping",
            source=source,
            key=key,
            value=data if data is None else type(data).__name__,
        )
    return data
