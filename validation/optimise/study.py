"""``finray optimise``: NSGA-II on the validated beam model, the front thinned to the reported points.

:func:`optimise` runs :func:`validation.optimise.nsga.run_nsga` on the :class:`Evaluator` of a question
(the Table I finger, when it lies in the box, is the first point of the first population, and is
evaluated in any case as the reference point of the gains). Its answer is the non-dominated feasible
set of every design evaluated; :func:`spread` keeps at most ``n_report`` of them, spread evenly along
the front by the first objective (its extremes always), which are the designs reported and checked
against the continuum reference (:mod:`validation.optimise.checks`).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from geometry import FinRayDesign
from validation.optimise.engine import Evaluator
from validation.optimise.nsga import run_nsga
from validation.optimise.objectives import constraint_vector, objective_vector

__all__ = ["OptimiseRun", "optimise", "spread", "gains"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class OptimiseRun:
    """An optimisation: the archive of evaluations, the front (archive indices), the reported points, the
    Table I finger's evaluation, and the run's figures (seconds, evaluations computed and cached)."""

    question: object
    box: object
    evaluations: tuple = field(repr=False)
    front: tuple
    reported: tuple
    base: object
    n_gen: int
    wall_s: float
    compute_s: float
    cpu_s: float
    n_computed: int
    n_cached: int
    pop_size: int
    seed: int


def spread(F: np.ndarray, n: int) -> np.ndarray:
    """Indices of at most ``n`` rows of the front F (m, n_obj), evenly spaced along its first objective."""
    if len(F) <= n:
        return np.argsort(F[:, 0], kind="stable")
    order = np.argsort(F[:, 0], kind="stable")
    targets = np.linspace(F[order[0], 0], F[order[-1], 0], n)
    chosen: list = []
    for t in targets:
        free = [i for i in order if i not in chosen]
        chosen.append(min(free, key=lambda i: abs(F[i, 0] - t)))
    return np.array(sorted(chosen, key=lambda i: F[i, 0]), dtype=int)


def optimise(question, box, spec, pop_size: int = 40, n_eval: int = 2000, seed: int = 1, n_jobs: int = 1,
             scheduler=None, cache_dir=None, progress: bool = True, n_report: int = 12) -> OptimiseRun:
    """Optimise ``question`` over ``box`` on the beam model ``spec`` (module docstring)."""
    t0 = time.perf_counter()
    evaluator = Evaluator(question, box, spec, n_jobs, scheduler, cache_dir, progress, total=n_eval + 1)
    archive: list = []
    try:
        base_x = box.point(FinRayDesign())
        in_box = bool(np.all(base_x >= box.lower - 1e-12) and np.all(base_x <= box.upper + 1e-12))
        base = evaluator([base_x])[0]

        def evaluate(X):
            evs = evaluator(X)
            archive.extend(evs)
            return (np.array([objective_vector(e, question.objectives) for e in evs]),
                    np.array([constraint_vector(e, question) for e in evs]))

        n_con = len(constraint_vector(base, question))
        integer = [v.integer for v in box.variables]
        res = run_nsga(evaluate, box.lower, box.upper, integer, len(question.objectives), n_con, pop_size,
                       n_eval, seed, initial=[base_x] if in_box else None)
    finally:
        evaluator.close()
    front = tuple(int(i) for i in res.front)
    F = res.F[list(front)] if front else np.zeros((0, len(question.objectives)))
    reported = tuple(front[i] for i in spread(F, n_report)) if front else ()
    return OptimiseRun(question, box, tuple(archive), front, reported, base, res.n_gen, time.perf_counter() - t0,
                       evaluator.compute_s, evaluator.cpu_s, evaluator.n_computed, evaluator.n_cached, pop_size, seed)


def gains(run: OptimiseRun) -> dict:
    """The front against the Table I finger, for two objectives (first, second): the best first objective among
    the front's designs at least as good as the finger in the second, and the converse; None where no front
    design is (a reason is given)."""
    names = run.question.objectives
    if len(names) != 2 or not run.base.ok:
        return {"reason": "gains are reported for two objectives and a Table I finger with values"}
    base = np.array(objective_vector(run.base, names))
    F = np.array([objective_vector(run.evaluations[i], names) for i in run.front])
    out = {}
    for a, b in ((0, 1), (1, 0)):
        ok = np.flatnonzero(F[:, b] <= base[b])
        key = f"{names[a]}_at_equal_{names[b]}"
        if not len(ok):
            out[key] = {"reason": f"no front design is as good as the Table I finger in {names[b]}"}
            continue
        j = ok[np.argmin(F[ok, a])]
        i = run.front[j]
        ev = run.evaluations[i]
        va, vb = ev.value(names[a]), run.base.value(names[a])
        out[key] = {"index": int(i), "design": ev.value(names[a]), "table_I": vb,
                    "ratio": va / vb if vb else None, "other": ev.value(names[b]), "other_table_I":
                    run.base.value(names[b]), "grip_N": ev.grip_N if "grip" in names else None,
                    "grip_table_I_N": run.base.grip_N if "grip" in names else None}
    return out
