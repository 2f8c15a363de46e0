"""The compressible neo-Hookean solid in 3D, batched over quadrature points.

The same strain energy as the 2D reference (``reference_fem.material``,
Simo–Pister / Bonet–Wood form), here without any plane assumption:

    W = μ/2 (I₁ − 3) − μ ln J + λ/2 (ln J)²,
    P = μ (F − F⁻ᵀ) + λ ln J F⁻ᵀ,
    A_iJkL = ∂P_iJ/∂F_kL = λ H_iJ H_kL + (μ − λ ln J) H_iL H_kJ + μ δ_ik δ_JL,  H = F⁻ᵀ

(Bonet & Wood 2008, Eqs. 6.28 and 6.32 pushed back to the reference). With
F₃₃ = 1 and F₁₃ = F₂₃ = F₃₁ = F₃₂ = 0 it is the 2D law in plane strain
(``tests/test_solid3d_material.py`` checks both that and the derivatives).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..material import lame

__all__ = ["Solid3DState", "neo_hookean_3d", "von_mises_3d"]


@dataclass(frozen=True)
class Solid3DState:
    """Stress state at a batch of points.

    Attributes
    ----------
    P : (..., 3, 3) first Piola–Kirchhoff stress [Pa]
    A : (..., 3, 3, 3, 3) tangent ∂P/∂F [Pa] (index order i, J, k, L), or None
    J : (...,) volume ratio det F [-]
    """

    P: np.ndarray
    A: np.ndarray | None
    J: np.ndarray


def neo_hookean_3d(F: np.ndarray, E: float, nu: float, tangent: bool = True) -> Solid3DState:
    """First Piola–Kirchhoff stress and tangent of the compressible neo-Hookean solid.

    Parameters
    ----------
    F : (..., 3, 3) array
        Deformation gradient [-]. Points with det F <= 0 give NaN stress.
    E, nu : float
        Young's modulus [Pa] and Poisson's ratio [-].
    tangent : bool
        Also compute A = ∂P/∂F.
    """
    lam, mu = lame(E, nu)
    J = np.linalg.det(F)
    bad = ~(J > 0)
    Fs = np.where(bad[..., None, None], np.eye(3), F) if np.any(bad) else F
    H = np.swapaxes(np.linalg.inv(Fs), -1, -2)
    with np.errstate(invalid="ignore", divide="ignore"):
        lnJ = np.log(np.where(bad, 1.0, J))
    P = mu * (Fs - H) + (lam * lnJ)[..., None, None] * H
    A = None
    if tangent:
        mp = (mu - lam * lnJ)[..., None, None, None, None]
        A = lam * np.einsum("...iJ,...kL->...iJkL", H, H) + mp * np.einsum("...iL,...kJ->...iJkL", H, H)
        A = A + mu * np.einsum("ik,JL->iJkL", np.eye(3), np.eye(3))
    if np.any(bad):
        P = np.where(bad[..., None, None], np.nan, P)
    return Solid3DState(P=P, A=A, J=J)


def von_mises_3d(F: np.ndarray, state: Solid3DState) -> np.ndarray:
    """Von Mises equivalent of the Cauchy stress σ = P Fᵀ / J [Pa], shape F.shape[:-2]."""
    sig = np.einsum("...iJ,...kJ->...ik", state.P, F) / state.J[..., None, None]
    dev = sig - np.trace(sig, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) / 3
    return np.sqrt(1.5 * np.einsum("...ij,...ij->...", dev, dev))
