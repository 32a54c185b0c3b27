"""Values with units in YAML: a bare number is in the default unit, a string carries its own.

``y: 49`` and ``y: "49 arcsec"`` and ``y: "0.8167 arcmin"`` are the same position; ``m200: 8e14``
and ``m200: "8e14 solMass"`` the same mass. A unit of the wrong kind is an error.
"""

from __future__ import annotations

import math

import astropy.units as u

from .errors import BayeswlInputError


def to_value(
    value: object, unit: str, *, key: str | None = None, source: str | None = None
) -> float:
    """``value`` as a float in ``unit`` ("" = dimensionless)."""
    if isinstance(value, bool) or value is None:
        raise BayeswlInputError(
            f"expected a number in {unit or 'dimensionless units'}",
            source=source,
            key=key,
            value=value,
        )
    if isinstance(value, int | float):
        out = float(value)
    elif isinstance(value, str) and is_plain_number(value):
        out = float(value)  # YAML 1.1 reads "8.0e14" (no exponent sign) as a string
    elif isinstance(value, str):
        try:
            q = u.Quantity(value)
        except (TypeError, ValueError):
            raise BayeswlInputError(
                f"not a number or a quantity in {unit or 'dimensionless'}",
                source=source,
                key=key,
                value=value,
            ) from None
        try:
            out = float(q.to_value(u.Unit(unit) if unit else u.dimensionless_unscaled))
        except u.UnitConversionError:
            raise BayeswlInputError(
                f"wrong unit, expected {unit or 'dimensionless'}",
                source=source,
                key=key,
                value=value,
            ) from None
    else:
        raise BayeswlInputError("expected a number", source=source, key=key, value=value)
    if not math.isfinite(out):
        raise BayeswlInputError("must be finite", source=source, key=key, value=value)
    return out


def is_plain_number(text: str) -> bool:
    """Whether ``text`` is a number that ``float`` reads (no unit)."""
    try:
        float(text)
    except ValueError:
        return False
    return True
