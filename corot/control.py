"""Force control (Part I, Algorithm 3) and displacement control (Part II, Algorithm 4).

Both are incremental Newton–Raphson paths on a :class:`corot.model.FrameModel`.

* :func:`solve_path` drives applied loads and prescribed DOF values together
  from a start state to their targets over ``n_inc`` increments. With no
  prescribed DOFs it is force control; with prescribed DOFs it is the exact
  displacement control: the prescribed values are Dirichlet data, the
  predictor is K_ff·Δu_f = R_f − K_fc·Δu_c (consistent, docs/formulas.md) and
  the forces at the prescribed DOFs are F_int there at equilibrium.
* :func:`corot.paper.solve_paper_displacement_control` is the paper's Eqs. (29)–(42)
  taken literally: a reference load F_ref along D_total, a load-ratio vector
  updated element by element. It is exact for one controlled DOF; with
  several it reaches displacements that drift from the prescribed ones,
  which the result reports.

The pieces: :class:`corot.path.PathProblem` (the banded system of the free
DOFs, the round-off floor, the compiled kernel's arrays) and the records a
path is described by; :mod:`corot.stepping` (the numpy increments);
:mod:`corot.backend` (numpy or the compiled kernel :mod:`corot.fast`);
:mod:`corot.continuation` (arc length through critical points). This module
puts them together.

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
import logging
import warnings

import numpy as np

from .backend import BACKENDS, fast_module, use_fast
from .continuation import follow
from .controls import ArcControls, PaperControls, PathControls, WarmStart
from .model import FrameModel, ModelError
from .paper import solve_paper_displacement_control
from .path import (DEFAULT_TOL, MAX_TOL, Increments, Loading, Newton, PathProblem, ToleranceWarning, WarmFactor,
                   check_vector)
from .results import SolveResult
from .stepping import Marched, march, singular_point

__all__ = ["solve_path", "solve_force_control", "solve_displacement_control", "solve_paper_displacement_control",
           "DEFAULT_TOL", "MAX_TOL", "BACKENDS", "ToleranceWarning", "WarmFactor", "singular_point", "Loading",
           "PathControls", "WarmStart"]

log = logging.getLogger(__name__)


def solve_path(model: FrameModel, loading: Loading | None = None, controls: PathControls | None = None,
               start: WarmStart | None = None, **legacy) -> SolveResult:
    """Follow applied loads and prescribed DOF values to their targets.

    Parameters
    ----------
    model : FrameModel
    loading : :class:`corot.path.Loading`: the controlled DOFs (m,) (3·node + dof), their values at the end
        of the path [m or rad], the applied loads (n_dof,) at its start and end [N, N·m]; build it with
        :meth:`Loading.of` (checked against the model) or :meth:`corot.ContactControl.loading`. None: no load
    controls : :class:`corot.PathControls` (default ``PathControls()``):
        ``n_inc`` equal increments (paper Eq. 29), each cut back by halves where it fails, at most
        ``newton.max_cutbacks`` times in a row; the Newton controls (module docstring; an ``atol`` below
        the round-off floor is clamped to it, :class:`ToleranceWarning`); ``backend`` "auto" (compiled when
        numba is installed, unless ``FINRAY_BACKEND=numpy``), "numpy" or "numba". ``newton.max_correction``:
        an increment whose Newton corrections move the state further than its predictor step (norm ratio
        above this) is rejected and cut back: Newton has left the connected equilibrium path, as it can past
        a crossbeam's buckling point. Under displacement control, from a stable start, an increment with an
        indefinite tangent at one of its correctors (Cholesky failed) is rejected too: it spans a stability
        limit (the ratio alone does not see every such step; ``tests/test_branch_guard.py``). ``arc``: under
        displacement control, a path whose increments cannot reach the target on a stable state (a critical
        point lies on it) is followed on by arc length through its critical points
        (:func:`corot.continuation.follow`, docs/snap.md, with the imperfection factor ``arc.eps``); None
        stops there and reports why, as force control does. Not for literal Eq. 6 cuts
        (``model.fd_tangent``): without a strain energy their tangent is not symmetric and stability is not
        defined
    start : :class:`corot.WarmStart`: the start displacements (a previous equilibrium) and the
        ``SolveResult.factor`` of the path that ended there (the first predictor solves with it instead of
        factoring, compiled backend); None: the unloaded frame
    legacy : the old keyword form (``loads``, ``controlled``, ``values``, ``loads0``, ``u0``, ``factor``,
        ``n_inc``, ``tol``, ``atol``, ``max_iter``, ``max_correction``, ``max_cutbacks``, ``backend``,
        ``continuation``, ``eps``), kept for one release with a DeprecationWarning

    Returns
    -------
    SolveResult
        ``converged=False`` with the failing load level and the reason when
        an increment cannot reach equilibrium; the fields then hold the last
        equilibrium. Past critical points, ``critical_points``, ``snap`` and
        ``stable`` say what the path went through.
    """
    if legacy or not (loading is None or isinstance(loading, Loading)):
        if loading is not None:  # the old second positional argument: the loads
            legacy["loads"] = loading
        return _legacy(model, legacy, controls, start, "solve_path(model, loads=..., n_inc=..., tol=...)")
    loading = Loading.of(model) if loading is None else loading.check_fits(model)
    controls = PathControls() if controls is None else controls
    if not isinstance(controls, PathControls):
        raise ModelError(f"controls must be a corot.PathControls, got {type(controls).__name__}")
    u = np.zeros(model.n_dof)
    if start is not None:
        u = check_vector(model, "the start displacements u0", start.u).copy()
    u[model.fixed] = 0.0
    factor = None if start is None else start.factor
    compiled = use_fast(controls.backend) and not model.fd_tangent
    problem = PathProblem.of(model, loading.c, compiled=compiled)
    newton = controls.newton.resolve(problem)
    # the continuation needs a symmetric tangent (a strain energy) to tell stable from unstable; the literal
    # Eq. 6 cuts have none (their central-difference tangent is not symmetric): their paths stop as before
    arc = controls.arc if (len(loading.c) > 0 and not model.fd_tangent) else None
    if compiled:
        res = _compiled_path(problem, loading, newton, u, controls.n_inc, factor, arc)
        if res is not None:
            return res
        log.debug("the compiled path stopped at a failing increment; rerunning with numpy")
    return _numpy_path(problem, loading, newton, u, controls.n_inc, factor, controls.arc)


#: the data names of the old keyword form (the rest are controls, :meth:`PathControls.of`)
_LEGACY_DATA = ("loads", "controlled", "values", "loads0", "u0", "factor")


def _legacy(model: FrameModel, kw: dict, controls, start, form: str) -> SolveResult:
    """The old keyword form of :func:`solve_path`: its records built from ``kw``, with a DeprecationWarning."""
    warnings.warn(f"{form} is deprecated and goes in the next release: pass the records, "
                  "solve_path(model, Loading.of(model, ...), PathControls(...), WarmStart(u0, factor))",
                  DeprecationWarning, stacklevel=3)
    data = {k: kw.pop(k) for k in _LEGACY_DATA if k in kw}
    loading = Loading.of(model, data.get("loads"), data.get("controlled"), data.get("values"), data.get("loads0"))
    controls = PathControls.of(controls, **kw)
    if data.get("u0") is not None or data.get("factor") is not None:
        u0 = np.zeros(model.n_dof) if data.get("u0") is None else check_vector(model, "u0", data["u0"])
        start = WarmStart(u0, data.get("factor"))
    return solve_path(model, loading, controls, start)


def _numpy_path(problem: PathProblem, loading: Loading, newton: Newton, u, n_inc: int, factor,
                arc_controls: ArcControls | None) -> SolveResult:
    """The path by the numpy increments (:func:`corot.stepping.march`), on by arc length where it cannot reach
    its target on a stable state and ``arc_controls`` allows (:func:`_continue`)."""
    model, c = problem.model, loading.c
    continuation = arc_controls is not None
    arc = continuation and len(c) > 0 and not model.fd_tangent
    m = march(problem, loading, newton, u, n_inc, factor, snap_on_jump=not arc)
    converged = m.lam >= 1.0 - 1e-12
    stable = None if not len(c) else (not converged or (m.chol[1] == 0 and m.n_iter and m.n_iter[-1] > 0)
                                      or problem.is_stable(m.u))
    if arc and not (converged and stable):
        inc = Increments(np.array(m.path_lam), np.array(m.path_u), np.array(m.path_F),
                         np.array(m.n_iter, dtype=np.int64), tuple(m.norms), m.chol[1])
        return _continue(problem, loading, newton, m.path_u[0], arc_controls, inc)
    message = m.message
    if not converged and continuation and len(c) and model.fd_tangent:
        message += ("; not followed past it: the literal Eq. 6 cuts have no strain energy, so the "
                    "stability that docs/snap.md follows is not defined")
    if converged and len(m.n_iter) > n_inc:
        message = f"converged ({len(m.n_iter) - n_inc} extra increments from automatic cut-back)"
    if converged and m.snaps:
        message += "; " + "; ".join(m.snaps)
    return _marched_result(problem, loading, m, message, stable if converged else None)


def _marched_result(problem: PathProblem, loading: Loading, m: Marched, message: str, stable) -> SolveResult:
    """The :class:`SolveResult` of the numpy increments ``m``."""
    converged = m.lam >= 1.0 - 1e-12
    return SolveResult(
        converged=converged, message=message, u=m.u, F_ext=m.path_F[-1], lam=m.lam, n_inc=len(m.n_iter),
        n_iter=np.array(m.n_iter, dtype=np.int64), residual_norms=tuple(m.norms), path_lam=np.array(m.path_lam),
        path_u=np.array(m.path_u), path_F=np.array(m.path_F), controlled=loading.c, prescribed=loading.v,
        method="exact" if len(loading.c) else "force", snaps=tuple(m.snaps), n_indefinite=m.chol[1],
        factor=None if m.chol[0] is None else WarmFactor(problem.system, m.chol[0], "lapack"),
        stable=stable,
    )


def _compiled_path(problem: PathProblem, loading: Loading, newton: Newton, u, n_inc: int, factor,
                   arc: ArcControls | None) -> SolveResult | None:
    """The path through :mod:`corot.fast`, on by arc length (``arc``; None: not followed) where it ends
    unstable or stops; None: it stopped at a failing increment and the numpy code reruns it (for its
    messages)."""
    res, partial = _solve_path_fast(problem, loading, newton, u, n_inc, factor)
    if res is not None and (res.stable is not False or problem.is_stable(res.u, res.factor)):
        return res if res.stable is not False else dataclasses.replace(res, stable=True)
    if res is not None and arc is None:
        return res
    if res is not None:  # it ended on an unstable state: that crossing does not count
        partial = Increments(res.path_lam, res.path_u, res.path_F, res.n_iter, tuple(res.residual_norms),
                             res.n_indefinite)
    if arc is not None:
        return _continue(problem, loading, newton, u, arc, partial)
    return None


def _warm_arrays(factor: WarmFactor | None, problem: PathProblem, u: np.ndarray):
    """(factor, K_e, F_int) of a compiled warm start from ``factor`` at ``u`` (None where it has none)."""
    if factor is None or factor.system is not problem.system or factor.kind != "numba":
        return None, None, None
    return (factor.C, *factor.state_at(u))


def _solve_path_fast(problem: PathProblem, loading: Loading, newton: Newton, u, n_inc: int,
                     factor) -> tuple[SolveResult | None, Increments | None]:
    """The path through :mod:`corot.fast`: (its result, None), or (None, the increments it reached) if an
    increment fails there (then the numpy code reruns it)."""
    c = loading.c
    ok, n_done, path_lam, path_u, path_F, n_iter, hist, C, fac_ok, n_indef, K_eq, q_eq = fast_module().solve(
        problem.fast, u, loading, newton, n_inc, _warm_arrays(factor, problem, u))
    if not ok:
        return None, Increments(path_lam[: n_done + 1], path_u[: n_done + 1], path_F[: n_done + 1], n_iter[:n_done],
                                tuple(hist[i, : n_iter[i] + 1] for i in range(n_done)), int(n_indef))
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
        prescribed=loading.v,
        method="exact" if len(c) else "force",
        n_indefinite=int(n_indef),
        factor=WarmFactor(problem.system, C, "numba", path_u[n_done], K_eq, path_F[n_done]) if fac_ok else None,
        q_l=q_eq,  # the kernel's local forces at the final state: a strain check without another evaluation
    ), None


def _continue(problem: PathProblem, loading: Loading, newton: Newton, u0, arc: ArcControls,
              inc: Increments) -> SolveResult:
    """The path on from its increments ``inc`` (stable equilibria from ``u0``) by arc length (docs/snap.md).

    The continuation starts at the increments' last equilibrium at least 0.1
    of the path before their last one (or the start), so that a restart
    after a bifurcation finds a stable state clearly before it.
    """
    path_lam, path_u = inc.lam, inc.u
    lam_end = float(path_lam[-1])
    i = max([k for k in range(len(path_lam)) if path_lam[k] <= lam_end - 0.1] or [0])
    while i > 0 and not problem.is_stable(path_u[i]):  # increments can step over a bifurcation
        i -= 1
    out = follow(problem, loading, newton, path_u[i], u0[loading.c].copy(), eps=arc.eps, budget=arc.budget())
    return _continued_result(loading, inc, i, out)


def _continued_result(loading: Loading, inc: Increments, i: int, out) -> SolveResult:
    """The :class:`SolveResult` of the increments ``inc`` up to their ``i``-th equilibrium, then the arc-length
    path ``out`` (:class:`corot.continuation.Outcome`)."""
    path_lam, path_u, path_F = inc.lam, inc.u, inc.F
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
        n_iter=np.array(list(inc.n_iter[:i]) + [P.n_iter for P in pts], dtype=np.int64),
        residual_norms=tuple(list(inc.norms[:i]) + [np.array(P.hist) for P in pts]),
        path_lam=np.array(lam_list),
        path_u=np.array(u_list),
        path_F=np.array(F_list),
        controlled=loading.c,
        prescribed=loading.v,
        method="exact",
        snaps=() if out.snap is None or not out.converged else (out.snap.describe(),),
        n_indefinite=int(inc.n_indefinite),
        critical_points=out.critical_points,
        snap=out.snap if out.converged else None,  # a snap to no reported state is in the message only
        stable=out.stable if out.converged else None,
    )


def solve_force_control(model: FrameModel, loads, controls: PathControls | None = None,
                        start: WarmStart | None = None, **legacy) -> SolveResult:
    """Force control (Part I, Algorithm 3): apply ``loads`` (n_dof,) [N, N·m] by ``controls``
    (:class:`corot.PathControls`; ``legacy``: the old keyword form, deprecated)."""
    if legacy:
        return _legacy(model, dict(legacy, loads=loads), controls, start, "solve_force_control(model, loads, n_inc=...)")
    return solve_path(model, Loading.of(model, loads=loads), controls, start)


def solve_displacement_control(model: FrameModel, controlled, values, controls=None, method: str = "exact",
                               start: WarmStart | None = None, **legacy) -> SolveResult:
    """Displacement control (Part II, Algorithm 4) of the DOFs ``controlled`` to ``values``.

    ``method="exact"`` (default) treats the prescribed values as Dirichlet
    data and hits them to round-off, by ``controls`` (:class:`corot.PathControls`);
    ``method="paper"`` runs Eqs. (29)–(42) literally (see :func:`solve_paper_displacement_control`) by
    ``controls`` (:class:`corot.PaperControls`), from ``start.u``; it has no warm factor, cut-backs,
    backend or continuation, and refuses them rather than dropping them. ``legacy``: the old keyword
    form (``n_inc=``, ``tol=``, ``u0=`` ...), kept for one release with a DeprecationWarning.
    """
    if method == "exact":
        if legacy:
            return _legacy(model, dict(legacy, controlled=controlled, values=values), controls, start,
                           "solve_displacement_control(model, controlled, values, n_inc=...)")
        return solve_path(model, Loading.of(model, controlled=controlled, values=values), controls, start)
    if method != "paper":
        raise ModelError(f"method must be 'exact' or 'paper', got {method!r}")
    if legacy:
        warnings.warn("solve_displacement_control(..., method='paper', n_inc=...) is deprecated and goes in the "
                      "next release: pass controls=PaperControls(...), start=WarmStart(u0)", DeprecationWarning,
                      stacklevel=2)
        u0 = legacy.pop("u0", None)
        if u0 is not None:
            start = WarmStart(u0)
        loads = legacy.pop("loads", None)
        if loads is not None:
            raise ModelError("method='paper' takes no other applied loads; use method='exact'")
        controls = PaperControls.of(**legacy) if controls is None else controls
    controls = PaperControls() if controls is None else controls
    if not isinstance(controls, PaperControls):
        raise ModelError(f"method='paper' takes corot.PaperControls (it has no cut-backs, backend or "
                         f"continuation), got {type(controls).__name__}")
    if start is not None and start.factor is not None:
        raise ModelError("method='paper' cannot use a warm factor (WarmStart.factor): give WarmStart(u) alone")
    c = dataclasses.asdict(controls)
    return solve_paper_displacement_control(model, controlled, values, n_inc=c.pop("n_inc"),
                                            u0=None if start is None else start.u, **c)
