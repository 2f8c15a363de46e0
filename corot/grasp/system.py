"""The gripper as one nonlinear system: two beam frames, their faces and a free rigid object.

Unknowns: each finger's displacements u (its own frame, base clamped) and the object's pose
q = (c_x, c_y, θ) in the world frame. A face point at x_loc(u) of the finger on a side stands at
x = (σ x_loc,x + b_x, x_loc,y) in the world (σ = ±1, the mirror, and b_x the base's position after the
stroke, :class:`geometry.gripper.Gripper`) and at ξ = Rᵀ(x − c) in the object's body frame, where the
law (:mod:`corot.grasp.law`) gives the traction t(ξ). The contact's virtual work Σ w t·δξ gives every
generalised force at once::

    f_z = Σ_i w_i (∂ξ_i/∂z)ᵀ t_i,   ∂ξ/∂u_e = Rᵀ A J,   ∂ξ/∂c = −Rᵀ,   ∂ξ/∂θ = −J ξ

(A = diag(σ, 1), J the element Jacobian of the point, J90 the 90° rotation, written J in ∂ξ/∂θ). The
residual is r_u = F_int(u) − f_u on each finger's free DOFs and r_q = −f_q − P on the object (P the
external load on it, at its body origin: weight or pull; [N, N, N·m]). Its tangent::

    K = K_int − Σ w [(∂ξ/∂z)ᵀ (∂t/∂ξ) (∂ξ/∂z) + t·∂²ξ/∂z²],
    t·∂²ξ/∂u∂u = (A R t)·∂²x_loc (face.hessian_contracted),  t·∂²ξ/∂u_e∂θ = (J90 t)ᵀ Rᵀ A J,
    t·∂²ξ/∂c∂θ = −R J90 t,  t·∂²ξ/∂θ² = −t·ξ,

is symmetric without friction (the penalty has a potential). Newton's correction is the bordered
solve: per finger K_uu⁻¹ [r_u, K_uq] (banded, corot.assembly.BandedSystem), then the 3 × 3 (or smaller)
Schur complement on the free pose components; a prescribed pose component is held and its load is
the reaction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._lapack import flapack
from ..assembly import BandedSystem, SingularTangent, assemble_vector, evaluate
from ..model import FrameModel
from ..markers import MarkerMap, marker_kinematics
from .face import Face, hessian_contracted
from .law import J90, BeamContactLaw, traction

__all__ = ["FingerPart", "GraspSystem", "Evaluation", "make_part"]


@dataclass(frozen=True, eq=False)
class FingerPart:
    """One finger in the system: its side ("right", "left", or "single" in its own frame), model, face."""

    side: str
    model: FrameModel
    face: Face
    system: BandedSystem


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Residuals, tangent blocks and tractions at one state (per finger lists, module docstring)."""

    r_u: list
    r_q: np.ndarray
    K_e: list
    K_uq: list
    K_qu: list
    K_qq: np.ndarray | None
    tractions: list
    xi: list
    x: list
    f_q: np.ndarray


def _rot(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


class GraspSystem:
    """The fingers ``parts`` (tuple of :class:`FingerPart`), placed by ``gripper`` (a
    :class:`geometry.gripper.Gripper`, or None for one finger in its own frame), the ``obstacle`` and the
    contact ``law``."""

    def __init__(self, parts, gripper, obstacle, law: BeamContactLaw, mirror: bool = False):
        self.parts, self.gripper, self.obstacle, self.law = tuple(parts), gripper, obstacle, law
        self.free = [~p.model.fixed for p in self.parts]
        #: the right finger stands for both: a mirror-symmetric grasp (the left finger is its mirror image, the
        #: object's x-force and moment vanish by symmetry, its y-force is twice the right finger's)
        self.mirror = bool(mirror)
        if self.mirror and [p.side for p in self.parts] != ["right"]:
            raise ValueError("a mirrored system is solved on its right finger alone")

    def placement(self, k: int, stroke: float) -> tuple[float, float]:
        """(σ, b_x) of finger k after ``stroke`` [m]: x_world = σ·x_local + b_x."""
        if self.gripper is None:
            return 1.0, 0.0
        side = self.parts[k].side
        return (1.0 if side == "right" else -1.0), self.gripper.base_x(side, stroke)

    def evaluate(self, us, q, stroke: float, hists, load, tangent: bool = True) -> Evaluation:
        """The :class:`Evaluation` at finger displacements ``us``, pose ``q`` (3,), ``stroke`` [m], contact
        histories ``hists`` and external load ``load`` (3,) [N, N, N·m] on the object."""
        R = _rot(q[2])
        c = np.asarray(q[:2], float)
        r_u, K_e, K_uq, K_qu, trs, xis, xs = [], [], [], [], [], [], []
        f_q = np.zeros(3)
        K_qq = np.zeros((3, 3)) if tangent else None
        for k, part in enumerate(self.parts):
            sig, bx = self.placement(k, stroke)
            model, face = part.model, part.face
            st = evaluate(model, us[k], tangent=tangent)
            x = marker_kinematics(model, face.points, us[k], jacobian=False)[0]
            x[:, 0] = sig * x[:, 0] + bx
            xi = (x - c) @ R
            tr = traction(self.law, self.obstacle, xi, hists[k])
            on = np.flatnonzero(tr.active)  # the points off the object carry no force and no tangent
            pts = face.points
            sub = MarkerMap(elem=pts.elem[on], xi=pts.xi[on], o=pts.o[on], dofs=pts.dofs[on])
            Jl = marker_kinematics(model, sub, us[k])[1]
            w = face.w[on]
            t_w = tr.t[on] @ R.T
            t_loc = t_w.copy()
            t_loc[:, 0] *= sig
            fe = np.einsum("nij,ni->nj", Jl, t_loc) * w[:, None]
            f_u = np.bincount(sub.dofs.ravel(), weights=fe.ravel(), minlength=model.n_dof)
            f_q[:2] -= (w[:, None] * t_w).sum(axis=0)
            f_q[2] -= (w * np.einsum("ni,ni->n", xi[on] @ J90.T, tr.t[on])).sum()
            r_u.append(assemble_vector(model, st.F_int) - f_u)
            trs.append(tr)
            xis.append(xi)
            xs.append(x)
            if not tangent:
                continue
            blocks = self._blocks(model, sub, w, sig, R, Jl, xi[on], tr.t[on], tr.dt[on], t_loc, us[k])
            Ke = st.K_t
            np.add.at(Ke, sub.elem, -blocks[0])
            K_e.append(Ke)
            K_uq.append(blocks[1])
            K_qu.append(blocks[2])
            K_qq -= blocks[3]
        if self.mirror:
            f_q = np.array([0.0, 2.0 * f_q[1], 0.0])
            if tangent:
                K_qq, K_qu = 2.0 * K_qq, [2.0 * K for K in K_qu]
        r_q = -f_q - np.asarray(load, float)
        return Evaluation(r_u=r_u, r_q=r_q, K_e=K_e, K_uq=K_uq, K_qu=K_qu, K_qq=K_qq, tractions=trs, xi=xis,
                          x=xs, f_q=f_q)

    def _blocks(self, model, pts, w, sig, R, Jl, xi, t, dt, t_loc, u):
        """∂f/∂z of one finger's contact at its active points ``pts`` (weights ``w``, body positions ``xi``,
        traction ``t`` and ∂t/∂ξ ``dt``): (n, 6, 6) on their elements, −K_uq (n_dof, 3), −K_qu (3, n_dof)
        and ∂f_q/∂q (3, 3)."""
        AJ = Jl.copy()
        AJ[:, 0, :] *= sig
        M = np.einsum("ji,njk->nik", R, AJ)  # Rᵀ A J (n, 2, 6)
        Q = np.empty((len(w), 2, 3))  # ∂ξ/∂q
        Q[:, :, :2] = -R.T[None]
        Q[:, :, 2] = -(xi @ J90.T)
        G = hessian_contracted(model, pts, u, t_loc)
        Kuu = w[:, None, None] * (np.einsum("nia,nij,njb->nab", M, dt, M) + G)
        Jt = t @ J90.T  # J90 t
        cross = np.einsum("nia,ni->na", M, Jt)  # (J90 t)ᵀ Rᵀ A J, the u–θ second derivative
        duq = np.einsum("nia,nij,njb->nab", M, dt, Q)
        duq[:, :, 2] += cross
        dqu = np.einsum("nia,nij,njb->nab", Q, dt, M)
        dqu[:, 2, :] += cross
        dofs = pts.dofs
        K_uq = np.stack([-np.bincount(dofs.ravel(), weights=(w[:, None] * duq[:, :, j]).ravel(),
                                      minlength=model.n_dof) for j in range(3)], axis=1)
        K_qu = np.stack([-np.bincount(dofs.ravel(), weights=(w[:, None] * dqu[:, j, :]).ravel(),
                                      minlength=model.n_dof) for j in range(3)], axis=0)
        dqq = np.einsum("n,nia,nij,njb->ab", w, Q, dt, Q)
        ct = -(w[:, None] * (Jt @ R.T)).sum(axis=0)  # t·∂²ξ/∂c∂θ = −R J90 t
        dqq[:2, 2] += ct
        dqq[2, :2] += ct
        dqq[2, 2] -= (w * np.einsum("ni,ni->n", t, xi)).sum()
        return Kuu, K_uq, K_qu, dqq

    # ------------------------------------------------------------------------------------------ solve
    def residual_norm(self, ev: Evaluation, q_free: np.ndarray) -> float:
        parts = [ev.r_u[k][self.free[k]] for k in range(len(self.parts))]
        return float(np.sqrt(sum(float(r @ r) for r in parts) + float(ev.r_q[q_free] @ ev.r_q[q_free])))

    def correction(self, ev: Evaluation, q_free: np.ndarray):
        """Newton's correction (du per finger, dq (3,)) of :class:`Evaluation` ``ev`` (module docstring)."""
        nf = int(q_free.sum())
        ys, Zs = [], []
        for k, part in enumerate(self.parts):
            rhs = np.column_stack([ev.r_u[k], ev.K_uq[k][:, q_free]])
            X = self._solve(part, ev.K_e[k], rhs)
            ys.append(X[:, 0])
            Zs.append(X[:, 1:])
        dq = np.zeros(3)
        if nf:
            S = ev.K_qq[np.ix_(q_free, q_free)].copy()
            b = -ev.r_q[q_free].copy()
            for k in range(len(self.parts)):
                B = ev.K_qu[k][q_free]
                S -= B @ Zs[k]
                b += B @ ys[k]
            dq[q_free] = _pose_correction(S, b)
        dus = [-ys[k] - Zs[k] @ dq[q_free] for k in range(len(self.parts))]
        return dus, dq

    def _solve(self, part: FingerPart, K_e, rhs):
        if self.law.mu_f == 0.0:
            return part.system.solve(K_e, rhs)
        sysb = part.system
        _, _, x, info = flapack().dgbsv(sysb.kl, sysb.ku, sysb.band(K_e), rhs[sysb.free_dofs], overwrite_ab=1,
                                        overwrite_b=1)
        if info != 0 or not np.all(np.isfinite(x)):
            raise SingularTangent(f"the finger's tangent is singular (LAPACK gbsv info {info})")
        out = np.zeros(rhs.shape)
        out[sysb.free_dofs] = x
        return out


def _pose_correction(S: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The solution of S x = b of least norm (in the scaled variables) when S is singular.

    The pose's units differ (m, rad), so S is scaled to a unit diagonal first. A direction of S whose
    singular value is below 1e-10 of the largest is one the contact does not determine: a cylinder
    whose every contact point slips can turn freely (the friction forces do not depend on how fast
    it turns), and the correction leaves it unchanged there. With no stiffness at all (no contact)
    the object is not held."""
    d = np.sqrt(np.abs(np.diag(S)))
    if not np.all(np.isfinite(S)) or not np.any(d > 0):
        raise SingularTangent("the object is not held: no contact determines its pose")
    d = np.where(d > 0, d, 1.0)
    U, sv, Vt = np.linalg.svd(S / d[:, None] / d[None, :])
    keep = sv > 1e-10 * sv[0]
    if sv[0] <= 0 or keep.sum() < 1:
        raise SingularTangent("the object is not held: no contact determines its pose")
    y = Vt[keep].T @ ((U[:, keep].T @ (b / d)) / sv[keep])
    return y / d


def make_part(side: str, model: FrameModel, face: Face) -> FingerPart:
    """A :class:`FingerPart` with its banded system on the model's free DOFs."""
    return FingerPart(side=side, model=model, face=face, system=BandedSystem(model, ~model.fixed))

