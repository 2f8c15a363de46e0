"""The rigid obstacles live in :mod:`geometry.obstacles` (both models touch them); re-exported here."""

from geometry.obstacles import SHAPES, BoxCorner, Cylinder, Plate, Pose, make_obstacle, spatial_gap

__all__ = ["Pose", "Cylinder", "Plate", "BoxCorner", "SHAPES", "make_obstacle", "spatial_gap"]
