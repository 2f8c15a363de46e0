"""The Fin-Ray finger design: one frozen description in SI units.

Layout (docs/conventions.md): x to the right, y up. The front (contact) beam runs
along x = 0 from the base (0, 0) to the tip (0, H); the back beam from (W, 0)
to the tip. Crossbeam k (k = 1..n) leaves the front beam at y_k = k·H/(n+1)
and rises at the inclination angle ``alpha`` (0 = horizontal) until it meets
the back beam. Both base corners are clamped.

Glossary
--------
W, H        width at the base and height [m]
n           number of crossbeams [-]
b           out-of-plane width of every member [m]
h_*         in-plane thickness of the front, back and cross members [m]
E, nu       Young's modulus [Pa] and Poisson's ratio [-]
R_node      physical joint (node) radius [m]
alpha       crossbeam inclination [rad], positive rising from front to back
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from geometry.inputs import InputError, loads_json, read_text
from geometry.outputs import write_text

__all__ = ["DesignError", "FinRayDesign", "MAX_FORCE_EBH"]


class DesignError(ValueError):
    """An invalid finger design; the message names the field and its unit."""


#: More crossbeams than this would not leave room for joints of any realistic size (and would make
#: meshes of millions of elements): a bound on input, not on the model.
MAX_CROSSBEAMS = 100

#: The largest contact force either model accepts, as a multiple of E·b·h (h the thinnest wall): under
#: Hooke's law that force stretches the wall to twice its length, far beyond the strains the material
#: laws were made for (the largest forces of the paper's cases are below 0.2·E·b·h).
MAX_FORCE_EBH = 1.0

_UNITS = {
    "width": "m",
    "height": "m",
    "n_crossbeams": "-",
    "b": "m",
    "h_front": "m",
    "h_back": "m",
    "h_cross": "m",
    "E": "Pa",
    "nu": "-",
    "R_node": "m",
    "alpha": "rad",
}


#: The thinnest wall a design may have, as a fraction of its width (0.04 mm on the paper's 40 mm finger).
MIN_WALL_FRACTION = 1e-3


@dataclass(frozen=True)
class FinRayDesign:
    """A Fin-Ray finger. Defaults are the paper's Table I (force-estimation μ = 0.7).

    Parameters
    ----------
    width, height : float
        Base width W and height H [m] (Table I: 40 mm, 80 mm).
    n_crossbeams : int
        Number of crossbeams n; the contact nodes are labelled 1..n.
    b : float
        Out-of-plane width of every member [m] (Table I: 20 mm).
    h_front, h_back, h_cross : float
        In-plane thickness of the front beam, back beam and crossbeams [m]
        (Table I: 1 mm each).
    E : float
        Young's modulus [Pa] (Table I: 2e7 Pa).
    nu : float
        Poisson's ratio [-], used by the continuum reference and by the
        shear-flexible beam option.
    R_node : float
        Physical joint radius [m] (Table I: 0.75 mm).
    alpha : float
        Crossbeam inclination [rad]; 0 is horizontal.
    """

    width: float = 40e-3
    height: float = 80e-3
    n_crossbeams: int = 9
    b: float = 20e-3
    h_front: float = 1e-3
    h_back: float = 1e-3
    h_cross: float = 1e-3
    E: float = 2e7
    nu: float = 0.4
    R_node: float = 0.75e-3
    alpha: float = 0.0

    def __post_init__(self) -> None:
        for name, unit in _UNITS.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise DesignError(f"{name} must be a number in {unit}, got {value!r} (a {type(value).__name__})")
            if not math.isfinite(value):
                raise DesignError(f"{name} must be a finite number in {unit}, got {value!r}")
        for name in ("width", "height", "b", "h_front", "h_back", "h_cross", "E", "R_node"):
            value = getattr(self, name)
            if value <= 0:
                raise DesignError(f"{name} must be positive (in {_UNITS[name]}), got {value!r}")
        if not isinstance(self.n_crossbeams, (int, np.integer)):
            raise DesignError(f"n_crossbeams must be an integer (-), got {self.n_crossbeams!r}")
        if not 1 <= self.n_crossbeams <= MAX_CROSSBEAMS:
            raise DesignError(f"n_crossbeams must lie in 1..{MAX_CROSSBEAMS} (-), got {self.n_crossbeams}")
        if not (math.isfinite(self.nu) and -1.0 < self.nu < 0.5):
            raise DesignError(f"nu (Poisson's ratio, -) must lie in (-1, 0.5), got {self.nu!r}")
        if not (math.isfinite(self.alpha) and abs(self.alpha) < math.pi / 2):
            raise DesignError(f"alpha (crossbeam inclination, rad) must lie in (-pi/2, pi/2), got {self.alpha!r}")
        ends = self._crossbeam_ends_unchecked()
        for k, (x, y) in enumerate(ends, start=1):
            if not (0.0 < y < self.height):
                raise DesignError(
                    f"alpha = {self.alpha:.4g} rad: crossbeam {k} leaves the finger "
                    f"(it meets the back beam at y = {y * 1e3:.3f} mm, outside (0, {self.height * 1e3:.3f}) mm)"
                )
        for name in ("h_front", "h_back", "h_cross"):  # thinner than this no mesher resolves the wall
            if getattr(self, name) < self.width * MIN_WALL_FRACTION:
                raise DesignError(f"{name} = {getattr(self, name)!r} m is thinner than {MIN_WALL_FRACTION:g} of the "
                                  f"width ({self.width * MIN_WALL_FRACTION * 1e3:.3g} mm), the limit")
        gap = self.crossbeam_spacing * math.cos(self.alpha)
        for name in ("h_front", "h_back", "h_cross"):
            if getattr(self, name) >= gap:
                raise DesignError(
                    f"{name} = {getattr(self, name) * 1e3:.3f} mm is not smaller than the gap between "
                    f"crossbeams ({gap * 1e3:.3f} mm)"
                )
        if 2 * self.R_node >= gap:
            raise DesignError(
                f"R_node = {self.R_node * 1e3:.3f} mm: the joint discs (diameter {2e3 * self.R_node:.3f} mm) "
                f"do not fit between crossbeams ({gap * 1e3:.3f} mm)"
            )
        if self.h_front / 2 + self.h_back / 2 >= self.width:
            raise DesignError(f"width = {self.width * 1e3:.3f} mm is too small for the member thicknesses (m)")

    # ------------------------------------------------------------------ geometry
    @property
    def crossbeam_spacing(self) -> float:
        """Vertical spacing H/(n+1) of the crossbeams on the front beam [m]."""
        return self.height / (self.n_crossbeams + 1)

    @property
    def contact_labels(self) -> tuple[int, ...]:
        """Labels 1..n of the contact nodes, base to tip."""
        return tuple(range(1, self.n_crossbeams + 1))

    def load_limits(self) -> dict:
        """The largest |contact displacement| [m] and |contact force| [N] a solve on this finger accepts, the one
        rule of both models and the CLI: ``{"m": W, "N": MAX_FORCE_EBH·E·b·h_min}``. A contact point pushed
        further than the width W would cross the back beam; h_min is the thinnest wall."""
        wall = min(self.h_front, self.h_back, self.h_cross)
        return {"m": float(self.width), "N": MAX_FORCE_EBH * float(self.E) * float(self.b) * float(wall)}

    def check_label(self, label: int) -> int:
        """Return ``label`` if it names a contact node, else raise DesignError."""
        if isinstance(label, bool) or not isinstance(label, (int, np.integer)) or not 1 <= label <= self.n_crossbeams:
            raise DesignError(
                f"node label {label!r} does not exist: contact nodes are labelled 1..{self.n_crossbeams}"
            )
        return int(label)

    def front_junctions(self) -> np.ndarray:
        """Crossbeam junctions on the front beam, shape (n, 2) [m]."""
        y = self.crossbeam_spacing * np.arange(1, self.n_crossbeams + 1)
        return np.column_stack([np.zeros_like(y), y])

    def _crossbeam_ends_unchecked(self) -> np.ndarray:
        W, H, a = self.width, self.height, self.alpha
        y0 = self.height / (self.n_crossbeams + 1) * np.arange(1, self.n_crossbeams + 1)
        # (0, y0) + t(cos a, sin a) meets x = W(1 - y/H)
        t = W * (1 - y0 / H) / (math.cos(a) + W / H * math.sin(a))
        return np.column_stack([t * math.cos(a), y0 + t * math.sin(a)])

    def back_junctions(self) -> np.ndarray:
        """Crossbeam junctions on the back beam, shape (n, 2) [m]."""
        return self._crossbeam_ends_unchecked()

    @property
    def tip(self) -> np.ndarray:
        return np.array([0.0, self.height])

    # ------------------------------------------------------------------ I/O
    def replace(self, **changes) -> "FinRayDesign":
        """A new design with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "FinRayDesign":
        """A design from a dict of field: value pairs (SI); DesignError naming a field that is unknown or
        whose value is not a number (strings, booleans, null, NaN are refused, not converted)."""
        if not isinstance(data, dict):
            raise DesignError(f"a design is an object of field: value pairs, got a {type(data).__name__}")
        known = {f.name for f in dataclasses.fields(cls)}
        if "mu" in data:
            raise DesignError("mu (the node-radius modification factor, -) is not a design field: it is an option "
                              "of the beam model (a model file's \"mu\", or --mu)")
        unknown = sorted(set(data) - known)
        if unknown:
            raise DesignError(f"unknown design field(s) {unknown}; known fields: {sorted(known)}")
        kwargs = {}
        for key, value in data.items():
            if key == "n_crossbeams":
                if isinstance(value, float) and math.isfinite(value) and value.is_integer():
                    value = int(value)
            elif isinstance(value, (int, float)) and not isinstance(value, bool):
                value = float(value)
            kwargs[key] = value
        return cls(**kwargs)

    def save(self, path: str | Path) -> None:
        """Write the design as JSON (SI units)."""
        write_text(Path(path), json.dumps(self.to_dict(), indent=2) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> "FinRayDesign":
        """Read a design from a JSON file of field: value pairs (SI units)."""
        try:
            data = loads_json(read_text(path, "design file"), f"design file {path}")
        except InputError as exc:
            raise DesignError(str(exc)) from None
        if not isinstance(data, dict):
            raise DesignError(f"design file {path} must hold a JSON object of field: value pairs")
        try:
            return cls.from_dict(data)
        except DesignError as exc:
            raise DesignError(f"design file {path}: {exc}") from None
