"""The public control records of a path: what :func:`corot.solve_path`, :func:`corot.sense` and
:class:`corot.Sensor` take whole.

* :class:`NewtonControls`: the convergence test and the step controls of every increment;
* :class:`ArcControls`: the arc-length continuation through critical points (docs/snap.md);
* :class:`PathControls`: increments, backend, a :class:`NewtonControls` and an :class:`ArcControls`
  (None: a path that cannot reach its target on a stable state stops there and says why);
* :class:`PaperControls`: the paper's literal method (``method="paper"``), which has no cut-backs,
  backend, warm factor or continuation, so it has its own record instead of ignoring those;
* :class:`WarmStart`: the equilibrium a path starts from, and the factor the path before left there.

Each is frozen and validated in ``__post_init__`` (the message names the field and its unit).
Adding a Newton control is one field here and its use in :mod:`corot.stepping` /
:mod:`corot.fast`. :meth:`PathControls.of` builds the record from the flat names of the old
keyword form (``n_inc``, ``tol``, ``atol``, ``max_iter``, ``max_correction``, ``max_cutbacks``,
``backend``, ``continuation``, ``eps``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .backend import BACKENDS
from .continuation import DEFAULT_EPS, ArcBudget
from .model import ModelError
from .path import DEFAULT_TOL, MAX_TOL, Newton, PathProblem, WarmFactor

__all__ = ["NewtonControls", "ArcControls", "PathControls", "PaperControls", "WarmStart", "NEWTON_NAMES",
           "ARC_NAMES"]

#: the flat keyword names of the Newton controls and of the arc-length controls (the old keyword form)
NEWTON_NAMES = ("tol", "atol", "max_iter", "max_correction", "max_cutbacks")
ARC_NAMES = ("eps", "ds_max", "max_steps", "max_arc", "max_restarts")


def _positive_int(owner: str, name: str, value, what: str, lo: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
        raise ModelError(f"{owner}.{name} ({what}) must be an integer >= {lo}, got {value!r}")
    return int(value)


def _number(owner: str, name: str, value, what: str, positive: bool = True) -> float:
    ok = not isinstance(value, bool) and isinstance(value, (int, float, np.floating)) and np.isfinite(value)
    if not ok or (value <= 0 if positive else value < 0):
        raise ModelError(f"{owner}.{name} ({what}) must be a finite number {'> 0' if positive else '>= 0'}, "
                         f"got {value!r}")
    return float(value)


def _tol(owner: str, tol) -> float:
    if isinstance(tol, bool) or not isinstance(tol, (int, float, np.floating)) or not (0 < tol <= MAX_TOL):
        raise ModelError(f"{owner}.tol (relative residual tolerance, -) must lie in (0, {MAX_TOL:g}], got {tol!r}: "
                         f"a looser test accepts states that are not equilibria")
    return float(tol)


@dataclass(frozen=True)
class NewtonControls:
    """The Newton controls of every increment (convergence: ||R_f|| <= max(tol·scale, atol), :mod:`corot.control`).

    Attributes
    ----------
    tol : relative residual tolerance [-], in (0, 1e-3]
    atol : absolute residual floor [N], or None: the model's round-off floor (an ``atol`` below it is clamped
        to it with a :class:`corot.ToleranceWarning`)
    max_iter : corrector iterations per increment
    max_correction : largest ratio of an increment's corrections to its predictor step [-]
        (:func:`corot.solve_path`)
    max_cutbacks : halvings of a failing increment in a row
    """

    tol: float = DEFAULT_TOL
    atol: float | None = None
    max_iter: int = 100
    max_correction: float = 1.0
    max_cutbacks: int = 8

    def __post_init__(self) -> None:
        o = "NewtonControls"
        object.__setattr__(self, "tol", _tol(o, self.tol))
        if self.atol is not None:
            object.__setattr__(self, "atol", _number(o, "atol", self.atol, "absolute residual tolerance, N",
                                                     positive=False))
        object.__setattr__(self, "max_iter", _positive_int(o, "max_iter", self.max_iter, "corrector iterations"))
        object.__setattr__(self, "max_correction", _number(o, "max_correction", self.max_correction,
                                                           "correction to predictor ratio, -"))
        object.__setattr__(self, "max_cutbacks", _positive_int(o, "max_cutbacks", self.max_cutbacks,
                                                               "halvings in a row", lo=0))

    def resolve(self, problem: PathProblem) -> Newton:
        """The stepping's :class:`corot.path.Newton` on ``problem``: ``atol`` at least its round-off floor."""
        return Newton(tol=self.tol, atol=problem.tolerance(self.atol), max_iter=self.max_iter,
                      max_correction=self.max_correction, max_cutbacks=self.max_cutbacks)


@dataclass(frozen=True)
class ArcControls:
    """The arc-length continuation through critical points (:func:`corot.continuation.follow`, docs/snap.md).

    Attributes
    ----------
    eps : the imperfection factor ε of a bifurcation [-]
    ds_max : largest arc-length step [-] (s = 1: the motion of a unit λ at the start state)
    max_steps, max_arc : the budget: steps and total arc length [-]; beyond either, non-convergence
    max_restarts : re-followings after bifurcations
    """

    eps: float = DEFAULT_EPS
    ds_max: float = ArcBudget.ds_max
    max_steps: int = ArcBudget.max_steps
    max_arc: float = ArcBudget.max_arc
    max_restarts: int = ArcBudget.max_restarts

    def __post_init__(self) -> None:
        o = "ArcControls"
        object.__setattr__(self, "eps", _number(o, "eps", self.eps, "imperfection factor, -"))
        object.__setattr__(self, "ds_max", _number(o, "ds_max", self.ds_max, "largest arc-length step, -"))
        object.__setattr__(self, "max_arc", _number(o, "max_arc", self.max_arc, "arc-length budget, -"))
        object.__setattr__(self, "max_steps", _positive_int(o, "max_steps", self.max_steps, "arc-length steps"))
        object.__setattr__(self, "max_restarts", _positive_int(o, "max_restarts", self.max_restarts,
                                                               "re-followings", lo=0))

    def budget(self) -> ArcBudget:
        return ArcBudget(ds_max=self.ds_max, max_steps=self.max_steps, max_arc=self.max_arc,
                         max_restarts=self.max_restarts)


@dataclass(frozen=True)
class PathControls:
    """How a path is solved (:func:`corot.solve_path`).

    Attributes
    ----------
    n_inc : equal increments of the path (paper Eq. 29), each cut back by halves where it fails
    backend : "auto" (compiled when numba is installed, unless ``FINRAY_BACKEND=numpy``), "numpy" or "numba"
    newton : the Newton controls of every increment
    arc : the arc-length continuation of a displacement-controlled path that cannot reach its target on a
        stable state, or None: it stops there and reports why, as force control does
    """

    n_inc: int = 10
    backend: str = "auto"
    newton: NewtonControls = field(default_factory=NewtonControls)
    arc: ArcControls | None = field(default_factory=ArcControls)

    def __post_init__(self) -> None:
        if isinstance(self.n_inc, bool) or not isinstance(self.n_inc, (int, np.integer)) or self.n_inc < 1:
            raise ModelError(f"n_inc (number of increments) must be a positive integer, got {self.n_inc!r}")
        object.__setattr__(self, "n_inc", int(self.n_inc))
        if self.backend not in BACKENDS:
            raise ModelError(f"backend must be one of {BACKENDS}, got {self.backend!r}")
        if not isinstance(self.newton, NewtonControls):
            raise ModelError(f"PathControls.newton must be a NewtonControls, got {type(self.newton).__name__}")
        if self.arc is not None and not isinstance(self.arc, ArcControls):
            raise ModelError(f"PathControls.arc must be an ArcControls or None, got {type(self.arc).__name__}")

    @classmethod
    def of(cls, base: PathControls | None = None, **flat) -> PathControls:
        """``base`` (default: the defaults) changed by the flat names of the old keyword form: ``n_inc``,
        ``backend``, the Newton names (:data:`NEWTON_NAMES`), ``continuation`` (False: ``arc=None``) and the
        arc names (:data:`ARC_NAMES`); a ModelError names an unknown one."""
        base = cls() if base is None else base
        unknown = set(flat) - {"n_inc", "backend", "continuation", *NEWTON_NAMES, *ARC_NAMES}
        if unknown:
            raise ModelError(f"unknown path control(s) {', '.join(sorted(unknown))}: PathControls takes n_inc, "
                             f"backend, continuation, {', '.join(NEWTON_NAMES)}, {', '.join(ARC_NAMES)}")
        newton = {k: flat[k] for k in NEWTON_NAMES if k in flat}
        arc = {k: flat[k] for k in ARC_NAMES if k in flat}
        top = {k: flat[k] for k in ("n_inc", "backend") if k in flat}
        if newton:
            top["newton"] = dataclasses.replace(base.newton, **newton)
        if flat.get("continuation", True) is False:
            top["arc"] = None
        elif arc or flat.get("continuation") is True:
            top["arc"] = dataclasses.replace(base.arc or ArcControls(), **arc)
        return dataclasses.replace(base, **top)


@dataclass(frozen=True)
class PaperControls:
    """The paper's literal displacement control, Eqs. (29)–(42) (:func:`corot.solve_paper_displacement_control`).

    Attributes
    ----------
    n_inc : equal increments (paper Eq. 29), no cut-backs
    tol : relative residual tolerance [-] (the paper's 1e-3 by default)
    max_iter : iterations per increment
    atol : absolute residual floor [N], or None: the round-off floor
    F_ref_scale : magnitude of the reference load per unit D_total [N/m], or None: the least-squares fit
    """

    n_inc: int = 10
    tol: float = 1e-3
    max_iter: int = 100
    atol: float | None = None
    F_ref_scale: float | None = None

    def __post_init__(self) -> None:
        o = "PaperControls"
        object.__setattr__(self, "n_inc", _positive_int(o, "n_inc", self.n_inc, "number of increments"))
        object.__setattr__(self, "tol", _tol(o, self.tol))
        object.__setattr__(self, "max_iter", _positive_int(o, "max_iter", self.max_iter, "iterations"))
        if self.atol is not None:
            object.__setattr__(self, "atol", _number(o, "atol", self.atol, "absolute residual tolerance, N",
                                                     positive=False))
        if self.F_ref_scale is not None:
            object.__setattr__(self, "F_ref_scale", _number(o, "F_ref_scale", self.F_ref_scale,
                                                            "reference load per unit displacement, N/m"))

    @classmethod
    def of(cls, **flat) -> PaperControls:
        """From flat names; a ModelError names those the paper's method does not have (it has no cut-backs,
        backend, warm factor, start loads or continuation: they are refused, not dropped)."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(flat) - names
        if unknown:
            raise ModelError(f"method='paper' does not take {', '.join(sorted(unknown))}: it has "
                             f"{', '.join(sorted(names))} only (use method='exact' for the others)")
        return cls(**flat)


@dataclass(frozen=True, eq=False)
class WarmStart:
    """Where a path starts: the equilibrium ``u`` (n_dof,) [m, rad] of the path before and, optionally, the
    factor it left there (``SolveResult.factor``: the first predictor solves with it instead of factoring)."""

    u: np.ndarray
    factor: WarmFactor | None = None

    def __post_init__(self) -> None:
        u = np.asarray(self.u, dtype=float)
        if u.ndim != 1 or not np.all(np.isfinite(u)):
            raise ModelError(f"WarmStart.u must be a finite (n_dof,) array of displacements (m, rad), "
                             f"got shape {u.shape}")
        object.__setattr__(self, "u", u)
        if self.factor is not None and not isinstance(self.factor, WarmFactor):
            raise ModelError(f"WarmStart.factor must be a WarmFactor or None, got {type(self.factor).__name__}")
