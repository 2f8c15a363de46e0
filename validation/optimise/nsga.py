"""NSGA-II (pymoo) over a box with integer variables and constraints, on any batch evaluation.

:func:`run_nsga` is generic: ``evaluate(X) -> (F, G)`` for a batch X (n, n_var) gives the minimised
objectives F (n, n_obj) and the constraints G (n, n_con), feasible where G <= 0. The integer
variables are rounded by a repair after every variation (pymoo's SBX crossover and polynomial mutation
work on reals); the first population is a Latin hypercube of the box (seeded) with the ``initial``
points first. The run stops after ``n_eval`` evaluations; its answer is the non-dominated feasible set
of every point evaluated (the archive, not only the last population). With a fixed seed a run is
repeatable, so a rerun on the evaluation cache walks the same populations and resumes where it stopped.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

__all__ = ["NsgaResult", "run_nsga", "non_dominated", "latin_hypercube"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class NsgaResult:
    """What :func:`run_nsga` found: the archive of every point evaluated and the indices of its front."""

    X: np.ndarray = field(repr=False)  # (n_eval, n_var)
    F: np.ndarray = field(repr=False)  # (n_eval, n_obj)
    G: np.ndarray = field(repr=False)  # (n_eval, n_con)
    front: np.ndarray  # indices into the archive of the non-dominated feasible points
    n_gen: int
    n_eval: int

    @property
    def feasible(self) -> np.ndarray:
        return np.all(self.G <= 0, axis=1) if self.G.size else np.ones(len(self.X), bool)


def latin_hypercube(lower, upper, n: int, rng) -> np.ndarray:
    """``n`` points of a Latin hypercube over the box [lower, upper] (n, n_var)."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    u = (rng.permuted(np.tile(np.arange(n), (len(lower), 1)), axis=1).T + rng.random((n, len(lower)))) / n
    return lower + u * (upper - lower)


def non_dominated(F: np.ndarray) -> np.ndarray:
    """Indices of the rows of F (n, n_obj), minimised, that no other row dominates (duplicates: the first)."""
    F = np.asarray(F, float)
    keep = []
    for i in range(len(F)):
        le = np.all(F <= F[i], axis=1)
        lt = np.any(F < F[i], axis=1)
        dominated = np.any(le & lt)
        twin = np.any(np.all(F[:i] == F[i], axis=1)) if i else False
        if not dominated and not twin:
            keep.append(i)
    return np.array(keep, dtype=int)


def run_nsga(evaluate, lower, upper, integer, n_obj: int, n_con: int, pop_size: int = 40,
             n_eval: int = 400, seed: int = 1, initial=None) -> NsgaResult:
    """NSGA-II on ``evaluate`` over the box (module docstring); ``integer`` (n_var,) bools."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.core.repair import Repair
    from pymoo.optimize import minimize

    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    integer = np.asarray(integer, bool)
    archive_X, archive_F, archive_G = [], [], []

    class _Round(Repair):
        def _do(self, problem, X, **kwargs):
            X = np.clip(np.asarray(X, float), lower, upper)
            X[:, integer] = np.round(X[:, integer])
            return X

    class _Problem(Problem):
        def __init__(self):
            super().__init__(n_var=len(lower), n_obj=n_obj, n_ieq_constr=n_con, xl=lower, xu=upper)

        def _evaluate(self, X, out, *args, **kwargs):
            F, G = evaluate(X)
            archive_X.append(np.array(X, float))
            archive_F.append(np.array(F, float))
            archive_G.append(np.array(G, float).reshape(len(X), n_con))
            out["F"] = np.asarray(F, float)
            if n_con:
                out["G"] = np.asarray(G, float)

    rng = np.random.default_rng(seed)
    X0 = latin_hypercube(lower, upper, pop_size, rng)
    if initial is not None:
        initial = np.atleast_2d(np.asarray(initial, float))
        X0[: len(initial)] = initial[:pop_size]
    X0[:, integer] = np.round(X0[:, integer])
    algorithm = NSGA2(pop_size=pop_size, sampling=X0, repair=_Round(), eliminate_duplicates=True)
    res = minimize(_Problem(), algorithm, ("n_eval", n_eval), seed=seed, verbose=False)
    X, F = np.vstack(archive_X), np.vstack(archive_F)
    G = np.vstack(archive_G) if n_con else np.zeros((len(X), 0))
    ok = np.all(G <= 0, axis=1) if n_con else np.ones(len(X), bool)
    idx = np.flatnonzero(ok)
    front = idx[non_dominated(F[idx])] if len(idx) else np.zeros(0, int)
    log.info("NSGA-II: %d generations, %d evaluations, %d feasible, front of %d", res.algorithm.n_gen, len(X),
             len(idx), len(front))
    return NsgaResult(X, F, G, front, int(res.algorithm.n_gen), len(X))
