"""The continuum outline of a finger, for the reference solid (no gmsh here).

Every member is a strip of its own thickness along its centre line; every
physical joint is a disc of radius R_node; the solid is clipped to the base
line y = 0 (clamped) and to the outer face of the front beam x = -h_front/2,
which stays straight so that each contact pad is a straight boundary segment
of length 2·R_node centred at its node's height.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from geometry.design import DesignError

from .design import FinRayDesign

__all__ = ["Member", "Pad", "ContinuumOutline", "continuum_outline"]


@dataclass(frozen=True)
class Member:
    """A straight strip: centre line from ``start`` to ``end`` [m], thickness ``h`` [m]."""

    start: tuple[float, float]
    end: tuple[float, float]
    h: float
    family: str  # "front", "back" or "cross"


@dataclass(frozen=True)
class Pad:
    """A contact pad on the outer face of the front beam.

    ``label`` is the contact node label (1..n); the pad is the segment
    x = ``x_face``, |y - ``y``| <= ``half_length`` [m].
    """

    label: int
    y: float
    x_face: float
    half_length: float


@dataclass(frozen=True)
class ContinuumOutline:
    members: tuple[Member, ...]
    joints: np.ndarray  # (n_joint, 2) joint centres [m]
    joint_radius: float  # [m]
    pads: tuple[Pad, ...]
    x_face: float  # outer face of the front beam [m]
    y_base: float  # clamped base line [m] (the depth b is the design's)

    def pad(self, label: int) -> Pad:
        for p in self.pads:
            if p.label == label:
                return p

        raise DesignError(f"node label {label!r} does not exist: contact nodes are labelled 1..{len(self.pads)}")


def continuum_outline(design: FinRayDesign) -> ContinuumOutline:
    """The 2D solid outline of ``design`` (see module docstring)."""
    fj, bj, tip = design.front_junctions(), design.back_junctions(), design.tip
    members = [
        Member((0.0, 0.0), tuple(tip), design.h_front, "front"),
        Member((design.width, 0.0), tuple(tip), design.h_back, "back"),
    ]
    members += [Member(tuple(a), tuple(b), design.h_cross, "cross") for a, b in zip(fj, bj)]
    x_face = -design.h_front / 2
    pads = tuple(
        Pad(label=k, y=float(fj[k - 1, 1]), x_face=x_face, half_length=design.R_node)
        for k in design.contact_labels
    )
    return ContinuumOutline(
        members=tuple(members),
        joints=np.vstack([fj, bj, tip[None, :]]),
        joint_radius=design.R_node,
        pads=pads,
        x_face=x_face,
        y_base=0.0,
    )
