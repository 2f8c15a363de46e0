"""Contact traction at the boundary's Gauss points, and its consistent tangent.

Normal part: penalty with augmented-Lagrangian (Uzawa) updates
---------------------------------------------------------------
The pressure [Pa] (force per reference area)::

    p = ⟨λ_N − ε_N g⟩₊                              pressure [Pa] (force per reference area)

with g the obstacle's signed distance of the point's current position x,
λ_N the Uzawa multiplier (the pressure of the last augmentation, 0 for a
pure penalty) and ε_N [Pa/m] the penalty. Between Newton solves of a step
λ_N ← p (Uzawa); as the augmentations converge the gap of the contact points
tends to zero whatever ε_N (Wriggers 2006, Computational Contact Mechanics,
§6.3; Simo & Laursen 1992).

Tangential part: Coulomb friction by return mapping
---------------------------------------------------
The point's previous converged position, carried with the obstacle's rigid
motion to the new pose, is x̃ = c' + R' Rᵀ (x_old − c). Its slip increment
along the tangent τ = (−n_y, n_x) is Δg_T = τ·(x − x̃), and with the
tangential traction t_old of the last step (a force per area along τ)::

    t_tr = t_old − ε_T Δg_T                         (elastic predictor, stick)
    t_T  = t_tr                    if |t_tr| <= μ_f p  (stick)
         = μ_f p sign(t_tr)        otherwise            (slip: return to the Coulomb cone)

(Wriggers 2006, §5.2 and Eq. 10.35 for the 2D return map). The traction on
the finger is t = p n + t_T τ [Pa], and the contact force on its DOFs is
f_c = Σ_gp w N_a t. Its consistent tangent uses ∂t/∂x (2×2 per point)::

    ∂(p n)/∂x   = −ε_N n nᵀ + p H                    (H = ∂n/∂x, the obstacle's curvature)
    ∂t_tr/∂x    = −ε_T (τ + (J H)ᵀ (x − x̃))ᵀ,  J the 90° rotation (∂τ/∂x = J H)
    ∂(t_T τ)/∂x = τ ⊗ ∂t_T/∂x + t_T J H,  with ∂t_T/∂x = μ_f sign(t_tr) ∂p/∂x on slip

Slip makes the tangent unsymmetric; frictionless contact keeps it symmetric.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .boundary import ContactBoundary
from .obstacles import Pose, spatial_gap

__all__ = ["ContactLaw", "ContactState", "PointTraction", "point_traction", "contact_force", "initial_state"]

_J = np.array([[0.0, -1.0], [1.0, 0.0]])  # τ = J n


@dataclass(frozen=True)
class ContactLaw:
    """Penalties and friction of the contact.

    eps_N, eps_T : normal and tangential penalty [Pa/m]
    mu_f : Coulomb friction coefficient [-] (0: frictionless)
    rough_m : width δ [m] of a rough surface's exponential onset of pressure (0: the sharp penalty ramp)
    """

    eps_N: float
    eps_T: float
    mu_f: float = 0.0
    rough_m: float = 0.0

    def __post_init__(self) -> None:
        for name, v, unit in (("eps_N", self.eps_N, "Pa/m"), ("eps_T", self.eps_T, "Pa/m")):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive penalty in {unit}, got {v!r}")
        if not (math.isfinite(self.mu_f) and self.mu_f >= 0):
            raise ValueError(f"mu_f must be a friction coefficient >= 0 (dimensionless), got {self.mu_f!r}")
        if not (math.isfinite(self.rough_m) and self.rough_m >= 0):
            raise ValueError(f"rough_m must be a length >= 0 in m, got {self.rough_m!r}")


@dataclass(frozen=True, eq=False)
class ContactState:
    """The history of the contact at the Gauss points (n_f, n_gp): what a step starts from.

    lam_N : Uzawa multipliers [Pa]
    t_T : tangential traction of the last converged step [Pa], along its τ
    x_old : (n_f, n_gp, 2) positions at the last converged step [m]
    pose : the obstacle's pose at the last converged step
    """

    lam_N: np.ndarray
    t_T: np.ndarray
    x_old: np.ndarray
    pose: Pose


def initial_state(boundary: ContactBoundary, pose: Pose) -> ContactState:
    """No contact yet: zero multipliers and traction, the reference positions."""
    z = np.zeros(boundary.w.shape)
    return ContactState(lam_N=z, t_T=z.copy(), x_old=boundary.X.copy(), pose=pose)


@dataclass(frozen=True, eq=False)
class PointTraction:
    """The traction at the points (flattened, n = n_f·n_gp).

    g (n,) gap [m]; n, tau (n, 2); p (n,) pressure [Pa]; t_T (n,) tangential traction along tau [Pa];
    t (n, 2) traction on the finger [Pa]; dt (n, 2, 2) ∂t/∂x [Pa/m]; stick (n,) bool (active, not slipping);
    touch (n,) bool: in contact, p_tr = λ_N − ε_N g > 0 (with a rough law p > 0 also a little outside it)
    """

    g: np.ndarray
    n: np.ndarray
    tau: np.ndarray
    p: np.ndarray
    t_T: np.ndarray
    t: np.ndarray
    dt: np.ndarray
    stick: np.ndarray
    touch: np.ndarray


def point_traction(law: ContactLaw, obstacle, pose: Pose, x: np.ndarray, state: ContactState) -> PointTraction:
    """The traction (module docstring) at current positions x (n, 2) [m], history ``state`` flattened alike."""
    g, n, H = spatial_gap(obstacle, pose, x)
    lam = state.lam_N.ravel()
    p_tr = lam - law.eps_N * g
    if law.rough_m > 0:  # p = w ln(1 + exp(p_tr / w)), w = ε_N δ: C¹, and p_tr above a few w unchanged
        w = law.eps_N * law.rough_m
        z = p_tr / w
        p = w * np.logaddexp(0.0, z)
        dp = -law.eps_N * (0.5 * (1.0 + np.tanh(0.5 * z)))[:, None] * n
        act = p > 1e-300
    else:
        act = p_tr > 0
        p = np.where(act, p_tr, 0.0)
        dp = np.where(act[:, None], -law.eps_N * n, 0.0)  # ∂p/∂x (n, 2)
    dt = p[:, None, None] * H + n[:, :, None] * dp[:, None, :]
    tau = n @ _J.T
    JH = _J[None] @ H
    tT = np.zeros_like(p)
    stick = np.zeros_like(act)
    if law.mu_f > 0:
        x_rig = pose.to_space(state.pose.to_body(state.x_old.reshape(-1, 2)))
        d = x - x_rig
        t_tr = state.t_T.ravel() - law.eps_T * np.einsum("ni,ni->n", tau, d)
        dtr = -law.eps_T * (tau + np.einsum("nji,nj->ni", JH, d))
        t_tr = np.where(act, t_tr, 0.0)
        stick = act & (np.abs(t_tr) <= law.mu_f * p)
        slip = act & ~stick
        sgn = np.sign(t_tr)
        tT = np.where(stick, t_tr, np.where(slip, law.mu_f * p * sgn, 0.0))
        dtT = np.where(stick[:, None], dtr, np.where(slip[:, None], law.mu_f * sgn[:, None] * dp, 0.0))
        dt = dt + tau[:, :, None] * dtT[:, None, :] + tT[:, None, None] * JH
    t = p[:, None] * n + tT[:, None] * tau
    return PointTraction(g=g, n=n, tau=tau, p=p, t_T=tT, t=t, dt=dt, stick=stick & (p_tr > 0), touch=p_tr > 0)


def contact_force(boundary: ContactBoundary, law: ContactLaw, obstacle, pose: Pose, state: ContactState,
                  u: np.ndarray, n_dof: int, tangent: bool = True):
    """The contact force on the finger f_c (n_dof,) [N], the facet tangents K_c = −∂f_c/∂u (n_f, 6, 6) [N/m] on
    ``boundary.dofs()`` (or None), and the :class:`PointTraction` at the current field u."""
    x = boundary.positions(u).reshape(-1, 2)
    pt = point_traction(law, obstacle, pose, x, state)
    nf, ng = boundary.w.shape
    dofs = boundary.dofs()
    W = boundary.w[:, :, None]
    t = pt.t.reshape(nf, ng, 2)
    fe = np.einsum("fq,qa,fqi->fai", boundary.w, boundary.N, t).reshape(nf, 6)
    f_c = np.bincount(dofs.ravel(), weights=fe.ravel(), minlength=n_dof)
    if not tangent:
        return f_c, None, pt
    dt = pt.dt.reshape(nf, ng, 2, 2) * W[..., None]
    Ke = -np.einsum("qa,qb,fqik->faibk", boundary.N, boundary.N, dt).reshape(nf, 6, 6)
    return f_c, Ke, pt


def advanced(state: ContactState, boundary: ContactBoundary, pt: PointTraction, u: np.ndarray, pose: Pose,
             uzawa: bool = True) -> ContactState:
    """The history after a converged step: multipliers (Uzawa: λ_N ← p), tangential traction, positions, pose."""
    shape = boundary.w.shape
    return ContactState(lam_N=pt.p.reshape(shape).copy() if uzawa else state.lam_N, t_T=pt.t_T.reshape(shape).copy(),
                        x_old=boundary.positions(u), pose=pose)


def augmented(state: ContactState, pt: PointTraction, shape) -> ContactState:
    """One Uzawa update within a step: λ_N ← p, the step's start history otherwise kept."""
    return replace(state, lam_N=pt.p.reshape(shape).copy())
