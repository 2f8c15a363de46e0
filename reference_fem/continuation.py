"""Following a load path: substeps with cut-back, and arc length through a fold.

``march`` takes a converged Point from one load to another along the straight
line between them, in substeps that start as large as ``cap`` allows, are
halved when Newton rejects them (inversion, divergence, a stall, or the
stability guard of ``newton``) and grow again after easy steps. Under
displacement control, after ``arc_after`` successive rejections at the same
place it switches to arc-length continuation (Riks–Ramm, normal plane) with
the load factor λ as an extra unknown; arc length either passes the
difficulty and lands on the target, or establishes that the path folds back
(a snap-back: λ turns back), which is returned as a ``Fold`` verdict rather
than a failure to converge.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace

import numpy as np

from .newton import NewtonOptions, Point, newton

__all__ = ["Fold", "Substep", "MarchResult", "march", "fmt_load", "substep_of"]

log = logging.getLogger(__name__)

_END = 1.0 - 1e-12
#: [m] arc length follows a path whose pad displacements turn back by at most this much and then go
#: forward again (a small snap-back, e.g. a local instability under a pad's edge), reporting the fold
#: it passed; a path that turns back further folds: the case has no value on the connected path
MAX_FOLD_BACK = 0.5e-3


def fmt_load(load, mode: str) -> str:
    """Pad loads for messages: "[10 mm]" or "[0.5 N]"."""
    if mode == "disp":
        return "[" + ", ".join(f"{v * 1e3:.4g} mm" for v in load) + "]"
    return "[" + ", ".join(f"{v:.4g} N" for v in load) + "]"


@dataclass(frozen=True)
class Fold:
    """The displacement-controlled path folds back near ``load`` [m]: no nearby equilibrium beyond it."""

    load: tuple
    message: str


@dataclass(frozen=True)
class Substep:
    """An accepted substep: the load at its end, its Newton iterations and final residual [N]."""

    load: tuple
    iterations: int
    residual: float
    pad_forces: tuple = ()


@dataclass(frozen=True, eq=False)
class MarchResult:
    """Outcome of ``march``.

    ``point`` and ``load`` are the last accepted state (the target if
    ``reached``); ``reason`` says why not, ``fold`` is set when arc length
    established a fold of the path; ``passed_folds`` are the pad loads of
    the small folds it followed the path through.
    """

    point: Point
    load: np.ndarray
    reached: bool
    reason: str = ""
    fold: Fold | None = None
    substeps: tuple = field(default_factory=tuple)
    n_cutbacks: int = 0
    n_arc_steps: int = 0
    passed_folds: tuple = ()


def substep_of(point: Point, load, it: int, rn: float) -> Substep:
    return Substep(tuple(float(v) for v in load), it, rn,
                   tuple(float(v) for v in point.problem.pad_forces(point.ev)))


def march(start: Point, load0, target, mode: str, opts: NewtonOptions, cap: float, max_cutbacks: int = 12,
          max_substeps: int = 200, arc_after: int | None = None) -> MarchResult:
    """Substeps with cut-back from ``start`` at ``load0`` to ``target`` (see the module docstring).

    ``cap`` bounds the first substep's largest pad load change ([m] or [N]);
    under force control later steps also keep the pad displacement change
    within ``opts.max_step``.
    """
    load0 = np.asarray(load0, float)
    target = np.asarray(target, float)
    delta = target - load0
    span = float(np.abs(delta).max())
    s, ds = 0.0, (1.0 if span == 0 else min(1.0, cap / span))
    point, current, cuts, n_cut, n_arc = start, load0.copy(), 0, 0, 0
    subs: list[Substep] = []
    reason = ""
    i_u0, nf = start.problem.i_u0, start.problem.n_free(mode)
    last_len = None  # length of the last accepted step in the free unknowns [m]
    while s < _END:
        ds = min(ds, 1.0 - s)
        s_new = 1.0 if s + ds >= _END else s + ds
        trial = target.copy() if s_new == 1.0 else load0 + s_new * delta
        res = newton(point, trial, mode, opts)
        if not res.converged:
            reason, cuts, n_cut = res.reason, cuts + 1, n_cut + 1
            log.info("substep to %s rejected (%s); cutting back", fmt_load(trial, mode), res.reason)
            if mode == "disp" and arc_after is not None and cuts == arc_after:
                arc = arc_length(point, load0, delta, s, opts, subs,
                                 ds_len=0.5 * max(last_len or 0.0, 1e-6))
                n_arc += arc.n_steps
                if arc.point is not None:
                    return MarchResult(arc.point, target.copy(), True, "", None, tuple(subs), n_cut, n_arc,
                                       arc.passed)
                reason = f"{reason}; then {arc.reason} at {fmt_load(load0 + arc.lam * delta, mode)}"
                if arc.fold is not None:
                    return MarchResult(point, current, False, reason, arc.fold, tuple(subs), n_cut, n_arc)
            if cuts > max_cutbacks:
                return MarchResult(point, current, False, f"{max_cutbacks} successive cut-backs; last failure: "
                                   f"{reason}", None, tuple(subs), n_cut, n_arc)
            ds *= 0.5
            continue
        du = float(np.abs(res.point.q[i_u0] - point.q[i_u0]).max())
        last_len = float(np.linalg.norm(res.point.q[:nf] - point.q[:nf]))
        point, current, s, cuts = res.point, trial, s_new, 0
        subs.append(substep_of(point, trial, res.iterations, res.residual))
        if len(subs) >= max_substeps and s < _END:
            return MarchResult(point, current, False, f"substep limit ({max_substeps}) reached at "
                               f"{fmt_load(trial, mode)}", None, tuple(subs), n_cut, n_arc)
        if res.iterations <= 5:
            grow = min(2 * ds, cap / span if span else 1.0)
            if mode == "force" and du > 0:
                # less where the finger has softened, so that u0 changes by about max_step at most
                grow = min(grow, ds * opts.max_step / du)
            ds = grow
    return MarchResult(point, current, True, "", None, tuple(subs), n_cut, n_arc)


@dataclass(frozen=True, eq=False)
class _Arc:
    point: Point | None
    lam: float
    n_steps: int
    reason: str = ""
    fold: Fold | None = None
    passed: tuple = ()


def arc_length(start: Point, load0, delta, s0: float, opts: NewtonOptions, subs: list, n_steps_max: int = 40,
               ds_len: float | None = None) -> _Arc:
    """Follow the displacement-controlled path c(λ) = load0 + λ·delta from λ = s0 through a fold.

    λ is an unknown and each step has length ``ds_len`` along the path in the
    space of the free unknowns and λ (Riks–Ramm normal plane). Accepted
    steps are appended to ``subs``. Ends at the first converged point with
    λ >= 1 after landing exactly on λ = 1 by displacement control (on a
    stable state: its free tangent positive definite), or with a ``Fold`` as
    soon as the pad displacements have turned back by more than
    ``MAX_FOLD_BACK`` from the farthest point reached: the path folds there,
    and whatever lies beyond is reached only by a snap, whichever waypoints
    the path was split into (the bound is a displacement, not a fraction of
    the segment). Folds passed on the way (the path turned back by less and
    came forward again) are returned in ``passed``.
    """
    pb = start.problem
    nf = pb.n_free("disp")
    span = float(np.abs(delta).max())
    point, lam, lam_max, t_prev = start, s0, s0, None
    passed, turned = [], False
    ds_len = 1e-6 if ds_len is None else ds_len
    for n_steps in range(n_steps_max):
        Kfc_d = point.K[:nf, nf:] @ delta
        t = np.concatenate([point.factor("disp").solve(-Kfc_d), [1.0]])
        t /= np.linalg.norm(t)
        if t_prev is not None and t @ t_prev < 0:
            t = -t
        step = None
        for _ in range(8):  # step cut-backs
            step = _arc_corrector(point, load0, delta, lam, t, ds_len, opts)
            if step[0] is not None:
                break
            ds_len *= 0.5
        new, lam_new, it, rn, why = step
        if new is None:
            return _Arc(None, lam, n_steps, f"arc-length step failed ({why or 'no convergence'})")
        log.info("arc length: λ %.6f → %.6f in %d iterations", lam, lam_new, it)
        if lam_new >= 1.0:
            # land on λ = 1 by displacement control from the nearer end
            # unguarded: the landing starts beyond the critical point it passed
            for p in (new, point):
                res = newton(p, load0 + delta, "disp", replace(opts, inertia_guard=False))
                if res.converged and res.point.n_negative("disp") in (0, None):
                    subs.append(substep_of(res.point, load0 + delta, res.iterations, res.residual))
                    return _Arc(res.point, 1.0, n_steps + 1, passed=tuple(passed))
            return _Arc(None, lam, n_steps + 1, "could not land on a stable state at the waypoint after the "
                        "arc-length steps")
        if lam_new < lam_max and not turned:
            turned = True
            passed.append(tuple(float(v) for v in load0 + lam_max * delta))
        elif lam_new > lam_max:
            turned = False
        if (lam_max - lam_new) * span > MAX_FOLD_BACK:
            at = load0 + lam_max * delta
            msg = (f"the displacement-controlled path folds back (snap-back) near {fmt_load(at, 'disp')}: "
                   "no nearby equilibrium beyond it")
            return _Arc(None, lam, n_steps + 1, msg, Fold(tuple(float(v) for v in at), msg))
        lam_max = max(lam_max, lam_new)
        point, lam, t_prev = new, lam_new, t
        subs.append(substep_of(point, load0 + lam * delta, it, rn))
        if it <= 5:
            ds_len *= 1.5
    return _Arc(None, lam, n_steps_max, f"arc-length limit of {n_steps_max} steps")


def _arc_corrector(point: Point, load0, delta, lam, t, ds_len, opts):
    """One arc-length step: (Point, λ, iterations, residual, "") or (None, λ, it, residual, reason)."""
    pb = point.problem
    nf, i_u0 = pb.n_free("disp"), pb.i_u0
    x = np.concatenate([point.q[:nf], [lam]]) + ds_len * t
    rn = float("nan")
    for it in range(1, opts.max_iter + 1):
        q = point.q.copy()
        q[:nf] = x[:nf]
        q[i_u0] = load0 + x[-1] * delta
        ev = pb.evaluate(q)
        if ev is None:
            return None, lam, it, rn, "element inversion"
        r = pb.residual(ev, "disp")
        rn = float(np.linalg.norm(r))
        if not np.isfinite(rn):
            return None, lam, it, rn, "non-finite residual"
        trial = Point(pb, ev)
        if pb.converged(rn, ev, opts.rtol, opts.atol):
            return trial, float(x[-1]), it, rn, ""
        K = trial.K
        sol = trial.factor("disp").solve(np.column_stack([-r, -(K[:nf, nf:] @ delta)]))
        a, bb = sol[:, 0], sol[:, 1]
        # stay on the normal plane through the predictor: t·δx = 0
        dlam = -(t[:nf] @ a) / (t[:nf] @ bb + t[-1])
        x[:nf] += a + dlam * bb
        x[-1] += dlam
    return None, lam, opts.max_iter, rn, "no convergence"
