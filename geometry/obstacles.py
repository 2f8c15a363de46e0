"""Rigid obstacles: signed distance, outward normal and its derivative, at a pose.

Each shape is written in its own body frame (ξ, η) and placed by a
:class:`Pose` (translation c [m], rotation θ [rad]): x = c + R(θ) ξ. For a
point x of the finger's boundary the obstacle gives::

    g(x)   signed distance to its surface [m]: > 0 outside, < 0 inside (penetration)
    n(x)   the unit outward normal at the closest surface point, n = ∇g [-]
    H(x)   ∂n/∂x = ∇∇g (2, 2) [1/m]: (I − n nᵀ)/d on a round part at distance d from its centre,
           0 on a flat part

all batched over points (shape (n, 2) in, (n,), (n, 2), (n, 2, 2) out). The
round shapes are "a convex core grown by a radius": the distance to a
cylinder is the distance to its centre minus r, and the rounded box corner is
a sharp right-angled corner grown by its edge radius ρ, so g, n and H are
exact (the closest point of a convex set is unique).

Shapes, in the body frame
-------------------------
::

    Cylinder(radius)      a disc of radius r centred at the origin.
    Plate()               the half plane ξ <= 0, face ξ = 0, outward normal +ξ.
    BoxCorner(radius)     a right-angled box corner whose bisector is +ξ, its rounded edge's
                          apex at the origin (the box fills ξ <= 0 between the faces at ±45°).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Pose", "Cylinder", "Plate", "BoxCorner", "SHAPES", "make_obstacle", "spatial_gap"]


def _rot(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True)
class Pose:
    """Placement of an obstacle: translation ``c`` (2,) [m] and rotation ``theta`` [rad]."""

    c: tuple
    theta: float = 0.0

    def __post_init__(self) -> None:
        c = tuple(float(v) for v in np.asarray(self.c, float).ravel())
        if len(c) != 2 or not all(math.isfinite(v) for v in c):
            raise ValueError(f"a pose's translation c must be 2 finite numbers in m, got {self.c!r}")
        if not math.isfinite(float(self.theta)):
            raise ValueError(f"a pose's rotation theta must be a finite angle in rad, got {self.theta!r}")
        object.__setattr__(self, "c", c)
        object.__setattr__(self, "theta", float(self.theta))

    @property
    def R(self) -> np.ndarray:
        return _rot(self.theta)

    def to_body(self, x: np.ndarray) -> np.ndarray:
        """Spatial points (n, 2) [m] in the body frame."""
        return (np.asarray(x, float) - np.asarray(self.c)) @ self.R

    def to_space(self, xi: np.ndarray) -> np.ndarray:
        """Body-frame points (n, 2) [m] in space."""
        return np.asarray(xi, float) @ self.R.T + np.asarray(self.c)

    def moved(self, dc, dtheta: float = 0.0) -> "Pose":
        """This pose translated by ``dc`` [m] and turned by ``dtheta`` [rad] about its own origin."""
        return Pose(tuple(np.asarray(self.c) + np.asarray(dc, float)), self.theta + float(dtheta))


def _round(xi: np.ndarray, centre: np.ndarray, radius: float):
    """g, n, H in the body frame of a disc of ``radius`` about ``centre`` (points not at the centre)."""
    d_vec = xi - centre
    d = np.maximum(np.linalg.norm(d_vec, axis=1), 1e-300)
    n = d_vec / d[:, None]
    H = (np.eye(2)[None] - n[:, :, None] * n[:, None, :]) / d[:, None, None]
    return d - radius, n, H


@dataclass(frozen=True)
class Cylinder:
    """A rigid cylinder (a disc in the plane) of radius ``radius`` [m]."""

    radius: float
    name = "cylinder"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise ValueError(f"a cylinder's radius must be a positive length in m, got {self.radius!r}")

    def body_gap(self, xi: np.ndarray):
        return _round(xi, np.zeros(2), self.radius)

    def apex(self) -> np.ndarray:
        """The body-frame surface point on the +ξ axis (the one placed against the finger)."""
        return np.array([self.radius, 0.0])

    def outline(self, n: int = 200) -> np.ndarray:
        t = np.linspace(0, 2 * np.pi, n)
        return self.radius * np.column_stack([np.cos(t), np.sin(t)])


@dataclass(frozen=True)
class Plate:
    """A rigid flat plate: the half plane ξ <= 0 (its face ξ = 0) in the body frame."""

    name = "plate"

    def body_gap(self, xi: np.ndarray):
        n = np.zeros_like(xi)
        n[:, 0] = 1.0
        return xi[:, 0].copy(), n, np.zeros((len(xi), 2, 2))

    def apex(self) -> np.ndarray:
        return np.zeros(2)

    def outline(self, n: int = 2, half: float = 0.1) -> np.ndarray:
        return np.array([[0.0, -half], [0.0, half], [-0.01, half], [-0.01, -half], [0.0, -half]])


@dataclass(frozen=True)
class BoxCorner:
    """A rigid box corner (90°) with a rounded edge of radius ``radius`` [m], bisector +ξ, apex at the origin."""

    radius: float
    name = "box corner"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise ValueError(f"a box corner's edge radius must be a positive length in m, got {self.radius!r}")

    def body_gap(self, xi: np.ndarray):
        s = 1.0 / math.sqrt(2.0)
        n1, n2 = np.array([s, s]), np.array([s, -s])
        core = np.array([-self.radius * math.sqrt(2.0), 0.0])  # the sharp core's apex
        p = xi - core
        a, b = p @ n1, p @ n2
        g, n, H = _round(xi, core, self.radius)
        face1 = (a > 0) & (b <= 0) | ((a <= 0) & (b <= 0) & (a >= b))
        face2 = ~((a > 0) & (b > 0)) & ~face1
        for sel, nk, dk in ((face1, n1, a), (face2, n2, b)):
            g[sel] = dk[sel] - self.radius
            n[sel] = nk
            H[sel] = 0.0
        return g, n, H

    def apex(self) -> np.ndarray:
        return np.zeros(2)

    def outline(self, n: int = 60, arm: float = 0.04) -> np.ndarray:
        r, s = self.radius, 1.0 / math.sqrt(2.0)
        core = np.array([-r * math.sqrt(2.0), 0.0])
        t = np.linspace(-np.pi / 4, np.pi / 4, n)
        arc = core + r * np.column_stack([np.cos(t), np.sin(t)])
        lo = arc[0] + arm * np.array([-s, -s])
        hi = arc[-1] + arm * np.array([-s, s])
        return np.vstack([lo, arc, hi])


SHAPES = ("cylinder", "plate", "box")


def make_obstacle(shape: str, radius: float | None = None):
    """The obstacle named ``shape`` ("cylinder", "plate", "box") with its radius [m] (a cylinder's, a box edge's)."""
    if shape == "cylinder":
        return Cylinder(float(radius))
    if shape == "plate":
        return Plate()
    if shape == "box":
        return BoxCorner(float(radius))
    raise ValueError(f"object must be one of {SHAPES}, got {shape!r}")


def spatial_gap(obstacle, pose: Pose, x: np.ndarray):
    """g (n,) [m], n (n, 2) and H (n, 2, 2) [1/m] of ``obstacle`` at ``pose`` for spatial points x (n, 2) [m]."""
    R = pose.R
    g, nb, Hb = obstacle.body_gap(pose.to_body(x))
    return g, nb @ R.T, R[None] @ Hb @ R.T[None]
