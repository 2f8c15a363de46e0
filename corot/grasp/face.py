"""The finger's contact face in the beam model: material points on the elements' interpolated shape.

The face is the front beam's outer face (offset +h_front/2 from its centre line, where the object
touches) and the rounded tip beyond it (a quarter circle of radius h_front/2 about the front beam's
last end, from the face round to the top). It is sampled at Gauss points: ``n_gp`` Gauss–Legendre
points on every front element's chord, with weights of the undeformed arc length [m] they stand for,
and ``n_tip`` midpoints on the tip's quarter circle. Every point is a material point of its element,
whose position and Jacobian are the marker kinematics of :func:`corot.markers.marker_kinematics`
(the chord plus the cubic Hermite deflection of the element's local end rotations, the normal offset
turned with the section)::

    x = P_A + ξ·d + g(ξ)·d⊥ + R(φ)·o,   g = H₂ θ̄_A + H₄ θ̄_B,   φ = β − β₀ + g'(ξ).

A contact traction λ (2,) at a point needs the second derivative of x as well, contracted with it
(the geometric part of the contact tangent): :func:`hessian_contracted` gives λ·∂²x/∂q_a∂q_b (6, 6)
on the element's DOFs q = [u_A, w_A, θ_A, u_B, w_B, θ_B], from::

    ∂²P_A/∂θ_A² = −r_A,   ∂²d/∂θ_A² = r_A,   ∂²d/∂θ_B² = −r_B       (r = R(θ)·e, the rigid offsets)
    ∂²β = Dᵀ H_β D + ∇β·∂²d,   H_β = [[2d_x d_y, d_y² − d_x²], [d_y² − d_x², −2d_x d_y]] / l⁴
    ∂²g = −(H₂ + H₄) ∂²β,   ∂²φ = (1 − H₂′ − H₄′) ∂²β,   ∂²(R(φ)o) = −R(φ)o ∂φ∂φᵀ + (R(φ)o)⊥ ∂²φ

(tests/test_beam_grasp_face.py checks it against differences of the Jacobian). Crossbeams meet the
front beam behind its face and are not part of it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..markers import MarkerMap, beam_ends, front_face_point, marker_kinematics, member_elements
from ..model import FrameModel, ModelError

__all__ = ["Face", "contact_face", "face_kinematics", "hessian_contracted"]


@dataclass(frozen=True, eq=False)
class Face:
    """The contact points of one finger's face.

    Attributes
    ----------
    points : MarkerMap of the n points (element, chord place ξ, normal offset, element DOFs)
    w : (n,) undeformed arc length each point stands for [m]
    s : (n,) arc length along the face from the base [m] (the height on the straight face)
    X : (n, 2) undeformed positions in the finger's frame [m]
    on_tip : (n,) bool, the point lies on the rounded tip
    """

    points: MarkerMap
    w: np.ndarray
    s: np.ndarray
    X: np.ndarray
    on_tip: np.ndarray

    @property
    def n(self) -> int:
        return len(self.w)


def contact_face(model: FrameModel, design, n_gp: int = 3, n_tip: int = 4) -> Face:
    """The :class:`Face` of ``model`` (the beam model of ``design``): ``n_gp`` Gauss points per front element
    and ``n_tip`` points on the rounded tip (0: none)."""
    if n_gp < 1 or n_tip < 0:
        raise ModelError(f"a face needs n_gp >= 1 points per element and n_tip >= 0 tip points, got {n_gp}, {n_tip}")
    front = member_elements(model, "front")
    ends = beam_ends(model)[front]
    s_a, s_b = ends[:, 0, 1], ends[:, 1, 1]  # the front beam runs along y from the base
    order = np.argsort(s_a)
    s_a, s_b = s_a[order], s_b[order]
    t, wg = np.polynomial.legendre.leggauss(n_gp)
    t = 0.5 * (t + 1.0)
    s = (s_a[:, None] + (s_b - s_a)[:, None] * t[None, :]).ravel()
    w = (0.5 * (s_b - s_a)[:, None] * wg[None, :]).ravel()
    pts = front_face_point(model, design, s)
    X = marker_kinematics(model, pts, np.zeros(model.n_dof), jacobian=False)[0]
    if n_tip:
        r = 0.5 * design.h_front
        a = (np.arange(n_tip) + 0.5) * (0.5 * np.pi / n_tip)  # from the face (−x) round to the top (+y)
        last = int(front[order[-1]])
        e_tip = np.full(n_tip, last)
        d0 = ends[order[-1], 1] - ends[order[-1], 0]
        t0 = d0 / np.linalg.norm(d0)
        o = r * (np.cos(a)[:, None] * np.array([-t0[1], t0[0]]) + np.sin(a)[:, None] * t0)
        tip = MarkerMap(elem=e_tip, xi=np.ones(n_tip), o=o, dofs=model.dofs[e_tip])
        pts = MarkerMap(elem=np.concatenate([pts.elem, tip.elem]), xi=np.concatenate([pts.xi, tip.xi]),
                        o=np.vstack([pts.o, tip.o]), dofs=np.vstack([pts.dofs, tip.dofs]))
        X = np.vstack([X, marker_kinematics(model, tip, np.zeros(model.n_dof), jacobian=False)[0]])
        s = np.concatenate([s, s_b[-1] + r * a])
        w = np.concatenate([w, np.full(n_tip, r * 0.5 * np.pi / n_tip)])
    on_tip = np.zeros(len(w), bool)
    on_tip[len(w) - n_tip:] = n_tip > 0
    return Face(points=pts, w=w, s=s, X=X, on_tip=on_tip)


def face_kinematics(model: FrameModel, face: Face, u: np.ndarray):
    """Positions x (n, 2) [m] of the face's points at displacements ``u`` and their Jacobian J (n, 2, 6)."""
    return marker_kinematics(model, face.points, u)


def _perp(v):
    return np.stack([-v[:, 1], v[:, 0]], axis=1)


def _rot(th, v):
    c, s = np.cos(th), np.sin(th)
    return np.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]], axis=1)


def hessian_contracted(model: FrameModel, mm: MarkerMap, u: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """λ·∂²x/∂q∂q (n, 6, 6) of the points ``mm`` at ``u`` for vectors ``lam`` (n, 2) (module docstring)."""
    q = u[mm.dofs]
    n = len(mm.xi)
    eA = np.zeros((n, 2)) if model.offset is None else model.offset[mm.elem, 0]
    eB = np.zeros((n, 2)) if model.offset is None else model.offset[mm.elem, 1]
    XA, XB = model.X[model.conn[mm.elem, 0]], model.X[model.conn[mm.elem, 1]]
    rA, rB = _rot(q[:, 2], eA), _rot(q[:, 5], eB)
    d = XB + q[:, 3:5] + rB - XA - q[:, 0:2] - rA
    d0 = (XB + eB) - (XA + eA)
    beta, beta0 = np.arctan2(d[:, 1], d[:, 0]), np.arctan2(d0[:, 1], d0[:, 0])
    tA, tB = q[:, 2] + beta0 - beta, q[:, 5] + beta0 - beta
    tA, tB = np.arctan2(np.sin(tA), np.cos(tA)), np.arctan2(np.sin(tB), np.cos(tB))
    xi = mm.xi
    H2, H4 = xi - 2 * xi**2 + xi**3, -xi**2 + xi**3
    H2p, H4p = 1 - 4 * xi + 3 * xi**2, -2 * xi + 3 * xi**2
    g = H2 * tA + H4 * tB
    ro = _rot(beta - beta0 + H2p * tA + H4p * tB, mm.o)
    D = np.zeros((n, 2, 6))  # ∂d/∂q
    D[:, 0, 3] = D[:, 1, 4] = 1.0
    D[:, 0, 0] = D[:, 1, 1] = -1.0
    D[:, :, 2] = -_perp(rA)
    D[:, :, 5] = _perp(rB)
    l2 = (d * d).sum(axis=1)
    grad_b = _perp(d) / l2[:, None]  # ∇β
    db = np.einsum("ni,nij->nj", grad_b, D)
    dtA, dtB = -db.copy(), -db.copy()
    dtA[:, 2] += 1.0
    dtB[:, 5] += 1.0
    dg = H2[:, None] * dtA + H4[:, None] * dtB
    dphi = db + H2p[:, None] * dtA + H4p[:, None] * dtB
    Hb = np.empty((n, 2, 2))
    Hb[:, 0, 0] = 2 * d[:, 0] * d[:, 1]
    Hb[:, 1, 1] = -Hb[:, 0, 0]
    Hb[:, 0, 1] = Hb[:, 1, 0] = d[:, 1] ** 2 - d[:, 0] ** 2
    Hb /= (l2 ** 2)[:, None, None]
    d2b = np.einsum("nia,nij,njb->nab", D, Hb, D)  # ∂²β, its ∇β·∂²d part added below
    d2b[:, 2, 2] += (grad_b * rA).sum(axis=1)
    d2b[:, 5, 5] -= (grad_b * rB).sum(axis=1)
    lam = np.asarray(lam, float)
    G = (-(H2 + H4) * (lam * _perp(d)).sum(axis=1) + (1 - H2p - H4p) * (lam * _perp(ro)).sum(axis=1))[:, None, None] \
        * d2b
    lpD = np.einsum("ni,nij->nj", lam, _perp(D))  # λ·(∂d/∂q)⊥
    G += dg[:, :, None] * lpD[:, None, :] + lpD[:, :, None] * dg[:, None, :]
    G -= (lam * ro).sum(axis=1)[:, None, None] * dphi[:, :, None] * dphi[:, None, :]
    # the sparse second derivatives of P_A and d (rotations of the rigid offsets)
    lrA, lrB = (lam * rA).sum(axis=1), (lam * rB).sum(axis=1)
    lprA, lprB = (lam * _perp(rA)).sum(axis=1), (lam * _perp(rB)).sum(axis=1)
    G[:, 2, 2] += -lrA + xi * lrA + g * lprA
    G[:, 5, 5] += -xi * lrB - g * lprB
    return G
