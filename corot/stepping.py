"""The numpy stepping of a path: equal increments of the load level, each a consistent predictor and Newton.

:func:`march` drives the load level λ of a :class:`corot.path.Loading` from 0
to 1 in ``n_inc`` equal increments (paper Eq. 29), each cut back by halves
on failure; :func:`newton_increment` is one increment: the consistent
predictor K_ff·Δu_f = R_f − K_fc·Δu_c (docs/formulas.md), then Newton on the
free DOFs with the exact tangent. Both factor K_ff by banded Cholesky and
fall back to LU where it is not positive definite. :func:`singular_point`
says why a path stops where its tangent is (nearly) singular. The compiled
kernel (:mod:`corot.fast`) runs the same arithmetic in one call.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from .assembly import SingularTangent, assemble_sparse, assemble_vector, evaluate, matvec_elements
from .model import FrameModel
from .path import Loading, Newton, PathProblem, WarmFactor

__all__ = ["newton_increment", "march", "Marched", "snap_note", "singular_point"]

log = logging.getLogger(__name__)


def newton_increment(problem: PathProblem, loading: Loading, newton: Newton, state, u, du_c, F_target,
                     chol=None):
    """One increment from the equilibrium ``state`` at ``u``: consistent predictor, then Newton on the free DOFs.

    ``du_c`` (m,) moves the controlled DOFs, ``F_target`` (n_dof,) are the
    applied loads at the increment's end. Returns (ok, reason, trial, state,
    residual norms): ``ok`` True, False or "jump" (Newton left the connected
    path: corrections above ``newton.max_correction`` times the predictor).

    ``chol`` = [factor, n_indefinite, last]: the predictor solves with
    ``factor`` (the Cholesky factor of the previous increment's last
    corrector) when there is one, as :func:`corot.fast.path_kernel` does;
    ``n_indefinite`` counts factorisations whose K_ff was not positive
    definite; ``last`` receives the factor of the last solve (None after an LU).
    Under displacement control, from a positive definite start, an
    increment in which a corrector's tangent is indefinite is rejected (cut
    back): it spans a stability limit. Not under force control, where
    Newton's iterates of a long load step are often indefinite on the way
    to a stable equilibrium (a cantilever under a large tip load) and the
    path's own limit point is found by the stall of its increments.
    """
    chol = [None, 0, None] if chol is None else chol
    model, system, free, c = problem.model, problem.system, problem.free, loading.c
    tol, atol, max_iter, max_correction = newton.tol, newton.atol, newton.max_iter, newton.max_correction

    def solve(K_t, rhs):
        x, fac = system.solve_info(K_t, rhs)
        chol[1] += fac is None
        chol[2] = fac
        return x

    F_int = assemble_vector(model, state.F_int)
    rhs = F_target - F_int
    if len(c):
        cmask = np.zeros(model.n_dof)
        cmask[c] = du_c
        rhs = rhs - matvec_elements(model, state.K_t, cmask)
    try:
        if chol[0] is not None:
            du = system.solve_factor(chol[0], rhs)
            chol[2] = chol[0]
        else:
            du = solve(state.K_t, rhs)
            chol[0] = chol[2]  # the equilibrium's own factor, for a retry after a cut-back
    except SingularTangent as exc:
        return False, str(exc), None, None, []
    start_pd, n_indef0 = chol[0] is not None and len(c) > 0, chol[1]
    trial = u + du
    trial[c] += du_c
    pred = trial.copy()
    hist = []
    first = None
    for k in range(max_iter + 1):
        st = evaluate(model, trial)
        F_int = assemble_vector(model, st.F_int)
        R = F_target - F_int
        norm = float(np.linalg.norm(R[free]))
        scale = max(float(np.linalg.norm(F_target[free])), float(np.linalg.norm(F_int[~free])))
        hist.append(norm)
        if not np.isfinite(norm):
            return False, f"non-finite residual at iteration {k}", None, None, hist
        if norm <= max(tol * scale, atol):
            corr, step = float(np.linalg.norm(trial - pred)), float(np.linalg.norm(pred - u))
            if step > 0 and corr > max_correction * step:
                return "jump", (f"Newton left the connected path (corrections {corr / step:.3g} times the "
                                "predictor step: a branch jump past a buckling point)"), trial, st, hist
            if start_pd and chol[1] > n_indef0:
                # from a stable start, an indefinite tangent within the increment means it spans a stability
                # limit (or strays far from the path): the step is too long to be trusted
                return False, ("the tangent became indefinite within the increment (a stability limit lies "
                               "within it)"), None, None, hist
            return True, "", trial, st, hist
        if first is None:
            first = norm
        elif norm > 1e8 * max(first, 1e-300):
            return False, f"Newton diverged (residual {norm:.3e} N at iteration {k})", None, None, hist
        if k >= 8 and norm > 0.5 * hist[k - 4]:
            # with the exact tangent Newton converges in a few iterations; a residual that has not
            # halved in four more is stalling (near a singular tangent): cut the increment back
            return False, (f"Newton stalled (residual {norm:.3e} N at iteration {k}, {hist[k - 4]:.3e} N four "
                           "iterations earlier)"), None, None, hist
        if k == max_iter:
            break
        try:
            trial = trial + solve(st.K_t, R)
        except SingularTangent as exc:
            return False, f"{exc} at iteration {k}", None, None, hist
    return False, f"no convergence in {max_iter} iterations (residual {hist[-1]:.3e} N, scale {scale:.3e} N)", None, None, hist


@dataclass
class Marched:
    """The numpy increments of a path (:func:`march`): the last equilibrium and the path up to it.

    ``chol`` = [LAPACK factor of the last accepted increment, indefinite factorisations, latest factor];
    ``message`` is "converged" or why the path stopped."""

    u: np.ndarray
    state: object
    lam: float
    n_iter: list
    norms: list
    path_lam: list
    path_u: list
    path_F: list
    snaps: list
    chol: list
    message: str = "converged"


def march(problem: PathProblem, loading: Loading, newton: Newton, u, n_inc: int, factor: WarmFactor | None,
          snap_on_jump: bool) -> Marched:
    """Equal increments of the load level, each cut back by halves on failure (paper Eq. 29).

    ``snap_on_jump``: where Newton leaves the connected path for a stable state
    even at the smallest step (a member buckles), take that state and record
    the snap (without continuation); else the path stops there.
    """
    model, system = problem.model, problem.system
    c, v, F0, F1 = loading.c, loading.v, loading.F0, loading.F1
    max_cutbacks = newton.max_cutbacks
    uc0 = u[c].copy()
    state = evaluate(model, u)
    chol = [factor.C if factor is not None and factor.system is system and factor.kind == "lapack" else None, 0, None]
    m = Marched(u, state, 0.0, [], [], [0.0], [u.copy()], [assemble_vector(model, state.F_int)], [], chol)
    dlam, streak, cutbacks = 1.0 / n_inc, 0, 0
    while m.lam < 1.0 - 1e-12:
        lam_new = min(1.0, m.lam + dlam)
        F_target = F0 + lam_new * (F1 - F0)
        du_c = uc0 + lam_new * (v - uc0) - m.u[c]
        ok, reason, trial, st, hist = newton_increment(problem, loading, newton, m.state, m.u, du_c, F_target, chol)
        if ok == "jump" and snap_on_jump and cutbacks >= max_cutbacks and problem.stable_at(st):
            m.snaps.append(snap_note(model, m.state, st, lam_new, c if len(c) else np.flatnonzero(F1 != 0)))
            log.warning(m.snaps[-1])
            ok = True
            dlam = 1.0 / n_inc
        if ok is True:
            m.u, m.state, m.lam = trial, st, lam_new
            chol[0] = chol[2]
            m.n_iter.append(len(hist) - 1)
            m.norms.append(np.array(hist))
            m.path_lam.append(m.lam)
            m.path_u.append(m.u.copy())
            m.path_F.append(assemble_vector(model, st.F_int))
            cutbacks = 0
            streak += 1
            if streak >= 2 and dlam < 1.0 / n_inc:
                dlam, streak = min(2 * dlam, 1.0 / n_inc), 0
            continue
        cutbacks += 1
        streak = 0
        log.debug("increment to load level %.6g failed (%s); cutting back", lam_new, reason)
        if cutbacks > max_cutbacks:
            m.message = (f"no equilibrium beyond load level {m.lam:.6g} of the path: the increment to {lam_new:.6g} "
                         f"failed after {max_cutbacks} cut-backs ({reason})")
            why = singular_point(model, m.state, problem.free, c, v - uc0, F1 - F0)
            if why:
                m.message += f"; {why}"
            break
        dlam /= 2.0
    return m


def snap_note(model, before, after, lam: float, where) -> str:
    """The message of a snap without continuation: the path ends at a singular point, the state jumps."""
    F_before = assemble_vector(model, before.F_int)
    F_after = assemble_vector(model, after.F_int)
    return (f"snap at load level {lam:.6g}: the connected equilibrium path ends at a singular point "
            f"(a member buckles); the stable state reached changes the forces at the loaded DOFs from "
            f"{np.round(F_before[where], 4).tolist()} to {np.round(F_after[where], 4).tolist()} N")


def singular_point(model: FrameModel, state, free: np.ndarray, controlled, dv, dF, max_dof: int = 3000) -> str:
    """Why a path stops at ``state``: "" unless the free tangent there is (nearly) singular.

    The lowest eigenpair (λ, φ) of the symmetric part of K_ff is compared
    with the unloaded finger's lowest eigenvalue λ₀; below 2 % of it (or
    negative) the tangent counts as singular. The load direction
    g = dF_f − K_fc·dv (applied load and prescribed-displacement
    increments) then tells a *bifurcation* (|φ·g| < 10⁻³·‖g‖: the buckling
    mode is orthogonal to the load, a member buckles and the path branches)
    from a *limit point* (the path folds back: the structure would snap).
    The member holding most of the mode's strain energy φₑᵀKₑφₑ is named.
    Dense eigen-solves, skipped (returns "") above ``max_dof`` free DOFs.
    """
    f = np.flatnonzero(free)
    if len(f) == 0 or len(f) > max_dof:
        return ""
    K = assemble_sparse(model, state.K_t)
    Kff = K[f][:, f].toarray()
    w, V = np.linalg.eigh(0.5 * (Kff + Kff.T))
    K0 = assemble_sparse(model, evaluate(model, np.zeros(model.n_dof)).K_t)[f][:, f].toarray()
    w0 = float(np.linalg.eigvalsh(0.5 * (K0 + K0.T))[0])
    if not (w0 > 0 and w[0] < 0.02 * w0):
        return ""
    phi = np.zeros(model.n_dof)
    phi[f] = V[:, 0]
    c = np.asarray(controlled, dtype=np.int64)
    g = np.asarray(dF, float)[f].copy()
    if len(c):
        g -= K[f][:, c] @ np.asarray(dv, float)
    gn = float(np.linalg.norm(g))
    align = abs(float(V[:, 0] @ g)) / gn if gn > 0 else 0.0
    kind = ("a bifurcation: the mode is orthogonal to the load (|phi.g| = %.1e |g|), a member buckles and the "
            "path branches" % align) if align < 1e-3 else \
        ("a limit point: the mode carries the load (|phi.g| = %.2g |g|), the path folds back and the "
         "structure would snap" % align)
    pe = phi[model.dofs]
    energy = np.abs(np.einsum("ei,eij,ej->e", pe, state.K_t, pe))
    if model.member:
        names = np.asarray(model.member)
        share = {n: float(energy[names == n].sum()) for n in dict.fromkeys(model.member)}
    else:
        share = {f"element {e}": float(energy[e]) for e in range(model.n_elem)}
    total = sum(share.values()) or 1.0
    top = sorted(share.items(), key=lambda kv: -kv[1])[:2]
    where = ", ".join(f"{n} ({100 * v / total:.0f} %)" for n, v in top)
    state_word = "singular" if w[0] >= 0 else "past singular (indefinite)"
    return (f"the tangent is {state_word} there (its lowest eigenvalue is {w[0] / w0:.2g} times the unloaded "
            f"structure's): {kind}; the mode's strain energy is in {where}")
