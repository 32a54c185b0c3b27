"""Validated YAML: fields (what to simulate) and models (what to fit) as typed objects.

Every input error is raised here as a :class:`~bayeswl.errors.BayeswlInputError` whose one-line
message names the file, the key and the value. Defaults follow CONVENTIONS.

* :mod:`.yaml_io`: reading YAML (size, duplicate keys, split prior calls), deep merge, pydantic
  errors as one-line messages;
* :mod:`.common`: typed numbers, the strict base model, a halo entry's profile and parameters;
* :mod:`.field`: :class:`FieldConfig` (what to simulate);
* :mod:`.model`: :class:`ModelConfig` (what to fit: priors, likelihood, sampler).
"""

from .common import Float, Int, Seed
from .field import (
    MAX_GALAXIES,
    ContaminantSpec,
    FieldConfig,
    GalaxySpec,
    HaloSpec,
    RedshiftSpec,
    SurveySpec,
    field_from_dict,
    load_field,
    parse_field_halo,
)
from .model import (
    LikelihoodSpec,
    ModelConfig,
    ModelHalo,
    NzSpec,
    SamplerSpec,
    fit_queue_to_live_set,
    load_model,
    model_from_dict,
    parse_model_halo,
    parse_prior_with_unit,
    queue_for_live_set,
)
from .yaml_io import (
    MAX_YAML_BYTES,
    deep_merge,
    parse_yaml_text,
    pydantic_validate,
    read_yaml,
    validate_value,
)

__all__ = [
    "ContaminantSpec",
    "FieldConfig",
    "Float",
    "GalaxySpec",
    "HaloSpec",
    "Int",
    "LikelihoodSpec",
    "MAX_GALAXIES",
    "MAX_YAML_BYTES",
    "ModelConfig",
    "ModelHalo",
    "NzSpec",
    "RedshiftSpec",
    "SamplerSpec",
    "Seed",
    "SurveySpec",
    "deep_merge",
    "field_from_dict",
    "fit_queue_to_live_set",
    "load_field",
    "load_model",
    "model_from_dict",
    "parse_field_halo",
    "parse_model_halo",
    "parse_prior_with_unit",
    "parse_yaml_text",
    "pydantic_validate",
    "queue_for_live_set",
    "read_yaml",
    "validate_value",
]
