"""Compiled (numba) kernels for the exact displacement-control and force-control path.

The whole path of :func:`corot.control.solve_path` (predictor, Newton
iterations and convergence test of every increment) runs inside one
compiled function, :func:`path_kernel`, so a full solve is one call. It
evaluates the elements with the formulas of :func:`corot.element.element_state`
(rigid arms and Timoshenko shear through the precomputed ``Kb``, the literal
``cut`` of paper Eq. 6), assembles F_int and the free-DOF tangent straight
into band storage in the reverse Cuthill–McKee order of
:class:`corot.assembly.BandedSystem`, and solves it with a banded LU with
partial pivoting (the LAPACK gbtf2/gbtrs algorithm, written out here because
LAPACK cannot be called from numba code).

The kernel handles the increments that converge at the requested step. When
an increment fails (singular tangent, divergence, no convergence) it stops
and reports failure; :func:`corot.control.solve_path` then reruns the whole
path with the numpy code, so cut-backs and failure messages are exactly
those of the numpy path.

This module imports numba at import time; :func:`corot.backend.fast_module` imports it
only when numba is installed (``pip install finray[fast]``).

Glossary as in :mod:`corot.element`: L0, L chord lengths [m]; β0 initial
angle [rad]; q_l = [N, M1, M2] [N, N·m]; F_int [N, N·m]; K_t tangent; λ
load level of the path (0..1).
"""

from __future__ import annotations

import math
import time

import numba
import numpy as np

from geometry.interrupts import deferred_signals

from .element import K_INDEX, K_SIGN

__all__ = ["FastSystem", "path_kernel", "solve", "max_strain"]


class FastSystem:
    """Precomputed arrays of one free-DOF set, in the numbering of a :class:`BandedSystem`.

    Attributes
    ----------
    pos : (n_dof,) int64, reduced (band) index of each global DOF, -1 if not free
    free_dofs : (n,) int64, global DOF of each reduced unknown
    kl : lower (= upper) bandwidth of the reduced tangent
    """

    def __init__(self, model, system):
        """The arrays of ``system`` (:class:`corot.assembly.BandedSystem`) of ``model``; held by the
        :class:`corot.path.PathProblem` of that free-DOF set."""
        ec = model.constants
        self.free_dofs = np.ascontiguousarray(system.free_dofs, dtype=np.int64)
        self.pos = np.full(model.n_dof, -1, dtype=np.int64)
        self.pos[self.free_dofs] = np.arange(len(self.free_dofs))
        self.kl = int(system.kl)
        self.dofs = np.ascontiguousarray(model.dofs, dtype=np.int64)
        self.dX = np.ascontiguousarray(ec.dX, dtype=float)
        self.L0 = np.ascontiguousarray(ec.L0, dtype=float)
        # (cos β0, sin β0) per element: the kernel turns them by the node rotations
        self.beta0 = np.ascontiguousarray(np.column_stack([np.cos(ec.beta0), np.sin(ec.beta0)]))
        self.cut = np.ascontiguousarray(ec.cut, dtype=float)
        self.EA_l = np.ascontiguousarray(ec.EA_l, dtype=float)
        self.Kb = np.ascontiguousarray(ec.Kb, dtype=float)
        # neo-Hookean axial law: flexible lengths and (λ/E, μ/E); μ/E = 0 selects Hooke's law
        self.l = np.ascontiguousarray(ec.l if ec.l is not None else ec.L0, dtype=float)
        self.nh = np.array(ec.lame if ec.lame is not None else (0.0, 0.0), dtype=float)
        # rigid offsets [e1x, e1y, e2x, e2y] per element (zero: none)
        self.ecc = np.zeros((model.n_elem, 4))
        if ec.offset is not None:
            self.ecc[ec.offset_elems] = ec.offset.reshape(-1, 4)
        self.has_ecc = np.ascontiguousarray(np.any(self.ecc != 0, axis=1))


# a Cholesky pivot below this fraction of its diagonal entry counts as zero: K_ff is (numerically)
# singular or indefinite, and the pivoting LU decides (4500·ε: a condition beyond 1e12 leaves no digits)
SINGULAR_PIVOT = 1e-12

_KI = np.ascontiguousarray(K_INDEX, dtype=np.int64)
_KS = np.ascontiguousarray(K_SIGN, dtype=float)


@numba.njit(cache=True)
def _nh_axial(u_l, l, EA_l, lam, mu):
    """Axial force and stiffness of the neo-Hookean axial law (as :func:`corot.element._nh_uniaxial`)."""
    l1 = 1.0 + u_l / l
    if not l1 > 0.0:
        return math.nan, math.nan
    ln1 = math.log(l1)
    a1 = -lam / (2 * (lam + mu))
    y = ln1 * (a1 - mu * a1 * a1 / (lam + mu) * ln1)  # ln t to second order in ln λ₁
    t2 = math.exp(2 * y)
    for _ in range(30):
        dy = (mu * (t2 - 1) + lam * (ln1 + 2 * y)) / (2 * mu * t2 + 2 * lam)
        y -= dy
        # Newton's error after a step is below dy²·μ/(μ + λ) <= dy²: |dy| < 1e-8 leaves 1e-16
        t2 *= 1.0 - 2.0 * dy * (1.0 - dy)  # exp(−2dy) to O(dy³)
        if abs(dy) < 1e-8:
            break
        t2 = math.exp(2 * y)
    P = mu * (l1 * l1 - t2) / l1
    dy_dl = -lam / (l1 * (2 * mu * t2 + 2 * lam))
    dP = mu * (1 + t2 / (l1 * l1)) - 2 * mu * t2 * dy_dl / l1
    return EA_l * l * P, EA_l * dP


@numba.njit(cache=True)
def _elements(dX, L0, beta0, cut, EA_l, Kb, ll, nh, ecc, has_ecc, dofs, u, KI, KS, F_int, K_e, q_l):
    """Paper Algorithms 1 and 2 on every element; F_int (n_dof,) assembled, K_e (n_elem, 6, 6) and the local
    forces q_l (n_elem, 3) = [N, M1, M2] per element.

    Element by element the same arithmetic as :func:`corot.element.element_state`;
    ``ll`` the flexible lengths and ``nh`` = (λ/E, μ/E) of the neo-Hookean
    axial law (μ/E = 0: Hooke's law); ``ecc`` (n_elem, 4) the rigid offsets
    e1, e2 of the elements flagged in ``has_ecc``; ``beta0`` (n_elem, 2) holds
    cos β0 and sin β0 (the node triads' sines and cosines then come from one
    sin and cos per node instead of four per element).
    """
    F_int[:] = 0.0
    vals = np.empty(10)
    n_node = len(u) // 3
    # the nodes' rotations' cosines and sines, once per node (a node joins two or three elements)
    cn = np.empty(n_node)
    sn = np.empty(n_node)
    for i in range(n_node):
        cn[i] = math.cos(u[3 * i + 2])
        sn[i] = math.sin(u[3 * i + 2])
    for e in range(len(L0)):
        d = dofs[e]
        n1, n2 = d[2] // 3, d[5] // 3
        dx = dX[e, 0] + u[d[3]] - u[d[0]]
        dy = dX[e, 1] + u[d[4]] - u[d[1]]
        c1, s1, c2, s2 = cn[n1], sn[n1], cn[n2], sn[n2]
        r1x = r1y = r2x = r2y = 0.0
        if has_ecc[e]:  # the beam's ends: the nodes plus their turned offsets R(θ)·e
            r1x, r1y = c1 * ecc[e, 0] - s1 * ecc[e, 1], s1 * ecc[e, 0] + c1 * ecc[e, 1]
            r2x, r2y = c2 * ecc[e, 2] - s2 * ecc[e, 3], s2 * ecc[e, 2] + c2 * ecc[e, 3]
            dx += r2x - ecc[e, 2] - r1x + ecc[e, 0]
            dy += r2y - ecc[e, 3] - r1y + ecc[e, 1]
        L = math.hypot(dx, dy)
        c = dx / L
        s = dy / L
        cb0, sb0 = beta0[e, 0], beta0[e, 1]  # cos β0, sin β0: the node triads at θ + β0
        sb1, cb1 = s1 * cb0 + c1 * sb0, c1 * cb0 - s1 * sb0
        sb2, cb2 = s2 * cb0 + c2 * sb0, c2 * cb0 - s2 * sb0
        th1 = math.atan2(c * sb1 - s * cb1, c * cb1 + s * sb1)
        th2 = math.atan2(c * sb2 - s * cb2, c * cb2 + s * sb2)
        u_l = (L * L - L0[e] * L0[e]) / (L + L0[e])  # = L - L0, better conditioned
        if nh[1] > 0.0:
            N, a = _nh_axial(u_l, ll[e], EA_l[e], nh[0], nh[1])
        else:
            N, a = EA_l[e] * u_l, EA_l[e]
        k11, k12, k21, k22 = Kb[e, 0, 0], Kb[e, 0, 1], Kb[e, 1, 0], Kb[e, 1, 1]
        M1 = k11 * th1 + k12 * th2
        M2 = k21 * th1 + k22 * th2
        Lm = L - cut[e]  # paper Eq. 6
        q_l[e, 0], q_l[e, 1], q_l[e, 2] = N, M1, M2
        t = (M1 + M2) / Lm
        fx = -N * c - t * s
        fy = -N * s + t * c
        F_int[d[0]] += fx
        F_int[d[1]] += fy
        F_int[d[2]] += M1 + r1x * fy - r1y * fx
        F_int[d[3]] += -fx
        F_int[d[4]] += -fy
        F_int[d[5]] += M2 - r2x * fy + r2y * fx
        b = (k11 + 2 * k12 + k22) / (Lm * Lm) + N / Lm
        g = t / Lm
        cc, ss, cs = c * c, s * s, c * s
        h1 = (k11 + k12) / Lm
        h2 = (k12 + k22) / Lm
        vals[0] = a * cc + b * ss - 2 * g * cs
        vals[1] = a * ss + b * cc + 2 * g * cs
        vals[2] = a * cs - b * cs + g * (cc - ss)
        vals[3], vals[4], vals[5], vals[6] = s * h1, c * h1, s * h2, c * h2
        vals[7], vals[8], vals[9] = k11, k22, k12
        Ke = K_e[e]
        for m in range(36):
            Ke[m // 6, m % 6] = vals[KI[m]] * KS[m]
        if has_ecc[e]:  # Tᵀ·K·T with T = ∂(beam ends)/∂(nodes), plus −r·f from ∂T/∂θ
            for i in range(6):
                Ke[i, 2] += -r1y * Ke[i, 0] + r1x * Ke[i, 1]
                Ke[i, 5] += -r2y * Ke[i, 3] + r2x * Ke[i, 4]
            for j in range(6):
                Ke[2, j] += -r1y * Ke[0, j] + r1x * Ke[1, j]
                Ke[5, j] += -r2y * Ke[3, j] + r2x * Ke[4, j]
            Ke[2, 2] -= r1x * fx + r1y * fy
            Ke[5, 5] += r2x * fx + r2y * fy


def max_strain(q_l, inv_EA, c_EI):
    """The compiled :func:`_max_strain` (its docstring), Ctrl-C held off until it returns."""
    with deferred_signals():
        return _max_strain(q_l, inv_EA, c_EI)


@numba.njit(cache=True)
def _max_strain(q_l, inv_EA, c_EI):
    """(largest surface strain [-], its element) of local forces ``q_l`` (n_elem, 3): the measure of
    :func:`corot.validity.element_strains`, ``inv_EA`` and ``c_EI`` its per-element factors; the first
    element with a force that is not a finite number gives (inf, that element)."""
    best, at = -1.0, 0
    for e in range(q_l.shape[0]):
        N, M1, M2 = q_l[e, 0], q_l[e, 1], q_l[e, 2]
        if not (math.isfinite(N) and math.isfinite(M1) and math.isfinite(M2)):
            return math.inf, e
        eps = abs(N) * inv_EA[e] + max(abs(M1), abs(M2)) * c_EI[e]
        if eps > best:
            best, at = eps, e
    return best, at


@numba.njit(cache=True)
def _chol(K_e, dofs, pos, n, kd, C, col, diag):
    """Assemble the free-DOF tangent's lower band and factor it in place: K_ff = L·Lᵀ (banded Cholesky).

    Row storage: row i of ``C`` (n·(kd + 1),) holds L[i, i - kd .. i].
    Right-looking: column k of L is copied to ``col`` (kd + 1,) and each
    trailing row is updated by a contiguous axpy, which vectorises (43 µs
    against 94 µs for the inner-product form on the calibrated finger,
    654 unknowns, bandwidth 17; LAPACK pbtrf through scipy 62 µs).
    Returns False when a pivot is not positive or not finite: K_ff is not
    positive definite (the caller falls back to LU; at an equilibrium the
    state is unstable under this control); also when a pivot is below
    ``SINGULAR_PIVOT`` times its diagonal entry, so that the LU decides
    whether the matrix is singular.
    """
    W = kd + 1
    C[:] = 0.0
    for e in range(len(dofs)):
        for i_ in range(6):
            i = pos[dofs[e, i_]]
            if i < 0:
                continue
            for j_ in range(6):
                j = pos[dofs[e, j_]]
                if 0 <= j <= i:
                    C[i * W + kd + j - i] += K_e[e, i_, j_]
    for k in range(n):
        diag[k] = abs(C[k * W + kd])
    for k in range(n):
        rk = k * W + kd - k  # C[rk + j] = L[k, j]
        a = C[rk + k]
        if not (a > 0.0 and math.isfinite(a)):
            return False
        if a <= SINGULAR_PIVOT * diag[k]:
            return False
        p = math.sqrt(a)
        C[rk + k] = p
        inv = 1.0 / p
        m = min(n - 1, k + kd) - k
        for t in range(m):
            at = (k + 1 + t) * (W - 1) + kd + k  # (k + 1 + t, k)
            C[at] *= inv
            col[t] = C[at]
        for t in range(m):
            i = k + 1 + t
            ri = i * W + kd - i
            lik = col[t]
            seg = C[ri + k + 1 : ri + i + 1]
            for q in range(t + 1):
                seg[q] -= lik * col[q]
    return True


@numba.njit(cache=True)
def _chol_solve(C, n, kd, b):
    """Solve L·Lᵀ·x = b in place with the factor of :func:`_chol`; False if x is not finite."""
    W = kd + 1
    for i in range(n):
        ri = i * W + kd - i
        acc = b[i]
        for k in range(max(0, i - kd), i):
            acc -= C[ri + k] * b[k]
        b[i] = acc / C[ri + i]
    for i in range(n - 1, -1, -1):
        ri = i * W + kd - i
        xi = b[i] / C[ri + i]
        b[i] = xi
        seg = C[ri + max(0, i - kd) : ri + i]
        off = max(0, i - kd)
        for q in range(len(seg)):
            b[off + q] -= seg[q] * xi
    for i in range(n):
        if not math.isfinite(b[i]):
            return False
    return True


@numba.njit(cache=True)
def _band_solve(K_e, dofs, pos, n, kl, B, piv, d, urow, b):
    """Assemble the free-DOF tangent into band storage and solve K_ff·x = b in place (the LU fallback).

    Banded LU with partial pivoting (the algorithm of LAPACK gbtf2/gbtrs) in
    row storage: ``B`` (n·(3·kl + 1),) holds in row i the columns
    i - kl .. i + 2·kl, room for the fill-in of the row interchanges. The
    matrix is first scaled symmetrically to unit diagonal, D·K_ff·D with
    D = |diag K_ff|^(-1/2): translations (EA/L) and rotations (EI/L) differ
    by orders of magnitude, and unscaled pivoting interchanges 149 of 198
    rows on the dense finger and widens the band of U (71 with the scaling).
    Returns False on a zero pivot or a non-finite solution (as LAPACK gbsv
    info > 0, or the check of BandedSystem.solve).
    """
    W = 3 * kl + 1
    B[:] = 0.0
    for e in range(len(dofs)):
        for i_ in range(6):
            i = pos[dofs[e, i_]]
            if i < 0:
                continue
            for j_ in range(6):
                j = pos[dofs[e, j_]]
                if j >= 0:
                    B[i * W + j - i + kl] += K_e[e, i_, j_]
    for i in range(n):
        a = abs(B[i * W + kl])
        d[i] = 1.0 / math.sqrt(a) if a > 0.0 and math.isfinite(a) else 1.0
    for i in range(n):
        for j in range(max(0, i - kl), min(n, i + kl + 1)):
            B[i * W + j - i + kl] *= d[i] * d[j]
    ku = kl
    ju = 0  # last column of U reached so far (gbtf2's JU)
    for k in range(n):
        last = min(n - 1, k + kl)
        rk = k * W + kl  # (k, k)
        p = k
        amax = abs(B[rk])
        for i in range(k + 1, last + 1):
            v = abs(B[i * W + k - i + kl])
            if v > amax:
                amax, p = v, i
        piv[k] = p
        rp = p * W + k - p + kl  # (p, k)
        if B[rp] == 0.0:
            return False
        ju = max(ju, min(n - 1, p + ku))
        cnt = ju - k
        if p != k:
            rowk = B[rk : rk + cnt + 1]
            rowp = B[rp : rp + cnt + 1]
            for t in range(cnt + 1):
                tmp = rowk[t]
                rowk[t] = rowp[t]
                rowp[t] = tmp
        inv = 1.0 / B[rk]
        # the pivot row in its own buffer, and slices indexed from 0: the update
        # loop then vectorises (one assemble-and-solve 140 µs -> 80 µs on the dense finger)
        for t in range(cnt):
            urow[t] = B[rk + 1 + t]
        for i in range(k + 1, last + 1):
            ri = i * W + k - i + kl  # (i, k)
            m = B[ri] * inv
            B[ri] = m
            row = B[ri + 1 : ri + 1 + cnt]
            for t in range(cnt):
                row[t] -= m * urow[t]
    for i in range(n):
        b[i] *= d[i]
    # forward: the row interchanges and multipliers in the order they were made (gbtrs)
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
        bk = b[k]
        for i in range(k + 1, min(n - 1, k + kl) + 1):
            b[i] -= B[i * W + k - i + kl] * bk
    for k in range(n - 1, -1, -1):
        rk = k * W + kl
        acc = b[k]
        for j in range(k + 1, min(n - 1, k + kl + ku) + 1):
            acc -= B[rk + j - k] * b[j]
        b[k] = acc / B[rk]
    for i in range(n):
        b[i] *= d[i]
        if not math.isfinite(b[i]):
            return False
    return True


@numba.njit(cache=True)
def _factor_solve(K_e, dofs, pos, n, kl, C, B, piv, dscale, urow, x, flags):
    """Solve K_ff·x = x in place: banded Cholesky, LU where K_ff is not positive definite.

    ``flags``: [0] True while ``C`` holds the Cholesky factor of the last
    matrix, [1] the count of factorisations that were not positive definite
    (the stability signal of :class:`corot.results.SolveResult`).
    """
    if _chol(K_e, dofs, pos, n, kl, C, urow, dscale):
        flags[0] = 1
        return _chol_solve(C, n, kl, x)
    flags[0] = 0
    flags[1] += 1
    return _band_solve(K_e, dofs, pos, n, kl, B, piv, dscale, urow, x)


@numba.njit(cache=True)
def _predictor_rhs(F_target, F_eq, K_eq, dofs, free_dofs, u, c, v, uc0, lam_new, R, cmask, x):
    """Right-hand side R_f − K_fc·Δu_c of the consistent predictor K_ff·Δu_f at the last equilibrium.

    ``cmask`` receives Δu_c at the controlled DOFs (zero elsewhere), ``x``
    the reduced right-hand side; K_fc·Δu_c is taken element by element.
    """
    for i in range(len(R)):
        R[i] = F_target[i] - F_eq[i]
    if len(c):
        cmask[:] = 0.0
        for a in range(len(c)):
            cmask[c[a]] = uc0[a] + lam_new * (v[a] - uc0[a]) - u[c[a]]
        for e in range(len(dofs)):
            for i_ in range(6):
                acc = 0.0
                for j_ in range(6):
                    acc += K_eq[e, i_, j_] * cmask[dofs[e, j_]]
                R[dofs[e, i_]] -= acc
    for a in range(len(free_dofs)):
        x[a] = R[free_dofs[a]]


@numba.njit(cache=True)
def _grow(a, rows):
    """``a`` with ``rows`` rows, the old ones copied (the new ones zero)."""
    b = np.zeros((rows,) + a.shape[1:], dtype=a.dtype)
    b[: len(a)] = a
    return b


@numba.njit(cache=True)
def _predicted(trial, u, x, free_dofs, c, cmask):
    """trial = u + the predictor: ``x`` on the free DOFs (band order), ``cmask`` on the controlled ones."""
    trial[:] = u
    for a in range(len(free_dofs)):
        trial[free_dofs[a]] += x[a]
    for a in range(len(c)):
        trial[c[a]] += cmask[c[a]]


@numba.njit(cache=True)
def _jumped(u, pred, trial, max_correction) -> bool:
    """The correctors moved the state further than ``max_correction`` times the predictor step (u → pred)."""
    corr = 0.0
    step = 0.0
    for i in range(len(u)):
        corr += (trial[i] - pred[i]) ** 2
        step += (pred[i] - u[i]) ** 2
    return step > 0.0 and math.sqrt(corr) > max_correction * math.sqrt(step)


@numba.njit(cache=True)
def _element_work(n_e, n_dof):
    """Work arrays of :func:`path_kernel` over the elements and DOFs: element tangents and local forces
    (the iterate's and the last equilibrium's), internal forces (both), the residual, the control mask."""
    return (np.empty((n_e, 6, 6)), np.empty((n_e, 6, 6)), np.empty((n_e, 3)), np.empty((n_e, 3)),
            np.empty(n_dof), np.empty(n_dof), np.empty(n_dof), np.zeros(n_dof))


@numba.njit(cache=True)
def _band_work(n, kl):
    """Work arrays of the banded factorisations of ``n`` unknowns and bandwidth ``kl``: Cholesky factor
    (the current and the last equilibrium's), LU storage, pivots, solution, scaling, a row, flags."""
    W = kl + 1
    return (np.empty(n * W), np.empty(n * W), np.empty(n * (3 * kl + 1)), np.empty(n, dtype=np.int64),
            np.empty(n), np.empty(n), np.empty(2 * kl + 1), np.zeros(2, dtype=np.int64))


@numba.njit(cache=True)
def path_kernel(
    dX, L0, beta0, cut, EA_l, Kb, ll, nh, ecc, has_ecc, dofs, KI, KS, pos, free_dofs, kl,
    u0, c, v, F0, F1, n_inc, tol, atol, max_iter, max_correction, max_cutbacks, fac0, K0, Fint0, budget,
):  # fmt: skip
    """The increments of :func:`corot.control.solve_path`, cut-backs included, in one call.

    Parameters
    ----------
    dX .. Kb : element constants (:class:`corot.element.ElementConstants`)
    ll, nh : flexible lengths and (λ/E, μ/E) of the neo-Hookean axial law (μ/E = 0: Hooke)
    ecc, has_ecc : rigid offsets (:class:`FastSystem`)
    dofs : (n_elem, 6) global DOFs of each element
    KI, KS : closed-form tangent pattern of :mod:`corot.element`
    pos, free_dofs, kl : band numbering (:class:`FastSystem`)
    u0 : (n_dof,) start displacements, zero at the supports
    c, v : (m,) controlled DOFs and their target values
    F0, F1 : (n_dof,) applied loads at the start and at the end of the path
    n_inc, tol, atol, max_iter, max_correction, max_cutbacks : as in ``solve_path``
    fac0 : a Cholesky factor (:func:`_chol` storage) of K_ff near ``u0`` for
        the first predictor (a warm start), or an empty array
    K0, Fint0 : the element tangents (n_elem, 6, 6) and internal forces
        (n_dof,) at ``u0`` (a warm start from the equilibrium a path ended
        at: one element evaluation saved), or empty arrays

    Returns
    -------
    ok : every increment converged (after cut-backs of at most ``max_cutbacks``
        halvings in a row); False: the numpy code reruns the path for its messages
    n_done : number of converged increments
    path_lam (cap,), path_u, path_F (cap, n_dof) : the equilibria, the first ``n_done + 1`` rows
    n_iter (cap,) : corrector iterations of each increment
    hist (cap, max_iter + 1) : residual norms [N] of each increment, the
        first ``n_iter[i] + 1`` entries of row i
    fac : the last Cholesky factor (of the last corrector's tangent), for a warm start
    fac_ok : ``fac`` is valid
    n_indefinite : factorisations of K_ff that were not positive definite
    K_eq : (n_elem, 6, 6) element tangents at the last equilibrium
    q_eq : (n_elem, 3) local forces [N, M1, M2] of every element there (valid where ``ok``)

    The predictor of each increment solves with the factor of the previous
    increment's last corrector (its tangent is that of the equilibrium up
    to the last correction), so an increment costs one factorisation per
    corrector iteration.
    """
    n_dof = len(u0)
    n_e = len(L0)
    n = len(free_dofs)
    # the path's rows grow by doubling up to n_inc + 64 increments (cut-backs): fresh arrays of 65 rows
    # cost a warm one-increment update about 10 % in page faults
    cap = n_inc
    K_eq = np.empty((n_e, 6, 6))
    Q_eq = np.empty((n_e, 3))
    F_eq = np.empty(n_dof)
    C_eq = np.empty(n * (kl + 1))
    flags = np.zeros(2, dtype=np.int64)
    W = kl + 1
    # np.empty: only the rows of converged increments are written and read (zeroing 2 x 65 rows of
    # 660 DOFs cost about 30 µs of a warm update)
    path_lam = np.zeros(cap + 1)
    path_u = np.empty((cap + 1, n_dof))
    path_F = np.empty((cap + 1, n_dof))
    n_iter = np.zeros(cap, dtype=np.int64)
    hist = np.empty((cap, max_iter + 1))

    u = u0.copy()
    uc0 = u0[c].copy()
    if len(K0) == n_e and len(Fint0) == n_dof:
        K_eq[:] = K0
        F_eq[:] = Fint0
    else:
        _elements(dX, L0, beta0, cut, EA_l, Kb, ll, nh, ecc, has_ecc, dofs, u, KI, KS, F_eq, K_eq, Q_eq)
    eq_fac = len(fac0) == n * W
    if eq_fac:
        C_eq[:] = fac0
    path_u[0] = u
    path_F[0] = F_eq
    sc = np.array([0.0, 1.0 / n_inc])  # lam, dlam
    si = np.array([0, 0, 0, 1 if eq_fac else 0, cap, 0], dtype=np.int64)  # inc, streak, cutbacks, eq_fac, cap, state
    return _march(dX, L0, beta0, cut, EA_l, Kb, ll, nh, ecc, has_ecc, dofs, KI, KS, pos, free_dofs, kl,
                  c, v, F0, F1, n_inc, tol, atol, max_iter, max_correction, max_cutbacks,
                  u, uc0, K_eq, Q_eq, F_eq, C_eq, flags, path_lam, path_u, path_F, n_iter, hist, sc, si, budget)


#: :func:`_march`'s state: still marching (``budget`` attempts spent; call :func:`path_resume`), or done
MARCHING, DONE = 1, 0


@numba.njit(cache=True)
def _march(dX, L0, beta0, cut, EA_l, Kb, ll, nh, ecc, has_ecc, dofs, KI, KS, pos, free_dofs, kl,
           c, v, F0, F1, n_inc, tol, atol, max_iter, max_correction, max_cutbacks,
           u, uc0, K_eq, Q_eq, F_eq, C_eq, flags, path_lam, path_u, path_F, n_iter, hist, sc, si, budget):
    """The increments of :func:`path_kernel` from the state it (or the last call) left, at most ``budget``
    increment attempts (cut-backs count) per call, so that a long march returns to Python in bounded
    chunks (Ctrl-C is honoured between them). Returns path_kernel's results and the state
    (``u, uc0, F_eq, flags, sc, si``; ``si[5]`` is :data:`MARCHING` when the budget ran out first)."""
    n_dof = len(u)
    n_e = len(L0)
    n = len(free_dofs)
    max_cap = n_inc + 64
    K_e, Q, F_int, R, cmask = np.empty((n_e, 6, 6)), np.empty((n_e, 3)), np.empty(n_dof), np.empty(n_dof), \
        np.zeros(n_dof)
    C, B, piv = np.empty(n * (kl + 1)), np.empty(n * (3 * kl + 1)), np.empty(n, dtype=np.int64)
    x, dscale, urow = np.empty(n), np.empty(n), np.empty(2 * kl + 1)
    lam, dlam = sc[0], sc[1]
    inc, streak, cutbacks, eq_fac, cap = si[0], si[1], si[2], si[3] == 1, si[4]
    trial = u.copy()
    pred = u.copy()
    F_target = np.empty(n_dof)
    spent = 0
    ok_path = True
    marching = False
    while lam < 1.0 - 1e-12:
        if spent == budget:
            marching = True
            break
        spent += 1
        if inc == cap:
            if cap == max_cap:
                ok_path = False
                break
            cap = min(2 * cap, max_cap)
            path_lam = _grow(path_lam, cap + 1)
            path_u = _grow(path_u, cap + 1)
            path_F = _grow(path_F, cap + 1)
            n_iter = _grow(n_iter, cap)
            hist = _grow(hist, cap)
        lam_new = min(1.0, lam + dlam)
        for i in range(n_dof):
            F_target[i] = F0[i] + lam_new * (F1[i] - F0[i])
        _predictor_rhs(F_target, F_eq, K_eq, dofs, free_dofs, u, c, v, uc0, lam_new, R, cmask, x)
        if eq_fac:
            C[:] = C_eq
            flags[0] = 1
            solved = _chol_solve(C, n, kl, x)
        else:
            solved = _factor_solve(K_eq, dofs, pos, n, kl, C, B, piv, dscale, urow, x, flags)
            if solved and flags[0] == 1:
                C_eq[:] = C
                eq_fac = True
        start_pd = eq_fac and len(c) > 0  # the stability test of control._newton_increment
        n_indef0 = flags[1]
        ok = False
        if solved:
            _predicted(trial, u, x, free_dofs, c, cmask)
            pred[:] = trial
            ok = _newton(dX, L0, beta0, cut, EA_l, Kb, ll, nh, ecc, has_ecc, dofs, KI, KS, pos, free_dofs, kl,
                         trial, F_target, F_int, K_e, Q, R, C, B, piv, dscale, urow, x, flags, hist[inc], n_iter[inc:],
                         tol, atol, max_iter)  # fmt: skip
        if ok:
            # a branch jump (corrections larger than the predictor) is cut back like a failure, and so is,
            # from a stable start, an increment with an indefinite tangent in it (it spans a stability limit)
            ok = not _jumped(u, pred, trial, max_correction) and not (start_pd and flags[1] > n_indef0)
        if not ok:
            cutbacks += 1
            streak = 0
            if cutbacks > max_cutbacks:
                ok_path = False
                break
            dlam /= 2.0
            continue
        u[:] = trial
        F_eq[:] = F_int
        K_eq[:] = K_e
        Q_eq[:] = Q
        eq_fac = flags[0] == 1  # C holds the last factor used (or an LU: factor again next time)
        if eq_fac:
            C_eq[:] = C
        lam = lam_new
        inc += 1
        path_lam[inc] = lam
        path_u[inc] = u
        path_F[inc] = F_int
        cutbacks = 0
        streak += 1
        if streak >= 2 and dlam < 1.0 / n_inc:
            dlam = min(2 * dlam, 1.0 / n_inc)
            streak = 0
    sc[0], sc[1] = lam, dlam
    si[0], si[1], si[2], si[3], si[4], si[5] = inc, streak, cutbacks, 1 if eq_fac else 0, cap, MARCHING if marching else DONE
    return (ok_path, inc, path_lam, path_u, path_F, n_iter, hist, C_eq, eq_fac and ok_path, flags[1], K_eq, Q_eq,
            u, uc0, F_eq, flags, sc, si)


@numba.njit(cache=True)
def _newton(dX, L0, beta0, cut, EA_l, Kb, ll, nh, ecc, has_ecc, dofs, KI, KS, pos, free_dofs, kl,
            trial, F_target, F_int, K_e, Q, R, C, B, piv, dscale, urow, x, flags, hist, n_iter, tol, atol, max_iter):
    """Newton correctors from the predictor ``trial`` (updated in place); True once the residual is converged.

    The convergence test and the divergence and stall rules of
    :func:`corot.stepping.newton_increment`; ``hist`` receives the residual
    norms, ``n_iter[0]`` the number of correctors. Every corrector factors
    the tangent at its iterate (full Newton): reusing the previous factor
    (modified Newton) was measured slower on the calibrated finger, whose
    geometric stiffness changes fast (a 0.1 mm warm update: residual
    5e-2 -> 1e-4 -> 1e-4 N, against 5e-2 -> 3e-6 -> 9e-12 N).
    """
    n_dof = len(trial)
    n = len(free_dofs)
    first = -1.0
    for k in range(max_iter + 1):
        _elements(dX, L0, beta0, cut, EA_l, Kb, ll, nh, ecc, has_ecc, dofs, trial, KI, KS, F_int, K_e, Q)
        sq = 0.0
        sq_t = 0.0
        sq_r = 0.0
        for i in range(n_dof):
            R[i] = F_target[i] - F_int[i]
            if pos[i] >= 0:
                sq += R[i] * R[i]
                sq_t += F_target[i] * F_target[i]
            else:
                sq_r += F_int[i] * F_int[i]
        norm = math.sqrt(sq)
        scale = max(math.sqrt(sq_t), math.sqrt(sq_r))
        hist[k] = norm
        if not math.isfinite(norm):
            return False
        if norm <= max(tol * scale, atol):
            n_iter[0] = k
            return True
        if first < 0.0:
            first = norm
        elif norm > 1e8 * max(first, 1e-300):
            return False
        if k >= 8 and norm > 0.5 * hist[k - 4]:
            return False  # stalling (control.py's rule): cut the increment back
        if k == max_iter:
            return False
        for a in range(n):
            x[a] = R[free_dofs[a]]
        if not _factor_solve(K_e, dofs, pos, n, kl, C, B, piv, dscale, urow, x, flags):
            return False
        for a in range(n):
            trial[free_dofs[a]] += x[a]
    return False


#: Increment attempts of the first compiled chunk of a path (every path of the finger's CLI and sensor fits in
#: one); later chunks are sized to take about :data:`CHUNK_S` each.
CHUNK = 256
#: The target time of one compiled chunk [s]: a long march returns to Python (and honours Ctrl-C) this often.
CHUNK_S = 0.1


def solve(fs: FastSystem, u0, loading, newton, n_inc, warm=None):
    """Run :func:`path_kernel` on a :class:`FastSystem` from ``u0`` (n_dof,).

    ``loading`` (:class:`corot.path.Loading`: ``c``, ``v``, ``F0``, ``F1``) and
    ``newton`` (:class:`corot.path.Newton`: ``tol``, ``atol``, ``max_iter``,
    ``max_correction``, ``max_cutbacks``) are those of ``path_kernel``;
    ``warm`` = (fac0, K0, Fint0), any of them None, its warm start. Returns the
    first twelve outputs of ``path_kernel``.

    The compiled march returns to Python after :data:`CHUNK` increment attempts and is resumed
    (:func:`_march`) in chunks of about :data:`CHUNK_S` seconds, Ctrl-C deferred to between chunks
    (``geometry.interrupts.deferred_signals``, over the first call too: a signal inside a dispatcher's call
    corrupts it), so Ctrl-C stops a long path within a bounded time; the results are
    those of one uninterrupted march, bit for bit.
    """
    import time

    consts = (fs.dX, fs.L0, fs.beta0, fs.cut, fs.EA_l, fs.Kb, fs.l, fs.nh, fs.ecc, fs.has_ecc, fs.dofs, _KI, _KS,
              fs.pos, fs.free_dofs, fs.kl)
    fac0, K0, Fint0 = (None, None, None) if warm is None else warm
    c = np.ascontiguousarray(loading.c, dtype=np.int64)
    v = np.ascontiguousarray(loading.v, dtype=float)
    F0 = np.ascontiguousarray(loading.F0, dtype=float)
    F1 = np.ascontiguousarray(loading.F1, dtype=float)
    rules = (int(n_inc), float(newton.tol), float(newton.atol), int(newton.max_iter), float(newton.max_correction),
             int(newton.max_cutbacks))
    budget = CHUNK
    t0 = time.perf_counter()
    with deferred_signals() as ctrl_c:  # Ctrl-C and SIGTERM between compiled calls, never inside one
        out = path_kernel(
            *consts, u0, c, v, F0, F1, *rules, _EMPTY if fac0 is None else fac0,
            _EMPTY3 if K0 is None else K0, _EMPTY if Fint0 is None else Fint0, budget,
        )  # fmt: skip
        while out[17][5] == MARCHING and ctrl_c.hit is None:  # a long march: in chunks
            dt = time.perf_counter() - t0
            budget = max(1, min(65536, int(budget * CHUNK_S / max(dt, 1e-6))))
            t0 = time.perf_counter()
            ok, inc, path_lam, path_u, path_F, n_iter, hist, C_eq, _, _, K_eq, Q_eq, u, uc0, F_eq, flags, sc, si = out
            out = _march(*consts, c, v, F0, F1, *rules, u, uc0, K_eq, Q_eq, F_eq, C_eq, flags, path_lam, path_u,
                         path_F, n_iter, hist, sc, si, budget)
    return out[:12]


_EMPTY = np.zeros(0)
_EMPTY3 = np.zeros((0, 6, 6))
