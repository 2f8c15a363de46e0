"""Compiled element kernel for the neo-Hookean solid (numba), the fast path of ``assembly.evaluate``.

One pass over the elements and their quadrature points computes what the
numpy path computes in several batched steps (``Discretisation.
deformation_gradient``, ``material.stress_and_tangent``,
``Discretisation.internal_force`` and ``element_tangent``): F = I + ∇u, the
compressible neo-Hookean stress P and tangent A (plane stress through the
out-of-plane stretch λ₃, plane strain, or the depth law's mix of the two;
formulas in ``material``), the
element internal forces Bᵀ P w and tangents Bᵀ A B w. It never forms the
(n_elem, n_qp, 2, 2, 2, 2) tangent array. The numpy path stays the
definition: a test checks that both agree to round-off.

Available when numba imports (``pip install -e ".[fast]"``, in the test
extra); ``FINRAY_REFERENCE_KERNEL=numpy`` selects the numpy path.
"""

from __future__ import annotations

import math
import os

import numpy as np

from geometry.interrupts import deferred_signals

__all__ = ["available", "neo_hookean_elements"]

ENV_VAR = "FINRAY_REFERENCE_KERNEL"

try:
    import numba
except ImportError:  # the numpy path serves
    numba = None


def available() -> bool:
    """True if the compiled kernel can be used (numba present and not switched off)."""
    return numba is not None and os.environ.get(ENV_VAR, "").strip().lower() != "numpy"


def _jit(fn):
    """numba.njit(fn) where numba imports (compiled at first call), else fn."""
    return numba.njit(cache=True, fastmath=False)(fn) if numba is not None else fn


@_jit
def _point(F00, F01, F10, F11, J2, lam, mu, plane_stress, weight, want_K, Pq, A):
    """Add ``weight`` × the neo-Hookean P (Pq, 4) and A (4 × 4, unless not want_K) of one branch at one
    point (plane stress or plane strain); returns (J, λ₃) of that branch."""
    C00 = F00 * F00 + F10 * F10
    C01 = F00 * F01 + F10 * F11
    C11 = F01 * F01 + F11 * F11
    detC = C00 * C11 - C01 * C01
    i00, i01, i11 = C11 / detC, -C01 / detC, C00 / detC
    lnJ2 = math.log(J2)
    s3 = 0.0
    if plane_stress:
        s3 = -lam * lnJ2 / (lam + 2 * mu)
        for _ in range(30):
            e2s = math.exp(2 * s3)
            ds = (mu * (e2s - 1) + lam * (lnJ2 + s3)) / (2 * mu * e2s + lam)
            s3 -= ds
            if abs(ds) < 1e-15:
                break
    lnJ = lnJ2 + s3
    S00 = mu * (1 - i00) + lam * lnJ * i00
    S01 = -mu * i01 + lam * lnJ * i01
    S11 = mu * (1 - i11) + lam * lnJ * i11
    Pq[0] += weight * (F00 * S00 + F01 * S01)
    Pq[1] += weight * (F00 * S01 + F01 * S11)
    Pq[2] += weight * (F10 * S00 + F11 * S01)
    Pq[3] += weight * (F10 * S01 + F11 * S11)
    if want_K:
        mu_p = mu - lam * lnJ
        lam_p = 2 * lam * mu_p / (lam + 2 * mu_p) if plane_stress else lam
        # H = F C⁻¹; A_iJkL = λ' H_iJ H_kL + μ' H_iL H_kJ + δ_ik (μ' C⁻¹_JL + S_JL)
        H = (F00 * i00 + F01 * i01, F00 * i01 + F01 * i11, F10 * i00 + F11 * i01, F10 * i01 + F11 * i11)
        D = (mu_p * i00 + S00, mu_p * i01 + S01, mu_p * i01 + S01, mu_p * i11 + S11)
        for i in range(2):
            for jj in range(2):
                for k in range(2):
                    for ll in range(2):
                        v = lam_p * H[2 * i + jj] * H[2 * k + ll] + mu_p * H[2 * i + ll] * H[2 * k + jj]
                        if i == k:
                            v += D[2 * jj + ll]
                        A[2 * i + jj, 2 * k + ll] += weight * v
    return math.exp(lnJ), math.exp(s3)


def _kernel(B, ue, dV, lam, mu, f, want_K, fe, Ke, P, J, lam3):
    n_elem, n_qp = dV.shape
    n_e = B.shape[2]
    Fq = np.empty(4)
    Pq = np.empty(4)
    A = np.empty((4, 4))
    AB = np.empty((4, n_e))
    for e in range(n_elem):
        for a in range(n_e):
            fe[e, a] = 0.0
        if want_K:
            for a in range(n_e):
                for c in range(n_e):
                    Ke[e, a, c] = 0.0
        for q in range(n_qp):
            r0 = 4 * q
            for r in range(4):
                s = 0.0
                for a in range(n_e):
                    s += B[e, r0 + r, a] * ue[e, a]
                Fq[r] = s
            F00, F01, F10, F11 = Fq[0] + 1.0, Fq[1], Fq[2], Fq[3] + 1.0
            J2 = F00 * F11 - F01 * F10
            if not J2 > 0.0:
                J[e, q] = math.nan
                P[e, q, 0, 0] = math.nan
                continue
            Pq[:] = 0.0
            A[:, :] = 0.0
            # the depth law's energy (1 − f) W_stress + f W_strain; J, λ₃ of the free face (plane stress)
            if f < 1.0:
                J[e, q], lam3[e, q] = _point(F00, F01, F10, F11, J2, lam, mu, True, 1.0 - f, want_K, Pq, A)
            if f > 0.0:
                Jq, l3 = _point(F00, F01, F10, F11, J2, lam, mu, False, f, want_K, Pq, A)
                if f == 1.0:
                    J[e, q], lam3[e, q] = Jq, l3
            P00, P01, P10, P11 = Pq[0], Pq[1], Pq[2], Pq[3]
            P[e, q, 0, 0], P[e, q, 0, 1], P[e, q, 1, 0], P[e, q, 1, 1] = P00, P01, P10, P11
            w = dV[e, q]
            for a in range(n_e):
                fe[e, a] += w * (B[e, r0, a] * P00 + B[e, r0 + 1, a] * P01 + B[e, r0 + 2, a] * P10
                                 + B[e, r0 + 3, a] * P11)
            if not want_K:
                continue
            # Ke += Bᵀ (w A B): AB first, 4 × n_e
            for r in range(4):
                for c in range(n_e):
                    s = 0.0
                    for t in range(4):
                        s += A[r, t] * B[e, r0 + t, c]
                    AB[r, c] = w * s
            for a in range(n_e):
                b0, b1, b2, b3 = B[e, r0, a], B[e, r0 + 1, a], B[e, r0 + 2, a], B[e, r0 + 3, a]
                for c in range(n_e):
                    Ke[e, a, c] += b0 * AB[0, c] + b1 * AB[1, c] + b2 * AB[2, c] + b3 * AB[3, c]


_compiled = None


def neo_hookean_elements(B, ue, dV, lam: float, mu: float, f: float, want_K: bool):
    """Element internal forces and tangents of the neo-Hookean solid.

    Parameters
    ----------
    B : (n_elem, 4·n_qp, n_e) gradient operator (``Discretisation.B``)
    ue : (n_elem, n_e) element displacements [m]
    dV : (n_elem, n_qp) quadrature weights × Jacobian × b [m³]
    lam, mu : 3D Lamé constants [Pa]
    f : plane-strain weight in [0, 1]: 0 plane stress, 1 plane strain, between the depth law's mix
    want_K : bool

    Returns
    -------
    fe (n_elem, n_e) [N], Ke (n_elem, n_e, n_e) [N/m] or None, P (n_elem, n_qp, 2, 2) [Pa],
    J, lam3 (n_elem, n_qp) (of the plane-stress branch where f < 1); J is NaN (and P[..., 0, 0] NaN) where det F <= 0.
    """
    global _compiled
    if _compiled is None:
        _compiled = numba.njit(cache=True, fastmath=False)(_kernel)
    n_elem, n_qp = dV.shape
    n_e = B.shape[2]
    fe = np.empty((n_elem, n_e))
    Ke = np.empty((n_elem, n_e, n_e) if want_K else (1, 1, 1))
    P = np.zeros((n_elem, n_qp, 2, 2))
    J = np.ones((n_elem, n_qp))
    lam3 = np.ones((n_elem, n_qp))
    with deferred_signals():  # Ctrl-C after the compiled call, never inside its dispatcher (geometry.interrupts)
        _compiled(np.ascontiguousarray(B), np.ascontiguousarray(ue), np.ascontiguousarray(dV), float(lam),
                  float(mu), float(f), bool(want_K), fe, Ke, P, J, lam3)
    return fe, (Ke if want_K else None), P, J, lam3
