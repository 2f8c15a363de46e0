"""A rectangular elastic block meshed with gmsh, graded towards a point of its front face: the closed-form checks.

The block occupies 0 <= x <= depth, y_lo <= y <= y_lo + width (front face x = 0,
``x_face`` = 0). Named boundaries: ``base`` the back face x = depth, ``bottom``
y = y_lo, ``top``. The element size is ``size_near`` within ``near`` of the grading
point (0, y_c) and grows to ``size_far`` at ``far`` (gmsh Distance + Threshold).
"""

from __future__ import annotations

import math

import numpy as np

from ..mesh import ReferenceMesh

__all__ = ["build_block_mesh"]


def _edges(gmsh, lookup, curves):
    out = []
    for c in curves:
        _, _, enodes = gmsh.model.mesh.getElements(1, c)
        for en in enodes:
            out.append(lookup[en.astype(np.int64)].reshape(-1, 2))
    return np.vstack(out)


def build_block_mesh(width: float, depth: float, E: float, nu: float, b: float, size_near: float,
                     size_far: float | None = None, y_c: float | None = None, near: float = 0.0,
                     far: float | None = None, y_lo: float = 0.0) -> ReferenceMesh:
    """The block as a :class:`ReferenceMesh` (no pads; ``label`` "block"), see the module docstring. Lengths [m],
    E [Pa]."""
    import gmsh

    for name, v in (("width", width), ("depth", depth), ("b", b), ("E", E), ("size_near", size_near)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be positive (m, or Pa for E), got {v!r}")
    size_far = size_near if size_far is None else size_far
    y_c = y_lo + width / 2 if y_c is None else y_c
    far = max(width, depth) if far is None else far
    owner = not gmsh.isInitialized()
    if owner:
        gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("block")
        occ = gmsh.model.occ
        s = occ.addRectangle(0.0, y_lo, 0.0, depth, width)
        p = occ.addPoint(0.0, y_c, 0.0)
        occ.synchronize()
        curves = [c for _, c in gmsh.model.getBoundary([(2, s)], oriented=False)]
        fld = gmsh.model.mesh.field
        dist = fld.add("Distance")
        fld.setNumbers(dist, "PointsList", [p])
        thr = fld.add("Threshold")
        fld.setNumber(thr, "InField", dist)
        for k, v in (("SizeMin", size_near), ("SizeMax", size_far), ("DistMin", near), ("DistMax", far)):
            fld.setNumber(thr, k, v)
        fld.setAsBackgroundMesh(thr)
        for k, v in (("Mesh.MeshSizeFromPoints", 0), ("Mesh.MeshSizeFromCurvature", 0),
                     ("Mesh.MeshSizeExtendFromBoundary", 0), ("Mesh.Algorithm", 6),
                     ("Mesh.MeshSizeMin", size_near), ("Mesh.MeshSizeMax", size_far)):
            gmsh.option.setNumber(k, v)
        gmsh.model.mesh.generate(2)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        lookup = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
        lookup[tags.astype(np.int64)] = np.arange(len(tags))
        _, _, en = gmsh.model.mesh.getElements(2, s)
        tri = lookup[en[0].astype(np.int64)].reshape(-1, 3)
        named = {}
        for c in curves:  # gmsh pads bounding boxes by 1e-7: classify by the box centre
            x0, y0, _, x1, y1, _ = gmsh.model.getBoundingBox(1, c)
            cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
            if abs(cx - depth) < 0.25 * depth:
                named["base"] = _edges(gmsh, lookup, [c])
            elif abs(cy - y_lo) < 0.25 * width:
                named["bottom"] = _edges(gmsh, lookup, [c])
            elif abs(cy - y_lo - width) < 0.25 * width:
                named["top"] = _edges(gmsh, lookup, [c])
        xyz = coords.reshape(-1, 3)
    finally:
        gmsh.model.remove()
        if owner:
            gmsh.finalize()
    used, inv = np.unique(tri, return_inverse=True)
    renum = np.full(len(xyz), -1, dtype=np.int64)
    renum[used] = np.arange(len(used))
    points = xyz[used, :2].copy()
    tri = inv.reshape(-1, 3)
    q = points[tri]
    area2 = (q[:, 1, 0] - q[:, 0, 0]) * (q[:, 2, 1] - q[:, 0, 1]) - (q[:, 2, 0] - q[:, 0, 0]) * (q[:, 1, 1] - q[:, 0, 1])
    tri[area2 < 0] = tri[area2 < 0][:, [0, 2, 1]]
    return ReferenceMesh(points=points, triangles=tri, boundaries={k: renum[v] for k, v in named.items()},
                         pad_labels=np.zeros(0, dtype=np.int64), pad_y=np.zeros(0), pad_half_length=size_near,
                         pad_vertex=np.zeros(0, dtype=np.int64), x_face=0.0, E=float(E), nu=float(nu), b=float(b),
                         mesh_size=float(size_near), label="block", design=None)
