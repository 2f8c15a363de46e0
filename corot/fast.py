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

This module imports numba at import time; :mod:`corot.control` imports it
only when numba is installed (``pip install finray[fast]``).

Glossary as in :mod:`corot.element`: L0, L chord lengths [m]; β0 initial
angle [rad]; q_l = [N, M1, M2] [N, N·m]; F_int [N, N·m]; K_t tangent; λ
load level of the path (0..1).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .element import _K_INDEX, _K_SIGN

__all__ = ["FastSystem", "prepare", "path_kernel"]


class FastSystem:
    """Precomputed arrays of one free-DOF set, in the numbering of a :class:`BandedSystem`.

    Attributes
    ----------
    pos : (n_dof,) int64, reduced (band) index of each global DOF, -1 if not free
    free_dofs : (n,) int64, global DOF of each reduced unknown
    kl : lower (= upper) bandwidth of the reduced tangent
    """

    def __init__(self, model, system):
        ec = model.constants
        self.free_dofs = np.ascontiguousarray(system.free_dofs, dtype=np.int64)
        self.pos = np.full(model.n_dof, -1, dtype=np.int64)
        self.pos[self.free_dofs] = np.arange(len(self.free_dofs))
        self.kl = int(system.kl)
        self.dofs = np.ascontiguousarray(model.dofs, dtype=np.int64)
        self.dX = np.ascontiguousarray(ec.dX, dtype=float)
        self.L0 = np.ascontiguousarray(ec.L0, dtype=float)
        self.beta0 = np.ascontiguousarray(ec.beta0, dtype=float)
        self.cut = np.ascontiguousarray(ec.cut, dtype=float)
        self.EA_l = np.ascontiguousarray(ec.EA_l, dtype=float)
        self.Kb = np.ascontiguousarray(ec.Kb, dtype=float)
        # neo-Hookean axial law: flexible lengths and (λ/E, μ/E); μ/E = 0 selects Hooke's law
        self.l = np.ascontiguousarray(ec.l if ec.l is not None else ec.L0, dtype=float)
        self.nh = np.array(ec.lame if ec.lame is not None else (0.0, 0.0), dtype=float)


def prepare(model, system) -> FastSystem:
    """The :class:`FastSystem` of ``system``, cached on the model like the banded system."""
    cache = model.__dict__.setdefault("_fast_cache", {})
    key = id(system)
    fs = cache.get(key)
    if fs is None or fs[0] is not system:
        if len(cache) > 64:
            cache.clear()
        fs = cache[key] = (system, FastSystem(model, system))
    return fs[1]


_KI = np.ascontiguousarray(_K_INDEX, dtype=np.int64)
_KS = np.ascontiguousarray(_K_SIGN, dtype=float)


@numba.njit(cache=True)
def _nh_axial(u_l, l, EA_l, lam, mu):
    """Axial force and stiffness of the neo-Hookean axial law (as :func:`corot.element._nh_uniaxial`)."""
    l1 = 1.0 + u_l / l
    if not l1 > 0.0:
        return math.nan, math.nan
    ln1 = math.log(l1)
    y = -lam / (2 * (lam + mu)) * ln1
    for _ in range(30):
        t2 = math.exp(2 * y)
        dy = (mu * (t2 - 1) + lam * (ln1 + 2 * y)) / (2 * mu * t2 + 2 * lam)
        y -= dy
        if abs(dy) < 1e-15:
            break
    t2 = math.exp(2 * y)
    P = mu * (l1 * l1 - t2) / l1
    dy_dl = -lam / (l1 * (2 * mu * t2 + 2 * lam))
    dP = mu * (1 + t2 / (l1 * l1)) - 2 * mu * t2 * dy_dl / l1
    return EA_l * l * P, EA_l * dP


@numba.njit(cache=True)
def _elements(dX, L0, beta0, cut, EA_l, Kb, ll, nh, dofs, u, KI, KS, F_int, K_e):
    """Paper Algorithms 1 and 2 on every element; F_int (n_dof,) assembled, K_e (n_elem, 6, 6) per element.

    Element by element the same arithmetic as :func:`corot.element.element_state`;
    ``ll`` the flexible lengths and ``nh`` = (λ/E, μ/E) of the neo-Hookean
    axial law (μ/E = 0: Hooke's law).
    """
    F_int[:] = 0.0
    vals = np.empty(10)
    for e in range(len(L0)):
        d = dofs[e]
        dx = dX[e, 0] + u[d[3]] - u[d[0]]
        dy = dX[e, 1] + u[d[4]] - u[d[1]]
        L = math.hypot(dx, dy)
        c = dx / L
        s = dy / L
        b1 = u[d[2]] + beta0[e]
        b2 = u[d[5]] + beta0[e]
        sb1, cb1 = math.sin(b1), math.cos(b1)
        sb2, cb2 = math.sin(b2), math.cos(b2)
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
        t = (M1 + M2) / Lm
        fx = -N * c - t * s
        fy = -N * s + t * c
        F_int[d[0]] += fx
        F_int[d[1]] += fy
        F_int[d[2]] += M1
        F_int[d[3]] += -fx
        F_int[d[4]] += -fy
        F_int[d[5]] += M2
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
        for m in range(36):
            K_e[e, m // 6, m % 6] = vals[KI[m]] * KS[m]


@numba.njit(cache=True)
def _band_solve(K_e, dofs, pos, n, kl, B, piv, d, urow, b):
    """Assemble the free-DOF tangent into band storage and solve K_ff·x = b in place.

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
def path_kernel(
    dX, L0, beta0, cut, EA_l, Kb, ll, nh, dofs, KI, KS, pos, free_dofs, kl,
    u0, c, v, F0, F1, n_inc, tol, atol, max_iter, max_correction,
):  # fmt: skip
    """The increments of :func:`corot.control.solve_path` at the requested step, in one call.

    Parameters
    ----------
    dX .. Kb : element constants (:class:`corot.element.ElementConstants`)
    ll, nh : flexible lengths and (λ/E, μ/E) of the neo-Hookean axial law (μ/E = 0: Hooke)
    dofs : (n_elem, 6) global DOFs of each element
    KI, KS : closed-form tangent pattern of :mod:`corot.element`
    pos, free_dofs, kl : band numbering (:class:`FastSystem`)
    u0 : (n_dof,) start displacements, zero at the supports
    c, v : (m,) controlled DOFs and their target values
    F0, F1 : (n_dof,) applied loads at the start and at the end of the path
    n_inc, tol, atol, max_iter, max_correction : as in ``solve_path``

    Returns
    -------
    ok : every increment converged at the requested step
    path_lam (n_inc + 1,), path_u, path_F (n_inc + 1, n_dof) : the equilibria
    n_iter (n_inc,) : corrector iterations of each increment
    hist (n_inc, max_iter + 1) : residual norms [N] of each increment, the
        first ``n_iter[i] + 1`` entries of row i

    On the dense finger (76 elements, 198 free DOFs, bandwidth 17, 2-core
    test machine, ``benchmarks/bench_corot.py``, ``sense`` included): a full
    solve of 10 mm in 10 increments 7.8 ms → 2.1 ms (one node) and
    7.5 ms → 2.0 ms (three nodes); a warm-started 1-increment update
    1.06 ms → 0.40 ms. One element evaluation 140 µs → 12 µs, one banded
    assemble-and-solve 130 µs (LAPACK gbsv) → 80 µs; the first call of a
    process compiles for 9 s, or loads the on-disk cache in 0.5 s.
    """
    n_dof = len(u0)
    n_e = len(L0)
    n = len(free_dofs)
    K_e = np.empty((n_e, 6, 6))
    F_int = np.empty(n_dof)
    B = np.empty(n * (3 * kl + 1))
    piv = np.empty(n, dtype=np.int64)
    x = np.empty(n)
    dscale = np.empty(n)
    urow = np.empty(2 * kl + 1)
    R = np.empty(n_dof)
    cmask = np.zeros(n_dof)
    path_lam = np.zeros(n_inc + 1)
    path_u = np.zeros((n_inc + 1, n_dof))
    path_F = np.zeros((n_inc + 1, n_dof))
    n_iter = np.zeros(n_inc, dtype=np.int64)
    hist = np.zeros((n_inc, max_iter + 1))

    u = u0.copy()
    uc0 = u0[c].copy()
    _elements(dX, L0, beta0, cut, EA_l, Kb, ll, nh, dofs, u, KI, KS, F_int, K_e)
    path_u[0] = u
    path_F[0] = F_int
    lam = 0.0
    dlam = 1.0 / n_inc
    inc = 0
    trial = u.copy()
    F_target = np.empty(n_dof)
    while lam < 1.0 - 1e-12:
        if inc == n_inc:  # round-off in λ: the numpy path would add an increment
            return False, path_lam, path_u, path_F, n_iter, hist
        lam_new = min(1.0, lam + dlam)
        for i in range(n_dof):
            F_target[i] = F0[i] + lam_new * (F1[i] - F0[i])
        # consistent predictor K_ff·Δu_f = R_f − K_fc·Δu_c (F_int, K_e hold the last equilibrium)
        for i in range(n_dof):
            R[i] = F_target[i] - F_int[i]
        if len(c):
            cmask[:] = 0.0
            for a in range(len(c)):
                cmask[c[a]] = uc0[a] + lam_new * (v[a] - uc0[a]) - u[c[a]]
            for e in range(n_e):
                for i_ in range(6):
                    acc = 0.0
                    for j_ in range(6):
                        acc += K_e[e, i_, j_] * cmask[dofs[e, j_]]
                    R[dofs[e, i_]] -= acc
        for a in range(n):
            x[a] = R[free_dofs[a]]
        if not _band_solve(K_e, dofs, pos, n, kl, B, piv, dscale, urow, x):
            return False, path_lam, path_u, path_F, n_iter, hist
        trial[:] = u
        for a in range(n):
            trial[free_dofs[a]] += x[a]
        for a in range(len(c)):
            trial[c[a]] += cmask[c[a]]
        pred = trial.copy()
        ok = False
        first = -1.0
        for k in range(max_iter + 1):
            _elements(dX, L0, beta0, cut, EA_l, Kb, ll, nh, dofs, trial, KI, KS, F_int, K_e)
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
            hist[inc, k] = norm
            if not math.isfinite(norm):
                break
            if norm <= max(tol * scale, atol):
                ok = True
                n_iter[inc] = k
                break
            if first < 0.0:
                first = norm
            elif norm > 1e8 * max(first, 1e-300):
                break
            if k >= 8 and norm > 0.5 * hist[inc, k - 4]:
                break  # stalling (control.py's rule): the numpy path cuts the increment back
            if k == max_iter:
                break
            for a in range(n):
                x[a] = R[free_dofs[a]]
            if not _band_solve(K_e, dofs, pos, n, kl, B, piv, dscale, urow, x):
                break
            for a in range(n):
                trial[free_dofs[a]] += x[a]
        if not ok:
            return False, path_lam, path_u, path_F, n_iter, hist
        corr = 0.0
        step = 0.0
        for i in range(n_dof):
            corr += (trial[i] - pred[i]) ** 2
            step += (pred[i] - u[i]) ** 2
        if step > 0.0 and math.sqrt(corr) > max_correction * math.sqrt(step):
            return False, path_lam, path_u, path_F, n_iter, hist  # a branch jump: numpy cuts back
        u[:] = trial
        lam = lam_new
        inc += 1
        path_lam[inc] = lam
        path_u[inc] = u
        path_F[inc] = F_int
    return inc == n_inc, path_lam, path_u, path_F, n_iter, hist


def solve(fs: FastSystem, u0, c, v, F0, F1, n_inc, tol, atol, max_iter, max_correction):
    """Run :func:`path_kernel` on a :class:`FastSystem`; the arguments are those of ``path_kernel``."""
    return path_kernel(
        fs.dX, fs.L0, fs.beta0, fs.cut, fs.EA_l, fs.Kb, fs.l, fs.nh, fs.dofs, _KI, _KS, fs.pos, fs.free_dofs, fs.kl,
        u0, c, v, F0, F1, int(n_inc), float(tol), float(atol), int(max_iter), float(max_correction),
    )  # fmt: skip
