"""What a design question is: the variables and their box, the grasp task, the objectives and constraints.

The variables are fields of :class:`geometry.FinRayDesign`. Their bounds (:data:`VALIDATED_BOX`) are the
ranges of the design family the beam model is validated on (``validation/data/designs.json``,
docs/accuracy.md: walls 0.5–2 mm, node radius 0.5–1.25 mm, 5–12 crossbeams, crossbeam angle 0–0.2 rad,
60–100 mm high, 30–40 mm wide, 5–40 mm deep); a box is refused outside them. A variable not varied keeps
the base design's value (default: the paper's Table I finger).

Glossary (SI units)
-------------------
x           a point of the box in the variables' order (n_crossbeams a real rounded to the nearest integer)
stroke      how far the object is pressed into the finger's front face [m]
height      the height on the front face at which the object first touches it [m]
sigma       the markers' standard deviation per component [m]
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from corot.validity import STRAIN_LIMIT
from geometry import DesignError, FinRayDesign
from geometry.obstacles import SHAPES

__all__ = ["VALIDATED_BOX", "OBJECTIVES", "Variable", "DesignBox", "GraspTask", "Question", "OptimiseError"]


class OptimiseError(ValueError):
    """An invalid design question; the message names the field or option and its unit."""


@dataclass(frozen=True)
class Variable:
    """One design variable: a field of FinRayDesign and its bounds [SI]; ``integer`` for n_crossbeams."""

    name: str
    lower: float
    upper: float
    integer: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lower) and math.isfinite(self.upper) and self.lower < self.upper):
            raise OptimiseError(f"variable {self.name}: bounds must be finite with lower < upper, got "
                                f"{self.lower!r}, {self.upper!r}")


#: The ranges of the validated design family (module docstring) [SI].
VALIDATED_BOX = {
    "h_front": Variable("h_front", 0.5e-3, 2.0e-3),
    "h_back": Variable("h_back", 0.5e-3, 2.0e-3),
    "h_cross": Variable("h_cross", 0.5e-3, 2.0e-3),
    "n_crossbeams": Variable("n_crossbeams", 5, 12, integer=True),
    "alpha": Variable("alpha", 0.0, 0.2),
    "R_node": Variable("R_node", 0.5e-3, 1.25e-3),
    "width": Variable("width", 30e-3, 40e-3),
    "height": Variable("height", 60e-3, 100e-3),
    "b": Variable("b", 5e-3, 40e-3),
}

#: Objectives a user may choose, each minimised as written: grip is the negative grip force.
OBJECTIVES = {
    "grip": "grip force on the object at the stroke [N] (maximised)",
    "sensing": "Cramér–Rao bound of the grip force from the marker budget [N] (minimised)",
    "sensing-paper": "grip-force error from the contact nodes' measured displacements, the paper's way [N] "
                     "(minimised)",
    "strain": "peak member surface strain at the stroke [-] (minimised)",
    "volume": "material volume of the members [m^3] (minimised)",
}


@dataclass(frozen=True)
class DesignBox:
    """The variables varied, in order, around a base design."""

    variables: tuple
    base: FinRayDesign = FinRayDesign()

    def __post_init__(self) -> None:
        if not self.variables:
            raise OptimiseError("--vary needs at least one design variable")
        for v in self.variables:
            ref = VALIDATED_BOX.get(v.name)
            if ref is None:
                raise OptimiseError(f"--vary: {v.name!r} is not a design variable; choose from {sorted(VALIDATED_BOX)}")
            if v.lower < ref.lower * (1 - 1e-9) or v.upper > ref.upper * (1 + 1e-9):
                raise OptimiseError(f"variable {v.name}: bounds [{v.lower:g}, {v.upper:g}] leave the validated "
                                    f"range [{ref.lower:g}, {ref.upper:g}] (SI)")

    @classmethod
    def of(cls, names=None, base: FinRayDesign | None = None) -> "DesignBox":
        """The validated box over ``names`` (default: every variable)."""
        names = list(VALIDATED_BOX) if names is None else list(names)
        unknown = [n for n in names if n not in VALIDATED_BOX]
        if unknown:
            raise OptimiseError(f"--vary: {unknown} are not design variables; choose from {sorted(VALIDATED_BOX)}")
        if len(set(names)) != len(names):
            raise OptimiseError(f"--vary names a variable twice: {names}")
        return cls(tuple(VALIDATED_BOX[n] for n in names), FinRayDesign() if base is None else base)

    @property
    def names(self) -> tuple:
        return tuple(v.name for v in self.variables)

    @property
    def lower(self) -> np.ndarray:
        return np.array([v.lower for v in self.variables], float)

    @property
    def upper(self) -> np.ndarray:
        return np.array([v.upper for v in self.variables], float)

    def snap_to_grid(self, x) -> np.ndarray:
        """``x`` (n_var,) with the integer variables rounded and every value clipped into the box."""
        x = np.clip(np.asarray(x, float), self.lower, self.upper)
        for i, v in enumerate(self.variables):
            if v.integer:
                x[i] = float(np.round(x[i]))
        return x

    def design(self, x) -> FinRayDesign:
        """The design at ``x`` (DesignError if the combination is not a valid finger)."""
        x = self.snap_to_grid(x)
        changes = {v.name: (int(xi) if v.integer else float(xi)) for v, xi in zip(self.variables, x)}
        return dataclasses.replace(self.base, **changes)

    def point(self, design: FinRayDesign) -> np.ndarray:
        """The point of the box that is ``design`` (its fields in the variables' order)."""
        return np.array([float(getattr(design, n)) for n in self.names])

    def to_json(self) -> dict:
        return {"variables": [dataclasses.asdict(v) for v in self.variables], "base": self.base.to_dict()}


def _mm(value) -> str:
    """A length [m] as the user types it, in mm (or as given when it is not a number)."""
    return f"{value * 1e3:g}mm" if isinstance(value, (int, float)) and not isinstance(value, bool) else repr(value)


@dataclass(frozen=True)
class GraspTask:
    """The object and the stroke: ``shape`` ("cylinder", "plate", "box") of ``radius_m`` (a cylinder's, a box
    edge's), first touching the front face at ``height_m`` and pressed ``stroke_m`` into it."""

    shape: str = "cylinder"
    radius_m: float | None = 20e-3
    height_m: float = 32e-3
    stroke_m: float = 6e-3

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise OptimiseError(f"--object must be one of {SHAPES}, got {self.shape!r}")
        if self.shape != "plate" and not (self.radius_m is not None and math.isfinite(self.radius_m)
                                          and self.radius_m > 0):
            raise OptimiseError(f"--radius must be a positive length for a {self.shape}, got "
                                f"{_mm(self.radius_m)}")
        if not (math.isfinite(self.height_m) and self.height_m > 0):
            raise OptimiseError(f"--height must be a positive length, got {_mm(self.height_m)}")
        if not (math.isfinite(self.stroke_m) and 0 < self.stroke_m <= 20e-3):
            raise OptimiseError(f"--stroke must lie in (0, 20] mm, got {_mm(self.stroke_m)}")

    def label(self) -> str:
        r = "" if self.shape == "plate" else f" r = {self.radius_m * 1e3:g} mm"
        return f"{self.shape}{r} at {self.height_m * 1e3:g} mm, stroke {self.stroke_m * 1e3:g} mm"


#: The grip models (validation.optimise.grip.GRIP_MODELS): the beam model's grasp, or the paper's way at the nodes.
GRIPS = ("beam-grasp", "node")


@dataclass(frozen=True)
class Question:
    """A design question: the task, the objectives (names of :data:`OBJECTIVES`), the constraints' limits and
    the sensing budget (``n_markers`` markers of σ ``sigma_m`` [m] on the members, ``sigma_m`` too for the
    paper's way, per contact node) and the grip model (:data:`GRIPS`)."""

    task: GraspTask = GraspTask()
    objectives: tuple = ("grip", "sensing")
    strain_limit: float = STRAIN_LIMIT
    no_snap: bool = True
    n_markers: int = 12
    sigma_m: float = 0.05e-3
    marker_spacing_m: float = 4e-3
    grip: str = "beam-grasp"

    def __post_init__(self) -> None:
        if not self.objectives:
            raise OptimiseError("--objectives needs at least one of " + ", ".join(OBJECTIVES))
        bad = [o for o in self.objectives if o not in OBJECTIVES]
        if bad:
            raise OptimiseError(f"--objectives: {bad} unknown; choose from {', '.join(OBJECTIVES)}")
        if len(set(self.objectives)) != len(self.objectives):
            raise OptimiseError(f"--objectives names one twice: {list(self.objectives)}")
        if not (math.isfinite(self.strain_limit) and 0 < self.strain_limit <= STRAIN_LIMIT):
            raise OptimiseError(f"--strain-limit must lie in (0, {STRAIN_LIMIT:g}] (-), the beam model's validity, "
                                f"got {self.strain_limit!r}")
        if isinstance(self.n_markers, bool) or not isinstance(self.n_markers, int) or not 2 <= self.n_markers <= 60:
            raise OptimiseError(f"--markers must be an integer in 2..60, got {self.n_markers!r}")
        if not (math.isfinite(self.sigma_m) and self.sigma_m > 0):
            raise OptimiseError(f"--sigma must be a positive length (m), got {self.sigma_m!r}")
        if self.grip not in GRIPS:
            raise OptimiseError(f"--grip must be one of {GRIPS}, got {self.grip!r}")
        if self.grip != "node" and "sensing-paper" in self.objectives:
            raise OptimiseError("--objectives sensing-paper needs --grip node (the paper's way senses at the contact "
                                "nodes)")

    def to_json(self) -> dict:
        d = dataclasses.asdict(self)
        d["objectives"] = list(self.objectives)
        return d


def check_design(box: DesignBox, x) -> tuple:
    """(design or None, reason): the design at ``x`` and "" if it is a valid finger, else None and why."""
    try:
        return box.design(x), ""
    except DesignError as exc:
        return None, str(exc)
