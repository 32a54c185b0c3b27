"""What field and model files share: numbers that are not booleans, the strict frozen base
model, and a halo entry's name, profile and parameter names (``concentration`` = ``c200``)."""

from __future__ import annotations

import re
from typing import Annotated, Any

import numpy as np
from pydantic import (
    AllowInfNan,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
)

from ..errors import SEED_MAX, BayeswlInputError
from ..profiles import get_profile
from .yaml_io import require_mapping


def _not_bool(v):
    """YAML's ``true``/``yes`` are booleans: not taken as 1 where a number is asked for."""
    if isinstance(v, bool | np.bool_):
        raise ValueError(f"expected a number, not the boolean {v}")
    return v


#: an integer that is not a boolean
Int = Annotated[int, BeforeValidator(_not_bool)]
#: a finite float that is not a boolean (no inf, no nan)
Float = Annotated[float, BeforeValidator(_not_bool), AllowInfNan(False)]
#: a seed: 0 <= seed <= SEED_MAX
Seed = Annotated[int, BeforeValidator(_not_bool), Field(ge=0, le=SEED_MAX)]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


_PARAM_UNITS_ALIAS = {"concentration": "c200"}


#: halo names: they make parameter names ``halo.param``, HDF5 attributes and report labels
_HALO_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,31}")


def halo_entry(name: str, spec: Any, *, source: str):
    """The key prefix, the mapping and the registered profile of one halo entry."""
    if not isinstance(name, str) or not _HALO_NAME.fullmatch(name):
        raise BayeswlInputError(
            "a halo name must be a letter, then letters, digits or _ (at most 32; it names "
            "parameters halo.param)",
            source=source,
            key="halos",
            value=name,
        )
    key = f"halos.{name}"
    spec = require_mapping(spec, source=source, key=key)
    if "profile" not in spec:
        raise BayeswlInputError("missing key", source=source, key=f"{key}.profile")
    try:
        profile = get_profile(spec["profile"])
    except BayeswlInputError:
        raise BayeswlInputError(
            "unknown profile", source=source, key=f"{key}.profile", value=spec["profile"]
        ) from None
    return key, spec, profile


def param_name(profile, k: str, raw: object, *, source: str, key: str) -> str:
    """The profile parameter a YAML key names (``concentration`` = ``c200``), or an error."""
    pname = _PARAM_UNITS_ALIAS.get(k, k)
    if pname not in profile.params:
        raise BayeswlInputError(
            f"unknown parameter for profile {profile.name} (has {', '.join(profile.params)})",
            source=source,
            key=f"{key}.{k}",
            value=raw,
        )
    return pname
