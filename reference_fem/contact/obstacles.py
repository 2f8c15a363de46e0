"""The rigid obstacles live in :mod:`geometry.obstacles` (both models touch them); re-exported here."""

from geometry.obstacles import (OBJECTS, SHAPES, BoxCorner, Cylinder, Ellipse, Mirrored, Plate, Pose, RoundedBox,
                                make_obstacle, plate_between, spatial_gap)

__all__ = ["Pose", "Cylinder", "Plate", "BoxCorner", "RoundedBox", "Ellipse", "Mirrored", "plate_between", "OBJECTS",
           "SHAPES", "make_obstacle", "spatial_gap"]
