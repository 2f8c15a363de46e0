"""Newton's method on the pad problem: one routine for displacement and force control.

A ``Point`` is a converged equilibrium with its tangent; its factorisation
under a mode (with the inertia, ``linalg.Factor.n_negative``) is computed
when first asked for and kept. ``newton`` goes from a Point to the
equilibrium at a new load:

- the consistent predictor: under displacement control the prescribed
  increment Δc of the pad displacements enters through the start tangent,
  K_ff Δq_f = −(r_f + K_fc Δc), rather than by writing values into the
  constrained unknowns; under force control K Δq = −(r − ΔF);
- full Newton corrections, or (``fixed=``) modified Newton with one fixed
  factorisation;
- convergence when ‖r_free‖ <= atol + rtol·‖Tᵀ f_int‖.

The stability guard (displacement control): the tangent at every iterate
is factorised anyway, and its negative pivots count its negative
eigenvalues. An iterate or a converged state with more negative
eigenvalues than the start state lies beyond a limit or bifurcation point
of the path, so the step is rejected: the caller cuts it back, and a fold is
never stepped over onto a distant branch without being seen. A secondary
guard rejects steps whose Newton corrections exceed ``max_correction``
times the predictor step.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from .linalg import Factor
from .problem import Evaluation, PadProblem

__all__ = ["Point", "NewtonOptions", "NewtonResult", "newton", "start_point"]

log = logging.getLogger(__name__)


class Point:
    """A converged state: evaluation, reduced tangent, and its factorisation per mode (lazily)."""

    def __init__(self, problem: PadProblem, ev: Evaluation):
        self.problem = problem
        self.ev = ev
        self._K = None
        self._factors: dict = {}

    @property
    def K(self):
        """The reduced tangent at this state [N/m] (the evaluation must carry element tangents)."""
        if self._K is None:
            if self.ev.Ke is None:
                self.ev = self.problem.evaluate(self.ev.q)
            self._K = self.problem.tangent(self.ev)
        return self._K

    @property
    def q(self) -> np.ndarray:
        return self.ev.q

    def factor(self, mode: str) -> Factor:
        if mode not in self._factors:
            self._factors[mode] = self.problem.factor(self.K, mode)
        return self._factors[mode]

    def n_negative(self, mode: str) -> int | None:
        return self.factor(mode).n_negative


def start_point(problem: PadProblem, q: np.ndarray) -> Point | None:
    """The Point at reduced state q (None if an element is inverted there)."""
    ev = problem.evaluate(q)
    return None if ev is None else Point(problem, ev)


@dataclass(frozen=True)
class NewtonOptions:
    """Tolerances and guards.

    - rtol, atol : convergence ‖r_free‖ <= atol + rtol·‖Tᵀ f_int‖ [N]
    - max_iter : iterations before giving up
    - max_correction : displacement control: reject when the corrections move the
      free unknowns further than this times the predictor step
    - inertia_guard : displacement control: reject when an iterate's tangent has
      more negative eigenvalues than the start's
    - max_step : [m] the largest pad displacement change per substep (used by the stepping)
    """

    rtol: float
    atol: float
    max_iter: int = 25
    max_correction: float = 1.0
    inertia_guard: bool = True
    max_step: float = 2e-3


@dataclass(frozen=True, eq=False)
class NewtonResult:
    """Outcome of ``newton``: the new Point, or the reason there is none."""

    converged: bool
    point: Point | None
    iterations: int
    residual: float
    reason: str = ""


def _fail(reason: str, it: int = 0, rn: float = float("nan")) -> NewtonResult:
    return NewtonResult(False, None, it, rn, reason)


def _predict(start: Point, mode: str, load) -> np.ndarray:
    """The consistent predictor from the equilibrium ``start`` to ``load``."""
    pb = start.problem
    q = start.q.copy()
    nf = pb.n_free(mode)
    if mode == "disp":
        dc = load - q[pb.i_u0]
        r = pb.residual(start.ev, "disp")
        q[:nf] += start.factor(mode).solve(-(r + start.K[:nf, nf:] @ dc))
        q[pb.i_u0] = load
    else:
        r = pb.residual(start.ev, "force", load)
        q += start.factor(mode).solve(-r)
    return q


def newton(start: Point, load, mode: str, opts: NewtonOptions, fixed: Factor | None = None,
           q0: np.ndarray | None = None) -> NewtonResult:
    """From the equilibrium ``start`` to the equilibrium at ``load``.

    Parameters
    ----------
    start : Point
    load : (m,) pad displacements [m] (mode "disp") or forces [N] (mode "force")
    mode : {"disp", "force"}
    opts : NewtonOptions
    fixed : Factor, optional
        Modified Newton: every correction uses this factorisation (of the
        full tangent, force control); at most 12 iterations, each reducing
        the residual at least threefold.
    q0 : array, optional
        Start the iterations here instead of at the predictor.

    Returns
    -------
    NewtonResult with a Point whose tangent is evaluated (and, unless
    ``fixed``, factorised under ``mode``).
    """
    pb = start.problem
    nf = pb.n_free(mode)
    if q0 is not None:
        q = q0.copy()
    elif fixed is not None:
        q = start.q - fixed.solve(pb.residual(start.ev, mode, load))
    else:
        q = _predict(start, mode, load)
    pred_step = float(np.linalg.norm(q[:nf] - start.q[:nf])) if mode == "disp" and q0 is None else 0.0
    q_pred = q[:nf].copy()
    n_neg0 = start.n_negative(mode) if mode == "disp" and opts.inertia_guard and fixed is None else None
    max_iter = 12 if fixed is not None else opts.max_iter
    norms: list[float] = []
    for it in range(1, max_iter + 1):
        ev = pb.evaluate(q, tangent=fixed is None)
        if ev is None:
            return _fail(f"element inversion (det F <= 0 at a quadrature point) in Newton iteration {it}", it)
        r = pb.residual(ev, mode, load)
        rn = float(np.linalg.norm(r))
        norms.append(rn)
        if not np.isfinite(rn):
            return _fail(f"non-finite residual in Newton iteration {it}", it)
        done = pb.converged(rn, ev, opts.rtol, opts.atol)
        if fixed is not None:
            if done:
                return NewtonResult(True, Point(pb, ev), it, rn)
            if it > 1 and rn > norms[-2] / 3.0:
                return _fail("modified Newton slowed down", it, rn)
            q = q - fixed.solve(r)
            continue
        if pred_step > 0:
            corr = float(np.linalg.norm(q[:nf] - q_pred))
            limit = (1.0 if done else 3.0) * opts.max_correction * pred_step
            if corr > limit:
                return _fail(f"Newton left the connected path in iteration {it} (corrections "
                             f"{corr / pred_step:.3g} times the predictor step: over a fold, to a distant "
                             "equilibrium)", it, rn)
        point = Point(pb, ev)
        if n_neg0 is not None:
            n_neg = point.n_negative(mode)
            if n_neg is not None and n_neg > n_neg0:
                return _fail(f"the tangent lost positive definiteness in Newton iteration {it} ({n_neg} "
                             f"negative eigenvalue(s), {n_neg0} at the start): the step crosses a limit or "
                             "bifurcation point", it, rn)
        if done:
            return NewtonResult(True, point, it, rn)
        if it >= 4 and rn > 1e3 * min(norms):
            return _fail(f"Newton diverging: residual {rn:.3e} N at iteration {it}", it, rn)
        if mode == "force" and it >= 8 and rn > 0.5 * norms[-5]:
            # under force control a residual that has not halved in four iterations is stalling
            # at a force limit (no equilibrium nearby): give up now, not after max_iter
            return _fail(f"Newton stalled: residual {rn:.3e} N at iteration {it}, {norms[-5]:.3e} N four "
                         "iterations earlier (near a force limit point)", it, rn)
        q = q.copy()
        q[:nf] -= point.factor(mode).solve(r)
    return _fail(f"Newton stalled: residual {norms[-1]:.3e} N after {max_iter} iterations", max_iter, norms[-1])
