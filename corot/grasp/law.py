"""The contact law of the beam model's face: penalty with Uzawa augmentations, Coulomb friction.

Everything is written in the object's body frame: a face point at world position x sits at
ξ = Rᵀ(x − c) of the object at pose (c, θ), where the object's surface gives the signed distance
g(ξ), the outward normal n(ξ) and its derivative H = ∂n/∂ξ (``geometry.obstacles``). The traction
on the finger is a force per unit face length [N/m] (the finger's depth b is inside it, as in every
beam force)::

    p    = ⟨λ_N − ε_N g⟩₊                      normal traction (λ_N: the Uzawa multiplier, 0 for pure penalty)
    t_tr = t_old − ε_T τ·(ξ − ξ_old)            tangential predictor, τ = (−n_y, n_x), ξ_old the point's
                                                body-frame position at the last converged state
    t_T  = t_tr if |t_tr| <= μ_f p (stick), μ_f p sign(t_tr) otherwise (slip)
    t    = p n + t_T τ

(Wriggers 2006, Computational Contact Mechanics, §5.2, §6.3; the same law as the continuum
reference's ``reference_fem.contact.forms``, there per area). The body-frame slip ξ − ξ_old is the
relative motion of finger and object, whichever of them moves, so a free object needs no other
history. Its derivative ∂t/∂ξ (2, 2)::

    ∂(p n)/∂ξ   = −ε_N n nᵀ + p H
    ∂t_tr/∂ξ    = −ε_T (τ + (J H)ᵀ (ξ − ξ_old))ᵀ,   J the 90° rotation (∂τ/∂ξ = J H)
    ∂(t_T τ)/∂ξ = τ ⊗ ∂t_T/∂ξ + t_T J H,   ∂t_T/∂ξ = μ_f sign(t_tr) ∂p/∂ξ on slip

Glossary: ε_N, ε_T penalties [N/m²]; λ_N multiplier [N/m]; μ_f Coulomb coefficient [-].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

__all__ = ["BeamContactLaw", "ContactHistory", "Traction", "traction", "J90"]

#: the 90° rotation, τ = J n
J90 = np.array([[0.0, -1.0], [1.0, 0.0]])


@dataclass(frozen=True)
class BeamContactLaw:
    """Penalties ``eps_N``, ``eps_T`` [N/m²] (force per face length per penetration) and friction ``mu_f`` [-]."""

    eps_N: float
    eps_T: float
    mu_f: float = 0.0

    def __post_init__(self) -> None:
        for name in ("eps_N", "eps_T"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive penalty in N/m^2, got {v!r}")
        if isinstance(self.mu_f, bool) or not (math.isfinite(self.mu_f) and self.mu_f >= 0):
            raise ValueError(f"mu_f must be a friction coefficient >= 0 (dimensionless), got {self.mu_f!r}")


@dataclass(frozen=True, eq=False)
class ContactHistory:
    """What a step starts from, per face point: multipliers ``lam_N`` [N/m], tangential traction ``t_T``
    [N/m] along its τ, and the body-frame positions ``xi_old`` (n, 2) [m] of the last converged state."""

    lam_N: np.ndarray
    t_T: np.ndarray
    xi_old: np.ndarray

    @classmethod
    def start(cls, xi: np.ndarray) -> "ContactHistory":
        n = len(xi)
        return cls(lam_N=np.zeros(n), t_T=np.zeros(n), xi_old=np.array(xi, float))

    def augmented(self, p: np.ndarray) -> "ContactHistory":
        """One Uzawa update, λ_N ← p."""
        return replace(self, lam_N=np.array(p, float))

    def advanced(self, tr: "Traction", xi: np.ndarray, uzawa: bool) -> "ContactHistory":
        """The history after a converged step."""
        return ContactHistory(lam_N=tr.p.copy() if uzawa else self.lam_N, t_T=tr.t_T.copy(), xi_old=xi.copy())


@dataclass(frozen=True, eq=False)
class Traction:
    """The traction at the points (n): gap g [m], normal n and tangent tau (n, 2), p and t_T [N/m],
    t (n, 2) [N/m] and dt = ∂t/∂ξ (n, 2, 2) [N/m²], all in the body frame; stick (n,) bool."""

    g: np.ndarray
    n: np.ndarray
    tau: np.ndarray
    p: np.ndarray
    t_T: np.ndarray
    t: np.ndarray
    dt: np.ndarray
    stick: np.ndarray

    @property
    def active(self) -> np.ndarray:
        return self.p > 0


def traction(law: BeamContactLaw, obstacle, xi: np.ndarray, hist: ContactHistory) -> Traction:
    """The traction (module docstring) at body-frame positions ``xi`` (n, 2) [m] with history ``hist``."""
    g, n, H = obstacle.body_gap(xi)
    p_tr = hist.lam_N - law.eps_N * g
    act = p_tr > 0
    p = np.where(act, p_tr, 0.0)
    dp = np.where(act[:, None], -law.eps_N * n, 0.0)
    dt = p[:, None, None] * H + n[:, :, None] * dp[:, None, :]
    tau = n @ J90.T
    tT = np.zeros_like(p)
    stick = np.zeros_like(act)
    if law.mu_f > 0:
        JH = J90[None] @ H
        d = xi - hist.xi_old
        t_tr = np.where(act, hist.t_T - law.eps_T * np.einsum("ni,ni->n", tau, d), 0.0)
        dtr = -law.eps_T * (tau + np.einsum("nji,nj->ni", JH, d))
        stick = act & (np.abs(t_tr) <= law.mu_f * p)
        slip = act & ~stick
        sgn = np.sign(t_tr)
        tT = np.where(stick, t_tr, np.where(slip, law.mu_f * p * sgn, 0.0))
        dtT = np.where(stick[:, None], dtr, np.where(slip[:, None], law.mu_f * sgn[:, None] * dp, 0.0))
        dt = dt + tau[:, :, None] * dtT[:, None, :] + tT[:, None, None] * JH
    t = p[:, None] * n + tT[:, None] * tau
    return Traction(g=g, n=n, tau=tau, p=p, t_T=tT, t=t, dt=dt, stick=stick)
