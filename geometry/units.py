"""Quantities with unit suffixes for the command line: ``10mm``, ``0.5N``, ``2e-3``.

Plain numbers are SI. Only the suffixes that make sense for the expected
unit are accepted, so ``--disp 2N`` is an error, not a surprise.
"""

from __future__ import annotations

import math
import re

__all__ = ["parse_quantity", "QuantityError"]


class QuantityError(ValueError):
    """A value that is not a number of the expected unit."""


_SCALE = {
    "m": {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6},
    "N": {"N": 1.0, "mN": 1e-3, "kN": 1e3},
    "Pa": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "GPa": 1e9},
    "rad": {"rad": 1.0, "deg": math.pi / 180},
}
_PATTERN = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([A-Za-zµ]*)\s*$")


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
            raise QuantityError(f"{name}: {text!r} is not a number with an optional unit ({unit})")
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
