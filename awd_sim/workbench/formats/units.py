"""Unit conversion of measured channels to the canonical SI units, through pint (no hand-written factors).

A channel logged in ``unit`` is converted as ``y_SI = (y [unit] * scale + offset).to(SI unit of the signal)``, with
``scale`` and ``offset`` pint quantities (``1/16.88``, ``1/(0.35 m)``, ``-1``, ``0.5 deg``); an offset without a unit
is in the signal's SI unit. Angles are
dimensionless in pint, so ``deg -> rad``, ``rpm -> rad/s`` and ``km/h / m -> rad/s`` convert; a mismatch of
dimensions is an error. ``g`` is pint's gram; for an acceleration it is read as the standard gravity ``g_0``.
"""

from __future__ import annotations

import functools
from typing import Any

__all__ = ["registry", "quantity", "linear_conversion", "UnitProblem"]


class UnitProblem(ValueError):
    """A unit text pint cannot parse, or quantities of incompatible dimensions (message says which)."""


@functools.cache
def registry() -> Any:
    """The one pint UnitRegistry (imported on first use: pint takes ~0.7 s to load)."""
    import pint

    try:  # parsed definitions cached on disk (flexcache, the user's cache folder): 0.4 s -> 0.03 s
        return pint.UnitRegistry(cache_folder=":auto:")
    except OSError:  # no writable cache folder
        return pint.UnitRegistry()


def quantity(text: str | float | int, what: str) -> Any:
    """``text`` as a pint quantity (a number is dimensionless); ``what`` names it in the error."""
    ureg = registry()
    if isinstance(text, bool):
        raise UnitProblem(f"{what}: expected a number or a quantity such as '1/16.88' or '1/(0.35 m)', got {text!r}")
    if isinstance(text, int | float):
        return ureg.Quantity(float(text), "")
    try:
        q = ureg.parse_expression(str(text).strip())
    except Exception as e:  # pint raises several types (UndefinedUnitError, DefinitionSyntaxError, TokenError...)
        raise UnitProblem(f"{what}: {text!r} is not a unit or quantity pint knows ({type(e).__name__})") from None
    return q if hasattr(q, "to") else ureg.Quantity(float(q), "")


def linear_conversion(unit: str, scale: Any, offset: Any, target: str, what: str) -> tuple[float, float]:
    """``(a, b)`` with ``y_SI = a * y + b`` for a channel in ``unit`` (module doc); ``target`` the SI unit."""
    ureg = registry()
    src = quantity(unit, f"{what}.unit")
    tgt = ureg.parse_units(target if target != "1" else "")
    if not (src * scale).check(tgt) and src.units == ureg.gram and ureg.Quantity(1, "g_0").check(tgt):
        src = ureg.Quantity(float(src.magnitude), "g_0")
    try:
        a = float((src * scale).to(tgt).magnitude)
        b = float(offset.to("").magnitude if offset.dimensionless else offset.to(tgt).magnitude)
    except Exception as e:  # DimensionalityError
        raise UnitProblem(
            f"{what}: {unit!r} times scale {scale:~P} is not convertible to {target!r}"
            + (f" nor offset {offset:~P}" if not offset.check(tgt) else "")
            + f" ({type(e).__name__})"
        ) from None
    return a, b
