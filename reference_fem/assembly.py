"""Total-Lagrangian internal force and tangent on P2 triangles, batched over elements.

Unknowns are the nodal displacements of a quadratic (P2) Lagrange field on
the linear gmsh triangles, two per scalar DOF s: global index 2·s + i
(i = 0 for x, 1 for y), the same interleaving as skfem's
``ElementVector(ElementTriP2())``.

Per Newton iteration the deformation gradient F = I + ∇u is evaluated once
at every quadrature point, the material law gives P and A = ∂P/∂F there
(material.py), and then

    f_int[a i] = Σ_q w_q b P_iJ ∂N_a/∂X_J                      (internal force)
    K[a i, b k] = Σ_q w_q b ∂N_a/∂X_J A_iJkL ∂N_b/∂X_L         (tangent)

are formed for all elements at once and scattered into a fixed sparsity
pattern (``Pattern``), so no sparse-matrix construction happens inside
Newton. The same weak forms written as skfem ``LinearForm``/``BilinearForm``
with F passed as a field live in ``forms.py``; a test checks that both agree.

Quadrature: the 3-point rule (``intorder=2``), exact for the linear-elastic
P2 stiffness on straight triangles and the lowest order that keeps P2 free of
spurious zero-energy modes. Measured on the default finger mesh (14 472
triangles, 63 k DOFs): one internal force + tangent evaluation ≈ 0.1 s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from reference_fem import kernels

from .material import MaterialState, check_weight, lame, stress_and_tangent
from .mesh import ReferenceMesh

__all__ = ["Discretisation", "discretise", "Pattern", "make_pattern", "INTORDER"]

INTORDER = 2


@dataclass(frozen=True, eq=False)
class Discretisation:
    """P2 field on a ReferenceMesh: basis gradients, weights and DOF maps.

    Attributes
    ----------
    G : (n_elem, n_qp, 6, 2) reference gradients ∂N_a/∂X_J [1/m]
    dV : (n_elem, n_qp) quadrature weights × Jacobian × thickness b [m³]
    edofs : (n_elem, 12) global DOFs of each element, order (a, i)
    doflocs : (n_s, 2) reference coordinates of the scalar DOFs [m]
    n_s : number of scalar P2 DOFs (n_dof = 2·n_s)
    B : (n_elem, 4·n_qp, 12) gradient operator, rows (q, i, J), columns (b, k):
        ∇u_iJ at point q = Σ B[(q,i,J),(b,k)] u_bk [1/m]
    basis : skfem scalar P2 ``Basis`` (for probes, interpolation, export)
    """

    G: np.ndarray
    dV: np.ndarray
    edofs: np.ndarray
    doflocs: np.ndarray
    n_s: int
    basis: object
    B: np.ndarray

    @property
    def n_dof(self) -> int:
        return 2 * self.n_s

    @property
    def n_elem(self) -> int:
        return int(self.G.shape[0])

    def boundary_dofs(self, mesh: ReferenceMesh, name: str) -> np.ndarray:
        """Scalar DOFs (vertices and edge midpoints) on a named boundary."""
        sm = mesh.skfem_mesh()
        return np.unique(self.basis.get_dofs(sm.boundaries[name]).all())

    def deformation_gradient(self, u: np.ndarray) -> np.ndarray:
        """F = I + ∇u at every quadrature point, shape (n_elem, n_qp, 2, 2)."""
        nq = self.G.shape[1]
        F = (self.B @ u[self.edofs][:, :, None]).reshape(self.n_elem, nq, 2, 2)
        F[..., 0, 0] += 1.0
        F[..., 1, 1] += 1.0
        return F

    def internal_force(self, P: np.ndarray) -> np.ndarray:
        """Assemble f_int (n_dof,) [N] from P (n_elem, n_qp, 2, 2) [Pa]."""
        Pw = (P * self.dV[..., None, None]).reshape(self.n_elem, -1, 1)
        fe = np.swapaxes(self.B, -1, -2) @ Pw
        return np.bincount(self.edofs.ravel(), weights=fe.ravel(), minlength=self.n_dof)

    def element_tangent(self, A: np.ndarray) -> np.ndarray:
        """Element tangents (n_elem, 12, 12) [N/m] from A (n_elem, n_qp, 2, 2, 2, 2) [Pa].

        K_e = Bᵀ · blockdiag_q(w_q b A_q) · B with 12×12 batched matmuls
        (measured on the default mesh: one einsum 0.26 s, einsum with an
        optimised path 0.04 s, this form 0.03 s).
        """
        ne, nq = self.dV.shape
        Aw = (A * self.dV[..., None, None, None, None]).reshape(ne, nq, 4, 4)
        Ab = np.zeros((ne, nq, 4, nq, 4))
        for q in range(nq):
            Ab[:, q, :, q, :] = Aw[:, q]
        Ab = Ab.reshape(ne, 4 * nq, 4 * nq)
        return np.swapaxes(self.B, -1, -2) @ (Ab @ self.B)


def discretise(mesh: ReferenceMesh) -> Discretisation:
    """The P2 discretisation of ``mesh`` (built once, kept on the mesh: ``ReferenceMesh.memo``)."""
    return mesh.memo("disc", lambda: _discretisation(mesh))


def _discretisation(mesh: ReferenceMesh) -> Discretisation:
    from skfem import Basis, ElementTriP2

    basis = Basis(mesh.skfem_mesh(), ElementTriP2(), intorder=INTORDER)
    G = np.stack([basis.basis[a][0].grad for a in range(6)])  # (6, 2, nel, nq)
    G = np.ascontiguousarray(G.transpose(2, 3, 0, 1))
    dV = basis.dx * mesh.b
    sd = basis.element_dofs.T  # (nel, 6)
    edofs = (2 * sd[:, :, None] + np.arange(2)[None, None, :]).reshape(-1, 12)
    ne, nq = dV.shape
    B = np.zeros((ne, nq, 2, 2, 6, 2))  # (e, q, i, J, b, k): δ_ik ∂N_b/∂X_J
    GT = G.transpose(0, 1, 3, 2)
    B[:, :, 0, :, :, 0] = GT
    B[:, :, 1, :, :, 1] = GT
    disc = Discretisation(
        G=G, dV=dV, edofs=edofs, doflocs=basis.doflocs.T.copy(), n_s=int(basis.N), basis=basis,
        B=B.reshape(ne, 4 * nq, 12),
    )
    return disc


@dataclass(frozen=True, eq=False)
class Pattern:
    """Fixed sparsity of the reduced tangent Tᵀ K T, u = T q.

    ``data = bincount(slot, weights=coef * Ke.ravel()[src])`` gives the CSR
    values directly from the element matrices, with T folded in: each full
    DOF maps to at most two reduced unknowns (a pad x-DOF to u0 and φ).
    """

    src: np.ndarray
    coef: np.ndarray
    slot: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    n_red: int

    def matrix(self, Ke: np.ndarray) -> sp.csr_matrix:
        data = np.bincount(self.slot, weights=self.coef * Ke.ravel()[self.src], minlength=len(self.indices))
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.n_red, self.n_red))


def make_pattern(disc: Discretisation, T: sp.csr_matrix) -> Pattern:
    """Precompute the reduced sparsity pattern for transformation T (n_dof × n_red)."""
    T = sp.csr_matrix(T)
    T.sort_indices()
    n_red = T.shape[1]
    R = np.repeat(disc.edofs, 12, axis=1).ravel()
    C = np.tile(disc.edofs, (1, 12)).ravel()
    deg = np.diff(T.indptr)
    nr, nc = deg[R], deg[C]
    cnt = nr * nc
    src = np.repeat(np.arange(len(R)), cnt)
    start = np.cumsum(cnt) - cnt
    o = np.arange(int(cnt.sum())) - np.repeat(start, cnt)
    ncs = nc[src]
    tr = T.indptr[R[src]] + o // ncs
    tc = T.indptr[C[src]] + o % ncs
    rows, cols = T.indices[tr], T.indices[tc]
    coef = T.data[tr] * T.data[tc]
    keys = rows.astype(np.int64) * n_red + cols
    ukeys, slot = np.unique(keys, return_inverse=True)
    urows = ukeys // n_red
    indices = (ukeys % n_red).astype(np.int32)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(urows, minlength=n_red))]).astype(np.int32)
    return Pattern(src=src, coef=coef, slot=slot.ravel(), indptr=indptr, indices=indices, n_red=n_red)


def evaluate(
    disc: Discretisation, u: np.ndarray, E: float, nu: float, material: str, plane: str, tangent: bool = True,
    kernel: str | None = None, f: float | None = None,
) -> tuple[np.ndarray, MaterialState, np.ndarray, np.ndarray | None]:
    """F, material state, f_int and (optionally) element tangents at displacement u.

    ``plane``: "stress", "strain" or "depth" with its plane-strain weight ``f``
    (``material.stress_and_tangent``). ``kernel``: "numpy" (batched numpy, the
    definition) or "numba" (``kernels``, neo-Hookean only; its state carries no
    A); default numba where available.
    """
    w = check_weight(plane, f)
    if kernel is None:
        kernel = "numba" if material == "neo-hookean" and kernels.available() else "numpy"
    F = disc.deformation_gradient(u)
    if kernel == "numba":
        lam, mu = lame(E, nu)
        fe, Ke, P, J, lam3 = kernels.neo_hookean_elements(disc.B, u[disc.edofs], disc.dV, lam, mu, w, tangent)
        S33 = np.zeros_like(J)  # the depth average of S₃₃: 0 in plane stress, w·λ ln J₂ otherwise
        if w > 0.0:
            with np.errstate(invalid="ignore", divide="ignore"):
                S33 = w * lam * np.log(F[..., 0, 0] * F[..., 1, 1] - F[..., 0, 1] * F[..., 1, 0])
        state = MaterialState(P=P, A=None, J=J, lam3=lam3, S33=S33)
        fi = np.bincount(disc.edofs.ravel(), weights=fe.ravel(), minlength=disc.n_dof)
        return F, state, fi, Ke
    state = stress_and_tangent(F, E, nu, material, plane, tangent=tangent, f=f)
    fi = disc.internal_force(state.P)
    Ke = disc.element_tangent(state.A) if tangent else None
    return F, state, fi, Ke
