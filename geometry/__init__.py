"""Fin-Ray finger geometry: one frozen design, its beam frame and its continuum outline.

Glossary (SI units): W width [m], H height [m], n crossbeams, b out-of-plane
width [m], h thickness [m], E Young's modulus [Pa], nu Poisson's ratio,
R_node joint radius [m], alpha crossbeam inclination [rad]. (The node-radius
factor μ is an option of the beam model, ``corot.BeamSpec.mu``, not of the design.)
"""

from .design import DesignError, FinRayDesign
from .frame import BACK, CROSS, FRONT, BeamFrame, beam_frame, elements_per_segment
from .outline import ContinuumOutline, Member, Pad, continuum_outline
from .units import QuantityError, parse_quantity

__all__ = [
    "DesignError",
    "FinRayDesign",
    "BeamFrame",
    "beam_frame",
    "elements_per_segment",
    "FRONT",
    "BACK",
    "CROSS",
    "ContinuumOutline",
    "Member",
    "Pad",
    "continuum_outline",
    "parse_quantity",
    "QuantityError",
]
