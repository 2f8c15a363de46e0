"""gmsh (OpenCASCADE) geometry and linear triangle mesh of the finger or a strip.

The solid (geometry.continuum_outline): every member is a strip of its own
thickness along its centre line, every physical joint a disc of radius
R_node; the union (OCC fuse) is clipped to y >= 0 (the clamped base line) and
x >= x_face (the outer face of the front beam stays straight). Members that
start on the base line are extended below it before clipping, so the base
cut is a clean straight line across every member; at the tip the front and
back strips overlap and the tip joint disc rounds the outside corner. The
pad end points and centres are fragmented into the front face, so each pad
is a union of boundary curves, a named boundary group ``pad_k`` of length
2·R_node centred at its node's height; the base is the group ``base``.

The mesh is linear (P1) triangles; the solver uses quadratic P2 elements on
it (after gmsh ``setOrder(2)`` skfem's loader drops named boundaries,
docs/formulas.md). ``ReferenceMesh`` holds plain arrays only, so it pickles for
multiprocessing; ``skfem_mesh()`` rebuilds the skfem mesh on demand.
"""

from __future__ import annotations

import logging
import math
import threading
from dataclasses import dataclass, field

import numpy as np

from geometry import DesignError, FinRayDesign, continuum_outline
from geometry.outputs import replacing

__all__ = [
    "ReferenceMesh",
    "PadAt",
    "build_mesh",
    "build_strip_mesh",
    "default_mesh_size",
    "write_mesh",
    "N_THROUGH_DEFAULT",
    "N_THROUGH_QUICK",
]

log = logging.getLogger(__name__)

#: elements through the thinnest wall on the default and on the quick mesh
N_THROUGH_DEFAULT = 4
N_THROUGH_QUICK = 2
CONTACTS = ("pad", "point")
#: elements through the thinnest wall a finger mesh may have: with less than one the mesh cannot
#: follow the walls at all; more than MAX_THROUGH exceeds a few million unknowns
MIN_THROUGH = 1
MAX_THROUGH = 16
#: finger meshes are graded by default: fine at the joints, the quick size along the members
GRADED = True

_GMSH_LOCK = threading.Lock()


@dataclass(frozen=True)
class PadAt:
    """A pad centred at height ``y`` [m] on the straight front face, between or at the contact nodes.

    Passed among the ``nodes`` of ``solve_reference`` in place of a contact
    label. Its pad is every face DOF within ``pad_half_length`` of ``y``: a
    mesh need not have a vertex there, because the pad's tilt is free and
    so its resultant x-force acts at ``y`` exactly (the reaction of the
    tilt, Σ f_i (Y_i − y), is zero at equilibrium). Pads at the labelled
    nodes keep their own names (integer labels) and cache keys.
    """

    y: float

    def __post_init__(self) -> None:
        y = float(self.y)
        if not math.isfinite(y):
            raise ValueError(f"a pad centre height must be a finite number in m, got {self.y!r}")
        object.__setattr__(self, "y", y)

    def __repr__(self) -> str:
        return f"y={self.y * 1e3:.4g}mm"


@dataclass(frozen=True, eq=False)
class ReferenceMesh:
    """A linear triangle mesh of the reference solid, plain arrays only.

    Attributes
    ----------
    points : (n_vertex, 2) float
        Vertex coordinates [m].
    triangles : (n_elem, 3) int
        Counter-clockwise vertex indices.
    boundaries : dict[str, (n_edge, 2) int]
        Named boundary edges as vertex pairs: ``"base"`` (clamped) and
        ``"pad_k"`` for each contact label k.
    pad_labels : (n_pad,) int
        Contact labels, base to tip.
    pad_y : (n_pad,) float
        Pad centre heights y0 [m] (the node heights).
    pad_half_length : float
        Half the pad length, R_node [m].
    pad_vertex : (n_pad,) int
        Vertex at each pad centre (for ``contact="point"``).
    x_face : float
        x of the straight outer face carrying the pads [m].
    E, nu, b : float
        Young's modulus [Pa], Poisson's ratio [-], out-of-plane thickness [m].
    mesh_size : float
        Target element size used by gmsh [m].
    contact : {"pad", "point"}
        Default contact model for solves on this mesh.
    label : str
        What was meshed ("finger", "finger (quick)", "strip").
    design : FinRayDesign or None
        The finger design (None for a strip).
    """

    points: np.ndarray
    triangles: np.ndarray
    boundaries: dict
    pad_labels: np.ndarray
    pad_y: np.ndarray
    pad_half_length: float
    pad_vertex: np.ndarray
    x_face: float
    E: float
    nu: float
    b: float
    mesh_size: float
    contact: str = "pad"
    label: str = "finger"
    design: FinRayDesign | None = None
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.contact not in CONTACTS:
            raise ValueError(f"contact must be one of {CONTACTS}, got {self.contact!r}")

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_cache"] = {}
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)

    @property
    def n_vertex(self) -> int:
        return int(self.points.shape[0])

    @property
    def n_elem(self) -> int:
        return int(self.triangles.shape[0])

    def check_label(self, label) -> int:
        """Return ``label`` as int if it names a pad, else raise DesignError naming it.

        A :class:`PadAt` is returned as it is if its pad lies on the straight
        front face, clear of the base and of the tip joint.
        """
        if isinstance(label, PadAt):
            return self.check_height(label)
        if self.design is not None:
            return self.design.check_label(label)
        ok = isinstance(label, (int, np.integer)) and not isinstance(label, bool) and int(label) in set(
            self.pad_labels.tolist()
        )
        if not ok:
            raise DesignError(
                f"node label {label!r} does not exist: contact nodes are labelled "
                f"{', '.join(str(k) for k in self.pad_labels)}"
            )
        return int(label)

    def face_range(self) -> tuple[float, float]:
        """The lowest and highest pad centre [m] on the straight front face (a pad clear of base and tip)."""
        top = float(self.points[np.abs(self.points[:, 0] - self.x_face) < 1e-9 + 1e-6 * self.mesh_size, 1].max())
        if self.design is not None:  # the straight face ends where the tip joint's disc begins
            top = min(top, float(self.design.height - self.design.R_node))
        return self.pad_half_length + self.mesh_size, top - self.pad_half_length

    def check_height(self, pad: PadAt) -> PadAt:
        """``pad`` if its centre lies in :meth:`face_range`, else DesignError naming the height in mm."""
        lo, hi = self.face_range()
        if not lo <= pad.y <= hi:
            raise DesignError(f"pad centre y = {pad.y * 1e3:.4g} mm is off the straight front face: a pad of half "
                              f"length {self.pad_half_length * 1e3:.3g} mm is centred between {lo * 1e3:.4g} and "
                              f"{hi * 1e3:.4g} mm")
        return pad

    #: Derived objects a mesh keeps (its skfem mesh and P2 discretisation, a pad system with its symbolic
    #: factorisation per loaded pad set, step scales): at most this many, the least recently used dropped
    #: first. A study's worker meets a few dozen pad sets per mesh (Tables II-IV: about 40 keys), which the
    #: bound must hold, or every job re-analyses its pads.
    MEMO_SIZE = 256

    def memo(self, key, make):
        """``make()``, kept on this mesh under ``key`` (bounded by :data:`MEMO_SIZE`, least recently used
        dropped; never pickled with the mesh)."""
        if key in self._cache:
            value = self._cache.pop(key)
        else:
            value = make()
            while len(self._cache) >= self.MEMO_SIZE:
                self._cache.pop(next(iter(self._cache)))
        self._cache[key] = value  # the most recently used last
        return value

    def skfem_mesh(self):
        """The skfem ``MeshTri`` with named boundaries (``mesh.boundaries``), kept (:meth:`memo`)."""
        return self.memo("mesh", self._make_skfem_mesh)

    def _make_skfem_mesh(self):
        from skfem import MeshTri

        m = MeshTri(self.points.T.copy(), self.triangles.T.copy(), sort_t=False)
        facets = m.facets  # (2, n_facet), sorted vertex pairs
        n = self.n_vertex
        keys = facets[0].astype(np.int64) * n + facets[1]
        order = np.argsort(keys)
        named = {}
        for name, edges in self.boundaries.items():
            e = np.sort(np.asarray(edges, dtype=np.int64), axis=1)
            k = e[:, 0] * n + e[:, 1]
            pos = np.searchsorted(keys, k, sorter=order)
            idx = order[np.clip(pos, 0, len(order) - 1)]
            if not np.all(keys[idx] == k):
                raise RuntimeError(f"boundary {name!r}: edges not found among mesh facets")
            named[name] = np.sort(idx)
        return m.with_boundaries(named)


def default_mesh_size(design: FinRayDesign, quick: bool = False) -> float:
    """Default element size [m]: the thinnest wall over N_THROUGH_DEFAULT (or _QUICK)."""
    h_min = min(design.h_front, design.h_back, design.h_cross)
    return h_min / (N_THROUGH_QUICK if quick else N_THROUGH_DEFAULT)


def _check_size(mesh_size) -> float:
    try:
        value = float(mesh_size)
    except (TypeError, ValueError):
        raise ValueError(f"mesh_size must be a positive length in m, got {mesh_size!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"mesh_size must be a positive length in m, got {mesh_size!r}")
    return value


def _restore_signal_handlers() -> None:
    """Python's handlers of SIGINT and SIGTERM put back at the C level: gmsh's initialisation replaces them
    (a SIGTERM would end the process at once, without the run's cleanup). Main thread only."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return
    for sig in (signal.SIGINT, signal.SIGTERM):
        handler = signal.getsignal(sig)
        if handler is not None:
            signal.signal(sig, handler)


class _Gmsh:
    """Initialise gmsh if needed (quiet, no signal handler: works off the main thread)."""

    def __enter__(self):
        import gmsh

        _GMSH_LOCK.acquire()
        self.gmsh = gmsh
        self.owner = not gmsh.isInitialized()
        if self.owner:
            gmsh.initialize(readConfigFiles=False, interruptible=False)
            _restore_signal_handlers()
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("reference_fem")
        return gmsh

    def __exit__(self, *exc):
        try:
            self.gmsh.model.remove()
            if self.owner:
                self.gmsh.finalize()
        finally:
            _GMSH_LOCK.release()
        return False


def _strip_surface(occ, a, b, h, extend_start=0.0, extend_end=0.0):
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    d = (b - a) / np.linalg.norm(b - a)
    a = a - extend_start * d
    b = b + extend_end * d
    n = np.array([-d[1], d[0]]) * h / 2
    corners = [a + n, b + n, b - n, a - n]
    pts = [occ.addPoint(p[0], p[1], 0.0) for p in corners]
    lines = [occ.addLine(pts[i], pts[(i + 1) % 4]) for i in range(4)]
    return (2, occ.addPlaneSurface([occ.addCurveLoop(lines)]))


def _mesh_and_collect(gmsh, surfaces, x_face, y_base, pad_y, half, size, tol, grading=None):
    """Fragment pad points into the face, mesh, and return arrays.

    ``grading`` = (centres (n, 2) [m], near [m], far [m], size_far [m]): the
    element size is ``size`` within ``near`` of a centre and grows linearly
    to ``size_far`` at ``far`` (gmsh Distance + Threshold fields).
    """
    occ = gmsh.model.occ
    pts = [
        (0, occ.addPoint(x_face, y, 0.0))
        for y0 in pad_y
        for y in (y0 - half, y0, y0 + half)
    ]
    out, _ = occ.fragment(surfaces, pts)
    occ.synchronize()
    surfs = [e for e in out if e[0] == 2]
    curves = [c for _, c in gmsh.model.getBoundary(surfs, combined=True, oriented=False)]
    base, pads = [], {k: [] for k in range(len(pad_y))}
    for c in curves:
        x0, y0, _, x1, y1, _ = gmsh.model.getBoundingBox(1, c)
        if abs(y0 - y_base) < tol and abs(y1 - y_base) < tol:
            base.append(c)
        elif abs(x0 - x_face) < tol and abs(x1 - x_face) < tol:
            for k, yc in enumerate(pad_y):
                if y0 > yc - half - tol and y1 < yc + half + tol:
                    pads[k].append(c)
    if not base:
        raise RuntimeError("gmsh geometry: no boundary curve found on the base line")
    gmsh.model.addPhysicalGroup(2, [s for _, s in surfs], name="solid")
    gmsh.model.addPhysicalGroup(1, base, name="base")
    for k, cs in pads.items():
        if not cs:
            raise RuntimeError(f"gmsh geometry: pad {k + 1} found no boundary curve on the face")
        gmsh.model.addPhysicalGroup(1, cs, name=f"pad_{k + 1}")

    opt = gmsh.option.setNumber
    opt("Mesh.MeshSizeMin", size)
    opt("Mesh.MeshSizeMax", size if grading is None else grading[3])
    if grading is not None:
        centres, near, far, size_far = grading
        fld = gmsh.model.mesh.field
        tags = [gmsh.model.occ.addPoint(float(x), float(y), 0.0) for x, y in centres]
        gmsh.model.occ.synchronize()
        dist = fld.add("Distance")
        fld.setNumbers(dist, "PointsList", tags)
        thr = fld.add("Threshold")
        fld.setNumber(thr, "InField", dist)
        fld.setNumber(thr, "SizeMin", size)
        fld.setNumber(thr, "SizeMax", size_far)
        fld.setNumber(thr, "DistMin", near)
        fld.setNumber(thr, "DistMax", far)
        fld.setAsBackgroundMesh(thr)
    opt("Mesh.MeshSizeFromPoints", 0)
    opt("Mesh.MeshSizeFromCurvature", 0)
    opt("Mesh.MeshSizeExtendFromBoundary", 0)
    opt("Mesh.Algorithm", 6)
    gmsh.model.mesh.generate(2)

    tags, coords, _ = gmsh.model.mesh.getNodes()
    xyz = coords.reshape(-1, 3)
    lookup = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
    lookup[tags.astype(np.int64)] = np.arange(len(tags))
    tri = []
    for _, s in surfs:
        etypes, _, enodes = gmsh.model.mesh.getElements(2, s)
        for et, en in zip(etypes, enodes):
            if et != 2:
                raise RuntimeError(f"gmsh produced element type {et}, expected 3-node triangles")
            tri.append(lookup[en.astype(np.int64)].reshape(-1, 3))
    tri = np.vstack(tri)

    def edges_of(curve_tags):
        out_edges = []
        for c in curve_tags:
            etypes, _, enodes = gmsh.model.mesh.getElements(1, c)
            for et, en in zip(etypes, enodes):
                out_edges.append(lookup[en.astype(np.int64)].reshape(-1, 2))
        return np.vstack(out_edges)

    bnd = {"base": edges_of(base)}
    pad_edges = [edges_of(pads[k]) for k in range(len(pad_y))]

    used, inverse = np.unique(tri, return_inverse=True)
    renum = np.full(len(tags), -1, dtype=np.int64)
    renum[used] = np.arange(len(used))
    points = xyz[used, :2].copy()
    tri = inverse.reshape(-1, 3)
    # counter-clockwise orientation
    p = points[tri]
    area2 = (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1]) - (p[:, 2, 0] - p[:, 0, 0]) * (
        p[:, 1, 1] - p[:, 0, 1]
    )
    tri[area2 < 0] = tri[area2 < 0][:, [0, 2, 1]]
    bnd = {k: renum[v] for k, v in bnd.items()}
    pad_edges = [renum[v] for v in pad_edges]
    centre = np.array(
        [int(np.argmin(np.hypot(points[:, 0] - x_face, points[:, 1] - y0))) for y0 in pad_y], dtype=np.int64
    )
    return points, tri, bnd, pad_edges, centre


def build_mesh(
    design: FinRayDesign | None = None,
    mesh_size: float | None = None,
    quick: bool = False,
    contact: str = "pad",
    graded: bool = GRADED,
) -> ReferenceMesh:
    """Mesh the finger once; reuse the result for any number of load cases.

    Parameters
    ----------
    design : FinRayDesign, optional
        The finger (default ``FinRayDesign()``).
    mesh_size : float, optional
        Target element size [m]. Default: the thinnest wall / 4
        (``N_THROUGH_DEFAULT``), or / 2 (``N_THROUGH_QUICK``) with ``quick``.
    quick : bool
        Use the coarser quick default size (ignored if ``mesh_size`` is given).
    contact : {"pad", "point"}
        Default contact model for solves on this mesh.
    graded : bool
        ``mesh_size`` within R_node + h/4 of every joint centre, growing to
        the quick size (the thinnest wall / ``N_THROUGH_QUICK``) over 1.5 h
        (h the thickest wall) along the members; False: ``mesh_size``
        everywhere. A mesh no finer than the quick size is uniform either way.

    Returns
    -------
    ReferenceMesh

    Raises
    ------
    ValueError
        If ``mesh_size`` is not a positive length in m, gives fewer than
        ``MIN_THROUGH`` or more than ``MAX_THROUGH`` elements through the
        thinnest wall, or ``contact`` is unknown.
    """
    design = FinRayDesign() if design is None else design
    if contact not in CONTACTS:
        raise ValueError(f"contact must be one of {CONTACTS}, got {contact!r}")
    size = default_mesh_size(design, quick) if mesh_size is None else _check_size(mesh_size)
    h_min = min(design.h_front, design.h_back, design.h_cross)
    if not MIN_THROUGH <= h_min / size <= MAX_THROUGH:
        raise ValueError(
            f"mesh_size must give {MIN_THROUGH}-{MAX_THROUGH} elements through the thinnest wall "
            f"({h_min * 1e3:g} mm): between {h_min / MAX_THROUGH * 1e3:.3g} and {h_min / MIN_THROUGH * 1e3:.3g} mm, "
            f"got {size * 1e3:.3g} mm (in m: {size!r})"
        )
    outline = continuum_outline(design)
    pad_y = np.array([p.y for p in outline.pads])
    half = outline.pads[0].half_length
    h_max = max(m.h for m in outline.members)
    with _Gmsh() as gmsh:
        occ = gmsh.model.occ
        shapes = []
        for m in outline.members:
            on_base = abs(m.start[1] - outline.y_base) < 1e-12
            shapes.append(_strip_surface(occ, m.start, m.end, m.h, extend_start=2 * h_max if on_base else 0.0))
        for c in outline.joints:
            r = outline.joint_radius
            shapes.append((2, occ.addDisk(float(c[0]), float(c[1]), 0.0, r, r)))
        union, _ = occ.fuse(shapes[:1], shapes[1:])
        span = 4 * max(design.width, design.height)
        box = occ.addRectangle(outline.x_face, outline.y_base, 0.0, span, span)
        solid, _ = occ.intersect(union, [(2, box)])
        occ.synchronize()
        grading = None
        size_far = h_min / N_THROUGH_QUICK if graded else size
        if size_far > size:
            # fine in and next to the joints (re-entrant corners, pad edges: where the error is), the
            # quick mesh's size along the members' middles
            near = outline.joint_radius + h_max / 4
            grading = (outline.joints, near, near + 1.5 * h_max, size_far)
        points, tri, bnd, pad_edges, centre = _mesh_and_collect(
            gmsh, solid, outline.x_face, outline.y_base, pad_y, half, size, tol=1e-3 * h_max, grading=grading
        )
    labels = np.array(design.contact_labels, dtype=np.int64)
    for k, e in zip(labels, pad_edges):
        bnd[f"pad_{k}"] = e
    log.info("finger mesh: %d vertices, %d triangles, size %.3g m", len(points), len(tri), size)
    return ReferenceMesh(
        points=points,
        triangles=tri,
        boundaries=bnd,
        pad_labels=labels,
        pad_y=pad_y,
        pad_half_length=float(half),
        pad_vertex=centre,
        x_face=float(outline.x_face),
        E=float(design.E),
        nu=float(design.nu),
        b=float(design.b),
        mesh_size=size,
        contact=contact,
        label="finger (quick)" if (quick and mesh_size is None) else "finger",
        design=design,
    )


def build_strip_mesh(
    length: float,
    thickness: float,
    E: float,
    nu: float,
    b: float,
    mesh_size: float | None = None,
    pad_half_length: float | None = None,
    contact: str = "pad",
) -> ReferenceMesh:
    """A straight vertical strip clamped at y = 0 with one end pad, through the same machinery.

    The strip occupies x_face <= x <= x_face + thickness, 0 <= y <= length,
    with x_face = -thickness/2 (centre line x = 0). Pad 1 is the segment of
    the left face x = x_face, length − 2c <= y <= length (c = pad half
    length, default thickness/2); its centre y0 = length − c is where a pad
    load acts (the pad carries no moment about y0).

    Parameters
    ----------
    length, thickness, b : float
        Strip length, in-plane thickness, out-of-plane width [m].
    E, nu : float
        Young's modulus [Pa], Poisson's ratio [-].
    mesh_size : float, optional
        Element size [m] (default thickness / 4).

    Returns
    -------
    ReferenceMesh with pad label 1.
    """
    size = thickness / N_THROUGH_DEFAULT if mesh_size is None else _check_size(mesh_size)
    for name, v, unit in (("length", length, "m"), ("thickness", thickness, "m"), ("b", b, "m"), ("E", E, "Pa")):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be positive (in {unit}), got {v!r}")
    c = thickness / 2 if pad_half_length is None else float(pad_half_length)
    x_face = -thickness / 2
    y0 = np.array([length - c])
    with _Gmsh() as gmsh:
        occ = gmsh.model.occ
        s = occ.addRectangle(x_face, 0.0, 0.0, thickness, length)
        occ.synchronize()
        points, tri, bnd, pad_edges, centre = _mesh_and_collect(
            gmsh, [(2, s)], x_face, 0.0, y0, c, size, tol=1e-3 * thickness
        )
    bnd["pad_1"] = pad_edges[0]
    return ReferenceMesh(
        points=points,
        triangles=tri,
        boundaries=bnd,
        pad_labels=np.array([1]),
        pad_y=y0,
        pad_half_length=c,
        pad_vertex=centre,
        x_face=x_face,
        E=float(E),
        nu=float(nu),
        b=float(b),
        mesh_size=size,
        contact=contact,
        label="strip",
        design=None,
    )


def write_mesh(mesh: ReferenceMesh, path) -> None:
    """Write the mesh with meshio (triangles plus the named boundary lines).

    Each cell carries ``gmsh:physical``-style integer ``group`` data (0 for the
    solid, 1.. for the boundaries, in ``mesh.boundaries`` order) and the
    names are stored as meshio ``field_data``.
    """
    import meshio

    names = list(mesh.boundaries)
    cells = [("triangle", mesh.triangles)] + [("line", mesh.boundaries[k]) for k in names]
    group = [np.zeros(mesh.n_elem, dtype=np.int64)] + [
        np.full(len(mesh.boundaries[k]), i + 1, dtype=np.int64) for i, k in enumerate(names)
    ]
    field_data = {"solid": np.array([0, 2])}
    field_data.update({k: np.array([i + 1, 1]) for i, k in enumerate(names)})
    pts = np.column_stack([mesh.points, np.zeros(mesh.n_vertex)])
    with replacing(path) as tmp:
        meshio.write(str(tmp), meshio.Mesh(pts, cells, cell_data={"group": group}, field_data=field_data))
