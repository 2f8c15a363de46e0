"""Quantities with unit suffixes for the command line: ``10mm``, ``0.5N``, ``2e-3``.

Plain numbers are SI. Only the suffixes that make sense for the expected
unit are accepted, so ``--disp 2N`` is an error, not a surprise.
"""

from __future__ import annotations

import math
import re

import numpy as np

from geometry.outputs import dumps_strict

__all__ = ["parse_quantity", "QuantityError", "finite_json", "dumps_json"]


class QuantityError(ValueError):
    """A value that is not a number of the expected unit."""


_SCALE = {
    "m": {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6},
    "N": {"N": 1.0, "mN": 1e-3, "kN": 1e3},
    "Pa": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "GPa": 1e9},
    "rad": {"rad": 1.0, "deg": math.pi / 180},
}
_EXAMPLE = {"m": "10mm", "N": "0.5N", "Pa": "20MPa", "rad": "5deg"}
_SPACED = re.compile(r"^\s*[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?\s+[A-Za-zµ]+\s*$")
_PATTERN = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)([A-Za-zµ]*)\s*$")


def parse_quantity(text: str | float, unit: str, name: str = "value") -> float:
    """Parse ``text`` as a quantity in ``unit`` ("m", "N", "Pa" or "rad"), returning SI.

    >>> parse_quantity("10mm", "m")
    0.01
    """
    if isinstance(text, (int, float)):
        value = float(text)
    else:
        match = _PATTERN.match(str(text))
        if not match:
            if _SPACED.match(str(text)):
                raise QuantityError(f"{name}: {text!r}: write the unit ({unit}) without a space, e.g. {_EXAMPLE[unit]}")
            raise QuantityError(f"{name}: {text!r} is not a number with an optional unit ({unit}), e.g. "
                                f"{_EXAMPLE[unit]}")
        number, suffix = match.groups()
        scales = _SCALE[unit]
        if suffix and suffix not in scales:
            raise QuantityError(
                f"{name}: unit {suffix!r} is not a unit of {unit}; use one of {', '.join(scales)} or a plain SI number"
            )
        value = float(number) * (scales[suffix] if suffix else 1.0)
    if not math.isfinite(value):
        raise QuantityError(f"{name} must be finite ({unit}), got {text!r}")
    return value


def finite_json(obj):
    """``obj`` with every non-finite float (NaN, ±inf) replaced by None and numpy values made plain.

    Dicts, lists, tuples and arrays are walked; the result is valid JSON
    (RFC 8259 has no NaN) with ``json.dumps(..., allow_nan=False)``.
    """
    if isinstance(obj, dict):
        return {k: finite_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_json(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return finite_json(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    return obj


def dumps_json(obj, **kw) -> str:
    """JSON text of ``obj`` with non-finite numbers as null: never ``NaN`` (``geometry.outputs.dumps_strict``)."""
    return dumps_strict(obj, **kw)
