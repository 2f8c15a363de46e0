"""The paper's displacement control, Part II Algorithm 4 (Eqs. 29–42), taken literally.

A reference load F_ref along D_total, a load-ratio vector λ updated element
by element. It is exact for one controlled DOF; with several it reaches
displacements that drift from the prescribed ones, which the result reports.
The exact displacement control, which hits the prescribed values to
round-off, is :func:`corot.control.solve_path`.
"""

from __future__ import annotations

import numpy as np

from .assembly import BandedSystem, SingularTangent, assemble_vector, evaluate
from .model import FrameModel, ModelError, dof_label
from .path import Newton, PathProblem, check_controlled, check_controls, check_vector
from .results import SolveResult

__all__ = ["solve_paper_displacement_control"]


def _paper_drift(u: np.ndarray, c: np.ndarray, v: np.ndarray, D_total: np.ndarray) -> tuple[bool, str]:
    """The verdict on the paper method's end state: its displacements drift from the prescription (it
    controls them only through λ), and a DOF that ends no closer to its prescription than it started, i.e.
    on the wrong side of it, has no solution of the requested case."""
    miss = u[c] - v
    wrong = np.abs(miss) >= np.abs(D_total)
    if wrong.any():
        k = int(np.flatnonzero(wrong)[0])
        d = int(c[k])
        return False, (f"the paper method's drift left DOF {d} ({dof_label(d)}) at "
                       f"{u[d]:.4g} where {v[k]:.4g} was prescribed, no closer than its start (m or rad): "
                       f"no solution of the prescribed displacements")
    return True, f"converged; largest drift from the prescribed displacements {float(np.max(np.abs(miss))):.3e}"


def solve_paper_displacement_control(
    model: FrameModel,
    controlled,
    values,
    n_inc: int = 10,
    tol: float = 1e-3,
    max_iter: int = 100,
    atol: float | None = None,
    u0=None,
    loads=None,
    F_ref_scale: float | None = None,
) -> SolveResult:
    """The paper's displacement control, Eqs. (29)–(42), taken literally.

    F_ref is directed along D_total (paper §II-B); its magnitude, left to
    trial and error in the paper, is set automatically so that the linear
    response K⁻¹F_ref matches D_total in the least-squares sense (or
    ``F_ref_scale`` [N/m] times D_total). The load ratio λ is a vector, one
    entry per controlled DOF, and Eqs. (31), (38), (39) divide element by
    element. The result reports the displacements actually reached.
    """
    if loads is not None:
        raise ModelError("method='paper' takes no other applied loads; use method='exact'")
    check_controls(n_inc, tol, max_iter)
    problem = PathProblem.of(model)
    atol = problem.tolerance(atol)
    newton = Newton(tol=tol, atol=atol, max_iter=max_iter)
    c, v = check_controlled(model, controlled, values)
    if not len(c):
        raise ModelError("displacement control needs at least one prescribed DOF")
    u = np.zeros(model.n_dof) if u0 is None else check_vector(model, "u0", u0).copy()
    D_total = v - u[c]
    if np.any(D_total == 0):
        raise ModelError(
            "method='paper' takes F_ref along D_total (paper Sec. II-B), so every prescribed DOF needs a "
            "non-zero displacement (m); use method='exact' for zero values such as sticking contact"
        )
    system = problem.system
    state = evaluate(model, u)
    F_ref_c = _paper_F_ref(model, system, state, c, D_total, F_ref_scale)
    F_int = assemble_vector(model, state.F_int)
    lam = F_int[c] / F_ref_c
    du_bar = D_total / n_inc  # Eq. (29)

    n_iter, norms = [], []
    path_lam, path_u, path_F = [0.0], [u.copy()], [F_int]
    message = "converged"
    converged = True
    for n in range(n_inc):
        try:
            u, lam = _paper_predictor(system, state, u, c, F_ref_c, lam, du_bar)
        except SingularTangent as exc:
            converged, message = False, f"increment {n + 1}: {exc}"
            break
        ok, u, state, F_int, dl, hist, why = _paper_corrector(problem, newton, u, c, F_ref_c, lam)
        n_iter.append(len(hist) - 1)
        norms.append(np.array(hist))
        if not ok:
            converged = False
            message = f"increment {n + 1} of {n_inc}: no convergence in {max_iter} iterations ({why})"
            break
        lam = lam + dl  # Eq. (42)
        path_lam.append((n + 1) / n_inc)
        path_u.append(u.copy())
        path_F.append(F_int)
    if converged:
        converged, message = _paper_drift(u, c, v, D_total)
    return SolveResult(
        converged=converged,
        message=message,
        u=path_u[-1],
        F_ext=path_F[-1],
        lam=path_lam[-1],
        n_inc=len(path_lam) - 1,
        n_iter=np.array(n_iter, dtype=np.int64),
        residual_norms=tuple(norms),
        path_lam=np.array(path_lam),
        path_u=np.array(path_u),
        path_F=np.array(path_F),
        controlled=c,
        prescribed=v,
        method="paper",
    )


def _paper_F_ref(model: FrameModel, system: BandedSystem, state, c, D_total, F_ref_scale) -> np.ndarray:
    """F_ref at the controlled DOFs [N]: along D_total, scaled so that K⁻¹F_ref matches D_total in the least-squares
    sense (paper §II-B leaves the magnitude to trial and error), or ``F_ref_scale`` [N/m] times D_total."""
    if F_ref_scale is None:
        probe = np.zeros(model.n_dof)
        probe[c] = D_total
        try:
            resp = system.solve(state.K_t, probe)[c]
        except SingularTangent as exc:
            raise ModelError(f"the start tangent is singular ({exc})") from None
        F_ref_scale = float(D_total @ D_total) / float(D_total @ resp)
    return F_ref_scale * D_total


def _paper_predictor(system: BandedSystem, state, u, c, F_ref_c, lam, du_bar):
    """Eqs. (30)–(35): the load-ratio step that moves every controlled DOF by ``du_bar``; (u, λ) after it."""
    F_ref = np.zeros(len(u))
    F_ref[c] = F_ref_c
    u_hat = system.solve(state.K_t, F_ref)  # Eq. (30)
    dlam = du_bar / u_hat[c]  # Eq. (31), element by element
    dF = np.zeros(len(u))
    dF[c] = dlam * F_ref_c  # Eq. (33)
    return u + system.solve(state.K_t, dF), lam + dlam  # Eqs. (32), (34), (35)


def _paper_corrector(problem: PathProblem, newton: Newton, u, c, F_ref_c, lam):
    """Eqs. (36)–(41): Newton on the residual, the load ratios corrected to hold the controlled DOFs.

    Returns (ok, u, state, F_int, dλ, residual norms, why it failed or "").
    """
    model, system = problem.model, problem.system
    tol, atol, max_iter = newton.tol, newton.atol, newton.max_iter
    m = len(c)
    cols = np.zeros((model.n_dof, m + 1))
    dl = np.zeros(m)
    hist = []
    for k in range(max_iter + 1):
        state = evaluate(model, u)  # Algorithm 1
        F_int = assemble_vector(model, state.F_int)
        R = np.zeros(model.n_dof)
        R[c] = (lam + dl) * F_ref_c
        R -= F_int
        R[model.fixed] = 0.0
        norm = float(np.linalg.norm(R))  # Eq. (37)
        scale = float(np.linalg.norm(F_int[c]) + np.linalg.norm(F_int[model.fixed]))
        hist.append(norm)
        if not np.isfinite(norm):
            return False, u, state, F_int, dl, hist, "the iteration diverged: the residual became non-finite"
        if norm <= max(tol * scale, atol):
            return True, u, state, F_int, dl, hist, ""
        if k == max_iter:
            break
        cols[:, 0] = R
        cols[:, 1:] = 0.0
        cols[c, 1 + np.arange(m)] = F_ref_c
        try:
            sol = system.solve(state.K_t, cols)  # Algorithm 2, then Eq. (38)
        except SingularTangent as exc:
            hist.append(np.nan)
            return False, u, state, F_int, dl, hist, str(exc)
        u_acute = sol[:, 0]
        u_grave = sol[:, 1:].sum(axis=1)
        ratio = u_acute[c] / u_grave[c]
        dl = dl - ratio  # Eq. (38)
        u = u + u_acute - sol[:, 1:] @ ratio  # Eq. (39)
    return False, u, state, F_int, dl, hist, f"residual {hist[-1]:.3e} N"
