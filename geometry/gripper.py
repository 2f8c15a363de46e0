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

In a finger's own frame the object is :meth:`Gripper.object_in_finger`: the right finger sees the shape at the
world pose shifted by its base; the left finger sees it mirrored (``obstacles.Mirrored``) at the mirrored pose
(x → −x, θ → −θ). A two-finger grasp both models solve is a :class:`GraspSetup` (the object, its initial
pose, the strokes, the pull, μ_f, the weight, which fingers are on).

Glossary (SI units)
-------------------
opening_m   distance between the front-beam centre lines at the bases, stroke 0 [m]
stroke      each base's travel towards the centre line [m]
side        "right" (the finger's own orientation) or "left" (its mirror image)
pull        the object's prescribed travel after closing, along ``pull_dir`` (world; default +y, out of the
            gripper towards the tips) [m]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from geometry.design import DesignError, FinRayDesign
from geometry.obstacles import Mirrored, Pose

__all__ = ["SIDES", "Gripper", "GraspSetup", "touching_gripper"]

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

    def object_in_finger(self, side: str, obstacle, pose: Pose, stroke: float = 0.0):
        """(shape, Pose) of a world object at ``pose`` in the frame of the finger on ``side`` after ``stroke`` [m]:
        the left finger sees the shape mirrored about its body η axis, at x → −x, θ → −θ."""
        c = self.to_local(side, [pose.c], stroke)[0]
        if _check_side(side) == "right":
            return obstacle, Pose(tuple(c), pose.theta)
        return Mirrored(obstacle), Pose(tuple(c), -pose.theta)

    def face_x(self, side: str, stroke: float = 0.0) -> float:
        """World x [m] of the straight front face of the finger on ``side`` after ``stroke`` [m]."""
        return float(self.to_world(side, [[-0.5 * self.design(side).h_front, 0.0]], stroke)[0, 0])


def _extent(obstacle, theta: float) -> tuple[float, float]:
    """(right, left) world-x reach [m] of ``obstacle`` centred at x = 0 and turned by ``theta`` [rad] (unturned: its
    apex, the objects of ``obstacles.OBJECTS`` being symmetric about their η axis; turned: its outline)."""
    if theta == 0.0:
        right = float(obstacle.apex()[0])
        return right, right
    R = Pose((0.0, 0.0), theta).R
    try:
        ol = obstacle.outline(4000)
    except TypeError:
        ol = obstacle.outline()
    x = (ol @ R.T)[:, 0]
    return float(x.max()), float(-x.min())


def touching_gripper(obstacle, design: FinRayDesign | None = None, left: FinRayDesign | None = None,
                     theta: float = 0.0) -> Gripper:
    """The gripper whose front faces both just touch ``obstacle`` (centred at x = 0, turned by ``theta`` [rad]) at
    stroke 0: opening = the object's wider half-reach × 2 + the front beams' half thicknesses."""
    design = FinRayDesign() if design is None else design
    left_d = design if left is None else left
    right, lft = _extent(obstacle, theta)
    half = max(right, lft)
    return Gripper(right=design, left=left, opening_m=2 * half + 0.5 * (design.h_front + left_d.h_front))


def _finite(name: str, v, unit: str, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or (positive and v <= 0):
        raise ValueError(f"grasp {name} must be a {'positive ' if positive else ''}finite number in {unit}, got {v!r}")
    return float(v)


@dataclass(frozen=True)
class GraspSetup:
    """One two-finger grasp, the same for both models.

    obstacle : a ``geometry.obstacles`` shape (its body +ξ axis towards the right finger at θ = 0)
    y_m : height of the object's centre (world y) [m]; x_m, theta_rad : its initial centre x [m] and turn [rad]
    strokes_m : each base's travel at the closing waypoints [m] (increasing, > 0)
    mu_f : Coulomb coefficient on both fingers [-]
    pull_m : the object's prescribed travel along ``pull_dir`` after closing [m] (0: no pull)
    pull_dir : unit world direction of the pull (default (0, 1): along the fingers, out towards the tips)
    weight_N : the object's weight, along −y [N]
    gripper : the two fingers (default: :func:`touching_gripper` of the paper's finger, faces touching at stroke 0)
    fingers : the sides on the gripper, ("right", "left"), or one of them alone (the object then stays held)
    """

    obstacle: object
    y_m: float
    strokes_m: tuple
    mu_f: float = 0.0
    pull_m: float = 0.0
    pull_dir: tuple = (0.0, 1.0)
    weight_N: float = 0.0
    gripper: Gripper | None = None
    x_m: float = 0.0
    theta_rad: float = 0.0
    fingers: tuple = SIDES

    def __post_init__(self) -> None:
        if not hasattr(self.obstacle, "body_gap"):
            raise ValueError(f"grasp obstacle must be a geometry.obstacles shape, got {type(self.obstacle).__name__}")
        for name, unit in (("y_m", "m"), ("x_m", "m"), ("theta_rad", "rad"), ("weight_N", "N")):
            object.__setattr__(self, name, _finite(name, getattr(self, name), unit))
        try:
            st = tuple(float(v) for v in np.atleast_1d(np.asarray(self.strokes_m, float)))
        except (TypeError, ValueError):
            raise ValueError(f"grasp strokes_m must be lengths in m, got {self.strokes_m!r:.60}") from None
        if not st or not all(math.isfinite(v) and v > 0 for v in st) or any(b <= a for a, b in zip(st, st[1:])):
            raise ValueError(f"grasp strokes_m must be increasing positive lengths in m, got {self.strokes_m!r:.60}")
        object.__setattr__(self, "strokes_m", st)
        mu = _finite("mu_f", self.mu_f, "(dimensionless)")
        if mu < 0:
            raise ValueError(f"grasp mu_f must be a friction coefficient >= 0 (dimensionless), got {self.mu_f!r}")
        object.__setattr__(self, "mu_f", mu)
        pull = _finite("pull_m", self.pull_m, "m")
        if pull < 0:
            raise ValueError(f"grasp pull_m must be a travel >= 0 in m, got {self.pull_m!r}")
        object.__setattr__(self, "pull_m", pull)
        d = np.asarray(self.pull_dir, float).ravel()
        if d.shape != (2,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0:
            raise ValueError(f"grasp pull_dir must be a nonzero 2-vector (world x, y), got {self.pull_dir!r}")
        object.__setattr__(self, "pull_dir", tuple(float(v) for v in d / np.linalg.norm(d)))
        fingers = tuple(self.fingers)
        if not fingers or len(set(fingers)) != len(fingers) or any(f not in SIDES for f in fingers):
            raise ValueError(f"grasp fingers must be distinct sides from {SIDES}, got {self.fingers!r}")
        object.__setattr__(self, "fingers", fingers)
        if self.gripper is None:
            object.__setattr__(self, "gripper", touching_gripper(self.obstacle, theta=self.theta_rad))
        elif not isinstance(self.gripper, Gripper):
            raise ValueError(f"grasp gripper must be a Gripper, got {type(self.gripper).__name__}")

    @property
    def pose0(self) -> Pose:
        """The object's initial world pose."""
        return Pose((self.x_m, self.y_m), self.theta_rad)

    @property
    def label(self) -> str:
        ob = self.obstacle
        size = ", ".join(f"{k} {getattr(ob, k) * 1e3:g}mm" for k in ("radius", "a", "b", "width", "height")
                         if isinstance(getattr(ob, k, None), float))
        pull = f", pull {self.pull_m * 1e3:g}mm" if self.pull_m else ""
        return (f"{ob.name} ({size}) at y {self.y_m * 1e3:.4g}mm, strokes to {self.strokes_m[-1] * 1e3:g}mm, "
                f"mu_f={self.mu_f:g}{pull}, {len(self.fingers)} finger(s)")


def _check_side(side: str) -> str:
    if side not in SIDES:
        raise ValueError(f"finger side must be one of {SIDES}, got {side!r}")
    return side


def _sign(side: str) -> float:
    return 1.0 if _check_side(side) == "right" else -1.0
