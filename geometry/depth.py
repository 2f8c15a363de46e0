"""The finger's depth in a 2D model: the idealisation and its plane-strain weight f.

A member of in-plane thickness h and depth b is neither in plane stress (a
thin finger, b → 0: the faces Z = ±b/2 are free, σ_zz = 0 through the depth)
nor in plane strain (an infinitely deep one: ε_zz = 0). The 3D solid lies
between (docs/idealisation.md). The depth-aware idealisation mixes the two
strain energies per unit undeformed area,

    W = (1 − f)·W_stress + f·W_strain,     0 <= f <= 1,

with the weight of plane strain from the depth law (:class:`DepthLaw`)

    f = 1 / (1 + (ℓ/b)^p),     ℓ = c·√(h̄·s),

h̄ the mean in-plane thickness of the front, back and cross members and
s = H/(n + 1) the crossbeam spacing. ℓ is the length of a shell's edge zone,
√(thickness × a length of the structure): within about ℓ of the joints a
member's faces cannot take the anticlastic (plane-stress) shape, so a finger
much deeper than ℓ is in plane strain. The law goes to 0 as b → 0 and to 1 as b → ∞; c and p are fitted once on 3D spot
cases (validation/fit/depth_fit.py, docs/idealisation.md). In small strain the mixed
energy's in-plane stiffness is C = (1 − f)·C_stress + f·C_strain, with

    C_stress = E/(1 − ν²)·[[1, ν], [ν, 1]],
    C_strain = E/((1 + ν)(1 − 2ν))·[[1 − ν, ν], [ν, 1 − ν]],

and a member in uniaxial in-plane stress (its in-plane transverse stress
free, as in a beam's fibres) has the modulus (:func:`modulus_factor`)

    E_eff = C₁₁ − C₁₂²/C₂₂,

E at f = 0 and E/(1 − ν²) at f = 1. It is not the mix of the two moduli,
(1 − f)·E + f·E/(1 − ν²): the transverse stress vanishes for the mixture, not
for each part (at ν = 0.4 the mix is up to 2.5 % softer, near f = 0.3). The in-plane
shear modulus is μ = E/(2(1 + ν)) in both laws and so in the mixture. Both
the continuum reference (``reference_fem``) and the beam model (``corot``)
take f from here, so the two models share one idealisation.

Idealisations (``PLANES``): ``"stress"`` (f = 0), ``"strain"`` (f = 1) and
``"depth"`` (f from the law; the default).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["PLANES", "DEFAULT_PLANE", "DepthLaw", "DEPTH_LAW", "Idealisation", "strain_weight", "modulus_factor",
           "plane_label"]

PLANES = ("stress", "strain", "depth")
DEFAULT_PLANE = "depth"


@dataclass(frozen=True)
class DepthLaw:
    """Weight of plane strain f = 1/(1 + (ℓ/b)^p), ℓ = c·√(h̄·s), of a finger of depth b (module docstring).

    Attributes
    ----------
    c : float
        Edge-zone factor [-] (ℓ over √(h̄·s)).
    p : float
        Exponent [-].
    source : where c and p come from (for reports)
    """

    c: float
    p: float
    source: str = ""

    def __post_init__(self) -> None:
        for name in ("c", "p"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} (a constant of the depth law, -) must be a positive number, got {v!r}")

    def length(self, design) -> float:
        """The edge-zone length ℓ [m] of ``design`` (a :class:`geometry.FinRayDesign`)."""
        h = (design.h_front + design.h_back + design.h_cross) / 3.0
        return float(self.c) * math.sqrt(h * design.height / (design.n_crossbeams + 1))

    def weight(self, design) -> float:
        """f in (0, 1) for ``design``."""
        return 1.0 / (1.0 + (self.length(design) / design.b) ** self.p)

    def describe(self) -> str:
        return f"f = 1/(1 + (l/b)^{self.p:.4g}), l = {self.c:.4g}·sqrt(h·s)"


#: The packaged depth law (fitted on the training 3D spot cases of validation/data/depth_3d.json:
#: validation/fit/depth_fit.py, docs/idealisation.md).
DEPTH_LAW = DepthLaw(c=4.4725, p=1.5735, source="validation/fit/depth_fit.py on the training 3D cases of "
                                                  "validation/data/depth_3d.json (validation/data/depth_law.json)")


def strain_weight(plane: str, design, law: DepthLaw | None = None) -> float:
    """The plane-strain weight f of idealisation ``plane`` for ``design``: 0, 1 or the depth law's."""
    if plane == "stress":
        return 0.0
    if plane == "strain":
        return 1.0
    if plane == "depth":
        return (law or DEPTH_LAW).weight(design)
    raise ValueError(f"plane (the 2D idealisation) must be one of {PLANES}, got {plane!r}")


def modulus_factor(f: float, nu: float) -> float:
    """E_eff / E = (C₁₁ − C₁₂²/C₂₂)/E: the small-strain uniaxial modulus of the mixed energy (module docstring)."""
    ps, pe = 1.0 / (1.0 - nu * nu), 1.0 / ((1.0 + nu) * (1.0 - 2.0 * nu))
    c11 = (1.0 - f) * ps + f * pe * (1.0 - nu)
    c12 = (1.0 - f) * ps * nu + f * pe * nu
    return c11 - c12 * c12 / c11


@dataclass(frozen=True)
class Idealisation:
    """The 2D idealisation of the finger's depth, made once and taken by both models: the plane and the
    plane-strain weight f of the mixed energy (module docstring).

    Attributes
    ----------
    plane : "stress" (f = 0), "strain" (f = 1) or "depth" (f in [0, 1], the depth law's or a given one)
    f : the plane-strain weight [-]
    """

    plane: str = DEFAULT_PLANE
    f: float = 0.0

    def __post_init__(self) -> None:
        if self.plane not in PLANES:
            raise ValueError(f"plane (the 2D idealisation) must be one of {PLANES}, got {self.plane!r}")
        f = self.f
        if isinstance(f, bool) or not (isinstance(f, (int, float)) and math.isfinite(f) and 0.0 <= f <= 1.0):
            raise ValueError(f"f (the plane-strain weight, -) must be a number in [0, 1], got {f!r}")
        want = {"stress": 0.0, "strain": 1.0}.get(self.plane)
        if want is not None and f != want:
            raise ValueError(f"plane {self.plane!r} has f = {want:g}, got f = {f!r} (use plane 'depth' for another f)")
        object.__setattr__(self, "f", float(f))

    @classmethod
    def of(cls, design, plane: str = DEFAULT_PLANE, law: DepthLaw | None = None) -> Idealisation:
        """The idealisation ``plane`` of ``design`` (the depth law ``law``, default :data:`DEPTH_LAW`)."""
        return cls(plane, strain_weight(plane, design, law))

    @classmethod
    def fixed(cls, f: float) -> Idealisation:
        """A depth idealisation with the weight ``f`` given (a fit varies it: ``validation/fit/depth_fit.py``)."""
        return cls("depth", f)

    def modulus_factor(self, nu: float) -> float:
        """E_eff / E of this idealisation at Poisson's ratio ``nu`` (:func:`modulus_factor`)."""
        return modulus_factor(self.f, nu)

    def label(self) -> str:
        return plane_label(self.plane, self.f)


def plane_label(plane: str, f: float | None = None) -> str:
    """A report's name of the idealisation, with its f where it is the depth law's."""
    if plane == "depth":
        return "depth-aware 2D" + (f" (f = {f:.4f})" if f is not None and math.isfinite(f) else "")
    return {"stress": "plane stress", "strain": "plane strain", "3d": "3D solid"}.get(plane, plane)
