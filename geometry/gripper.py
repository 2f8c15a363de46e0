"""A parallel gripper with two Fin-Ray fingers: where each finger stands, in one world frame.

Both models (the beam frame and the continuum reference) solve each finger in its own frame
(docs/conventions.md: front beam along x = 0 from the base (0, 0) to the tip (0, H), the back beam
towards +x, so the front face looks towards −x). The gripper places the fingers face to face::

    world x across the gripper, y along the fingers (base y = 0, tips y = H), origin midway.

    right finger: x_world =  (opening/2 − stroke) + x_local       (its own orientation)
    left finger:  x_world = −(opening/2 − stroke) − x_local       (the mirror image about x = 0)

``opening_m`` is the distance between the two front-beam centre lines at the bases before closing;
``stroke`` [m] is how far *each* base has moved towards the centre line (the gap closes by 2·stroke).
An object between the fingers is a :mod:`geometry.obstacles` shape at a world :class:`Pose`.

Glossary (SI units)
-------------------
opening_m   distance between the front-beam centre lines at the bases, stroke 0 [m]
stroke      each base's travel towards the centre line [m]
side        "right" (the finger's own orientation) or "left" (its mirror image)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from geometry.design import DesignError, FinRayDesign

__all__ = ["SIDES", "Gripper"]

SIDES = ("right", "left")


@dataclass(frozen=True)
class Gripper:
    """Two fingers face to face at ``opening_m`` [m]; ``left`` None means the mirror image of ``right``."""

    right: FinRayDesign = FinRayDesign()
    left: FinRayDesign | None = None
    opening_m: float = 0.08

    def __post_init__(self) -> None:
        for name in ("right", "left"):
            value = getattr(self, name)
            if value is not None and not isinstance(value, FinRayDesign):
                raise DesignError(f"gripper {name} must be a FinRayDesign, got {type(value).__name__}")
        if self.left is None:
            object.__setattr__(self, "left", self.right)
        o = self.opening_m
        if isinstance(o, bool) or not isinstance(o, (int, float)) or not np.isfinite(o) or o <= 0:
            raise DesignError(f"gripper opening_m must be a positive length in m, got {o!r}")
        object.__setattr__(self, "opening_m", float(o))

    def design(self, side: str) -> FinRayDesign:
        """The design of the finger on ``side`` ("right" or "left")."""
        return getattr(self, _check_side(side))

    def base_x(self, side: str, stroke: float = 0.0) -> float:
        """World x [m] of the finger's base (its front-beam centre line) after ``stroke`` [m]."""
        half = 0.5 * self.opening_m - float(stroke)
        return half if _check_side(side) == "right" else -half

    def to_world(self, side: str, x_local, stroke: float = 0.0) -> np.ndarray:
        """Points (n, 2) [m] of the finger on ``side``, in its own frame, in the world frame."""
        x = np.array(x_local, float, ndmin=2)
        sign = _sign(side)
        return np.column_stack([self.base_x(side, stroke) + sign * x[:, 0], x[:, 1]])

    def to_local(self, side: str, x_world, stroke: float = 0.0) -> np.ndarray:
        """World points (n, 2) [m] in the frame of the finger on ``side`` (the inverse of :meth:`to_world`)."""
        x = np.array(x_world, float, ndmin=2)
        sign = _sign(side)
        return np.column_stack([sign * (x[:, 0] - self.base_x(side, stroke)), x[:, 1]])

    def vector_to_world(self, side: str, v_local) -> np.ndarray:
        """Vectors (n, 2) (forces, normals, displacements) of the finger's frame in the world frame."""
        v = np.array(v_local, float, ndmin=2)
        return np.column_stack([_sign(side) * v[:, 0], v[:, 1]])

    def vector_to_local(self, side: str, v_world) -> np.ndarray:
        """World vectors (n, 2) in the frame of the finger on ``side`` (the mirror is its own inverse)."""
        return self.vector_to_world(side, v_world)


def _check_side(side: str) -> str:
    if side not in SIDES:
        raise ValueError(f"finger side must be one of {SIDES}, got {side!r}")
    return side


def _sign(side: str) -> float:
    return 1.0 if _check_side(side) == "right" else -1.0
