"""Hyperelastic material laws in 2D, batched over quadrature points.

Every function takes the in-plane deformation gradient ``F`` with shape
``(..., 2, 2)`` (any leading batch shape, typically ``(n_elem, n_qp)``) and
returns the first Piola–Kirchhoff stress ``P`` [Pa] and the consistent tangent
``A = ∂P/∂F`` [Pa] with shape ``(..., 2, 2, 2, 2)`` (index order
``A[..., i, J, k, L] = ∂P_iJ / ∂F_kL``).

Materials
---------
``"neo-hookean"`` (compressible, Simo–Pister / Bonet–Wood form)
    W = μ/2 (I₁ − 3) − μ ln J + λ/2 (ln J)²,
    S = μ (I − C⁻¹) + λ ln J C⁻¹,
    ℂ = λ C⁻¹⊗C⁻¹ + 2 (μ − λ ln J) 𝕀_{C⁻¹}  (Bonet & Wood 2008, Eq. 6.28).
``"svk"`` (St Venant–Kirchhoff)
    S = λ tr(E) I + 2 μ E,  E = (C − I)/2.

Plane treatment
---------------
``"stress"`` (true plane stress, S₃₃ = 0)
    Neo-Hookean: the out-of-plane stretch λ₃ solves
    μ (λ₃² − 1) + λ ln(J₂ λ₃) = 0 at every quadrature point (a monotone
    scalar equation in ln λ₃, solved by a vectorised Newton iteration to
    machine precision), J = J₂ λ₃. Static condensation of ℂ over E₃₃ is exact
    and gives the same form as in 3D with λ replaced by
    λ' = 2 λ μ' / (λ + 2 μ'), μ' = μ − λ ln J.
    SVK: the condensation is linear and exact, λ* = 2 λ μ / (λ + 2 μ).
``"strain"`` (λ₃ = 1)
    The 3D laws restricted to the plane, J = det F.
``"depth"`` (the finger's depth, ``geometry.depth``)
    The energy (1 − f)·W_stress + f·W_strain: P and A are the same mix of the
    two, with f the plane-strain weight of the depth law. f = 0 and f = 1 are
    plane stress and plane strain exactly.

In the linear limit both materials and both plane treatments reduce to
Hooke's law with E, ν (plane stress: E/(1 − ν²) in the plane-stress
constitutive matrix; plane strain: 1/(1 − ν²) stiffer in bending at ν = 0.4,
docs/formulas.md).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from geometry.depth import PLANES  # "stress", "strain", "depth"

__all__ = [
    "MATERIALS",
    "PLANES",
    "MaterialState",
    "lame",
    "stress_and_tangent",
    "cauchy_von_mises",
    "check_weight",
    "blend",
]

MATERIALS = ("neo-hookean", "svk")


def lame(E: float, nu: float) -> tuple[float, float]:
    """3D Lamé constants (λ, μ) [Pa] from Young's modulus E [Pa] and ν [-]."""
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    mu = E / (2 * (1 + nu))
    return lam, mu


@dataclass(frozen=True)
class MaterialState:
    """Stress state at a batch of points.

    Attributes
    ----------
    P : (..., 2, 2) first Piola–Kirchhoff stress [Pa] (force per reference area)
    A : (..., 2, 2, 2, 2) tangent ∂P/∂F [Pa], or None if not requested
    J : (...,) volume ratio det F₃ (including λ₃ in plane stress) [-]
    lam3 : (...,) out-of-plane stretch [-] (1 in plane strain)
    S33 : (...,) out-of-plane second Piola–Kirchhoff stress [Pa] (0 in plane stress)
    """

    P: np.ndarray
    A: np.ndarray | None
    J: np.ndarray
    lam3: np.ndarray
    S33: np.ndarray


def _inv_det(C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    det = C[..., 0, 0] * C[..., 1, 1] - C[..., 0, 1] * C[..., 1, 0]
    inv = np.empty_like(C)
    inv[..., 0, 0] = C[..., 1, 1] / det
    inv[..., 1, 1] = C[..., 0, 0] / det
    inv[..., 0, 1] = -C[..., 0, 1] / det
    inv[..., 1, 0] = -C[..., 1, 0] / det
    return inv, det


def _solve_lam3(lnJ2: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """ln λ₃ from μ(λ₃² − 1) + λ(ln J₂ + ln λ₃) = 0 (plane-stress Neo-Hookean).

    g(s) = μ(e^{2s} − 1) + λ(ln J₂ + s) is increasing and convex in s = ln λ₃,
    so Newton from the linearised root converges monotonically after one step.
    """
    s = -lam * lnJ2 / (lam + 2 * mu)
    for _ in range(30):
        e2s = np.exp(2 * s)
        g = mu * (e2s - 1) + lam * (lnJ2 + s)
        ds = g / (2 * mu * e2s + lam)
        s = s - ds
        if np.all(np.abs(ds) < 1e-15):
            break
    return s


def _neo_hookean(F: np.ndarray, lam: float, mu: float, plane_stress: bool, tangent: bool) -> MaterialState:
    """The neo-Hookean state in plane stress or plane strain (module docstring); P is not yet NaN-masked."""
    I2 = np.eye(2)
    C = np.einsum("...kI,...kJ->...IJ", F, F)
    J2 = F[..., 0, 0] * F[..., 1, 1] - F[..., 0, 1] * F[..., 1, 0]
    Cinv, _ = _inv_det(C)
    with np.errstate(invalid="ignore", divide="ignore"):
        lnJ2 = np.log(J2)
    ln_lam3 = _solve_lam3(lnJ2, lam, mu) if plane_stress else np.zeros_like(lnJ2)
    lnJ = lnJ2 + ln_lam3
    S = mu * (I2 - Cinv) + (lam * lnJ)[..., None, None] * Cinv
    mu_p = mu - lam * lnJ
    lam_p = 2 * lam * mu_p / (lam + 2 * mu_p) if plane_stress else np.full_like(mu_p, lam)
    S33 = np.zeros_like(lnJ) if plane_stress else lam * lnJ  # C33 = 1
    A = None
    if tangent:
        # F ℂ Fᵀ-contraction in closed form with H = F⁻ᵀ = F C⁻¹ (so F C⁻¹ Fᵀ = I):
        # A_iJkL = λ' H_iJ H_kL + μ'(δ_ik C⁻¹_JL + H_iL H_kJ) + δ_ik S_JL
        H = np.einsum("...iI,...IJ->...iJ", F, Cinv)
        lp = lam_p[..., None, None, None, None]
        mp = mu_p[..., None, None, None, None]
        A = lp * np.einsum("...iJ,...kL->...iJkL", H, H) + mp * np.einsum("...iL,...kJ->...iJkL", H, H)
        A = A + np.einsum("ik,...JL->...iJkL", np.eye(2), mp[..., 0, 0] * Cinv + S)
    P = np.einsum("...iI,...IJ->...iJ", F, S)
    return MaterialState(P=P, A=A, J=np.exp(lnJ), lam3=np.exp(ln_lam3), S33=S33)


def _svk(F: np.ndarray, lam: float, mu: float, plane_stress: bool, tangent: bool) -> MaterialState:
    """The St Venant–Kirchhoff state in plane stress or plane strain (module docstring)."""
    I2 = np.eye(2)
    C = np.einsum("...kI,...kJ->...IJ", F, F)
    J2 = F[..., 0, 0] * F[..., 1, 1] - F[..., 0, 1] * F[..., 1, 0]
    Eg = 0.5 * (C - I2)
    trE = Eg[..., 0, 0] + Eg[..., 1, 1]
    lam_s = 2 * lam * mu / (lam + 2 * mu) if plane_stress else lam
    S = lam_s * trE[..., None, None] * I2 + 2 * mu * Eg
    if plane_stress:
        E33 = -lam * trE / (lam + 2 * mu)
        with np.errstate(invalid="ignore"):
            lam3 = np.sqrt(1 + 2 * E33)
        S33 = np.zeros_like(trE)
    else:
        lam3 = np.ones_like(trE)
        S33 = lam * trE
    A = None
    if tangent:
        # A_iJkL = λ* F_iJ F_kL + μ((F Fᵀ)_ik δ_JL + F_iL F_kJ) + δ_ik S_JL
        b_left = np.einsum("...iI,...kI->...ik", F, F)
        A = lam_s * np.einsum("...iJ,...kL->...iJkL", F, F) + mu * np.einsum("...iL,...kJ->...iJkL", F, F)
        A = A + mu * np.einsum("...ik,JL->...iJkL", b_left, np.eye(2))
        A = A + np.einsum("ik,...JL->...iJkL", np.eye(2), S)
    P = np.einsum("...iI,...IJ->...iJ", F, S)
    return MaterialState(P=P, A=A, J=J2 * lam3, lam3=lam3, S33=S33)


def check_weight(plane: str, f: float | None) -> float:
    """The plane-strain weight of ``plane``: 0 ("stress"), 1 ("strain"), or ``f`` in [0, 1] ("depth")."""
    if plane not in PLANES:
        raise ValueError(f"plane must be one of {PLANES}, got {plane!r}")
    if plane != "depth":
        return 0.0 if plane == "stress" else 1.0
    if f is None or isinstance(f, bool) or not (isinstance(f, (int, float, np.floating)) and 0.0 <= f <= 1.0):
        raise ValueError(f"plane 'depth' needs its plane-strain weight f in [0, 1] (-), got {f!r}")
    return float(f)


def blend(stress: MaterialState, strain: MaterialState, f: float) -> MaterialState:
    """The depth-aware state (1 − f)·stress + f·strain of P and A (the energies mix linearly).

    J and λ₃ are the free faces' (the plane-stress branch's, the largest out-of-plane strain, so
    that ``reference_fem.validity`` is conservative); S₃₃ is the depth average f·S₃₃,strain.
    """
    A = None if stress.A is None else (1.0 - f) * stress.A + f * strain.A
    return MaterialState(P=(1.0 - f) * stress.P + f * strain.P, A=A, J=stress.J, lam3=stress.lam3,
                         S33=f * strain.S33)


def stress_and_tangent(
    F: np.ndarray,
    E: float,
    nu: float,
    material: str = "neo-hookean",
    plane: str = "stress",
    tangent: bool = True,
    f: float | None = None,
) -> MaterialState:
    """First Piola–Kirchhoff stress and its consistent tangent.

    Parameters
    ----------
    F : (..., 2, 2) array
        In-plane deformation gradient [-]. Points with det F <= 0 give NaN.
    E, nu : float
        Young's modulus [Pa] and Poisson's ratio [-].
    material : {"neo-hookean", "svk"}
    plane : {"stress", "strain", "depth"}
        "depth": the energy (1 − f)·W_stress + f·W_strain (``geometry.depth``).
    tangent : bool
        Also compute A = ∂P/∂F (module docstring).
    f : float, optional
        The plane-strain weight in [0, 1], required with ``plane="depth"`` (ignored otherwise).

    Returns
    -------
    MaterialState
    """
    if material not in MATERIALS:
        raise ValueError(f"material must be one of {MATERIALS}, got {material!r}")
    w = check_weight(plane, f)
    lam, mu = lame(E, nu)
    law = _neo_hookean if material == "neo-hookean" else _svk
    if w == 0.0:
        state = law(F, lam, mu, True, tangent)
    elif w == 1.0:
        state = law(F, lam, mu, False, tangent)
    else:
        state = blend(law(F, lam, mu, True, tangent), law(F, lam, mu, False, tangent), w)
    J2 = F[..., 0, 0] * F[..., 1, 1] - F[..., 0, 1] * F[..., 1, 0]
    bad = ~(J2 > 0)
    if np.any(bad):
        state = dataclasses.replace(state, P=np.where(bad[..., None, None], np.nan, state.P))
    return state


def cauchy_von_mises(F: np.ndarray, state: MaterialState) -> np.ndarray:
    """Von Mises equivalent of the Cauchy stress [Pa], shape F.shape[:-2].

    σ = P Fᵀ / J in the plane; σ₃₃ = λ₃² S₃₃ / J (zero in plane stress).
    """
    sig = np.einsum("...iJ,...kJ->...ik", state.P, F) / state.J[..., None, None]
    s33 = state.lam3**2 * state.S33 / state.J
    sxx, syy, sxy = sig[..., 0, 0], sig[..., 1, 1], sig[..., 0, 1]
    return np.sqrt(
        0.5 * ((sxx - syy) ** 2 + (syy - s33) ** 2 + (s33 - sxx) ** 2) + 3 * sxy**2
    )
