"""Internal force and tangent of the extruded solid, batched over all wedges.

Per evaluation the deformation gradient F = I + ∇u is formed at every
quadrature point, the neo-Hookean law gives P and A there, and

    f_int[a i]  = Σ_q dV_q P_iJ ∂N_a/∂X_J
    K[a i, b k] = Σ_q dV_q ∂N_a/∂X_J A_iJkL ∂N_b/∂X_L

for all elements at once (a loop over the 9 quadrature points, never over
elements). The reduced tangent Tᵀ K T (u = T q, pads and supports, see
``solver.py``) is scattered straight into the lower triangle of a CSC
matrix with a precomputed pattern (CHOLMOD reads only the lower triangle).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from geometry.interrupts import deferred_signals
from reference_fem.material import lame

from .material import Solid3DState, neo_hookean_3d
from .mesh import ExtrudedMesh

try:  # optional: the compiled pattern and scatter (same results, faster)
    from . import fast as _fast
except ImportError:  # pragma: no cover - depends on the machine
    _fast = None

__all__ = ["Evaluation", "evaluate", "LowerPattern", "lower_pattern", "element_matvec", "generic_tangent",
           "neo_hookean_tangent"]


@dataclass(frozen=True, eq=False)
class Evaluation:
    """State of the solid at one displacement field.

    F : (n_elem, 9, 3, 3); state : Solid3DState; f : (n_dof,) internal force [N];
    Ke : (n_elem, 54, 54) element tangents [N/m] or None.
    """

    F: np.ndarray
    state: Solid3DState
    f: np.ndarray
    Ke: np.ndarray | None


def evaluate(mesh: ExtrudedMesh, u: np.ndarray, tangent: bool = True) -> Evaluation:
    """F, stress, internal force and (optionally) element tangents at the full displacement u [m]."""
    ne, nq = mesh.dV.shape
    ue = u[mesh.edofs].reshape(ne, 18, 3)
    F = np.einsum("eai,eqaJ->eqiJ", ue, mesh.G)
    F += np.eye(3)
    state = neo_hookean_3d(F, mesh.base.E, mesh.base.nu, tangent=False)  # the tangent's closed form is below
    Pw = state.P * mesh.dV[..., None, None]
    fe = np.einsum("eqiJ,eqaJ->eai", Pw, mesh.G).reshape(ne, 54)
    f = np.bincount(mesh.edofs.ravel(), weights=fe.ravel(), minlength=mesh.n_dof)
    Ke = neo_hookean_tangent(mesh, F, state.J) if tangent else None
    return Evaluation(F=F, state=state, f=f, Ke=Ke)


def generic_tangent(mesh: ExtrudedMesh, A: np.ndarray) -> np.ndarray:
    """Element tangents (n_elem, 54, 54) [N/m] from any material tangent A (n_elem, 9, 3, 3, 3, 3) [Pa].

    K_e = Σ_q dV_q Bᵀ A_q B with small batched matmuls (the check of ``neo_hookean_tangent``):
    2.4–5 s on the quick finger with 2 layers (7 954 wedges; one shared core, timings vary 2×).
    """
    ne, nq = mesh.dV.shape
    Kt = np.zeros((ne, 18, 162))
    for q in range(nq):
        Gq = mesh.G[:, q]  # (ne, 18, 3)
        Aq = (A[:, q] * mesh.dV[:, q, None, None, None, None]).reshape(ne, 27, 3)
        AG = np.matmul(Aq, np.swapaxes(Gq, 1, 2)).reshape(ne, 3, 3, 54).swapaxes(1, 2).reshape(ne, 3, 162)
        Kt += np.matmul(Gq, AG)  # [a, (i, k, b)]
    return np.ascontiguousarray(Kt.reshape(ne, 18, 3, 3, 18).transpose(0, 1, 2, 4, 3)).reshape(ne, 54, 54)


def neo_hookean_tangent(mesh: ExtrudedMesh, F: np.ndarray, J: np.ndarray) -> np.ndarray:
    """Element tangents (n_elem, 54, 54) [N/m] of the neo-Hookean law from its closed form.

    With g_ai = H_iJ ∂N_a/∂X_J (H = F⁻ᵀ) the tangent A = λ H⊗H + μ' H_iL H_kJ + μ δ_ik δ_JL
    (material.py, μ' = μ − λ ln J) contracts to

        K[a i, b k] = Σ_q dV (λ g_ai g_bk + μ' g_ak g_bi + μ δ_ik ∇N_a·∇N_b),

    three batched products with the quadrature points as the inner dimension: 1.1–2.7 s
    against 2.4–5 s for ``generic_tangent`` (plus 0.7 s for A itself) on the quick finger with
    2 layers (7 954 wedges), measured on the same shared core; most of it is memory traffic
    of the (n_elem, 54, 54) result, hence the in-place sums.
    """
    lam, mu = lame(mesh.base.E, mesh.base.nu)
    ne, nq = mesh.dV.shape
    bad = ~(J > 0)  # inverted points: any finite tangent (the state is rejected by the solver)
    H = np.swapaxes(np.linalg.inv(np.where(bad[..., None, None], np.eye(3), F)), -1, -2)
    J = np.where(bad, 1.0, J)
    g = np.einsum("eqiJ,eqaJ->eqai", H, mesh.G)  # (ne, nq, 18, 3)
    w_lam = lam * mesh.dV
    w_mu = (mu - lam * np.log(J)) * mesh.dV
    gT = np.swapaxes(g.reshape(ne, nq, 54), 1, 2)  # (ne, 54 [a i], nq)
    K = np.matmul(gT * w_lam[:, None, :], g.reshape(ne, nq, 54))  # λ g_ai g_bk
    X = np.matmul(gT * w_mu[:, None, :], g.reshape(ne, nq, 54)).reshape(ne, 18, 3, 18, 3)  # [a, k, b, i]
    K = K.reshape(ne, 18, 3, 18, 3)
    K += X.transpose(0, 1, 4, 3, 2)  # in place: a new 300 MB array costs more than the product
    del X
    Gf = mesh.G.transpose(0, 2, 1, 3).reshape(ne, 18, nq * 3)
    GG = np.matmul(Gf * np.repeat(mu * mesh.dV, 3, axis=1)[:, None, :], np.swapaxes(Gf, 1, 2))  # (ne, 18, 18)
    for i in range(3):
        K[:, :, i, :, i] += GG
    return K.reshape(ne, 54, 54)


def element_matvec(mesh: ExtrudedMesh, Ke: np.ndarray, du: np.ndarray) -> np.ndarray:
    """K du [N] for a full displacement increment du [m], element by element (no matrix)."""
    fe = np.matmul(Ke, du[mesh.edofs][:, :, None])[:, :, 0]
    return np.bincount(mesh.edofs.ravel(), weights=fe.ravel(), minlength=mesh.n_dof)


@dataclass(frozen=True, eq=False)
class LowerPattern:
    """Lower triangle (row >= column) of Tᵀ K T in CSC, from the element tangents.

    ``data = bincount(slot, weights=coef * Ke.ravel()[src])``; ``full(data)``
    gives the symmetric matrix (for SuperLU), ``lower(data)`` the CSC lower triangle.
    """

    src: np.ndarray
    coef: np.ndarray
    slot: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    n_red: int

    def data(self, Ke: np.ndarray) -> np.ndarray:
        """The CSC lower-triangle values (nnz,) [N/m] from element tangents Ke (n_elem, 54, 54)."""
        if _fast is not None:
            with deferred_signals():  # Ctrl-C after the compiled call (geometry.interrupts)
                return _fast.scatter(self.slot, self.coef, self.src, Ke.reshape(-1), len(self.indices))
        return np.bincount(self.slot, weights=self.coef * Ke.ravel()[self.src], minlength=len(self.indices))

    def lower(self, data: np.ndarray) -> sp.csc_matrix:
        return sp.csc_matrix((data, self.indices, self.indptr), shape=(self.n_red, self.n_red))

    def full(self, data: np.ndarray) -> sp.csc_matrix:
        Lw = self.lower(data)
        return (Lw + Lw.T - sp.diags(Lw.diagonal())).tocsc()


def lower_pattern(edofs: np.ndarray, T: sp.csr_matrix, chunk: int = 1500) -> LowerPattern:
    """Precompute the lower-triangle pattern of Tᵀ K T for u = T q (T: n_dof × n_red).

    Each full DOF maps to at most a few reduced unknowns (a pad x-DOF to u0 and ψ).
    With numba, compiled (``fast.py``); without, element entries are expanded through T
    in chunks of ``chunk`` elements to bound memory. Both give the same pattern, entries
    in the same order.
    """
    T = sp.csr_matrix(T)
    T.sort_indices()
    n_red = T.shape[1]
    if _fast is not None:
        with deferred_signals():  # Ctrl-C after the compiled calls (geometry.interrupts)
            rows, cols, src, coef = _fast.pattern_entries(np.ascontiguousarray(edofs, dtype=np.int64),
                                                          T.indptr.astype(np.int64), T.indices.astype(np.int64),
                                                          T.data.astype(np.float64))
            indptr, indices, slot = _fast.compress_columns(rows, cols, n_red)
        return LowerPattern(src=src, coef=coef, slot=slot, indptr=indptr, indices=indices, n_red=n_red)
    return _lower_pattern_numpy(edofs, T, n_red, chunk)


def _lower_pattern_numpy(edofs: np.ndarray, T: sp.csr_matrix, n_red: int, chunk: int) -> LowerPattern:
    """``lower_pattern`` without numba: the entries' keys col·n_red + row made unique by sorting."""
    ne, nl = edofs.shape
    deg = np.diff(T.indptr)
    keys_all, src_all, coef_all = [], [], []
    for e0 in range(0, ne, chunk):
        ed = edofs[e0:e0 + chunk]
        R = np.repeat(ed, nl, axis=1).ravel()
        C = np.tile(ed, (1, nl)).ravel()
        cnt = deg[R] * deg[C]
        src = np.repeat(np.arange(len(R), dtype=np.int64), cnt)
        start = np.cumsum(cnt) - cnt
        o = np.arange(int(cnt.sum())) - np.repeat(start, cnt)
        ncs = deg[C][src]
        tr = T.indptr[R[src]] + o // ncs
        tc = T.indptr[C[src]] + o % ncs
        rows, cols = T.indices[tr], T.indices[tc]
        keep = rows >= cols
        keys_all.append(cols[keep].astype(np.int64) * n_red + rows[keep])  # column-major: CSC
        src_all.append(src[keep] + e0 * nl * nl)
        coef_all.append(T.data[tr[keep]] * T.data[tc[keep]])
    keys = np.concatenate(keys_all)
    ukeys, slot = np.unique(keys, return_inverse=True)
    del keys
    ucols = ukeys // n_red
    indices = (ukeys % n_red).astype(np.int32)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(ucols, minlength=n_red))]).astype(np.int64)
    return LowerPattern(src=np.concatenate(src_all), coef=np.concatenate(coef_all), slot=slot.ravel().astype(np.int64),
                        indptr=indptr, indices=indices, n_red=n_red)
