"""The gripper's load path: close by the strokes, then pull (or release the support under the weight).

Each phase marches a scalar control λ (the stroke [m], the pull travel [m], the weight's load factor [-]) in
substeps with cut-back and a secant predictor (the last substep's increment of every unknown per unit λ),
as ``grasp._march`` does for one finger. The phases and their stopping rules are described in
``gripper``; this module keeps the log (:class:`PathLog`) that ``gripper_results`` turns into a result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Controls", "PathLog", "march"]


@dataclass
class Controls:
    """What a substep prescribes: the stroke [m], the object's generalized coordinates p = (s_a, s_⊥, φ) (the held
    ones are targets), the indices of the free ones, and the external load (F_x, F_y, M) on the object [N, N m]."""

    stroke: float
    p: np.ndarray
    free: tuple
    F_ext: np.ndarray


@dataclass
class PathLog:
    """What the march produced: every converged substep, the waypoints (with fields), why it stopped, the pull."""

    steps: list = field(default_factory=list)
    ways: list = field(default_factory=list)
    message: str = ""
    closed: bool = False
    pull: dict = field(default_factory=dict)
    weight: dict = field(default_factory=dict)
    keep: bool = True


@dataclass
class _State:
    us: list
    p: np.ndarray
    states: list
    lam: float = 0.0
    rate: tuple | None = None


def _controls(solver, stroke, p, free, weight=0.0, extra=None):
    """Controls with ``weight`` [N] along −y and an ``extra`` generalized load (F_x, F_y, M) on the object."""
    F_ext = np.array([0.0, -weight, 0.0])
    if extra is not None:
        F_ext = F_ext + extra
    return Controls(stroke=stroke, p=np.asarray(p, float), free=tuple(free), F_ext=F_ext)


def _advance(solver, st: _State, lam_to: float, make, h: float, hmax: float, on_step, log: PathLog, phase: str,
             max_cut: int):
    """March ``st`` from st.lam to ``lam_to``; ``make(lam, p)`` gives the controls, ``on_step`` may stop the march
    (a reason string). Returns (h, '' | stop reason | failure message starting with 'failed')."""
    cuts = 0
    while st.lam < lam_to - 1e-15 * max(1.0, abs(lam_to)):
        lam_new = min(lam_to, st.lam + h)
        dl = lam_new - st.lam
        us0, p0 = st.us, st.p.copy()
        if st.rate is not None:
            us0 = [u + r * dl for u, r in zip(st.us, st.rate[0])]
            p0 = st.p + st.rate[1] * dl
        ctl = make(lam_new, p0)
        p0 = np.where(np.isin(np.arange(3), ctl.free), p0, ctl.p)
        out = solver.substep(us0, p0, ctl, st.states)
        if isinstance(out, str):
            cuts += 1
            if cuts > max_cut:
                return h, f"failed: {phase} from {_fmt(phase, st.lam)} to {_fmt(phase, lam_new)}: {out}"
            h *= 0.5
            st.rate = None
            continue
        us, p, outs, r_o, new, its, n_aug = out
        st.rate = ([(u - v) / dl for u, v in zip(us, st.us)], (p - st.p) / dl)
        st.us, st.p, st.states, st.lam = us, p, new, lam_new
        log.steps.append(dict(phase=phase, lam=lam_new, stroke=ctl.stroke, p=p.copy(), q=solver.q_of(p),
                              r_o=r_o.copy(), free=ctl.free, its=its, pts=[o[2] for o in outs], us=us))
        cuts = 0
        if its <= 8 * (n_aug + 1):  # as grasp._march
            h = min(2 * h, hmax)
        stop = on_step(log.steps[-1]) if on_step is not None else None
        if stop:
            return h, stop
    return h, ""


def _fmt(phase: str, lam: float) -> str:
    return f"{lam:.4g} of the weight" if phase == "weight" else f"{lam * 1e3:.4g} mm"


def _waypoint(log: PathLog, keep: bool) -> None:
    log.ways.append(dict(log.steps[-1]))


def _close(solver, st: _State, log: PathLog, keep: bool) -> str:
    opts = solver.options.grasp
    released = {"on": len(solver.fingers) == 0}

    def make(lam, p):
        return _controls(solver, lam, p, solver.free_after_touch("close") if released["on"] else ())

    def on_step(step):
        if not released["on"] and all(bool(np.any(pt.touch)) for pt in step["pts"]):
            released["on"] = True
        return None

    h = opts.max_step / 8
    for stroke in solver.setup.strokes_m:
        h, why = _advance(solver, st, stroke, make, h, opts.max_step, on_step, log, "close", opts.max_cutbacks)
        if why:
            return f"closing stopped at stroke {st.lam * 1e3:.4g} mm: {why[8:]}"
        _waypoint(log, keep)
    if not released["on"] and len(solver.fingers) > 1:
        return "closing reached the last stroke without every finger touching the object"
    log.closed = True
    return ""


def _pull(solver, st: _State, log: PathLog, keep: bool) -> str:
    """Displacement-controlled pull along a; its reaction P = aᵀ r_o[:2] (module ``gripper``)."""
    setup, opts = solver.setup, solver.options
    free = solver.free_after_touch()
    base_p = st.p.copy()
    stroke = setup.strokes_m[-1]
    track = {"max": -math.inf, "at": 0.0, "slip_run": 0, "slipped": "", "start": None}
    a = solver.A[:, 0]

    def make(lam, p):
        target = base_p.copy()
        target[0] = base_p[0] + lam
        target[list(free)] = p[list(free)]
        return _controls(solver, stroke, target, free, weight=setup.weight_N)

    def on_step(step):
        P = float(a @ step["r_o"])
        if track["start"] is None:
            track["start"] = P
        if P > track["max"]:
            track["max"], track["at"] = P, step["lam"]
        gross = setup.mu_f > 0 and all(pt.touch.any() and not np.any(pt.stick & pt.touch) for pt in step["pts"])
        track["slip_run"] = track["slip_run"] + 1 if gross else 0
        if track["slip_run"] >= 2:
            track["slipped"] = "every touching point of every finger slips (gross slip)"
        elif P < (1 - opts.slip_drop) * track["max"] and track["max"] > 0:
            track["slipped"] = f"the pull force fell {100 * opts.slip_drop:g} % below its largest value"
        return "slip" if track["slipped"] else None

    st.rate, st.lam = None, 0.0
    h = opts.pull_step_m / 4
    n_rec = max(1, int(math.ceil(setup.pull_m / opts.pull_record_m - 1e-9)))
    why = ""
    for k in range(1, n_rec + 1):
        target = min(setup.pull_m, k * opts.pull_record_m)
        h, why = _advance(solver, st, target, make, h, opts.pull_step_m, on_step, log, "pull",
                          opts.grasp.max_cutbacks)
        if why == "slip" or not why:
            _waypoint(log, keep)
        if why:
            break
    log.pull = dict(max_N=track["max"] if math.isfinite(track["max"]) else None, at_m=track["at"],
                    travel_m=st.lam, slipped=track["slipped"], failed=why[8:] if why.startswith("failed") else "")
    if why.startswith("failed"):
        return f"pull stopped at {st.lam * 1e3:.4g} mm: {why[8:]}"
    return ""


def _weight(solver, st: _State, log: PathLog, keep: bool) -> str:
    """Lift: the support released (s_a free; its reaction P = r_o, ramped to zero) and the weight ramped on."""
    R = np.asarray(log.steps[-1]["r_o"], float).copy() if log.steps else np.zeros(3)
    free = tuple(sorted(set((0,) + solver.free_after_touch())))
    st.rate, st.lam = None, 0.0
    W = solver.setup.weight_N

    def make(lam, p):
        return _controls(solver, solver.setup.strokes_m[-1], p, free, weight=lam * W, extra=(1.0 - lam) * R)

    h, why = _advance(solver, st, 1.0, make, 1.0 / solver.options.weight_steps, 1.0, None, log, "weight",
                      solver.options.grasp.max_cutbacks)
    log.weight = dict(held=not why, factor=st.lam)
    if why:
        return f"the grip does not hold the weight {solver.setup.weight_N:.4g} N: {why[8:]}"
    _waypoint(log, keep)
    return ""


def march(solver, keep_fields: bool = True) -> PathLog:
    """Close, then pull or release under the weight (``gripper``); a :class:`PathLog`."""
    log = PathLog(keep=keep_fields)
    us, p, states = solver.initial()
    st = _State(us=us, p=p, states=states)
    log.message = _close(solver, st, log, keep_fields)
    if log.message or len(solver.fingers) == 0:
        return log
    if solver.setup.weight_N > 0 and len(solver.fingers) > 1:
        log.message = _weight(solver, st, log, keep_fields)
    if solver.setup.pull_m > 0 and not log.message:
        log.message = _pull(solver, st, log, keep_fields)
    return log
