"""The contact boundary: P2 boundary facets of the finger and their Gauss points.

The finger's boundary facets that may touch an object are found from the mesh
itself (every boundary edge, the clamped base excepted, kept by a
selection): for the finger, the front beam's outer face (x = x_face) and the
rounded tip above it. On each facet the P2 field is the 1D quadratic through
its two vertices and its midpoint DOF, evaluated at ``n_gp`` Gauss points.

Arrays (n_f facets, n_gp points per facet)
------------------------------------------
sdofs (n_f, 3)        scalar P2 DOFs of each facet: vertex 0, vertex 1, midpoint
N (n_gp, 3)           1D quadratic shape values at the Gauss points [-]
w (n_f, n_gp)         weight × facet length × out-of-plane thickness b [m²]
X (n_f, n_gp, 2)      reference positions of the Gauss points [m]
s (n_f, n_gp)         arc-length coordinate along the contact boundary from its lowest end [m]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..assembly import discretise
from ..mesh import ReferenceMesh

__all__ = ["ContactBoundary", "contact_boundary", "front_face_edges", "boundary_edges"]


@dataclass(frozen=True, eq=False)
class ContactBoundary:
    """Gauss points of the facets that may touch an obstacle (module docstring for the arrays)."""

    sdofs: np.ndarray
    N: np.ndarray
    w: np.ndarray
    X: np.ndarray
    s: np.ndarray
    edges: np.ndarray

    @property
    def n_facet(self) -> int:
        return int(self.sdofs.shape[0])

    @property
    def n_gp(self) -> int:
        return int(self.N.shape[0])

    def dofs(self) -> np.ndarray:
        """(n_f, 6) global DOFs of each facet in the order (a, i): 2·sdof + i."""
        return (2 * self.sdofs[:, :, None] + np.arange(2)).reshape(self.n_facet, 6)

    def positions(self, u: np.ndarray) -> np.ndarray:
        """Current positions x = X + u of the Gauss points (n_f, n_gp, 2) [m] for the P2 field u (n_dof,)."""
        ux = u[2 * self.sdofs] @ self.N.T
        uy = u[2 * self.sdofs + 1] @ self.N.T
        return self.X + np.stack([ux, uy], axis=-1)


def boundary_edges(mesh: ReferenceMesh) -> np.ndarray:
    """Every boundary edge (n, 2) of the mesh as vertex pairs, the clamped base excepted."""
    tri = mesh.triangles
    e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    uniq, count = np.unique(e, axis=0, return_counts=True)
    edges = uniq[count == 1]
    base = {tuple(v) for v in np.sort(mesh.boundaries["base"], axis=1)}
    return np.array([v for v in edges if tuple(v) not in base], dtype=np.int64).reshape(-1, 2)


def front_face_edges(mesh: ReferenceMesh) -> np.ndarray:
    """The boundary edges of the front beam's outer face: on x = x_face, and (a finger) the rounded tip
    beyond the straight face, on the outside of the front beam (within half its thickness of x_face)."""
    edges = boundary_edges(mesh)
    P = mesh.points
    mid = 0.5 * (P[edges[:, 0]] + P[edges[:, 1]])
    tol = 1e-6 * mesh.mesh_size + 1e-12
    on_face = (np.abs(P[edges[:, 0], 0] - mesh.x_face) < tol) & (np.abs(P[edges[:, 1], 0] - mesh.x_face) < tol)
    if mesh.design is None:
        return edges[on_face]
    d = mesh.design
    top = float(d.height - d.R_node)
    # the tip joint's disc rounds the outer corner: its outer boundary above the straight face, on the front side
    tip = (mid[:, 1] > top - tol) & (mid[:, 0] < mesh.x_face + 0.5 * d.h_front + d.R_node)
    tip &= np.hypot(mid[:, 0] - (mesh.x_face + 0.5 * d.h_front), mid[:, 1] - d.height) > 0.5 * d.R_node
    tip &= mid[:, 0] < mesh.x_face + 0.5 * d.h_front + tol
    return edges[on_face | tip]


def _order_along(edges: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Edges sorted from the lowest end and the arc length at each edge's start (chains joined end to end)."""
    mid_y = 0.5 * (P[edges[:, 0], 1] + P[edges[:, 1], 1])
    order = np.argsort(mid_y, kind="stable")
    e = edges[order].copy()
    flip = P[e[:, 0], 1] > P[e[:, 1], 1]
    e[flip] = e[flip][:, ::-1]
    L = np.linalg.norm(P[e[:, 1]] - P[e[:, 0]], axis=1)
    s0 = np.concatenate([[0.0], np.cumsum(L)[:-1]]) + P[e[0, 0], 1]
    return e, s0


def contact_boundary(mesh: ReferenceMesh, edges: np.ndarray | None = None, n_gp: int = 4) -> ContactBoundary:
    """The :class:`ContactBoundary` of ``edges`` (default :func:`front_face_edges`) with ``n_gp`` Gauss points.

    The arc length s starts at the height of the lowest edge's lower vertex, so on a straight face
    from the base s equals the reference height Y [m].
    """
    disc = discretise(mesh)
    edges = front_face_edges(mesh) if edges is None else np.asarray(edges, dtype=np.int64)
    if len(edges) == 0:
        raise ValueError("the contact boundary has no facets")
    P = mesh.points
    edges, s0 = _order_along(edges, P)
    vdofs = disc.basis.nodal_dofs[0]
    mid = 0.5 * (P[edges[:, 0]] + P[edges[:, 1]])
    dist, mdof = cKDTree(disc.doflocs).query(mid)
    if np.max(dist) > 1e-9 * mesh.mesh_size + 1e-15:
        raise RuntimeError("contact boundary: an edge's midpoint DOF was not found")
    sdofs = np.column_stack([vdofs[edges[:, 0]], vdofs[edges[:, 1]], mdof]).astype(np.int64)
    xg, wg = np.polynomial.legendre.leggauss(n_gp)
    t = 0.5 * (xg + 1.0)  # on [0, 1]
    N = np.column_stack([(1 - t) * (1 - 2 * t), t * (2 * t - 1), 4 * t * (1 - t)])
    L = np.linalg.norm(P[edges[:, 1]] - P[edges[:, 0]], axis=1)
    w = 0.5 * wg[None, :] * L[:, None] * mesh.b
    X = P[edges[:, 0]][:, None, :] * (1 - t)[None, :, None] + P[edges[:, 1]][:, None, :] * t[None, :, None]
    s = s0[:, None] + L[:, None] * t[None, :]
    return ContactBoundary(sdofs=sdofs, N=N, w=w, X=X, s=s, edges=edges)
