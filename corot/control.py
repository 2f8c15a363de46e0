"""Force control (Part I, Algorithm 3) and displacement control (Part II, Algorithm 4).

Both are incremental Newton–Raphson paths on a :class:`corot.model.FrameModel`.

* :func:`solve_path` drives applied loads and prescribed DOF values together
  from a start state to their targets over ``n_inc`` increments. With no
  prescribed DOFs it is force control; with prescribed DOFs it is the exact
  displacement control: the prescribed values are Dirichlet data, the
  predictor is K_ff·Δu_f = R_f − K_fc·Δu_c (consistent, docs/formulas.md) and
  the forces at the prescribed DOFs are F_int there at equilibrium.
* :func:`solve_paper_displacement_control` is the paper's Eqs. (29)–(42)
  taken literally: a reference load F_ref along D_total, a load-ratio vector
  updated element by element. It is exact for one controlled DOF; with
  several it reaches displacements that drift from the prescribed ones,
  which the result reports.

Convergence: ||R_f|| <= max(tol·scale, atol), with ``scale`` the norm of the
external forces (applied loads, forces at prescribed DOFs and reactions), so
the criterion is relative and works in any unit scale. By default the
answers are converged to round-off: tol = 1e-12 (``DEFAULT_TOL``), and
``atol=None`` sets the floor to the round-off level of the element forces,
16·ε·sqrt(n_elem)·max(EA, K_b/L0) (measured noise: about 4·ε·EA), below
which no residual can be driven. An ``atol`` below that floor is clamped to
it with a :class:`ToleranceWarning` (asking for less than round-off would
only cost cut-backs and then fail). The paper's tol = 1e-3 is a loose
choice: on the calibrated finger it leaves forces 2e-4 off and displacements
1.5 µm short; pass it explicitly to reproduce the paper.

Backends: with numba installed (``pip install finray[fast]``), :func:`solve_path`
runs the whole path in one compiled call (:mod:`corot.fast`), cut-backs
included. ``backend="numpy"`` (or the environment variable
``FINRAY_BACKEND=numpy`` under the default ``backend="auto"``) keeps the
numpy code. A path the compiled kernel cannot finish (an increment that
fails after ``max_cutbacks`` halvings) is rerun with the numpy code, so the
messages (singular points, snaps) do not depend on the backend. Both factor
K_ff by banded Cholesky and fall back to LU where it is not positive
definite; ``SolveResult.n_indefinite`` counts those factorisations.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import os
import warnings
from dataclasses import dataclass

import numpy as np

from .assembly import BandedSystem, SingularTangent, assemble_vector, evaluate, matvec_elements
from .continuation import DEFAULT_EPS
from .model import FrameModel, ModelError, dof_label
from .results import SolveResult

__all__ = ["solve_path", "solve_force_control", "solve_displacement_control", "solve_paper_displacement_control",
           "DEFAULT_TOL", "ToleranceWarning", "WarmFactor"]

log = logging.getLogger(__name__)

DEFAULT_TOL = 1e-12  # relative residual: round-off level (the floor atol takes over below it)
#: the loosest relative residual accepted: the paper's 1e-3 (its method's default); a looser test
#: accepts states that are not equilibria (tol = 1e3 returned a "converged" force 7 % off)
MAX_TOL = 1e-3


class ToleranceWarning(UserWarning):
    """A requested tolerance lies below the round-off floor of the residual and was clamped to it."""


@dataclass(frozen=True, eq=False)
class WarmFactor:
    """The last Cholesky factor of a compiled path (:func:`corot.fast.path_kernel` storage).

    Valid only for the free-DOF set (``system``) it was made on; a warm start
    uses it for its first predictor instead of factoring again.
    """

    system: BandedSystem
    C: np.ndarray
    kind: str = "numba"  # "numba": corot.fast row storage; "lapack": pbtrf storage of the numpy path
    u: np.ndarray | None = None  # (n_dof,) the equilibrium the path ended at
    K_e: np.ndarray | None = None  # (n_elem, 6, 6) element tangents there (compiled path)
    F_int: np.ndarray | None = None  # (n_dof,) internal forces there (compiled path)

    def state_at(self, u: np.ndarray):
        """(K_e, F_int) if ``u`` is this factor's equilibrium (a warm start saves their evaluation), else (None, None)."""
        if self.K_e is not None and self.u is not None and np.array_equal(self.u, u):
            return self.K_e, self.F_int
        return None, None

    def __repr__(self) -> str:
        return f"WarmFactor({self.system.n} unknowns, bandwidth {self.system.kl})"


def _system(model: FrameModel, free: np.ndarray) -> BandedSystem:
    cache = model.__dict__.setdefault("_banded_cache", {})
    key = free.tobytes()
    if key not in cache:
        if len(cache) > 64:
            cache.clear()
        cache[key] = BandedSystem(model, free)
    return cache[key]


BACKENDS = ("auto", "numpy", "numba")


@functools.cache
def _fast_module():
    """:mod:`corot.fast`, or None when numba cannot be imported."""
    try:
        from . import fast
    except ImportError:
        return None
    return fast


def _use_fast(backend: str) -> bool:
    if backend not in BACKENDS:
        raise ModelError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "auto":
        backend = os.environ.get("FINRAY_BACKEND", "auto").strip().lower() or "auto"
        if backend not in BACKENDS:
            raise ModelError(f"FINRAY_BACKEND must be one of {BACKENDS}, got {backend!r}")
        if backend == "auto":
            return _fast_module() is not None
    if backend == "numpy":
        return False
    if _fast_module() is None:
        raise ModelError("backend 'numba' needs numba: pip install finray[fast]")
    return True


def _solve_path_fast(model, system, u, c, v, F0, F1, n_inc, tol, atol, max_iter, max_correction, max_cutbacks,
                     factor) -> SolveResult | None:
    """The path through :mod:`corot.fast`; None if an increment fails there (then the numpy code reruns it)."""
    fast = _fast_module()
    fac0 = K0 = Fint0 = None
    if factor is not None and factor.system is system and factor.kind == "numba":
        fac0 = factor.C
        K0, Fint0 = factor.state_at(u)
    ok, n_done, path_lam, path_u, path_F, n_iter, hist, C, fac_ok, n_indef, K_eq, q_eq = fast.solve(
        fast.prepare(model, system), u, c, v, F0, F1, n_inc, tol, atol, max_iter, max_correction, max_cutbacks, fac0,
        K0, Fint0)
    if not ok:
        return None, (path_lam[: n_done + 1], path_u[: n_done + 1], path_F[: n_done + 1], n_iter[:n_done],
                      [hist[i, : n_iter[i] + 1] for i in range(n_done)], int(n_indef))
    n_iter = n_iter[:n_done]
    message = "converged"
    if n_done > n_inc:
        message = f"converged ({n_done - n_inc} extra increments from automatic cut-back)"
    return SolveResult(
        converged=True,
        message=message,
        # every factorisation positive definite, the last one at the final equilibrium's last corrector
        stable=bool(n_indef == 0 and n_done and n_iter[n_done - 1] > 0) if len(c) else None,
        u=path_u[n_done].copy(),
        F_ext=path_F[n_done].copy(),
        lam=float(path_lam[n_done]),
        n_inc=n_done,
        n_iter=n_iter,
        residual_norms=tuple(hist[i, : n_iter[i] + 1] for i in range(n_done)),
        path_lam=path_lam[: n_done + 1],
        path_u=path_u[: n_done + 1],
        path_F=path_F[: n_done + 1],
        controlled=c,
        prescribed=v,
        method="exact" if len(c) else "force",
        n_indefinite=int(n_indef),
        factor=WarmFactor(system, C, "numba", path_u[n_done], K_eq, path_F[n_done]) if fac_ok else None,
    ), None


def _noise_floor(model: FrameModel) -> float:
    """Round-off level of the residual [N]: axial forces carry ε·EA, shear forces ε·K_b/L."""
    cached = model.__dict__.get("_noise_floor")
    if cached is not None:  # the model is immutable; this saves 25 µs of a 0.4 ms warm update
        return cached
    ec = model.constants
    bending = float(np.max(np.abs(ec.Kb).max(axis=(1, 2)) / ec.L0))
    floor = 16.0 * np.finfo(float).eps * np.sqrt(model.n_elem) * max(float(np.max(model.EA)), bending)
    model.__dict__["_noise_floor"] = floor
    return floor


def _check_controlled(model: FrameModel, controlled, values):
    c = np.asarray([] if controlled is None else controlled, dtype=np.int64).ravel()
    v = np.asarray([] if values is None else values, dtype=float).ravel()
    if c.shape != v.shape:
        raise ModelError(f"{len(c)} controlled DOFs but {len(v)} prescribed values")
    if len(c):
        if c.min() < 0 or c.max() >= model.n_dof:
            raise ModelError(f"controlled DOF indices must lie in 0..{model.n_dof - 1} (3·node + dof)")
        if len(set(c.tolist())) != len(c):
            raise ModelError("a DOF is prescribed twice")
        if np.any(model.fixed[c]):
            d = int(c[np.flatnonzero(model.fixed[c])[0]])
            raise ModelError(f"DOF {d} ({dof_label(d)}) is a support and cannot be prescribed")
        if not np.all(np.isfinite(v)):
            raise ModelError("prescribed displacements must be finite numbers (m or rad)")
    return c, v


def _check_vector(model: FrameModel, name: str, F) -> np.ndarray:
    if F is None:
        return np.zeros(model.n_dof)
    F = np.asarray(F, dtype=float)
    if F.shape != (model.n_dof,):
        raise ModelError(f"{name} must have one entry per DOF ({model.n_dof}), got shape {F.shape}")
    if not np.all(np.isfinite(F)):
        raise ModelError(f"{name} must be finite (N, N·m)")
    return F


def _tolerances(model: FrameModel, tol, atol) -> float:
    """The absolute floor of the convergence test: ``atol``, or the round-off floor, whichever is larger."""
    floor = _noise_floor(model)
    if atol is None:
        return floor
    atol = float(atol)
    if not (np.isfinite(atol) and atol >= 0):
        raise ModelError(f"atol (absolute residual tolerance, N) must be >= 0, got {atol!r}")
    if atol < floor:
        warnings.warn(f"atol = {atol:.3g} N lies below the round-off floor of this model's residual "
                      f"({floor:.3g} N) and was clamped to it", ToleranceWarning, stacklevel=3)
        return floor
    return atol


def _check_controls(n_inc, tol, max_iter):
    if isinstance(n_inc, bool) or not isinstance(n_inc, (int, np.integer)) or n_inc < 1:
        raise ModelError(f"n_inc (number of increments) must be a positive integer, got {n_inc!r}")
    if isinstance(tol, bool) or not isinstance(tol, (int, float, np.floating)) or not (0 < tol <= MAX_TOL):
        raise ModelError(f"tol (relative residual tolerance, -) must lie in (0, {MAX_TOL:g}], got {tol!r}: "
                         f"a looser test accepts states that are not equilibria")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise ModelError(f"max_iter must be a positive integer, got {max_iter!r}")


def solve_path(
    model: FrameModel,
    loads=None,
    controlled=None,
    values=None,
    n_inc: int = 10,
    tol: float = DEFAULT_TOL,
    max_iter: int = 100,
    atol: float | None = None,
    u0=None,
    loads0=None,
    max_cutbacks: int = 8,
    backend: str = "auto",
    max_correction: float = 1.0,
    factor: WarmFactor | None = None,
    continuation: bool = True,
    eps: float = DEFAULT_EPS,
) -> SolveResult:
    """Follow applied loads and prescribed DOF values to their targets.

    Parameters
    ----------
    model : FrameModel
    loads : (n_dof,) applied external forces at the end of the path [N, N·m]
    controlled : (m,) DOF indices (3·node + dof) with prescribed values
    values : (m,) prescribed values at the end of the path [m or rad]
    n_inc : number of equal increments (paper Eq. 29); an increment that
        fails is cut back by halves, at most ``max_cutbacks`` times in a row
    tol, max_iter, atol : Newton controls (module docstring); an ``atol``
        below the round-off floor is clamped to it (:class:`ToleranceWarning`)
    u0 : (n_dof,) start displacements (a previous equilibrium, for warm starts)
    factor : the ``SolveResult.factor`` of the path that ended at ``u0``: the
        first predictor solves with it instead of factoring (compiled backend)
    loads0 : (n_dof,) applied loads at the start state (default zero)
    backend : "auto" (compiled when numba is installed, unless
        ``FINRAY_BACKEND=numpy``), "numpy" or "numba" (module docstring)
    max_correction : an increment whose Newton corrections move the state
        further than its predictor step (norm ratio above this) is rejected
        and cut back: Newton has left the connected equilibrium path, as it
        can past a crossbeam's buckling point. Under displacement control,
        from a stable start, an increment with an indefinite tangent at one
        of its correctors (Cholesky failed) is rejected too: it spans a
        stability limit (the ratio alone does not see every such step;
        ``tests/test_branch_guard.py``)
    continuation : under displacement control, a path whose increments
        cannot reach the target on a stable state (a critical point lies on
        it) is followed on by arc length through its critical points
        (:func:`corot.continuation.follow`, docs/snap.md); False stops there
        and reports why, as force control does. Not for literal Eq. 6 cuts
        (``model.fd_tangent``): without a strain energy their tangent is not
        symmetric and stability is not defined
    eps : the imperfection factor ε of a bifurcation (docs/snap.md)

    Returns
    -------
    SolveResult
        ``converged=False`` with the failing load level and the reason when
        an increment cannot reach equilibrium; the fields then hold the last
        equilibrium. Past critical points, ``critical_points``, ``snap`` and
        ``stable`` say what the path went through.
    """
    _check_controls(n_inc, tol, max_iter)
    atol = _tolerances(model, tol, atol)
    F1 = _check_vector(model, "loads", loads)
    F0 = _check_vector(model, "loads0", loads0)
    c, v = _check_controlled(model, controlled, values)
    u = np.zeros(model.n_dof) if u0 is None else _check_vector(model, "u0", u0).copy()
    u[model.fixed] = 0.0
    free = ~model.fixed
    free[c] = False
    system = _system(model, free)
    # the continuation needs a symmetric tangent (a strain energy) to tell stable from unstable; the literal
    # Eq. 6 cuts have none (their central-difference tangent is not symmetric): their paths stop as before
    arc = continuation and len(c) > 0 and not model.fd_tangent
    if not (np.isfinite(eps) and eps > 0):
        raise ModelError(f"eps (imperfection factor, -) must be positive, got {eps!r}")
    path = _Path(model, system, c, v, F0, F1, free, tol, atol, max_iter, max_correction)
    if _use_fast(backend) and not model.fd_tangent:
        res = _compiled_path(path, u, n_inc, max_cutbacks, factor, arc, eps)
        if res is not None:
            return res
        log.debug("the compiled path stopped at a failing increment; rerunning with numpy")
    m = _march(path, u, n_inc, max_cutbacks, factor, snap_on_jump=not arc)
    converged = m.lam >= 1.0 - 1e-12
    stable = None if not len(c) else (not converged or (m.chol[1] == 0 and m.n_iter and m.n_iter[-1] > 0)
                                      or _is_stable(system, m.u, model))
    if arc and not (converged and stable):
        return _continue(model, system, m.path_u[0], c, v, F0, F1, tol, atol, max_iter, eps, np.array(m.path_lam),
                         np.array(m.path_u), np.array(m.path_F), np.array(m.n_iter, dtype=np.int64), m.norms,
                         m.chol[1])
    message = m.message
    if not converged and continuation and len(c) and model.fd_tangent:
        message += ("; not followed past it: the literal Eq. 6 cuts have no strain energy, so the "
                    "stability that docs/snap.md follows is not defined")
    if converged and len(m.n_iter) > n_inc:
        message = f"converged ({len(m.n_iter) - n_inc} extra increments from automatic cut-back)"
    if converged and m.snaps:
        message += "; " + "; ".join(m.snaps)
    return SolveResult(
        converged=converged, message=message, u=m.u, F_ext=m.path_F[-1], lam=m.lam, n_inc=len(m.n_iter),
        n_iter=np.array(m.n_iter, dtype=np.int64), residual_norms=tuple(m.norms), path_lam=np.array(m.path_lam),
        path_u=np.array(m.path_u), path_F=np.array(m.path_F), controlled=c, prescribed=v,
        method="exact" if len(c) else "force", snaps=tuple(m.snaps), n_indefinite=m.chol[1],
        factor=None if m.chol[0] is None else WarmFactor(system, m.chol[0], "lapack"),
        stable=stable if converged else None,
    )


@dataclass(frozen=True)
class _Path:
    """What a path of :func:`solve_path` is: the model, its free system, the controls and the Newton options."""

    model: FrameModel
    system: BandedSystem
    c: np.ndarray
    v: np.ndarray
    F0: np.ndarray
    F1: np.ndarray
    free: np.ndarray
    tol: float
    atol: float
    max_iter: int
    max_correction: float


def _compiled_path(path: _Path, u, n_inc, max_cutbacks, factor, arc, eps) -> SolveResult | None:
    """The path through :mod:`corot.fast`, on by arc length where it ends unstable or stops and ``arc``;
    None: it stopped at a failing increment and the numpy code reruns it (for its messages)."""
    model, system = path.model, path.system
    res, partial = _solve_path_fast(model, system, u, path.c, path.v, path.F0, path.F1, n_inc, path.tol, path.atol,
                                    path.max_iter, path.max_correction, max_cutbacks, factor)
    if res is not None and (res.stable is not False or _is_stable(system, res.u, model, res.factor)):
        return res if res.stable is not False else dataclasses.replace(res, stable=True)
    if res is not None and not arc:
        return res
    if res is not None:  # it ended on an unstable state: that crossing does not count
        partial = (res.path_lam, res.path_u, res.path_F, res.n_iter, list(res.residual_norms), res.n_indefinite)
    if arc:
        return _continue(model, system, u, path.c, path.v, path.F0, path.F1, path.tol, path.atol, path.max_iter, eps,
                         *partial)
    return None


@dataclass
class _Marched:
    """The numpy increments of a path (:func:`_march`): the last equilibrium and the path up to it.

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


def _march(path: _Path, u, n_inc, max_cutbacks, factor, snap_on_jump: bool) -> _Marched:
    """Equal increments of the load level, each cut back by halves on failure (paper Eq. 29).

    ``snap_on_jump``: where Newton leaves the connected path for a stable state
    even at the smallest step (a member buckles), take that state and record
    the snap (without continuation); else the path stops there.
    """
    model, system, c, v, F0, F1 = path.model, path.system, path.c, path.v, path.F0, path.F1
    uc0 = u[c].copy()
    cmask = np.zeros(model.n_dof)
    state = evaluate(model, u)
    chol = [factor.C if factor is not None and factor.system is system and factor.kind == "lapack" else None, 0, None]
    m = _Marched(u, state, 0.0, [], [], [0.0], [u.copy()], [assemble_vector(model, state.F_int)], [], chol)
    dlam, streak, cutbacks = 1.0 / n_inc, 0, 0
    while m.lam < 1.0 - 1e-12:
        lam_new = min(1.0, m.lam + dlam)
        F_target = F0 + lam_new * (F1 - F0)
        du_c = uc0 + lam_new * (v - uc0) - m.u[c]
        ok, reason, trial, st, hist = _newton_increment(
            model, system, m.state, m.u, c, du_c, F_target, cmask, path.free, path.tol, path.atol, path.max_iter,
            path.max_correction, chol
        )
        if ok == "jump" and snap_on_jump and cutbacks >= max_cutbacks and _stable(model, system, st):
            m.snaps.append(_snap_note(model, m.state, st, lam_new, c if len(c) else np.flatnonzero(F1 != 0)))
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
            why = singular_point(model, m.state, path.free, c, v - uc0, F1 - F0)
            if why:
                m.message += f"; {why}"
            break
        dlam /= 2.0
    return m


def _snap_note(model, before, after, lam: float, where) -> str:
    """The message of a snap without continuation: the path ends at a singular point, the state jumps."""
    F_before = assemble_vector(model, before.F_int)
    F_after = assemble_vector(model, after.F_int)
    return (f"snap at load level {lam:.6g}: the connected equilibrium path ends at a singular point "
            f"(a member buckles); the stable state reached changes the forces at the loaded DOFs from "
            f"{np.round(F_before[where], 4).tolist()} to {np.round(F_after[where], 4).tolist()} N")


def _is_stable(system: BandedSystem, u: np.ndarray, model: FrameModel, factor: WarmFactor | None = None) -> bool:
    """K_ff at ``u`` is positive definite (its banded Cholesky succeeds); ``factor`` may hold its element tangents."""
    K_e = factor.state_at(u)[0] if factor is not None else None
    K_e = evaluate(model, u).K_t if K_e is None else K_e
    return system.solve_info(K_e, np.zeros(model.n_dof))[1] is not None


def _continue(model, system, u0, c, v, F0, F1, tol, atol, max_iter, eps, path_lam, path_u, path_F, n_iter, norms,
              n_indef) -> SolveResult:
    """The path on from its increments (``path_*``, stable equilibria from ``u0``) by arc length (docs/snap.md).

    The continuation starts at the increments' last equilibrium at least 0.1
    of the path before their last one (or the start), so that a restart
    after a bifurcation finds a stable state clearly before it.
    """
    from .continuation import follow

    lam_end = float(path_lam[-1])
    i = max([k for k in range(len(path_lam)) if path_lam[k] <= lam_end - 0.1] or [0])
    while i > 0 and not _is_stable(system, path_u[i], model):  # increments can step over a bifurcation
        i -= 1
    uc0 = u0[c].copy()
    out = follow(model, system, path_u[i], c, uc0, v, F0, F1, tol, atol, max_iter, eps=eps)
    pts = out.points[1:]
    what = "; ".join(cp.describe() for cp in out.critical_points)
    if out.converged:
        message = out.message.replace("converged", "converged by arc length", 1) + (f" past {len(out.critical_points)} critical point(s): {what}"
                                              if what else "")
        if out.snap is not None:
            message += f"; on the post-snap branch, {out.snap.describe()}"
    else:
        message = (f"no stable equilibrium at the prescribed values on the connected path: {out.message}"
                   + (f"; critical points passed: {what}" if what else ""))
    last = pts[-1] if (pts and out.converged) else None
    lam_list = list(path_lam[: i + 1]) + [P.lam for P in pts]
    u_list = list(path_u[: i + 1]) + [P.u for P in pts]
    F_list = list(path_F[: i + 1]) + [P.F_int for P in pts]
    k_last = len(lam_list) - 1 if out.converged else i
    return SolveResult(
        converged=out.converged,
        message=message,
        u=(last.u if last is not None else path_u[i]).copy(),
        F_ext=(last.F_int if last is not None else path_F[i]).copy(),
        lam=float(lam_list[k_last]),
        n_inc=len(lam_list) - 1,
        n_iter=np.array(list(n_iter[:i]) + [P.n_iter for P in pts], dtype=np.int64),
        residual_norms=tuple(list(norms[:i]) + [np.array(P.hist) for P in pts]),
        path_lam=np.array(lam_list),
        path_u=np.array(u_list),
        path_F=np.array(F_list),
        controlled=c,
        prescribed=v,
        method="exact",
        snaps=() if out.snap is None or not out.converged else (out.snap.describe(),),
        n_indefinite=int(n_indef),
        critical_points=out.critical_points,
        snap=out.snap if out.converged else None,  # a snap to no reported state is in the message only
        stable=out.stable if out.converged else None,
    )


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
    from .assembly import assemble_sparse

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


def _stable(model: FrameModel, system: BandedSystem, state) -> bool:
    """True if the free-DOF tangent at ``state`` is positive definite (a stable equilibrium)."""
    from .assembly import assemble_sparse

    f = system.free_dofs
    K = assemble_sparse(model, state.K_t)[f][:, f].toarray()
    try:
        np.linalg.cholesky(0.5 * (K + K.T))
    except np.linalg.LinAlgError:
        return False
    return True


def _newton_increment(model, system, state, u, c, du_c, F_target, cmask, free, tol, atol, max_iter,
                      max_correction=np.inf, chol=None):
    """One increment: consistent predictor, then Newton on the free DOFs.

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

    def solve(K_t, rhs):
        x, fac = system.solve_info(K_t, rhs)
        chol[1] += fac is None
        chol[2] = fac
        return x

    F_int = assemble_vector(model, state.F_int)
    rhs = F_target - F_int
    if len(c):
        cmask[:] = 0.0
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


def solve_force_control(model: FrameModel, loads, n_inc: int = 10, **kw) -> SolveResult:
    """Force control (Part I, Algorithm 3): apply ``loads`` (n_dof,) [N, N·m] in ``n_inc`` increments."""
    return solve_path(model, loads=loads, n_inc=n_inc, **kw)


def solve_displacement_control(
    model: FrameModel, controlled, values, n_inc: int = 10, method: str = "exact", **kw
) -> SolveResult:
    """Displacement control (Part II, Algorithm 4) of the DOFs ``controlled`` to ``values``.

    ``method="exact"`` (default) treats the prescribed values as Dirichlet
    data and hits them to round-off; ``method="paper"`` runs Eqs. (29)–(42)
    literally (see :func:`solve_paper_displacement_control`).
    """
    if method == "exact":
        return solve_path(model, controlled=controlled, values=values, n_inc=n_inc, **kw)
    if method == "paper":
        kw.pop("max_cutbacks", None)
        kw.pop("loads0", None)
        kw.pop("backend", None)
        kw.pop("factor", None)
        kw.pop("max_correction", None)
        kw.pop("continuation", None)
        kw.pop("eps", None)
        return solve_paper_displacement_control(model, controlled, values, n_inc=n_inc, **kw)
    raise ModelError(f"method must be 'exact' or 'paper', got {method!r}")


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
    _check_controls(n_inc, tol, max_iter)
    atol = _tolerances(model, tol, atol)
    c, v = _check_controlled(model, controlled, values)
    if not len(c):
        raise ModelError("displacement control needs at least one prescribed DOF")
    u = np.zeros(model.n_dof) if u0 is None else _check_vector(model, "u0", u0).copy()
    D_total = v - u[c]
    if np.any(D_total == 0):
        raise ModelError(
            "method='paper' takes F_ref along D_total (paper Sec. II-B), so every prescribed DOF needs a "
            "non-zero displacement (m); use method='exact' for zero values such as sticking contact"
        )
    system = _system(model, ~model.fixed)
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
        ok, u, state, F_int, dl, hist, why = _paper_corrector(model, system, u, c, F_ref_c, lam, tol, atol, max_iter)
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


def _paper_corrector(model: FrameModel, system: BandedSystem, u, c, F_ref_c, lam, tol, atol, max_iter):
    """Eqs. (36)–(41): Newton on the residual, the load ratios corrected to hold the controlled DOFs.

    Returns (ok, u, state, F_int, dλ, residual norms, why it failed or "").
    """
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
