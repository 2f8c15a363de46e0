"""The beam frame of a finger: nodes, elements, sections, joints, contact nodes.

Node numbering is fixed so that contact label k is node k at every density:

* front beam: 0 = base (0, 0), 1..n = crossbeam junctions, n+1 = tip (0, H);
* back beam: n+1+k = junction of crossbeam k (k = 1..n), 2n+2 = base (W, 0);
* then the interior nodes of every segment, segment by segment.

A *segment* is a member between two physical nodes (front/back segments
between junctions, a whole crossbeam). ``sparse`` (paper Table I) puts one
element on each front/back segment and two on each crossbeam (30 nodes,
38 elements for n = 9); ``dense`` splits each of those in two (68 / 76);
an integer m puts m elements on each front/back segment and 2m on each
crossbeam.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .design import DesignError, FinRayDesign

__all__ = ["BeamFrame", "FRONT", "BACK", "CROSS", "beam_frame", "elements_per_segment"]

FRONT, BACK, CROSS = 0, 1, 2
_DENSITIES = {"sparse": 1, "dense": 2}


def elements_per_segment(mesh: str | int) -> int:
    """Elements per front/back segment for a mesh name or count (crossbeams get twice as many)."""
    if isinstance(mesh, str):
        if mesh not in _DENSITIES:
            raise DesignError(f"mesh must be 'sparse', 'dense' or a positive integer, got {mesh!r}")
        return _DENSITIES[mesh]
    if isinstance(mesh, bool) or not isinstance(mesh, (int, np.integer)) or mesh < 1:
        raise DesignError(f"mesh must be 'sparse', 'dense' or a positive integer, got {mesh!r}")
    return int(mesh)


@dataclass(frozen=True)
class BeamFrame:
    """A planar frame. Arrays are plain numpy, SI units.

    Attributes
    ----------
    X : (n_node, 2) initial nodal coordinates [m]
    conn : (n_elem, 2) node indices of each element
    family : (n_elem,) FRONT, BACK or CROSS
    h : (n_elem,) in-plane section thickness [m] (the depth b is the design's)
    joint_end : (n_elem, 2) True where an element end sits at a physical joint
    clamped : node indices whose three DOFs are fixed (the base corners)
    contact_nodes : (n,) node index of contact label k at position k-1
    joint_nodes : node indices of physical joints (junctions and tip)
    tip : node index of the tip, where the front and back beams meet (n + 1)
    back_top : node index of the back beam's junction with the top crossbeam (2n + 1)
    member : (n_elem,) name of the physical member each element belongs to,
        e.g. "crossbeam 1" or "front beam, base to node 1"
    """

    X: np.ndarray
    conn: np.ndarray
    family: np.ndarray
    h: np.ndarray
    joint_end: np.ndarray
    clamped: tuple[int, ...]
    contact_nodes: np.ndarray
    joint_nodes: tuple[int, ...]
    tip: int = -1
    back_top: int = -1
    design: FinRayDesign = field(repr=False, default=None)
    member: tuple = ()

    @property
    def n_node(self) -> int:
        return len(self.X)

    @property
    def n_elem(self) -> int:
        return len(self.conn)

    @property
    def n_dof(self) -> int:
        return 3 * self.n_node


def beam_frame(design: FinRayDesign, mesh: str | int = "dense") -> BeamFrame:
    """Discretise ``design`` into a beam frame (see module docstring)."""
    m = elements_per_segment(mesh)
    n = design.n_crossbeams
    front = np.vstack([[0.0, 0.0], design.front_junctions(), design.tip])
    back = np.vstack([design.back_junctions(), [design.width, 0.0]])
    X = [*front, *back]
    tip, back_base = n + 1, 2 * n + 2

    def back_node(k: int) -> int:  # k = 1..n
        return n + 1 + k

    segments = []  # (a, b, family, n_sub, member name)

    def where(k: int) -> str:
        return "the base" if k == 0 else ("the tip" if k == n + 1 else f"node {k}")

    for k in range(n + 1):
        segments.append((k, k + 1, FRONT, m, f"front beam, {where(k)} to {where(k + 1)}"))
    back_chain = [back_base] + [back_node(k) for k in range(1, n + 1)] + [tip]
    for i, (a, b) in enumerate(zip(back_chain[:-1], back_chain[1:])):
        segments.append((a, b, BACK, m, f"back beam, {where(i)} to {where(i + 1)}"))
    for k in range(1, n + 1):
        segments.append((k, back_node(k), CROSS, 2 * m, f"crossbeam {k}"))

    thickness = {FRONT: design.h_front, BACK: design.h_back, CROSS: design.h_cross}
    conn, fam, member = [], [], []
    for a, b, f, n_sub, name in segments:
        member.extend([name] * n_sub)
        chain = [a]
        for i in range(1, n_sub):
            t = i / n_sub
            X.append((1 - t) * X[a] + t * X[b])
            chain.append(len(X) - 1)
        chain.append(b)
        conn.extend(zip(chain[:-1], chain[1:]))
        fam.extend([f] * n_sub)

    X = np.asarray(X, dtype=float)
    conn = np.asarray(conn, dtype=np.int64)
    fam = np.asarray(fam, dtype=np.int64)
    joint_nodes = tuple(list(range(1, n + 1)) + [back_node(k) for k in range(1, n + 1)] + [tip])
    is_joint = np.zeros(len(X), dtype=bool)
    is_joint[list(joint_nodes)] = True
    return BeamFrame(
        X=X,
        conn=conn,
        family=fam,
        h=np.array([thickness[f] for f in fam]),
        joint_end=is_joint[conn],
        clamped=(0, back_base),
        contact_nodes=np.arange(1, n + 1),
        joint_nodes=joint_nodes,
        tip=tip,
        back_top=back_node(n),
        design=design,
        member=tuple(member),
    )
