"""Arc-length continuation of a displacement-controlled path through its critical points (docs/snap.md).

The unknowns are the free displacements u_f and the path parameter λ; the
controlled DOFs follow u_c(λ) = u_c0 + λ·D, the applied loads F(λ) =
F0 + λ·ΔF, plus a constant imperfection force f once a bifurcation has been
met. Equilibrium r(u_f, λ) = F(λ) + f − F_int(u) = 0 on the free DOFs, and
one arc-length equation (Riks' normal plane): tᵀ·W·(u − u_A) = Δs, t the
unit tangent at the last point A in the metric W (translations in m,
rotations times the mean element length, scaled so that s ≈ λ where the
path starts, for a path of a tenth of the frame's size or more). Each Newton step is solved by block
elimination with the banded factor of K_ff (two right-hand sides, Crisfield
(1991) Eq. 9.20): K_ff·[x_r, x_g] = [r, g], g = ΔF_f − K_fc·D, then
δλ from the linearised constraint and δu_f = x_r + δλ·x_g.

The case definition (docs/snap.md) is applied as written: the path is
followed from the last stable state until it reaches λ = 1 on a stable
state (K_ff positive definite: Cholesky succeeds); a crossing of λ = 1 on an
unstable state does not count. A step over which the number of negative
eigenvalues of K_ff changes is split until the critical point is located
(Illinois regula falsi on the crossing eigenvalue of the diagonally scaled
tangent; banded eigenvalues by LAPACK sbevx). A critical point where dλ/ds
changes sign is a limit point and is passed; otherwise it is a bifurcation:
the critical mode φ (its null vector) is turned into the force
f = ε·‖R_c‖·φ/max|φ_translation| on the free DOFs, oriented so that the tip
moves into the finger, and the path is re-followed from the last stable
state before it. Steps are cut back when Newton fails, when its correction
exceeds the step, or when the tangent turns by more than 20° (so a sharp
bend of the imperfect path is followed, not cut across).

Glossary: λ path parameter (0..1) [-]; D (n_dof,) controlled displacement
per unit λ [m, rad]; R_c reactions at the controlled DOFs [N, N·m]; ε
imperfection factor [-]; φ critical mode (free DOFs) [-]; s arc length [-].
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from geometry.critical import CriticalPoint, Snap, format_controlled
from geometry.interrupts import deferred_signals

from .assembly import SingularTangent, assemble_vector, evaluate, matvec_elements
from .path import Loading, Newton, PathProblem

__all__ = ["CriticalPoint", "Snap", "DEFAULT_EPS", "ArcBudget", "Outcome", "follow"]

log = logging.getLogger(__name__)

DEFAULT_EPS = 1e-4  # the imperfection factor ε of docs/snap.md
MAX_TURN = np.cos(np.radians(20.0))  # a step whose tangent turns by more is cut back


@dataclass(eq=False)
class _Point:
    u: np.ndarray
    lam: float
    st: object
    F_int: np.ndarray
    n_neg: int = 0
    t: np.ndarray | None = None  # unit tangent (n_dof,) in the metric, oriented along the path
    t_lam: float = 0.0  # dλ/ds
    n_iter: int = 0
    hist: tuple = ()


class _Path:
    """The equilibrium path of one displacement-controlled case in (u_f, λ): residual, corrector, tangent."""

    def __init__(self, problem: PathProblem, loading: Loading, newton: Newton, uc0: np.ndarray):
        model, system = problem.model, problem.system
        c, v, F0, F1 = loading.c, loading.v, loading.F0, loading.F1
        tol, atol, max_iter = newton.tol, newton.atol, newton.max_iter
        self.model, self.system = model, system
        self.c, self.uc0, self.v = c, uc0, v
        self.free = np.zeros(model.n_dof, bool)
        self.free[system.free_dofs] = True
        self.D = np.zeros(model.n_dof)
        self.D[c] = v - uc0
        self.F0, self.G = F0, F1 - F0
        self.f = np.zeros(model.n_dof)  # the imperfection force (free DOFs)
        self.tol, self.atol, self.max_iter = tol, atol, max_iter
        ell = float(np.mean(model.constants.L0))
        self.W = np.ones(model.n_dof)
        self.W[2::3] = ell**2
        self.trans = np.ones(model.n_dof, bool)
        self.trans[2::3] = False

    def scale_metric(self, st) -> None:
        """Scale the metric to the motion per unit λ at ``st``: s ≈ λ where the path starts, for a prescribed
        displacement of at least a tenth of the frame's size (a short path, such as one sample of a sensor,
        is measured in that tenth instead, so that its steps and budget are those of a long one)."""
        x = self.system.solve(st.K_t, self.g(st))
        X = self.model.X
        reach = 0.1 * float(np.max(X.max(axis=0) - X.min(axis=0)))
        size = float(np.linalg.norm(self.D[self.c][self.trans[self.c]])) or reach
        self.W = self.W / max(float(np.sum(self.W * (x + self.D) ** 2)), 1e-300) * (size / max(size, reach)) ** 2

    def uc(self, lam):
        return self.v + (lam - 1.0) * (self.v - self.uc0)  # exactly v at λ = 1

    def norm(self, x) -> float:
        return float(np.sqrt(np.sum(self.W * x * x)))

    def load(self, lam):
        return self.F0 + lam * self.G + self.f

    def g(self, st):
        """∂r/∂λ (n_dof,): the load increment minus K_fc·D, on the free DOFs."""
        return (self.G - matvec_elements(self.model, st.K_t, self.D)) * self.free

    def correct(self, u, lam, constraint):
        """Newton on r = 0 and ``constraint(u, λ) -> (N, a, b)`` (N = 0, ∂N/∂u = a, ∂N/∂λ = b); a _Point or a reason."""
        u = u.copy()
        u[self.c] = self.uc(lam)
        hist = []
        for k in range(self.max_iter + 1):
            st = evaluate(self.model, u)
            F_int = assemble_vector(self.model, st.F_int)
            F = self.load(lam)
            R = (F - F_int) * self.free
            norm = float(np.linalg.norm(R))
            scale = max(float(np.linalg.norm(F[self.free])), float(np.linalg.norm(F_int[~self.free])))
            hist.append(norm)
            N, a, b = constraint(u, lam)
            if not np.isfinite(norm):
                return f"non-finite residual at iteration {k}"
            if norm <= max(self.tol * scale, self.atol) and abs(N) <= 1e-9:
                return _Point(u, lam, st, F_int, n_iter=k, hist=tuple(hist))
            if k >= 8 and norm > 0.5 * hist[k - 4]:
                return f"Newton stalled (residual {norm:.3e} N at iteration {k})"
            if k == self.max_iter:
                break
            try:
                x = self.system.solve(st.K_t, np.column_stack([R, self.g(st)]))
            except SingularTangent as exc:
                return f"{exc} at iteration {k}"
            den = float(a @ x[:, 1]) + b
            dlam = (-N - float(a @ x[:, 0])) / den if den != 0 else 0.0
            u += x[:, 0] + dlam * x[:, 1]
            lam += dlam
            u[self.c] = self.uc(lam)
        return f"no convergence in {self.max_iter} iterations (residual {hist[-1]:.3e} N)"

    def at_lambda(self, u, lam):
        """Equilibrium at a fixed λ from ``u``."""
        return self.correct(u, lam, lambda uu, ll: (ll - lam, np.zeros(len(uu)), 1.0))

    def arc(self, A: _Point, ds: float):
        """One arc-length step of length ``ds`` from A along its tangent."""
        a = self.W * A.t * self.free
        b = float(np.sum(self.W * A.t * self.D))

        def riks(u, lam):
            return float(np.sum(self.W * A.t * (u - A.u))) - ds, a, b

        return self.correct(A.u + ds * A.t, A.lam + ds * A.t_lam, riks)

    def finish(self, P: _Point, direction) -> _Point:
        """P's tangent (oriented along ``direction``, or dλ > 0) and its count of negative eigenvalues."""
        x, spd = self.system.solve_info(P.st.K_t, self.g(P.st))
        t = x + self.D
        nt = self.norm(t)
        s = 1.0 if direction is None else float(np.sign(np.sum(self.W * t * direction)) or 1.0)
        P.t, P.t_lam = s * t / nt, s / nt
        P.n_neg = 0 if spd is not None else self.n_negative(P.st)
        return P

    def scaled_band(self, st):
        """K_ff scaled to unit diagonal (lower band storage) and the scaling d (n,)."""
        K_e = st.K_t if self.system.symmetric else 0.5 * (st.K_t + st.K_t.transpose(0, 2, 1))  # Eq. 6 cuts' FD tangent
        ab = self.system.lower_band(K_e)
        d = 1.0 / np.sqrt(np.abs(ab[0]))
        n = ab.shape[1]
        for k in range(ab.shape[0]):
            ab[k, : n - k] *= d[k:] * d[: n - k]
        return ab, d

    def n_negative(self, st) -> int:
        """Negative eigenvalues of K_ff (Sylvester's law of inertia: negative pivots of its LDLᵀ)."""
        ab, _ = self.scaled_band(st)
        return _negative_pivots(ab)

    def eigs(self, st, index=None):
        """Eigenvalues of the scaled K_ff: all below zero, or the one of ``index`` (ascending)."""
        from scipy.linalg import eigvals_banded

        ab, _ = self.scaled_band(st)
        if index is None:
            return eigvals_banded(ab, lower=True, select="v", select_range=(-np.inf, 0.0))
        return eigvals_banded(ab, lower=True, select="i", select_range=(index, index))

    def mode(self, st, index):
        """The null vector φ (n_dof,) of K_ff at a located critical point, max |translation| = 1.

        Inverse iteration with the banded solve: at the critical point the
        crossing eigenvalue is zero to the location's accuracy and the others
        are not, so a few solves converge (checked: the Rayleigh quotient of
        the scaled tangent falls below 1e-6 of its unit diagonal). Where it
        does not, the scaled eigenvector ``index`` from LAPACK (sbevx, about
        0.2 s on the finger).
        """
        ab, d = self.scaled_band(st)
        f = self.system.free_dofs
        x = np.zeros(self.model.n_dof)
        x[f] = d * np.linspace(1.0, 2.0, len(f))  # deterministic start, not orthogonal to a smooth mode
        try:
            for _ in range(6):
                x = self.system.solve(st.K_t, x * self.free)
                x /= np.abs(x).max()
            psi = x[f] / d
            Kx = matvec_elements(self.model, st.K_t, x)[f] * d
            ok = abs(float(psi @ Kx)) <= 1e-6 * float(psi @ psi)
        except SingularTangent:  # exactly singular: the band eigensolver below
            ok = False
        if not ok:
            from scipy.linalg import eig_banded

            _, V = eig_banded(ab, lower=True, select="i", select_range=(index, index))
            x = np.zeros(self.model.n_dof)
            x[f] = d * V[:, 0]
        return x / np.abs(x.reshape(-1, 3)[:, :2]).max()


def _negative_pivots(ab) -> int:
    """Negative pivots of the banded LDLᵀ of ``ab`` (compiled when numba is installed)."""
    kernel = _ldl_kernel()
    if kernel is None:
        neg = -1
    else:
        with deferred_signals():  # Ctrl-C after the compiled call (geometry.interrupts)
            neg = int(kernel(np.ascontiguousarray(ab.T)))
    if neg < 0:  # no numba, or a zero pivot: the eigenvalues themselves (sbevx, about 12 ms on the finger)
        from scipy.linalg import eigvals_banded

        neg = int(np.sum(eigvals_banded(ab, lower=True, select="v", select_range=(-np.inf, 0.0)) < 0))
    return neg


def _ldl_kernel():
    global _KERNEL
    if _KERNEL is False:
        try:
            import numba
        except ImportError:
            _KERNEL = None
            return None

        @numba.njit(cache=True)
        def ldl_negatives(abt):
            # abt (n, kd + 1): abt[j, i - j] = K[i, j]; right-looking LDLᵀ on the lower band in place
            n, W = abt.shape
            kd = W - 1
            a = abt.copy()
            col = np.empty(kd)
            neg = 0
            for k in range(n):
                d = a[k, 0]
                if d < 0.0:
                    neg += 1
                if d == 0.0 or not np.isfinite(d):
                    return -1
                m = min(n - 1, k + kd) - k
                for t in range(m):
                    col[t] = a[k, 1 + t]  # K[k + 1 + t, k]
                for t in range(m):
                    lt = col[t] / d
                    # K[k+1+t .. k+m, k+1+t] -= l_t · col[t .. m-1]
                    for q in range(t, m):
                        a[k + 1 + t, q - t] -= lt * col[q]
            return neg

        _KERNEL = ldl_negatives
    return _KERNEL


_KERNEL = False


def _orient(model, phi):
    """φ with the sign of docs/snap.md: the front beam's tip moves in +x; below 1e-6·max|φ| the back beam's
    top junction decides. A generic frame: its largest translation is positive."""
    for node in (model.tip_node, model.back_top_node):  # the frame's named nodes (geometry.BeamFrame)
        if node is not None and abs(phi[3 * node]) >= 1e-6 * np.abs(phi).max():
            return phi * np.sign(phi[3 * node])
    tr = phi.reshape(-1, 3)[:, :2].ravel()
    return phi * np.sign(tr[np.argmax(np.abs(tr))])


def _members(model, phi, top=2) -> tuple:
    """Members (or elements) where the mode's translations are largest, as "name (peak %)"."""
    amp = np.abs(phi.reshape(-1, 3)[:, :2]).max(axis=1)[model.conn].max(axis=1)  # (n_elem,)
    names = np.asarray(model.member) if model.member else np.array([f"element {e}" for e in range(model.n_elem)])
    peak = {}
    for name, a in zip(names, amp):
        peak[name] = max(peak.get(name, 0.0), float(a))
    best = sorted(peak.items(), key=lambda kv: -kv[1])[:top]
    return tuple(f"{n} ({100 * a / best[0][1]:.0f} %)" for n, a in best)


@dataclass
class Outcome:
    """What :func:`follow` found: the path's points, the critical points, the snap, the last state."""

    converged: bool
    message: str
    points: list
    critical_points: tuple
    snap: Snap | None
    stable: bool
    imperfection: np.ndarray


@dataclass(frozen=True)
class ArcBudget:
    """The steps and budget of :func:`follow`.

    Attributes
    ----------
    ds_max : largest arc-length step (s = 1: the motion of a unit λ at the start state, or of a tenth of
        the frame's size if the prescribed displacement is shorter)
    max_steps, max_arc : the budget: steps and total arc length; beyond either, non-convergence
    max_restarts : re-followings after bifurcations
    """

    ds_max: float = 0.02
    max_steps: int = 600
    max_arc: float = 20.0
    max_restarts: int = 6


def follow(problem: PathProblem, loading: Loading, newton: Newton, start_u: np.ndarray, uc0: np.ndarray,
           eps: float = DEFAULT_EPS, budget: ArcBudget = ArcBudget()) -> Outcome:
    """Follow the path from the stable equilibrium ``start_u`` (at λ = 0 of u_c0 → v) to a stable λ = 1.

    Parameters
    ----------
    problem : the model and the banded system of its free DOFs (:class:`corot.path.PathProblem`)
    loading : the controlled DOFs ``c`` (m,), their values ``v`` at λ = 1 [m, rad], the applied loads
        ``F0``, ``F1`` (n_dof,) at λ = 0 and λ = 1 [N, N·m]
    newton : Newton controls ``tol``, ``atol``, ``max_iter`` (as in :func:`corot.control.solve_path`)
    start_u : (n_dof,) a stable equilibrium on the path (its controlled values at some λ in [0, 1))
    uc0 : (m,) the controlled values at λ = 0 [m, rad]
    eps : imperfection factor ε (docs/snap.md)
    budget : steps and budget (:class:`ArcBudget`)
    """
    model, c, v = problem.model, loading.c, loading.v
    ds_max, max_steps, max_arc, max_restarts = budget.ds_max, budget.max_steps, budget.max_arc, budget.max_restarts
    p = _Path(problem, loading, newton, uc0)
    D = v - uc0
    if not np.any(D):
        return Outcome(False, "the prescribed values are those of the start state: no path to follow", [], (), None,
                       False, p.f)
    j = int(np.argmax(np.abs(D)))
    A = p.at_lambda(start_u, float((start_u[c][j] - uc0[j]) / D[j]))
    if isinstance(A, str):
        return Outcome(False, f"the start state is not an equilibrium ({A})", [], (), None, False, p.f)
    try:
        p.scale_metric(A.st)
    except SingularTangent as exc:
        return Outcome(False, f"the start state's tangent is singular ({exc})", [], (), None, False, p.f)
    w = _Walk(p, p.finish(A, None), ds_max)
    A = w.points[0][1]
    while True:
        w.steps += 1
        if w.steps > max_steps or w.arc > max_arc:
            return w.fail(f"no stable state at lambda = 1 within the budget ({max_steps} steps, arc length "
                          f"{max_arc:g} in units of the start's motion per unit lambda)")
        B = p.arc(A, w.ds)
        why = B if isinstance(B, str) else _rejected(p, A, p.finish(B, B.u - A.u), w.ds)
        if why is not None:
            w.ds /= 2
            if w.ds < 1e-10:
                return w.fail(f"the path cannot be followed further ({why})")
            continue
        if B.n_neg != A.n_neg:
            cp, before = _locate(p, model, A, B, w.ds)
            if cp.kind == "bifurcation":
                A = w.restart(A, cp, before, eps, max_restarts)
                if isinstance(A, Outcome):
                    return A
                continue
            w.cps.append((w.arc, cp))
            if A.n_neg == 0 and w.snap_start is None and w.snap is None:
                w.snap_start = (w.arc, before)
        if w.snap_start is not None and w.first_after is None and A.n_neg > 0 and B.n_neg == 0:
            w.first_after = B
        if A.n_neg == 0 and B.n_neg == 0:
            w.resolve_snap(A, B)
            if (A.lam - 1.0) * (B.lam - 1.0) <= 0:
                L = _land(p, A, B, 1.0)
                if L is None:
                    w.ds /= 2
                    continue
                return w.done(L)
        w.arc += w.ds
        w.points.append((w.arc, B))
        if B.n_neg == 0:
            w.stable.append((w.arc, B))
        A = B
        if B.n_iter <= 3:
            w.ds = min(1.5 * w.ds, w.ds_max)


class _Walk:
    """The state of :func:`follow`: the points passed (with their arc positions), the critical points, the snap."""

    def __init__(self, p: _Path, A: _Point, ds_max: float):
        self.p, self.ds_max, self.ds = p, ds_max, 0.25 * ds_max
        self.points, self.stable, self.cps = [(0.0, A)], [(0.0, A)], []  # (arc position, point)
        self.snap_start, self.first_after, self.snap = None, None, None  # (arc, point) where stability was lost
        self.arc, self.restarts, self.steps, self.seen = 0.0, 0, 0, []
        self.f_used = p.f

    def fail(self, why) -> Outcome:
        last, c = self.points[-1][1], self.p.c
        return Outcome(False, f"{why}; the path was followed to lambda = {last.lam:.6g} "
                              f"({format_controlled(self.p.uc(last.lam), c)}, {last.n_neg} negative eigenvalues)",
                       [P for _, P in self.points], tuple(cp for _, cp in self.cps), self.snap, False, self.p.f)

    def restart(self, A, cp, before, eps, max_restarts):
        """After the bifurcation ``cp``: the imperfection along its mode, and the last stable state before it
        (a _Point to go on from, or the failed Outcome)."""
        p = self.p
        self.restarts += 1
        if self.restarts > max_restarts:
            return self.fail(f"more than {max_restarts} re-followings after bifurcations")
        if any(abs(float(phi @ cp.mode)) > 0.9 * np.linalg.norm(phi) * np.linalg.norm(cp.mode) for phi in self.seen):
            self.ds_max /= 4  # the same mode again: the bend of the imperfect path was cut across
        else:
            self.seen.append(cp.mode)
            self.cps.append((self.arc, cp))
            # a force on the free translations (the mode's rotations would make it a moment in N/m)
            p.f = p.f + eps * float(np.linalg.norm(cp.reactions)) * cp.mode * (p.free & p.trans)
            self.f_used = p.f
        log.info("bifurcation at lambda = %.6g: re-following with an imperfection", cp.lam)
        arc_c = self.arc + _arc_to(p, A, before)
        arc, R = ([(s, P) for s, P in self.stable if arc_c - s >= 0.5 * self.ds_max] or self.stable[:1])[-1]
        A = p.at_lambda(R.u, R.lam)
        if isinstance(A, str):
            return self.fail(f"the restart after the bifurcation at lambda = {cp.lam:.6g} failed ({A})")
        A = p.finish(A, R.t)
        self.arc = arc
        self.points = [(s, P) for s, P in self.points if s < arc] + [(arc, A)]
        self.stable = [(s, P) for s, P in self.stable if s < arc] + [(arc, A)]
        self.cps = [(s, q) for s, q in self.cps if s <= arc or q is cp]
        if self.snap_start is not None and self.snap_start[0] > arc:
            self.snap_start, self.first_after = None, None
        self.ds = min(self.ds, 0.25 * self.ds_max)
        return A

    def resolve_snap(self, A, B) -> None:
        """On a stable step A → B that crosses the λ where the path lost stability: the state it snaps to."""
        if self.snap_start is None or self.first_after is None:
            return
        lam_s = self.snap_start[1].lam
        if (A.lam - lam_s) * (B.lam - lam_s) <= 0:
            L = _land(self.p, A, B, lam_s)
            if L is not None:
                self.snap, self.snap_start = _snap(self.p.c, self.p, self.snap_start[1], L), None

    def done(self, L) -> Outcome:
        if self.snap_start is not None:  # the stable branch does not reach back to the snap's displacement
            self.snap = _snap(self.p.c, self.p, self.snap_start[1], self.first_after or L)
        L, note = _release(self.p, L, self.ds_max)
        return Outcome(True, note, [P for _, P in self.points] + [L], tuple(q for _, q in self.cps), self.snap, True,
                       self.f_used)


def _release(p, L, ds_max):
    """The final state without the imperfection force: the selected branch's equilibrium of the structure itself.

    Newton at λ = 1 from the imperfect state; kept only if it converges to a
    stable state within a step of it, else the imperfect state is reported
    and the note says why.
    """
    if not np.any(p.f):
        return L, "converged"
    f, p.f = p.f, np.zeros_like(p.f)
    P = p.at_lambda(L.u, 1.0)
    if not isinstance(P, str):
        P = p.finish(P, None)
        if P.n_neg == 0 and p.norm(P.u - L.u) <= ds_max:
            return P, "converged"
    p.f = f
    why = P if isinstance(P, str) else "it lands on another state"
    return L, f"converged with the imperfection force kept (removing it failed: {why})"


def _rejected(p, A, B, ds):
    """Why the step A -> B is not accepted (None if it is): a jump, a sharp turn, two events at once."""
    if p.norm(B.u - (A.u + ds * A.t)) > ds:
        return "the corrector moved further than the step (a branch jump)"
    if float(np.sum(p.W * A.t * B.t)) < MAX_TURN:
        return "the tangent turned by more than 20 degrees"
    if abs(B.n_neg - A.n_neg) > 1 or (B.n_neg != A.n_neg and (B.lam - 1) * (A.lam - 1) <= 0):
        return "two events in one step"
    return None


def _arc_to(p, A, P) -> float:
    return float(np.sum(p.W * A.t * (P.u - A.u)))


def _land(p, A, B, lam):
    """The equilibrium at ``lam`` between A and B (stable), from the linear interpolation; None if it fails."""
    th = (lam - A.lam) / (B.lam - A.lam) if B.lam != A.lam else 0.0
    guess = A.u + th * (B.u - A.u)
    L = p.at_lambda(guess, lam)
    if isinstance(L, str):
        return None
    L = p.finish(L, B.u - A.u)
    if L.n_neg or p.norm(L.u - guess) > p.norm(B.u - A.u):
        return None
    return L


def _snap(c, p, before, after) -> Snap:
    return Snap(displacement_from=p.uc(before.lam), displacement_to=after.u[c].copy(),
                reactions_before=before.F_int[c].copy(), reactions_after=after.F_int[c].copy(),
                lam_from=float(before.lam), lam_to=float(after.lam), controlled=c)


def _locate(p, model, A, B, ds):
    """The critical point between A and B (the count of negative eigenvalues differs by one).

    Illinois regula falsi on s ↦ μ_k(s), the k-th (k = min of the two counts)
    eigenvalue of the scaled K_ff at the arc-length solution of length s
    from A, to a bracket of 1e-9 of a unit arc. Returns the CriticalPoint and
    the bracket's end on A's side (the last point before it).
    """
    k = min(A.n_neg, B.n_neg)
    lo, hi = (0.0, A), (ds, B)
    f_lo, f_hi = float(p.eigs(A.st, k)[0]), float(p.eigs(B.st, k)[0])
    side = 0
    while hi[0] - lo[0] > 1e-9:
        s = (lo[0] * f_hi - hi[0] * f_lo) / (f_hi - f_lo)
        if not lo[0] < s < hi[0]:
            s = 0.5 * (lo[0] + hi[0])
        P = p.arc(A, s)
        if isinstance(P, str):  # next to the singular point Newton can fail: bisect instead
            s = 0.5 * (lo[0] + hi[0])
            P = p.arc(A, s)
            if isinstance(P, str):
                break
        fs = float(p.eigs(P.st, k)[0])
        if np.sign(fs) == np.sign(f_lo):
            lo, f_lo = (s, P), fs
            f_hi, side = (f_hi / 2 if side == -1 else f_hi), -1  # Illinois: halve the stale end's value
        else:
            hi, f_hi = (s, P), fs
            f_lo, side = (f_lo / 2 if side == 1 else f_lo), 1
    crit = lo[1] if abs(f_lo) <= abs(f_hi) else hi[1]
    phi = _orient(model, p.mode(crit.st, k))
    # dλ/ds changes sign at a limit point: λ on both sides of it lies below (or above) λ_c; at a bifurcation
    # the path goes on through it. The sides are taken half a step away (the tangent itself is unreliable
    # there: K_ff⁻¹·g picks up the nearly singular mode)
    s_c = lo[0] if crit is lo[1] else hi[0]
    sides = []
    for s in (s_c - 0.5 * ds, s_c + 0.5 * ds):
        P = A if s <= 0 else p.arc(A, s)
        sides.append(P if not isinstance(P, str) else (A if s < s_c else B))
    kind = "limit" if (sides[0].lam - crit.lam) * (sides[1].lam - crit.lam) > 0 else "bifurcation"
    # how far the mode is from orthogonal to the load: φ·g vanishes at a bifurcation (invariant under the
    # diagonal scaling, ψ = φ/d and d·g, which makes the ratio independent of the DOFs' units)
    _, d = p.scaled_band(crit.st)
    f = p.system.free_dofs
    psi, g = phi[f] / d, p.g(crit.st)[f] * d
    align = abs(float(psi @ g)) / max(float(np.linalg.norm(psi) * np.linalg.norm(g)), 1e-300)
    members = _members(model, phi)
    cp = CriticalPoint(kind=kind, lam=float(crit.lam), values=p.uc(crit.lam), reactions=crit.F_int[p.c].copy(),
                       n_negative=(A.n_neg, B.n_neg), where=", ".join(members), controlled=p.c,
                       detail={"members": members, "alignment": align, "mode": phi})
    return cp, lo[1]
