"""The path problem: what every path of :func:`corot.control.solve_path` is solved on, and its records.

A :class:`PathProblem` is one free-DOF set of a :class:`corot.model.FrameModel`
(the supports and the controlled DOFs removed). It owns what the stepping
needs besides the model: the banded system of K_ff (:class:`corot.assembly.BandedSystem`,
its reverse Cuthill–McKee numbering and scatter index), the round-off floor of
the residual, and, on the compiled backend, the arrays of the compiled kernel
(:class:`corot.fast.FastSystem`). It is immutable; :meth:`PathProblem.of`
returns the one of a model and free-DOF set from a bounded cache that dies
with the model, so repeated calls (a sensor's samples, a table's cells) build
it once and a warm factor made on it (:class:`WarmFactor`) stays valid.

The small frozen records a path is described by: :class:`Loading` (the
controlled DOFs, their end values and the applied loads), :class:`Newton`
(the convergence test and the step controls), :class:`Increments` (the
equilibria a path's increments reached). The stepping modules take these
instead of long argument lists.

Convergence: ||R_f|| <= max(tol·scale, atol), ``scale`` the norm of the
external forces; ``atol`` is never below the round-off floor
16·ε·sqrt(n_elem)·max(EA, K_b/L0) of the element forces (measured noise:
about 4·ε·EA), below which no residual can be driven (:meth:`PathProblem.tolerance`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .assembly import BandedSystem, assemble_sparse, evaluate
from .backend import fast_module
from .model import FrameModel, ModelError, dof_label

__all__ = ["PathProblem", "Loading", "Newton", "Increments", "WarmFactor", "ToleranceWarning", "DEFAULT_TOL",
           "MAX_TOL", "noise_floor", "check_controlled", "check_vector", "check_controls"]

DEFAULT_TOL = 1e-12  # relative residual: round-off level (the floor atol takes over below it)
#: the loosest relative residual accepted: the paper's 1e-3 (its method's default); a looser test
#: accepts states that are not equilibria (tol = 1e3 returned a "converged" force 7 % off)
MAX_TOL = 1e-3
#: path problems kept per model (free-DOF sets and backends); beyond it the model's entries are dropped
MAX_PROBLEMS = 64


class ToleranceWarning(UserWarning):
    """A requested tolerance lies below the round-off floor of the residual and was clamped to it."""


def noise_floor(model: FrameModel) -> float:
    """Round-off level of the residual [N]: axial forces carry ε·EA, shear forces ε·K_b/L."""
    ec = model.constants
    bending = float(np.max(np.abs(ec.Kb).max(axis=(1, 2)) / ec.L0))
    return 16.0 * np.finfo(float).eps * np.sqrt(model.n_elem) * max(float(np.max(model.EA)), bending)




@dataclass(frozen=True, eq=False)
class PathProblem:
    """One free-DOF set of a model and what solving on it owns.

    Attributes
    ----------
    model : FrameModel
    free : (n_dof,) bool, the unknown DOFs (not a support, not controlled)
    system : BandedSystem of K_ff on ``free``
    noise_floor : round-off floor of the residual [N] (:func:`noise_floor`)
    fast : the compiled kernel's arrays of ``system`` (:class:`corot.fast.FastSystem`), or None
        (numpy backend)
    """

    model: FrameModel
    free: np.ndarray
    system: BandedSystem
    noise_floor: float
    fast: object = None

    @classmethod
    def of(cls, model: FrameModel, controlled=(), compiled: bool = False) -> PathProblem:
        """The problem of ``model`` with the DOFs ``controlled`` (m,) prescribed; ``compiled``: with the arrays
        of the compiled kernel (needs numba, :mod:`corot.fast`). Built once per model and free-DOF set: the
        compiled and the numpy problem of one set share their system."""
        free = ~model.fixed
        free[np.asarray(controlled, dtype=np.int64)] = False
        cache = model.path_problems  # held by the model: the problems die with it (FrameModel.path_problems)
        key = (free.tobytes(), bool(compiled))
        problem = cache.get(key)
        if problem is None:
            if len(cache) > MAX_PROBLEMS:
                cache.clear()
            base = cache.get((key[0], False))
            if base is None:
                base = cache[(key[0], False)] = cls(model, free, BandedSystem(model, free), noise_floor(model))
            problem = base if not compiled else cls(model, free, base.system, base.noise_floor,
                                                     _compiled_arrays(model, base.system))
            cache[key] = problem
        return problem

    def tolerance(self, atol) -> float:
        """The absolute floor of the convergence test [N]: ``atol``, or the round-off floor, whichever is
        larger (a :class:`ToleranceWarning` when ``atol`` is clamped); None: the floor."""
        floor = self.noise_floor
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

    def is_stable(self, u: np.ndarray, factor: WarmFactor | None = None) -> bool:
        """K_ff at ``u`` is positive definite (its banded Cholesky succeeds); ``factor`` may hold its element
        tangents there."""
        K_e = factor.state_at(u)[0] if factor is not None else None
        K_e = evaluate(self.model, u).K_t if K_e is None else K_e
        return self.system.solve_info(K_e, np.zeros(self.model.n_dof))[1] is not None

    def stable_at(self, state) -> bool:
        """True if the free-DOF tangent of the element ``state`` is positive definite (dense Cholesky of its
        symmetric part: also for the literal Eq. 6 cuts' tangent, which is not symmetric)."""
        f = self.system.free_dofs
        K = assemble_sparse(self.model, state.K_t)[f][:, f].toarray()
        try:
            np.linalg.cholesky(0.5 * (K + K.T))
        except np.linalg.LinAlgError:
            return False
        return True


def _compiled_arrays(model: FrameModel, system: BandedSystem):
    """The compiled kernel's :class:`corot.fast.FastSystem` of ``system`` (numba is imported then, late)."""
    fast = fast_module()
    if fast is None:
        raise ModelError("backend 'numba' needs numba: pip install finray[fast]")
    return fast.FastSystem(model, system)


@dataclass(frozen=True, eq=False)
class Loading:
    """Where a path goes: from its start (λ = 0) to λ = 1.

    Attributes
    ----------
    c : (m,) int64, controlled DOF indices (3·node + dof), empty under force control
    v : (m,) their prescribed values at λ = 1 [m or rad]
    F0, F1 : (n_dof,) applied loads at λ = 0 and λ = 1 [N, N·m]
    """

    c: np.ndarray
    v: np.ndarray
    F0: np.ndarray
    F1: np.ndarray

    def __post_init__(self) -> None:
        # the one check of the values a path is given (shapes agree, finite); :meth:`check_fits` checks them
        # against a model
        c = np.asarray(self.c, dtype=np.int64).ravel()
        v = np.asarray(self.v, dtype=float).ravel()
        if c.shape != v.shape:
            raise ModelError(f"{len(c)} controlled DOFs but {len(v)} prescribed values")
        if not np.all(np.isfinite(v)):
            raise ModelError("prescribed displacements must be finite numbers (m or rad)")
        F0, F1 = np.asarray(self.F0, dtype=float), np.asarray(self.F1, dtype=float)
        for name, F in (("loads", F1), ("loads0", F0)):
            if F.ndim != 1 or F.shape != F1.shape or not np.all(np.isfinite(F)):
                raise ModelError(f"{name} must be finite (N, N·m), one entry per DOF, got shape {F.shape}")
        for name, a in (("c", c), ("v", v), ("F0", F0), ("F1", F1)):
            object.__setattr__(self, name, a)

    @classmethod
    def of(cls, model: FrameModel, loads=None, controlled=None, values=None, loads0=None) -> Loading:
        """The checked loading of ``model``: applied loads ``loads`` (n_dof,) at λ = 1 and ``loads0`` at λ = 0
        [N, N·m] (zero by default), DOFs ``controlled`` (m,) (3·node + dof) prescribed to ``values`` (m,)
        [m or rad] at λ = 1."""
        F1, F0 = check_vector(model, "loads", loads), check_vector(model, "loads0", loads0)
        return cls(*check_controlled(model, controlled, values), F0, F1)

    def check_fits(self, model: FrameModel) -> Loading:
        """``self`` if it fits ``model`` (one load per DOF; controlled DOFs in range, not repeated, not a
        support); ModelError naming what does not."""
        if self.F1.shape != (model.n_dof,):
            raise ModelError(f"loads must have one entry per DOF ({model.n_dof}), got shape {self.F1.shape}")
        check_dofs(model, self.c)
        return self


@dataclass(frozen=True)
class Newton:
    """The Newton controls of every increment (:func:`corot.control.solve_path`).

    Attributes
    ----------
    tol : relative residual tolerance [-]
    atol : absolute residual floor [N], at least the problem's round-off floor
    max_iter : corrector iterations per increment
    max_correction : largest ratio of an increment's corrections to its predictor step
    max_cutbacks : halvings of a failing increment in a row
    """

    tol: float = DEFAULT_TOL
    atol: float = 0.0
    max_iter: int = 100
    max_correction: float = 1.0
    max_cutbacks: int = 8


@dataclass(frozen=True, eq=False)
class Increments:
    """The equilibria a path's increments reached, the start first.

    Attributes
    ----------
    lam : (k + 1,) load level of each [-]
    u : (k + 1, n_dof) displacements [m, rad]
    F : (k + 1, n_dof) internal (= external) forces [N, N·m]
    n_iter : (k,) corrector iterations of each increment
    norms : k arrays of residual norms [N]
    n_indefinite : factorisations of K_ff that were not positive definite
    """

    lam: np.ndarray
    u: np.ndarray
    F: np.ndarray
    n_iter: np.ndarray
    norms: tuple
    n_indefinite: int


@dataclass(frozen=True, eq=False)
class WarmFactor:
    """The last Cholesky factor of a path, for a warm start on the same free-DOF set.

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


def check_dofs(model: FrameModel, c: np.ndarray) -> None:
    """The controlled DOF indices ``c`` (m,) fit ``model``: in range, none twice, none a support; ModelError
    naming the first that does not (the one rule of :meth:`Loading.check_fits` and :func:`check_controlled`)."""
    if not len(c):
        return
    if c.min() < 0 or c.max() >= model.n_dof:
        raise ModelError(f"controlled DOF indices must lie in 0..{model.n_dof - 1} (3·node + dof)")
    if len(set(c.tolist())) != len(c):
        raise ModelError("a DOF is prescribed twice")
    if np.any(model.fixed[c]):
        d = int(c[np.flatnonzero(model.fixed[c])[0]])
        raise ModelError(f"DOF {d} ({dof_label(d)}) is a support and cannot be prescribed")


def check_controlled(model: FrameModel, controlled, values):
    """(c, v): the controlled DOF indices (m,) int64 and their values (m,) [m or rad], checked."""
    c = np.asarray([] if controlled is None else controlled, dtype=np.int64).ravel()
    v = np.asarray([] if values is None else values, dtype=float).ravel()
    if c.shape != v.shape:
        raise ModelError(f"{len(c)} controlled DOFs but {len(v)} prescribed values")
    check_dofs(model, c)
    if not np.all(np.isfinite(v)):
        raise ModelError("prescribed displacements must be finite numbers (m or rad)")
    return c, v


def check_vector(model: FrameModel, name: str, F) -> np.ndarray:
    """``F`` as an (n_dof,) float array (zeros for None), checked; ``name`` names it in the error."""
    if F is None:
        return np.zeros(model.n_dof)
    F = np.asarray(F, dtype=float)
    if F.shape != (model.n_dof,):
        raise ModelError(f"{name} must have one entry per DOF ({model.n_dof}), got shape {F.shape}")
    if not np.all(np.isfinite(F)):
        raise ModelError(f"{name} must be finite (N, N·m)")
    return F


def check_controls(n_inc, tol, max_iter) -> None:
    """Refuse an increment count, relative tolerance or iteration limit out of range."""
    if isinstance(n_inc, bool) or not isinstance(n_inc, (int, np.integer)) or n_inc < 1:
        raise ModelError(f"n_inc (number of increments) must be a positive integer, got {n_inc!r}")
    if isinstance(tol, bool) or not isinstance(tol, (int, float, np.floating)) or not (0 < tol <= MAX_TOL):
        raise ModelError(f"tol (relative residual tolerance, -) must lie in (0, {MAX_TOL:g}], got {tol!r}: "
                         f"a looser test accepts states that are not equilibria")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise ModelError(f"max_iter must be a positive integer, got {max_iter!r}")
