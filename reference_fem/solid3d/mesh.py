"""The finger (or a strip) extruded over its half depth into 18-node quadratic wedges.

The 2D reference mesh (``reference_fem.mesh.build_mesh``: gmsh triangles of
the outline, P2 field) is extruded from the depth's mid-plane Z = 0 (a
symmetry plane, u_z = 0) to the free face Z = b/2 in ``n_layer`` layers,
thinner towards the free face where the transverse stress σ_zz falls to
zero (geometric grading, ``grading`` = first / last layer thickness).

Each element is the tensor product of a P2 triangle (6 nodes) and a
quadratic Lagrange segment in Z (3 nodes): the 18-node serendipity-free
quadratic wedge, complete to second order. Its scalar nodes are the 2D P2
DOFs s repeated on the 2·n_layer + 1 node planes c:

    scalar DOF  = c · n_s2 + s,      vector DOF = 3 · scalar + i  (i = x, y, z)
    element e   = l · n_tri + t      (layer l, triangle t; layer 0 on the mid-plane)
    local node  = c_loc · 6 + a      (c_loc = 0, 1, 2 in Z; a the P2 node of t)

Quadrature: the 2D rule of the reference (3 points, ``assembly.INTORDER``)
times 3-point Gauss–Legendre in Z (exact for the quadratic wedge's
linear-elastic stiffness on the straight extrusion), 9 points an element.
The extrusion is straight, so ∂/∂X, ∂/∂Y come from the 2D basis and ∂/∂Z
from the segment alone.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from ..assembly import discretise
from ..mesh import ReferenceMesh

__all__ = ["ExtrudedMesh", "extrude", "layer_planes", "OUTER_FACES"]

log = logging.getLogger(__name__)

OUTER_FACES = ("free", "slide")
_ZG = np.array([-math.sqrt(0.6), 0.0, math.sqrt(0.6)])
_WG = np.array([5.0, 8.0, 5.0]) / 9.0


def _segment_basis(zeta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Quadratic Lagrange values and d/dζ at ζ, nodes ζ = −1, 0, 1: shapes (3, n)."""
    L = np.stack([zeta * (zeta - 1) / 2, 1 - zeta**2, zeta * (zeta + 1) / 2])
    dL = np.stack([zeta - 0.5, -2 * zeta, zeta + 0.5])
    return L, dL


def layer_planes(half_depth: float, n_layer: int, grading: float) -> np.ndarray:
    """Layer boundaries 0 = Z_0 < … < Z_n = half_depth [m], geometric, Z_1 − Z_0 = grading·(Z_n − Z_{n−1})."""
    if n_layer < 1:
        raise ValueError(f"n_layer must be at least 1, got {n_layer}")
    if not (math.isfinite(grading) and grading >= 1.0):
        raise ValueError(f"grading (first / last layer thickness) must be >= 1, got {grading!r}")
    r = grading ** (-1.0 / (n_layer - 1)) if n_layer > 1 else 1.0
    h = r ** np.arange(n_layer)
    return np.concatenate([[0.0], np.cumsum(h) / h.sum() * half_depth])


@dataclass(frozen=True, eq=False)
class ExtrudedMesh:
    """Half-depth quadratic-wedge discretisation of a 2D reference mesh (plain arrays).

    Attributes
    ----------
    base : ReferenceMesh
        The 2D mesh that was extruded (outline, pads, material, b).
    z_planes : (n_layer + 1,) layer boundaries [m]; z_nodes : (2 n_layer + 1,) node planes [m]
    outer_face : {"free", "slide"}
        Z = b/2 traction free (the finger) or u_z = 0 there too (a second
        symmetry plane: the infinitely deep finger, i.e. plane strain; a check).
    G : (n_elem, 9, 18, 3) reference gradients ∂N_a/∂X_J [1/m]
    dV : (n_elem, 9) quadrature weight × Jacobian [m³] (half depth)
    edofs : (n_elem, 54) global vector DOFs, order (local node, i)
    n_s2 : scalar P2 DOFs of the 2D mesh; doflocs2 : (n_s2, 2) their X, Y [m]
    base_s2 : 2D scalar DOFs on the clamped base
    pad_s2 : dict label -> 2D scalar DOFs on that pad (all node planes are on the pad)
    vertex_s2 : (n_vertex,) 2D scalar DOF of each mesh vertex
    n_layer, grading : layer count and grading
    """

    base: ReferenceMesh
    z_planes: np.ndarray
    z_nodes: np.ndarray
    outer_face: str
    G: np.ndarray
    dV: np.ndarray
    edofs: np.ndarray
    n_s2: int
    doflocs2: np.ndarray
    base_s2: np.ndarray
    pad_s2: dict
    vertex_s2: np.ndarray
    n_layer: int
    grading: float

    @property
    def n_plane(self) -> int:
        return 2 * self.n_layer + 1

    @property
    def n_dof(self) -> int:
        return 3 * self.n_plane * self.n_s2

    @property
    def n_elem(self) -> int:
        return int(self.G.shape[0])

    @property
    def n_tri(self) -> int:
        return self.base.n_elem

    def vector_dofs(self, s2: np.ndarray, planes, comp: int) -> np.ndarray:
        """Vector DOFs of component ``comp`` at 2D scalar DOFs ``s2`` on node planes ``planes``."""
        planes = np.atleast_1d(np.asarray(planes, dtype=np.int64))
        return (3 * (planes[:, None] * self.n_s2 + np.asarray(s2)[None, :]) + comp).ravel()

    def describe(self) -> str:
        return (f"{self.n_layer} layers over b/2 = {self.z_planes[-1] * 1e3:.3g} mm (grading {self.grading:g}), "
                f"{self.n_elem} wedges, {self.n_dof} DOFs, in-plane size {self.base.mesh_size * 1e3:.3g} mm")


def extrude(mesh2d: ReferenceMesh, n_layer: int = 4, grading: float = 3.0, outer_face: str = "free") -> ExtrudedMesh:
    """Extrude ``mesh2d`` over half its depth b/2 into quadratic wedges (module docstring).

    Parameters
    ----------
    mesh2d : ReferenceMesh
        From ``reference_fem.build_mesh`` (or ``build_strip_mesh``); its b is the full depth.
    n_layer : int
        Element layers over the half depth.
    grading : float
        Thickness of the mid-plane layer over that of the free-face layer (>= 1).
    outer_face : {"free", "slide"}
    """
    if outer_face not in OUTER_FACES:
        raise ValueError(f"outer_face must be one of {OUTER_FACES}, got {outer_face!r}")
    zp = layer_planes(mesh2d.b / 2, int(n_layer), float(grading))
    z_nodes = np.empty(2 * n_layer + 1)
    z_nodes[0::2] = zp
    z_nodes[1::2] = 0.5 * (zp[:-1] + zp[1:])
    disc = discretise(mesh2d)
    basis = disc.basis
    N2 = np.stack([np.asarray(basis.basis[a][0]) for a in range(6)], axis=-1)  # (n_tri, nq2, 6)
    G2 = disc.G  # (n_tri, nq2, 6, 2)
    dx2 = basis.dx  # (n_tri, nq2) [m²]
    L, dL = _segment_basis(_ZG)  # (3 nodes, 3 Gauss points)
    hz = np.diff(zp)  # (n_layer,)
    n_tri, nq2 = dx2.shape
    # G[l, t, g, q2, c, a, J]
    gxy = np.einsum("tqaJ,cg->tgqcaJ", G2, L)
    gz = np.einsum("tqa,cg->tgqca", N2, dL)
    G = np.empty((n_layer, n_tri, 3, nq2, 3, 6, 3))
    G[..., :2] = gxy[None]
    G[..., 2] = gz[None] * (2.0 / hz)[:, None, None, None, None, None]
    G = G.reshape(n_layer * n_tri, 3 * nq2, 18, 3)
    dV = (dx2[None, :, None, :] * _WG[None, None, :, None] * (hz / 2)[:, None, None, None]).reshape(n_layer * n_tri, -1)
    s2 = basis.element_dofs.T  # (n_tri, 6)
    planes = 2 * np.arange(n_layer)[:, None, None] + np.arange(3)[None, :, None]  # (l, c, 1)
    sc = planes[:, None, :, :] * disc.n_s + s2[None, :, None, :]  # (l, t, c, a)
    edofs = (3 * sc.reshape(n_layer * n_tri, 18)[:, :, None] + np.arange(3)).reshape(-1, 54)
    pad_s2 = {int(k): disc.boundary_dofs(mesh2d, f"pad_{k}") for k in mesh2d.pad_labels}
    ext = ExtrudedMesh(
        base=mesh2d, z_planes=zp, z_nodes=z_nodes, outer_face=outer_face, G=np.ascontiguousarray(G),
        dV=dV, edofs=edofs, n_s2=int(disc.n_s), doflocs2=disc.doflocs, base_s2=disc.boundary_dofs(mesh2d, "base"),
        pad_s2=pad_s2, vertex_s2=np.asarray(basis.nodal_dofs[0]), n_layer=int(n_layer), grading=float(grading),
    )
    log.info("extruded mesh: %s", ext.describe())
    return ext
