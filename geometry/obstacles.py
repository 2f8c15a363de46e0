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
    RoundedBox(width, height, radius)
                          a whole box |ξ| <= width/2, |η| <= height/2 centred at the origin, its four
                          edges rounded by ``radius`` (a rectangle grown by the radius); a thin tall one
                          is the plate held between two fingers (:func:`plate_between`).
    Ellipse(a, b)         the ellipse (ξ/a)² + (η/b)² <= 1 centred at the origin (semi-axes a along ξ,
                          b along η).
    Mirrored(shape)       ``shape`` mirrored about its η axis (ξ → −ξ): how a world object looks in
                          the left finger's own (mirrored) frame (:mod:`geometry.gripper`).

The ellipse is not a grown core: its closest point is the root of Eberly's monotone function of the
foot point's Lagrange multiplier t, F(t) = (a ξ/(t + a²))² + (b η/(t + b²))² − 1 (the quadrant's
reduced point, found by bisection to round-off), and H = κ/(1 + κ g) τ τᵀ with κ the curvature at the
foot point and τ the tangent (the derivative of the foot point's normal along the offset curve).
Every shape has ``body_gap(xi) -> (g, n, H)``, ``apex()`` (the body point placed against a finger,
on +ξ) and ``outline()`` (a closed polyline for figures).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Pose", "Cylinder", "Plate", "BoxCorner", "RoundedBox", "Ellipse", "Mirrored", "plate_between", "SHAPES",
           "OBJECTS", "make_obstacle", "spatial_gap"]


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
        core = np.array([-self.radius, 0.0])  # the edge's centre: the rounded apex at the origin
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
        core = np.array([-r, 0.0])
        t = np.linspace(-np.pi / 4, np.pi / 4, n)
        arc = core + r * np.column_stack([np.cos(t), np.sin(t)])
        lo = arc[0] + arm * np.array([-s, -s])
        hi = arc[-1] + arm * np.array([-s, s])
        return np.vstack([lo, arc, hi])


def _positive(owner: str, **values) -> None:
    for name, v in values.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            raise ValueError(f"{owner}'s {name} must be a positive length in m, got {v!r}")


@dataclass(frozen=True)
class RoundedBox:
    """A rigid box ``width`` × ``height`` [m] (along ξ, η) centred at the origin, its edges rounded by ``radius`` [m]
    (0 <= radius <= half the smaller side). Exact g, n, H: a rectangle of half-sides (w/2 − ρ, h/2 − ρ) grown by ρ."""

    width: float
    height: float
    radius: float = 0.0
    name: str = "rounded box"

    def __post_init__(self) -> None:
        _positive(self.name, width=self.width, height=self.height)
        r = self.radius
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not math.isfinite(r) or r < 0 or \
                r > 0.5 * min(self.width, self.height):
            raise ValueError(f"{self.name}'s edge radius must be a length in m between 0 and half its smaller side "
                             f"({0.5e3 * min(self.width, self.height):.4g} mm), got {r!r}")
        for k in ("width", "height", "radius"):
            object.__setattr__(self, k, float(getattr(self, k)))

    def body_gap(self, xi: np.ndarray):
        xi = np.asarray(xi, float)
        r = self.radius
        core = np.array([0.5 * self.width - r, 0.5 * self.height - r])
        sgn = np.where(xi >= 0, 1.0, -1.0)
        q = np.abs(xi) - core
        corner = (q[:, 0] > 0) & (q[:, 1] > 0)
        face_x = ~corner & (q[:, 0] >= q[:, 1])
        g = np.where(face_x, q[:, 0], q[:, 1]) - r
        n = np.zeros_like(xi)
        n[face_x, 0] = sgn[face_x, 0]
        face_y = ~corner & ~face_x
        n[face_y, 1] = sgn[face_y, 1]
        H = np.zeros((len(xi), 2, 2))
        if corner.any():
            qc = q[corner]
            d = np.linalg.norm(qc, axis=1)
            nc = sgn[corner] * qc / d[:, None]
            g[corner] = d - r
            n[corner] = nc
            H[corner] = (np.eye(2)[None] - nc[:, :, None] * nc[:, None, :]) / d[:, None, None]
        return g, n, H

    def apex(self) -> np.ndarray:
        return np.array([0.5 * self.width, 0.0])

    def outline(self, n: int = 24) -> np.ndarray:
        r = self.radius
        cx, cy = 0.5 * self.width - r, 0.5 * self.height - r
        pts = []
        for k, (sx, sy) in enumerate(((1, 1), (-1, 1), (-1, -1), (1, -1))):
            t = np.linspace(0.5 * np.pi * k, 0.5 * np.pi * (k + 1), max(n, 2))
            pts.append(np.column_stack([sx * cx + r * np.cos(t), sy * cy + r * np.sin(t)]))
        pts.append(pts[0][:1])
        return np.vstack(pts)


def plate_between(thickness: float, length: float, edge_radius: float | None = None) -> RoundedBox:
    """The plate held between two fingers: ``thickness`` [m] across (ξ), ``length`` [m] along the fingers (η),
    edges rounded by ``edge_radius`` [m] (default a quarter of the thickness)."""
    _positive("plate", thickness=thickness, length=length)
    r = 0.25 * thickness if edge_radius is None else edge_radius
    return RoundedBox(thickness, length, r, name="plate")


def _ellipse_foot(y0: np.ndarray, y1: np.ndarray, e0: float, e1: float):
    """Closest points (x0, x1) on the ellipse (x0/e0)² + (x1/e1)² = 1 (e0 >= e1) of first-quadrant points (y0, y1)
    (Eberly, "Distance from a point to an ellipse", 2013): the root of F(t) by bisection to round-off."""
    x0 = np.empty_like(y0)
    x1 = np.empty_like(y1)
    gen = y1 > 0
    if gen.any():
        a, b = e0 * y0[gen], e1 * y1[gen]
        lo = -e1 ** 2 + b  # F(lo) >= 0
        hi = -e1 ** 2 + np.hypot(a, b)  # F(hi) <= 0
        for _ in range(80):
            t = 0.5 * (lo + hi)
            F = (a / (t + e0 ** 2)) ** 2 + (b / (t + e1 ** 2)) ** 2 - 1.0
            pos = F > 0
            lo = np.where(pos, t, lo)
            hi = np.where(pos, hi, t)
        t = 0.5 * (lo + hi)
        x0[gen] = e0 ** 2 * y0[gen] / (t + e0 ** 2)
        x1[gen] = e1 ** 2 * y1[gen] / (t + e1 ** 2)
    axis = ~gen
    if axis.any():  # on the major axis: inside the evolute the foot point leaves the axis
        lim = (e0 ** 2 - e1 ** 2) / e0
        ya = y0[axis]
        inner = ya < lim
        xa = np.where(inner, e0 ** 2 * ya / np.where(e0 > e1, e0 ** 2 - e1 ** 2, 1.0), e0)
        x0[axis] = xa
        x1[axis] = np.where(inner, e1 * np.sqrt(np.maximum(0.0, 1.0 - (xa / e0) ** 2)), 0.0)
    return x0, x1


@dataclass(frozen=True)
class Ellipse:
    """A rigid ellipse with semi-axes ``a`` along ξ and ``b`` along η [m], centred at the origin."""

    a: float
    b: float
    name = "ellipse"

    def __post_init__(self) -> None:
        _positive("an ellipse", a=self.a, b=self.b)
        object.__setattr__(self, "a", float(self.a))
        object.__setattr__(self, "b", float(self.b))

    def closest_point(self, xi: np.ndarray) -> np.ndarray:
        """The closest surface points (n, 2) [m] of body-frame points xi (n, 2) [m]."""
        xi = np.asarray(xi, float)
        swap = self.a < self.b
        e0, e1 = (self.b, self.a) if swap else (self.a, self.b)
        y = xi[:, ::-1] if swap else xi
        x0, x1 = _ellipse_foot(np.abs(y[:, 0]), np.abs(y[:, 1]), e0, e1)
        p = np.column_stack([np.copysign(x0, y[:, 0]), np.copysign(x1, y[:, 1])])
        return p[:, ::-1] if swap else p

    def body_gap(self, xi: np.ndarray):
        xi = np.asarray(xi, float)
        a, b = self.a, self.b
        p = self.closest_point(xi)
        inside = (xi[:, 0] / a) ** 2 + (xi[:, 1] / b) ** 2 < 1.0
        g = np.linalg.norm(xi - p, axis=1) * np.where(inside, -1.0, 1.0)
        m = np.column_stack([p[:, 0] / a ** 2, p[:, 1] / b ** 2])
        n = m / np.linalg.norm(m, axis=1)[:, None]
        kappa = a * b / ((a * p[:, 1] / b) ** 2 + (b * p[:, 0] / a) ** 2) ** 1.5
        tau = np.column_stack([-n[:, 1], n[:, 0]])
        k_off = kappa / (1.0 + kappa * g)
        H = k_off[:, None, None] * tau[:, :, None] * tau[:, None, :]
        return g, n, H

    def apex(self) -> np.ndarray:
        return np.array([self.a, 0.0])

    def outline(self, n: int = 200) -> np.ndarray:
        t = np.linspace(0, 2 * np.pi, n)
        return np.column_stack([self.a * np.cos(t), self.b * np.sin(t)])


_M = np.array([-1.0, 1.0])


@dataclass(frozen=True)
class Mirrored:
    """``shape`` mirrored about its body η axis (ξ → −ξ): g(ξ) = g_s(Mξ), n = M n_s, H = M H_s M, M = diag(−1, 1)."""

    shape: object

    @property
    def name(self) -> str:
        return self.shape.name

    def __getattr__(self, item):  # the shape's sizes (radius, a, b, width ...) read through
        if item == "shape":
            raise AttributeError(item)
        return getattr(self.shape, item)

    def body_gap(self, xi: np.ndarray):
        g, n, H = self.shape.body_gap(np.asarray(xi, float) * _M)
        return g, n * _M, H * _M[None, :, None] * _M[None, None, :]

    def apex(self) -> np.ndarray:
        return self.shape.apex() * _M

    def outline(self, *args, **kwargs) -> np.ndarray:
        return self.shape.outline(*args, **kwargs) * _M


SHAPES = ("cylinder", "plate", "box")
#: the objects a two-finger gripper holds (:func:`make_object`)
OBJECTS = ("cylinder", "box", "plate", "ellipse")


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
