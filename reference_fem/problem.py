"""The pad problem: mesh, pads, material and their caches, and its residual and tangent.

Pads (docs/formulas.md)
-----------------------
A frictionless pad that translates and tilts: every x-DOF on pad k is
u_x = u0_k + φ_k (Y − y0_k) with u0_k and φ_k new unknowns and Y the
reference height of the DOF; the y-DOFs stay free (no friction). This is a
transformation u = T q of the full P2 field u onto the reduced unknowns

    q = [regular free DOFs | ψ_1 .. ψ_m | u0_1 .. u0_m],  ψ = φ·R_node

(clamped base DOFs are dropped), so the reduced residual and tangent are
Tᵀ f_int and Tᵀ K T (the pattern with T folded in is precomputed, see
``assembly.Pattern``). The pad carries a force (the u0 component of
Tᵀ f_int) and no moment (φ is free), the analogue of the beam model
prescribing u_x only and letting the node rotate. ``contact="point"`` ties a
single vertex at the pad centre instead (u_x = u0_k at that vertex, no φ).

Under displacement control the u0 are prescribed and the first
``n_free_disp`` unknowns are free; under force control all ``n_red`` are.
The u0 come last, so the free tangent is the leading block of the reduced
tangent in both modes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from geometry import depth

from .assembly import discretise, evaluate, make_pattern
from .linalg import Factor, SymmetricSolver
from .material import MATERIALS, PLANES, check_weight
from .mesh import CONTACTS, PadAt, ReferenceMesh

__all__ = ["PadSystem", "pad_system", "PadProblem", "Evaluation", "MODES", "mesh_strain_weight"]

MODES = ("disp", "force")


class PadSystem:
    """The reduced unknowns of a set of loaded pads on one mesh.

    Attributes
    ----------
    T : (n_dof, n_red) csr
        u = T q.
    Tt : (n_red, n_dof) csr
        Tᵀ, for the residual.
    pattern : assembly.Pattern
        Reduced tangent pattern.
    i_phi, i_u0 : (m,) int
        Indices of ψ_k = φ_k·R_node [m] and u0_k [m] in q (i_phi empty for
        point contact). Scaling φ by the pad half length keeps the tilt
        unknown in the unit and on the scale of u0.
    base_s : (n_base,) int
        Scalar DOFs on the clamped base.
    """

    def __init__(self, mesh: ReferenceMesh, labels: list[int], contact: str):
        disc = discretise(mesh)
        self.disc = disc
        n_dof = disc.n_dof
        base_s = disc.boundary_dofs(mesh, "base")
        clamped = np.concatenate([2 * base_s, 2 * base_s + 1])
        m = len(labels)
        pad_rows, pad_Y = [], []
        for k in labels:
            if isinstance(k, PadAt):
                s, y0 = _face_dofs(mesh, disc, k, contact), k.y
            else:
                idx = int(np.nonzero(mesh.pad_labels == k)[0][0])
                y0 = mesh.pad_y[idx]
                if contact == "pad":
                    s = disc.boundary_dofs(mesh, f"pad_{k}")
                else:
                    s = np.array([int(disc.basis.nodal_dofs[0, mesh.pad_vertex[idx]])])
            pad_rows.append(2 * s)
            pad_Y.append((disc.doflocs[s, 1] - y0) / mesh.pad_half_length)
        pad_rows_all = np.concatenate(pad_rows)
        if len(np.unique(pad_rows_all)) != len(pad_rows_all) or np.intersect1d(pad_rows_all, clamped).size:
            raise ValueError("pads overlap each other or the clamped base")
        regular = np.setdiff1d(np.arange(n_dof), np.concatenate([clamped, pad_rows_all]))
        n_reg = len(regular)
        n_phi = m if contact == "pad" else 0
        n_red = n_reg + n_phi + m
        rows, cols, vals = [regular], [np.arange(n_reg)], [np.ones(n_reg)]
        for j in range(m):
            rows.append(pad_rows[j])
            cols.append(np.full(len(pad_rows[j]), n_reg + n_phi + j))
            vals.append(np.ones(len(pad_rows[j])))
            if n_phi:
                rows.append(pad_rows[j])
                cols.append(np.full(len(pad_rows[j]), n_reg + j))
                vals.append(pad_Y[j])
        T = sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n_dof, n_red)
        )
        self.T = T
        self.Tt = sp.csr_matrix(T.T)
        self.pattern = make_pattern(disc, T)
        self.i_phi = np.arange(n_reg, n_reg + n_phi)
        self.i_u0 = np.arange(n_reg + n_phi, n_red)
        self.n_red = n_red
        self.n_free_disp = n_red - m
        self.base_s = base_s
        self.m = m


def _face_dofs(mesh: ReferenceMesh, disc, pad: PadAt, contact: str) -> np.ndarray:
    """Scalar DOFs on the straight front face within the pad half length of ``pad.y`` (a pad at a height)."""
    if contact != "pad":
        raise ValueError(f"a pad centred at a height ({pad!r}) needs contact='pad': a point load acts at a vertex")
    tol = 1e-6 * mesh.mesh_size
    X = disc.doflocs
    on = np.abs(X[:, 0] - mesh.x_face) < tol
    s = np.flatnonzero(on & (np.abs(X[:, 1] - pad.y) <= mesh.pad_half_length + tol))
    if len(s) < 3:
        raise ValueError(f"the pad at {pad!r} covers {len(s)} face DOFs of this mesh; it needs at least 3")
    return s


def _pad_key(k):
    """Cache key of a pad: the label (as before) or ("y", height [m]) for a :class:`PadAt`."""
    return ("y", k.y) if isinstance(k, PadAt) else int(k)


def pad_system(mesh: ReferenceMesh, labels, contact: str) -> PadSystem:
    """The PadSystem of ``mesh`` for these loaded labels and contact model, kept in the mesh's cache."""
    key = ("pads", tuple(_pad_key(k) for k in labels), contact)
    return mesh.memo(key, lambda: PadSystem(mesh, [PadAt(k[1]) if isinstance(k, tuple) else k for k in key[1]],
                                            contact))


@dataclass(frozen=True, eq=False)
class Evaluation:
    """The finger at reduced state q.

    Attributes
    ----------
    q : (n_red,) reduced unknowns [m]
    u : (n_dof,) full P2 displacement [m]
    F : (n_elem, n_qp, 2, 2) deformation gradient
    state : material.MaterialState (P, and A if the tangent was asked for)
    f : (n_dof,) internal force [N]
    reactions : (n_red,) Tᵀ f_int [N]; at u0 the force the finger exerts back on each pad
    Ke : (n_elem, 12, 12) element tangents [N/m] or None
    """

    q: np.ndarray
    u: np.ndarray
    F: np.ndarray
    state: object
    f: np.ndarray
    reactions: np.ndarray
    Ke: np.ndarray | None

    @property
    def scale(self) -> float:
        """‖Tᵀ f_int‖ [N], the force scale of the convergence test."""
        return float(np.linalg.norm(self.reactions))


def mesh_strain_weight(mesh: ReferenceMesh, plane: str, strain_weight: float | None = None) -> float:
    """The plane-strain weight f of ``plane`` on ``mesh``: 0 (stress), 1 (strain), or for "depth" the given
    ``strain_weight`` or the depth law's (``geometry.depth.DEPTH_LAW``) for the mesh's design (a strip has
    none: it needs ``strain_weight``)."""
    if plane not in PLANES:
        raise ValueError(f"plane must be one of {PLANES}, got {plane!r}")
    if plane != "depth":
        return check_weight(plane, None)
    if strain_weight is not None:
        return check_weight(plane, strain_weight)
    if mesh.design is None:
        raise ValueError("plane 'depth' on a mesh without a finger design (a strip) needs its strain_weight f")
    return depth.strain_weight("depth", mesh.design)


class PadProblem:
    """One mesh, one set of loaded pads, one material: residuals, tangents and factorisations.

    Parameters
    ----------
    mesh : ReferenceMesh
    labels : list of int
        Loaded contact labels (checked by the caller).
    contact : {"pad", "point"}
    material : {"neo-hookean", "svk"}
    plane : {"stress", "strain", "depth"}
        The 2D idealisation (``geometry.depth``); "depth" weighs plane strain by
        ``strain_weight``, or by the depth law of the mesh's design.
    backend : str, optional
        Linear solver backend (``linalg.BACKENDS``).
    strain_weight : float, optional
        f in [0, 1] for ``plane="depth"`` instead of the depth law's.

    The problem owns one ``SymmetricSolver`` per tangent block (the free
    block under displacement control and under force control), so each
    block's ordering and symbolic factorisation are computed once.
    """

    def __init__(self, mesh: ReferenceMesh, labels, contact: str, material: str, plane: str,
                 backend: str | None = None, strain_weight: float | None = None):
        if material not in MATERIALS:
            raise ValueError(f"material must be one of {MATERIALS}, got {material!r}")
        if plane not in PLANES:
            raise ValueError(f"plane must be one of {PLANES}, got {plane!r}")
        if contact not in CONTACTS:
            raise ValueError(f"contact must be one of {CONTACTS}, got {contact!r}")
        self.mesh = mesh
        self.labels = list(labels)
        self.contact, self.material, self.plane = contact, material, plane
        self.f = mesh_strain_weight(mesh, plane, strain_weight)
        self.pads = pad_system(mesh, self.labels, contact)
        self.disc = self.pads.disc
        self.m = self.pads.m
        self.i_u0 = self.pads.i_u0
        self._solvers = {mode: SymmetricSolver(backend) for mode in MODES}

    def n_free(self, mode: str) -> int:
        """Free unknowns under ``mode`` ("disp": all but the u0; "force": all)."""
        return self.pads.n_free_disp if mode == "disp" else self.pads.n_red

    def zero_state(self) -> np.ndarray:
        return np.zeros(self.pads.n_red)

    def evaluate(self, q: np.ndarray, tangent: bool = True) -> Evaluation | None:
        """The finger at q; None if an element inverts (det F <= 0) or a stress is not finite."""
        u = self.pads.T @ q
        F, state, f, Ke = evaluate(self.disc, u, self.mesh.E, self.mesh.nu, self.material, self.plane,
                                   tangent=tangent, f=self.f)
        detF = F[..., 0, 0] * F[..., 1, 1] - F[..., 0, 1] * F[..., 1, 0]
        if not np.all(detF > 0) or not np.all(np.isfinite(state.P)):
            return None
        return Evaluation(q=q, u=u, F=F, state=state, f=f, reactions=self.pads.Tt @ f, Ke=Ke)

    def residual(self, ev: Evaluation, mode: str, force=None) -> np.ndarray:
        """Out-of-balance force on the free unknowns [N]; under force control ``force`` is on the pads."""
        if mode == "disp":
            return ev.reactions[: self.pads.n_free_disp]
        r = ev.reactions.copy()
        r[self.i_u0] -= force
        return r

    def pad_forces(self, ev: Evaluation) -> np.ndarray:
        """Force the object exerts on each pad in equilibrium [N] (+x into the finger)."""
        return ev.reactions[self.i_u0].copy()

    def tangent(self, ev: Evaluation) -> sp.csr_matrix:
        """The reduced tangent Tᵀ K T [N/m] (Ke must have been evaluated)."""
        return self.pads.pattern.matrix(ev.Ke)

    def factor(self, K: sp.csr_matrix, mode: str) -> Factor:
        """Factorisation of the free block of K under ``mode``, with its inertia."""
        nf = self.n_free(mode)
        return self._solvers[mode].factor(K if nf == K.shape[0] else K[:nf, :nf])

    def atol(self) -> float:
        """Default absolute residual tolerance [N]: 1e-12·E·b·h (h the mesh size)."""
        return 1e-12 * self.mesh.E * self.mesh.b * self.mesh.mesh_size

    def converged(self, rn: float, ev: Evaluation, rtol: float, atol: float) -> bool:
        """‖r_free‖ <= atol + rtol·‖Tᵀ f_int‖."""
        return math.isfinite(rn) and rn <= atol + rtol * ev.scale
