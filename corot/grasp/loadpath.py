"""The load path of a beam-model grasp: close the gripper on the held object, release it, pull it out.

1. **close**: both bases travel towards the centre line by ``stroke`` (displacement control, in
   ``n_close`` increments, halved on a failure); the object is held at its start pose meanwhile (its
   reaction is the load that held it);
2. **release**: the pose becomes unknown and the load that held it is handed over to the external
   load (the case's ``load_N``, e.g. its weight) in steps: a frictionless object squeezed along the
   fingers slides as the hold is let go, and where it finds no equilibrium it is not held (the message
   says so). A frictionless cylinder keeps its rotation held: nothing determines it;
3. **pull** (optional): the object's c_y is driven out of the gripper (+y) in steps, c_x and θ free,
   the pull force is the reaction on c_y. The pull-out force is the largest force held on that path:
   the path stops once the force has fallen ``drop`` below its peak (past slip), and the states after
   the peak are flagged past slip.

Every equilibrium is Newton (:class:`corot.grasp.system.GraspSystem`) with Uzawa augmentations
λ_N ← p until the largest penetration is at most ``gap_tol``; then the contact history advances.
The penalty is ε_N = ε_T = κ E b / h_front (the finger's depth modulus over its front-beam
thickness); with the augmentations the answer does not depend on κ (tests/test_beam_grasp.py).
"""

from __future__ import annotations

import functools
import logging
import math
import time
from dataclasses import dataclass

import numpy as np

from geometry.obstacles import Cylinder, Pose, spatial_gap

from ..assembly import SingularTangent
from ..spec import DEFAULT, BeamSpec, build_model
from .face import contact_face
from .law import BeamContactLaw, ContactHistory
from .results import BeamGraspResult, FingerContact, PullPath, finger_contact, mirrored
from .system import GraspSystem, make_part

__all__ = ["BeamGraspControls", "BeamGraspCase", "BeamPushResult", "build_system", "solve_beam_grasp",
           "solve_beam_push", "equilibrium", "first_touch", "mirror_symmetric"]

log = logging.getLogger(__name__)


#: a Newton solve whose residual stalls (four iterations without halving) below this fraction of the
#: contact force is accepted: a contact point flips in and out at the edge of the contact (the penalty's
#: kink), most often where the object is held softly (a frictionless release along the fingers)
STALL_TOL = 1e-7


@dataclass(frozen=True)
class BeamGraspControls:
    """Settings of a beam-model grasp.

    kappa : penalty factor, ε_N = ε_T = κ E b / h_front [-]
    max_uzawa : augmentations per equilibrium (0: pure penalty)
    gap_tol : largest penetration accepted [m] (None: 1e-3 h_front)
    n_gp, n_tip : Gauss points per front element, points on the rounded tip
    n_close : closing increments; pull_step_m, max_pull_m : first pull step and the longest pull [m]
    drop : fall of the pull force below its peak that ends the pull [-] (the object leaves the fingers)
    rtol, atol : Newton stops at ‖r‖ <= atol + rtol·(Σ|contact force| + |load|) [N]
    max_iter, max_cutbacks : Newton iterations per equilibrium, halvings of a step
    spec : the beam model (corot.BeamSpec; None: the packaged default, corot.DEFAULT_SPEC)
    """

    kappa: float = 1.0
    max_uzawa: int = 6
    gap_tol: float | None = None
    n_gp: int = 3
    n_tip: int = 4
    n_close: int = 3
    pull_step_m: float = 0.5e-3
    max_pull_m: float = 30e-3
    drop: float = 0.5
    rtol: float = 1e-9
    atol: float = 1e-10
    max_iter: int = 16
    max_cutbacks: int = 8
    spec: BeamSpec | None = None

    def __post_init__(self) -> None:
        for name, unit in (("kappa", "-"), ("pull_step_m", "m"), ("max_pull_m", "m"), ("drop", "-"),
                           ("rtol", "-"), ("atol", "N")):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise ValueError(f"controls {name} must be a positive number ({unit}), got {v!r}")
        if self.gap_tol is not None and not (math.isfinite(self.gap_tol) and self.gap_tol > 0):
            raise ValueError(f"controls gap_tol must be a positive length in m, got {self.gap_tol!r}")
        for name in ("max_uzawa", "n_gp", "n_tip", "n_close", "max_iter", "max_cutbacks"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < (0 if name in ("max_uzawa", "n_tip",
                                                                                   "max_cutbacks") else 1):
                raise ValueError(f"controls {name} must be a whole number (count), got {v!r}")


@dataclass(frozen=True)
class BeamGraspCase:
    """One grasp: each base's travel ``stroke_m`` [m], the object's start ``pose`` in the gripper's world
    frame (held there while closing), friction ``mu_f`` [-], the external load on the object after release
    ``load_N`` (F_x [N], F_y [N], M [N·m], at its body origin: e.g. (0, −m g, 0)), and whether to ``pull``."""

    stroke_m: float
    pose: Pose
    mu_f: float = 0.0
    load_N: tuple = (0.0, 0.0, 0.0)
    pull: bool = True

    def __post_init__(self) -> None:
        s = self.stroke_m
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not (math.isfinite(s) and s >= 0):
            raise ValueError(f"case stroke_m must be a length >= 0 in m, got {s!r}")
        if not isinstance(self.pose, Pose):
            raise ValueError(f"case pose must be a geometry.obstacles.Pose, got {type(self.pose).__name__}")
        if isinstance(self.mu_f, bool) or not (math.isfinite(self.mu_f) and self.mu_f >= 0):
            raise ValueError(f"case mu_f must be a friction coefficient >= 0 (-), got {self.mu_f!r}")
        load = np.asarray(self.load_N, float).ravel()
        if load.shape != (3,) or not np.all(np.isfinite(load)):
            raise ValueError(f"case load_N must be 3 finite numbers (N, N, N·m), got {self.load_N!r}")
        object.__setattr__(self, "load_N", tuple(load.tolist()))


@functools.lru_cache(maxsize=16)
def _part(side: str, design, spec: BeamSpec, n_gp: int, n_tip: int):
    model = build_model(design, spec)
    return make_part(side, model, contact_face(model, design, n_gp, n_tip))


def build_system(gripper, obstacle, mu_f: float, controls: BeamGraspControls, design=None, face=None,
                 mirror: bool = False):
    """The :class:`GraspSystem` of ``gripper`` (a geometry.gripper.Gripper), or of one finger of ``design`` in
    its own frame when ``gripper`` is None (its contact points ``face``, default :func:`contact_face`), with
    the law's penalty ε_N [N/m²] and the gap tolerance [m]."""
    spec = DEFAULT if controls.spec is None else controls.spec
    if gripper is None:
        sides, designs = ("single",), (design,)
    else:
        sides = ("right",) if mirror else ("right", "left")
        designs = tuple(gripper.design(s) for s in sides)
    parts = [_part(s, d, spec, controls.n_gp, controls.n_tip) for s, d in zip(sides, designs)]
    if face is not None:
        if gripper is not None:
            raise ValueError("a face of one's own is for one finger (gripper None)")
        parts = [make_part("single", parts[0].model, face)]
    d0 = designs[0]
    eps = controls.kappa * d0.E * d0.b / d0.h_front
    law = BeamContactLaw(eps_N=eps, eps_T=eps, mu_f=float(mu_f))
    gap_tol = 1e-3 * d0.h_front if controls.gap_tol is None else controls.gap_tol
    return GraspSystem(parts, gripper, obstacle, law, mirror=mirror), eps, gap_tol


@dataclass
class _State:
    us: list
    q: np.ndarray
    hists: list
    ev: object = None


def _newton(sysm: GraspSystem, st: _State, stroke, load, q_free, ctl: BeamGraspControls, count):
    """Newton from ``st`` (its histories held): (us, q, evaluation, iterations) or the reason it failed.

    An iteration is counted in ``count`` whether the solve converges or not. A solve whose residual has
    not halved in four iterations is given up (an active set or a stick/slip state cycling) and the step
    cut, unless the residual is below :data:`STALL_TOL` of the contact force."""
    us, q = [u.copy() for u in st.us], st.q.copy()
    ev = sysm.evaluate(us, q, stroke, st.hists, load)
    rn0, norms = None, []
    for it in range(1, ctl.max_iter + 1):
        count.iters += 1
        rn = sysm.residual_norm(ev, q_free)
        norms.append(rn)
        if not math.isfinite(rn):
            return f"non-finite residual in Newton iteration {it} (an element inverted?)"
        scale = sum(float((p.face.w[:, None] * np.abs(t.t)).sum()) for p, t in zip(sysm.parts, ev.tractions))
        tol_scale = scale + float(np.abs(load).sum())
        if rn <= ctl.atol + ctl.rtol * tol_scale:
            return us, q, ev, it
        rn0 = rn if rn0 is None else rn0
        if it >= 8 and rn > 1e3 * rn0:
            return f"Newton diverging: residual {rn:.3e} N in iteration {it}"
        if it >= 8 and rn > 0.5 * norms[-5]:
            if rn <= STALL_TOL * tol_scale:  # a contact point flipping at its threshold: equilibrium to 1e-7
                return us, q, ev, it
            return f"Newton stalled: residual {rn:.3e} N in iteration {it}"
        try:
            dus, dq = sysm.correction(ev, q_free)
        except SingularTangent as exc:
            return str(exc)
        for _ in range(6):  # a correction that more than doubles the residual is halved
            t_us = [u + du for u, du in zip(us, dus)]
            t_q = q + dq
            t_ev = sysm.evaluate(t_us, t_q, stroke, st.hists, load)
            if sysm.residual_norm(t_ev, q_free) <= 2.0 * rn:
                break
            dus, dq = [0.5 * du for du in dus], 0.5 * dq
        us, q, ev = t_us, t_q, t_ev
    return f"Newton did not converge in {ctl.max_iter} iterations (residual {rn:.3e} N)"


def equilibrium(sysm: GraspSystem, st: _State, stroke, load, q_free, ctl, gap_tol, count):
    """Newton with Uzawa augmentations from ``st``: (new _State with advanced history, iterations,
    augmentations) or the reason it failed."""
    trial, its = st, 0
    for k in range(ctl.max_uzawa + 1):
        out = _newton(sysm, trial, stroke, load, q_free, ctl, count)
        if isinstance(out, str):
            return out
        us, q, ev, it = out
        its += it
        pen = max(float(max(0.0, -t.g[t.active].min())) if t.active.any() else 0.0 for t in ev.tractions)
        if pen <= gap_tol or k == ctl.max_uzawa:
            break
        trial = _State(us, q, [h.augmented(t.p) for h, t in zip(trial.hists, ev.tractions)])
    hists = [h.advanced(t, xi, ctl.max_uzawa > 0) for h, t, xi in zip(trial.hists, ev.tractions, ev.xi)]
    return _State(us, q, hists, ev), its, k


def _start(sysm: GraspSystem, q0: np.ndarray, stroke: float) -> _State:
    us = [np.zeros(p.model.n_dof) for p in sysm.parts]
    ev = sysm.evaluate(us, q0, stroke, [ContactHistory.start(np.zeros((p.face.n, 2))) for p in sysm.parts],
                       np.zeros(3), tangent=False)
    return _State(us, q0.copy(), [ContactHistory.start(xi) for xi in ev.xi])


class _Counter:
    def __init__(self):
        self.iters = self.uzawa = 0

    def add(self, out):
        self.uzawa += out[2]
        return out[0]


def _march(sysm, st, path, q_free, ctl, gap_tol, count, what: str, s0: float = 0.0):
    """Follow ``path(s)`` -> (stroke, q, load) for s from ``s0`` to 1 in ``ctl.n_close`` steps, halved on a
    failure, each step started from the secant predictor of the last: the final _State or the reason."""
    s, h, cuts, prev = s0, 0.25 * (1.0 - s0) / ctl.n_close, 0, None  # a gentle first contact
    while s < 1.0 - 1e-12:
        s_new = min(1.0, s + h)
        stroke, q, load = path(s_new)
        us, q_pred = st.us, np.where(q_free, st.q, q)
        if prev is not None:  # the secant predictor: the last step's change, scaled to this one
            a = (s_new - s) / (s - prev[0])
            us = [u + a * (u - up) for u, up in zip(st.us, prev[1])]
            q_pred = np.where(q_free, st.q + a * (st.q - prev[2]), q)
        out = equilibrium(sysm, _State(us, q_pred, st.hists), stroke, load, q_free, ctl, gap_tol, count)
        if isinstance(out, str):
            cuts += 1
            if cuts > ctl.max_cutbacks:
                return f"{what} stopped at {s:.4g} of the way after {ctl.max_cutbacks} halvings: {out}"
            h, prev = 0.5 * h, None
            continue
        prev = (s, st.us, st.q)
        st, s, cuts = count.add(out), s_new, 0
        h = min(2 * h, (1.0 - s0) / ctl.n_close) if out[1] <= 6 * (out[2] + 1) else h
    return st


def first_touch(sysm: GraspSystem, q: np.ndarray, stroke: float) -> float:
    """The fraction of ``stroke`` [m] at which the undeformed faces first reach the object at pose ``q``, a
    little before (the closing starts there): 0 if they touch at once, 1 if they never do."""
    R, c = Pose((0.0, 0.0), q[2]).R, np.asarray(q[:2])

    def gap(st):
        g = np.inf
        for k, part in enumerate(sysm.parts):
            sig, bx = sysm.placement(k, st)
            x = part.face.X.copy()
            x[:, 0] = sig * x[:, 0] + bx
            g = min(g, float(sysm.obstacle.body_gap((x - c) @ R)[0].min()))
        return g

    g0, g1 = gap(0.0), gap(stroke)
    if g0 <= 0 or stroke == 0:
        return 0.0
    if g1 > 0:
        return 1.0
    lo, hi = 0.0, 1.0
    for _ in range(30):  # bisection on the gap, monotone in the stroke
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if gap(mid * stroke) > 0 else (lo, mid)
    return max(0.0, lo - 0.02 * (1.0 - lo))


def _contacts(sysm: GraspSystem, st: _State, stroke: float) -> tuple:
    R = Pose((0.0, 0.0), st.q[2]).R
    return tuple(finger_contact(p.side, sysm.placement(k, stroke)[0], p.face, st.ev.tractions[k], st.ev.x[k], R)
                 for k, p in enumerate(sysm.parts))


def _pull(sysm, st, stroke, ctl, gap_tol, count, free):
    """The displacement-controlled pull from the grasp ``st``: (PullPath, pull-out [N] or None, message).

    Steps grow to 4 pull steps while the force changes by less than 5 % of its peak per step; once the
    object is out (the force fell by ``drop`` below its peak, or no contact is left) the steps on both
    sides of the peak are solved again in 8 steps each, from the state before it, so that the peak is
    resolved to an eighth of the step that passed it."""
    q_free = free & np.array([True, False, True])
    path = [(0.0, float(-st.ev.f_q[1]), _n_stick(st), st)]
    y0, h, cuts, prev = st.q[1], ctl.pull_step_m, 0, None
    while path[-1][0] < ctl.max_pull_m - 1e-12:
        y, st = path[-1][0], path[-1][3]
        out = _pull_step(sysm, st, prev, y0, y, min(ctl.max_pull_m, y + h), stroke, q_free, ctl, gap_tol, count)
        if isinstance(out, str):
            cuts += 1
            if cuts > ctl.max_cutbacks:
                return _pull_result(path, f"the pull stopped at {y * 1e3:.4g} mm: {out}", ended=False)
            h, prev = 0.5 * h, None
            continue
        prev, cuts = (y, st.us, st.q), 0
        path.append(_pull_record(count, out, y + h if y + h < ctl.max_pull_m else ctl.max_pull_m))
        force = [f for _, f, _, _ in path]
        peak = int(np.argmax(force))
        if (force[peak] > 0 and force[-1] < (1.0 - ctl.drop) * force[peak]) or not any(
                t.active.any() for t in path[-1][3].ev.tractions):
            return _pull_result(_refined(sysm, path, peak, y0, stroke, q_free, ctl, gap_tol, count), "", ended=True)
        change = abs(force[-1] - force[-2]) / max(abs(force[peak]), 1e-12)
        grow = 1.5 if out[1] <= 5 * (out[2] + 1) else 1.0
        h = float(np.clip(h * min(grow, 0.05 / max(change, 1e-12)), 0.5 * ctl.pull_step_m, 4 * ctl.pull_step_m))
    msg = f"no pull-out within the longest pull, {ctl.max_pull_m * 1e3:.4g} mm: the force was still rising"
    return _pull_result(path, msg, ended=False)


def _pull_step(sysm, st, prev, y0, y, y_new, stroke, q_free, ctl, gap_tol, count):
    """One pull step from travel y to y_new [m] (the secant predictor of ``prev``): equilibrium's output."""
    us, q = st.us, st.q.copy()
    if prev is not None:
        a = (y_new - y) / (y - prev[0])
        us, q = [u + a * (u - up) for u, up in zip(st.us, prev[1])], st.q + a * (st.q - prev[2])
    q[1] = y0 + y_new
    return equilibrium(sysm, _State(us, q, st.hists), stroke, np.zeros(3), q_free, ctl, gap_tol, count)


def _pull_record(count, out, y):
    st = count.add(out)
    return (y, float(-st.ev.f_q[1]), _n_stick(st), st)  # the reaction on the held c_y: the pull [N]


def _refined(sysm, path, peak, y0, stroke, q_free, ctl, gap_tol, count):
    """``path`` with the steps on both sides of its ``peak`` solved again in 8 steps each (a failure keeps
    the coarse steps)."""
    if peak == 0 or peak == len(path) - 1:
        return path
    y_a, y_b = path[peak - 1][0], path[peak + 1][0]
    fine, st, prev = [], path[peak - 1][3], None
    for y_new in np.linspace(y_a, y_b, 17)[1:-1]:
        y = fine[-1][0] if fine else y_a
        out = _pull_step(sysm, st, prev, y0, y, float(y_new), stroke, q_free, ctl, gap_tol, count)
        if isinstance(out, str):
            return path
        prev = (y, st.us, st.q)
        fine.append(_pull_record(count, out, float(y_new)))
        st = fine[-1][3]
    return path[:peak] + fine + path[peak + 1:]


def _n_stick(st: _State) -> int:
    return int(sum(int(t.stick.sum()) for t in st.ev.tractions))


def _pull_result(path, msg, ended: bool):
    travel, force = [p[0] for p in path], [p[1] for p in path]
    peak = int(np.argmax(force))
    past = tuple(k > peak for k in range(len(path)))
    pp = PullPath(travel_m=tuple(travel), force_N=tuple(force), n_stick=tuple(p[2] for p in path), past_slip=past)
    if ended and peak > 0:
        return pp, force[peak], (f"pulled out at {travel[peak] * 1e3:.4g} mm of travel; past it the force "
                                 f"fell below the peak (slip)")
    if ended:
        return pp, None, "no load held: the pull force fell from the start (the object slides out)"
    return pp, None, msg or "the pull did not reach a peak"


def mirror_symmetric(gripper, obstacle, case: BeamGraspCase) -> bool:
    """True when the grasp is its own mirror image about the gripper's centre line x = 0: the same design on
    both sides, the object's outline symmetric about x = 0 at its pose (checked on a ring of points about
    it), no sideways load or moment."""
    if gripper.left != gripper.right or case.load_N[0] != 0.0 or case.load_N[2] != 0.0:
        return False
    c = np.asarray(case.pose.c)
    a = np.linspace(0.0, 2 * np.pi, 48, endpoint=False)
    r = np.outer([2e-3, 1e-2, 3e-2], np.ones(len(a))).ravel()
    P = c + np.column_stack([r * np.cos(np.tile(a, 3)), r * np.sin(np.tile(a, 3))])
    M = P * np.array([-1.0, 1.0])
    g = spatial_gap(obstacle, case.pose, P)[0]
    gm = spatial_gap(obstacle, case.pose, M)[0]
    return bool(np.allclose(g, gm, rtol=0.0, atol=1e-12))


def solve_beam_grasp(gripper, obstacle, case: BeamGraspCase, controls: BeamGraspControls | None = None,
                     symmetry: bool = True) -> BeamGraspResult:
    """A grasp in the beam model: the two fingers of ``gripper`` (geometry.gripper.Gripper) close by
    ``case.stroke_m`` on ``obstacle`` (a geometry.obstacles shape) held at ``case.pose``, release it under
    ``case.load_N`` and, with ``case.pull``, pull it out along +y (module docstring). A mirror-symmetric
    grasp (:func:`mirror_symmetric`) is solved on the right finger alone unless ``symmetry`` is False.

    Returns a :class:`BeamGraspResult`; ``converged=False`` with a message saying where and why."""
    t0 = time.perf_counter()
    ctl = BeamGraspControls() if controls is None else controls
    mirror = symmetry and mirror_symmetric(gripper, obstacle, case)
    sysm, eps, gap_tol = build_system(gripper, obstacle, case.mu_f, ctl, mirror=mirror)
    q0 = np.array([*case.pose.c, case.pose.theta])
    count = _Counter()
    s0 = first_touch(sysm, q0, case.stroke_m)
    free = np.array([not mirror, True, not (mirror or (isinstance(obstacle, Cylinder) and case.mu_f == 0.0))])
    hold, pull, pull_out, pull_msg = (math.nan,) * 3, None, None, "no pull asked"
    if s0 >= 1.0:
        return _failed(case, eps, ctl, gap_tol, f"the fingers do not reach the object within the stroke "
                       f"{case.stroke_m * 1e3:.4g} mm", hold, count, t0)
    st = _march(sysm, _start(sysm, q0, s0 * case.stroke_m), lambda s: (s * case.stroke_m, q0, np.zeros(3)),
                np.zeros(3, bool), ctl, gap_tol, count, "closing", s0)
    if not isinstance(st, str):
        hold = tuple(float(v) for v in -st.ev.f_q)
        # the release: the holding load handed over to the case's load, the pose free
        held, load = np.where(free, -st.ev.f_q, 0.0), np.asarray(case.load_N)
        st = _march(sysm, st, lambda s: (case.stroke_m, q0, (1.0 - s) * held + s * load), free, ctl, gap_tol,
                    count, "the release (the object not held: it slides in the grasp, no equilibrium)")
    if isinstance(st, str):
        return _failed(case, eps, ctl, gap_tol, st, hold, count, t0)
    if case.pull:
        pull, pull_out, pull_msg = _pull(sysm, st, case.stroke_m, ctl, gap_tol, count, free)
    fingers = _contacts(sysm, st, case.stroke_m)
    if mirror:
        fingers = (fingers[0], mirrored(fingers[0]))
    grip = 0.5 * sum(abs(f.force_world_N[0]) for f in fingers)
    return BeamGraspResult(converged=True, message="", stroke_m=case.stroke_m, mu_f=case.mu_f, eps_N=eps,
                           kappa=ctl.kappa, gap_tol=gap_tol, fingers=fingers, pose=tuple(st.q.tolist()),
                           grip_force_N=grip, hold_N=hold, pull=pull, pull_out_N=pull_out, pull_message=pull_msg,
                           n_iter=count.iters, n_uzawa=count.uzawa, wall_time_s=time.perf_counter() - t0)


def _failed(case, eps, ctl, gap_tol, message, hold, count, t0) -> BeamGraspResult:
    return BeamGraspResult(converged=False, message=message, stroke_m=case.stroke_m, mu_f=case.mu_f, eps_N=eps,
                           kappa=ctl.kappa, gap_tol=gap_tol, fingers=(), pose=(math.nan,) * 3, grip_force_N=None,
                           hold_N=hold, pull=None, pull_out_N=None, pull_message="the grasp did not converge",
                           n_iter=count.iters, n_uzawa=count.uzawa, wall_time_s=time.perf_counter() - t0)


@dataclass(frozen=True)
class BeamPushResult:
    """One finger met by an object moved along a prescribed path (the continuum reference's
    ``reference_fem.contact.solve_grasp`` in the beam model): a FingerContact and the finger's displacements
    u (n_dof,) [m, rad] per waypoint reached."""

    contacts: tuple
    converged: bool
    message: str
    eps_N: float
    u: tuple
    n_iter: int
    n_uzawa: int
    wall_time_s: float


def solve_beam_push(design, obstacle, pose0: Pose, waypoints, mu_f: float = 0.0,
                    controls: BeamGraspControls | None = None, face=None) -> BeamPushResult:
    """Move ``obstacle`` from ``pose0`` (in the finger's frame) through ``waypoints`` (n_way, 3): offsets
    (dx [m], dy [m], dθ [rad]) from ``pose0``, each reached in ``controls.n_close`` steps (halved on a
    failure), against one beam finger of ``design`` (its contact points ``face``, default :func:`contact_face`)."""
    t0 = time.perf_counter()
    ctl = BeamGraspControls() if controls is None else controls
    w = np.atleast_2d(np.asarray(waypoints, float))
    if w.shape[1] == 2:
        w = np.column_stack([w, np.zeros(len(w))])
    sysm, eps, gap_tol = build_system(None, obstacle, mu_f, ctl, design=design, face=face)
    q0 = np.array([*pose0.c, pose0.theta])
    st, here, count, contacts, states = _start(sysm, q0, 0.0), np.zeros(3), _Counter(), [], []
    held = np.zeros(3, bool)
    for j, target in enumerate(w):
        a = here.copy()
        out = _march(sysm, st, lambda s, a=a, b=target: (0.0, q0 + a + s * (b - a), np.zeros(3)), held, ctl,
                     gap_tol, count, f"waypoint {j + 1}")
        if isinstance(out, str):
            return BeamPushResult(tuple(contacts), False, out, eps, tuple(states), count.iters, count.uzawa,
                                  time.perf_counter() - t0)
        st, here = out, target
        contacts.append(_contacts(sysm, st, 0.0)[0])
        states.append(st.us[0].copy())
    return BeamPushResult(tuple(contacts), True, "", eps, tuple(states), count.iters, count.uzawa,
                          time.perf_counter() - t0)
