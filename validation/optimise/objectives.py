"""One design evaluated on the beam model: its grip, sensing, strain and volume, and its constraints.

:func:`evaluate_point` builds the beam model of the design at a point of the box and computes, at the
task's stroke (:mod:`validation.optimise.grip`):

* ``grip_N``: the grip force on the object;
* ``sensing_N``: the Cramér–Rao bound of the grip force from ``n_markers`` markers of σ on the members,
  placed for this design and this grip by ``corot.placement.place_markers`` (greedy and exchange on
  the estimator's information, ``MarkerEstimator.sensitivity``) among candidates ``marker_spacing_m``
  apart, at one contact of the grip force at the forces' centroid (the estimator's single-contact model
  of the distributed grip: an approximation, stated);
* ``sensing_paper_N``: the paper's way, the grip force from the contact nodes' measured displacements:
  δF = 1ᵀ K δD with K the contact stiffness at the stroke, so σ_F = σ·|K 1| for independent node
  errors of σ;
* ``strain``: the largest member surface strain (``corot.validity``);
* ``volume_m3``: Σ member length × thickness × depth over the centre lines (joint discs not added).

Constraints (≤ 0 is feasible): strain − limit; snap (+1 if the path to the stroke snaps or ends unstable,
−1 else); a point that is no valid finger or whose beam model fails has every constraint +1 and no
objective values (``reason`` says why); the optimiser sees :data:`PENALTY` in their place.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import asdict, dataclass, replace

import numpy as np

from corot import ModelError
from corot.markers import member_lines
from corot.placement import LoadCase, candidate_points, place_markers
from validation.optimise.grip import GRIP_MODELS
from validation.optimise.problem import check_design

__all__ = ["Evaluation", "evaluate_point", "objective_vector", "constraint_vector", "volume", "PENALTY"]

log = logging.getLogger(__name__)

#: The objective value an optimiser sees for a point without one (infeasible by its constraints anyway).
PENALTY = 1e6


@dataclass(frozen=True)
class Evaluation:
    """One point of the box on the beam model (module docstring); None where a value is not available."""

    x: tuple
    ok: bool
    reason: str
    grip_N: float | None = None
    sensing_N: float | None = None
    sensing_paper_N: float | None = None
    strain: float | None = None
    volume_m3: float | None = None
    snapped: bool | None = None
    stable: bool | None = None
    nodes: tuple = ()
    disp_m: tuple = ()
    forces_N: tuple = ()
    height_m: float | None = None
    max_slide_m: float | None = None
    seconds: float = 0.0  # wall time of the evaluation [s] (a loaded machine's waits included)
    cpu_s: float = 0.0  # CPU time of the evaluation's process [s]

    def to_json(self) -> dict:
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, tuple):
                d[k] = list(v)
        return d

    @classmethod
    def from_json(cls, d: dict) -> "Evaluation":
        d = dict(d)
        for k in ("x", "nodes", "disp_m", "forces_N"):
            d[k] = tuple(d.get(k, ()))
        return cls(**d)

    def value(self, objective: str) -> float | None:
        """The objective's value as reported (grip as a force, not negated)."""
        return {"grip": self.grip_N, "sensing": self.sensing_N, "sensing-paper": self.sensing_paper_N,
                "strain": self.strain, "volume": self.volume_m3}[objective]


def volume(design) -> float:
    """Σ member length × in-plane thickness × depth b over the centre lines [m^3]."""
    return float(sum(np.hypot(*(b - a)) * h for a, b, h in member_lines(design).values()) * design.b)


def _sensing(model, design, grip, question) -> float:
    """The Cramér–Rao bound of the grip force [N] (module docstring)."""
    lo, hi = design.R_node + 1e-3, design.height - design.R_node - 1e-3
    y = float(np.clip(grip.height_m, lo, hi))
    cand = candidate_points(design, spacing=question.marker_spacing_m, sigma=question.sigma_m)
    placed = place_markers(model, design, question.n_markers, sigma=question.sigma_m,
                           loads=(LoadCase((grip.force_N,), (y,)),), candidates=cand)
    return float(placed.force_sigma[0, 0] * grip.force_N)


def _sensing_paper(grip, sigma: float) -> float:
    K = grip.result.contact_stiffness()
    return float(sigma * np.linalg.norm(K @ np.ones(len(K))))


def evaluate_point(question, box, spec, x, grip_model=None) -> Evaluation:
    """The :class:`Evaluation` of point ``x`` of ``box`` under ``question`` on the beam model ``spec``."""
    c0 = time.process_time()
    ev = _evaluate(question, box, spec, x, grip_model, time.perf_counter())
    return replace(ev, cpu_s=time.process_time() - c0)


def _evaluate(question, box, spec, x, grip_model, t0) -> Evaluation:
    x = tuple(float(v) for v in box.snap_to_grid(x))
    design, why = check_design(box, x)
    if design is None:
        return Evaluation(x, False, f"not a valid finger: {why}", seconds=time.perf_counter() - t0)
    vol = volume(design)
    try:
        model = spec.build(design)
    except ModelError as exc:
        return Evaluation(x, False, f"beam model cannot be built: {exc}", volume_m3=vol,
                          seconds=time.perf_counter() - t0)
    grip = (grip_model or GRIP_MODELS[question.grip]()).solve(model, design, question.task)
    if not grip.converged:
        return Evaluation(x, False, grip.message, volume_m3=vol, seconds=time.perf_counter() - t0)
    if not grip.force_N > 0:
        return Evaluation(x, False, f"no grip force ({grip.force_N:.4g} N)", volume_m3=vol,
                          seconds=time.perf_counter() - t0)
    sens = paper = None
    reason = ""
    try:
        if "sensing" in question.objectives:
            sens = _sensing(model, design, grip, question)
        if "sensing-paper" in question.objectives:
            paper = _sensing_paper(grip, question.sigma_m)
    except (ModelError, np.linalg.LinAlgError) as exc:
        reason = f"sensing bound not available: {exc}"
    ok = not reason
    return Evaluation(x, ok, reason, grip.force_N, sens, paper, grip.strain, vol, grip.snapped,
                      grip.stable, grip.nodes, grip.disp_m, grip.forces_N, grip.height_m, grip.max_slide_m,
                      time.perf_counter() - t0)


def objective_vector(ev: Evaluation, objectives) -> list:
    """The minimised objectives of ``ev`` (grip negated); :data:`PENALTY` where a value is missing."""
    out = []
    for name in objectives:
        v = ev.value(name) if ev.ok else None
        if v is None or not math.isfinite(v):
            out.append(PENALTY)
        else:
            out.append(-v if name == "grip" else v)
    return out


def constraint_vector(ev: Evaluation, question) -> list:
    """Constraints ≤ 0 feasible: [strain − limit] (+ [snap] with ``no_snap``); +1 each for a failed point."""
    n = 2 if question.no_snap else 1
    if not ev.ok or ev.strain is None:
        return [1.0] * n
    g = [ev.strain - question.strain_limit]
    if question.no_snap:
        g.append(1.0 if (ev.snapped or ev.stable is False) else -1.0)
    return g
