"""The steps of a beam-model grasp's path: Newton with Uzawa augmentations, marching along a path, one finger.

Every equilibrium (:func:`equilibrium`) is Newton on a :class:`corot.grasp.system.GraspSystem` with Uzawa
augmentations λ_N ← p until the largest penetration is at most ``gap_tol``; then the contact history
advances. :func:`march` follows a path of strokes, poses and loads in steps (halved on a failure, secant
predictors); :func:`first_touch` finds the stroke at which the faces reach the object. The penalty is
ε_N = ε_T = κ E b / h_front (the finger's modulus times depth over its front-beam thickness); with the
augmentations the answer does not depend on κ (tests/test_beam_grasp.py).

:func:`solve_beam_push` is one finger against an object moved along a prescribed path (the continuum
reference's ``reference_fem.contact.solve_grasp``); the two-finger grasp is :mod:`corot.grasp.gripper`.
"""

from __future__ import annotations

import functools
import logging
import math
import time
from dataclasses import dataclass

import numpy as np

from geometry.obstacles import Pose

from ..assembly import SingularTangent
from ..spec import DEFAULT, BeamSpec, build_model
from .face import contact_face
from .law import BeamContactLaw, ContactHistory
from .results import finger_contact
from .system import GraspSystem, make_part

__all__ = ["BeamGraspControls", "BeamPushResult", "build_system", "solve_beam_push", "equilibrium", "first_touch",
           "State", "Counter", "start_state", "march", "contacts", "STALL_TOL"]

log = logging.getLogger(__name__)


#: a Newton solve whose residual stalls (four iterations without halving) below this fraction of the
#: contact force is accepted: a contact point flips in and out at the edge of the contact (the penalty's
#: kink), most often where the object is held softly (a frictionless release along the fingers)
STALL_TOL = 1e-7


@dataclass(frozen=True)
class BeamGraspControls:
    """Settings of a beam-model grasp.

    Attributes
    ----------
    kappa : normal penalty factor, ε_N = κ E b / h_front [-]
    kappa_T : tangential penalty factor, ε_T = κ_T E b / h_front [-] (the stick's elastic slip; the
        augmentations act on the normal part only)
    max_uzawa : augmentations per equilibrium (0: pure penalty)
    gap_tol : largest penetration accepted [m] (None: 1e-3 h_front)
    n_gp, n_tip : Gauss points per front element, points on the rounded tip
    n_close : steps per closing waypoint (the first after contact a quarter of one)
    pull_step_m : first pull step [m] (steps then grow to 4 of them while the force changes little)
    drop : fall of the pull force below its largest value that ends the pull (slip) [-]
    slip_steps : consecutive pull steps with every touching point slipping that end it (gross slip)
    rtol, atol : Newton stops at ‖r‖ <= atol + rtol·(Σ ‖contact force‖ + Σ ‖load‖) [N]
    max_iter, max_cutbacks : Newton iterations per equilibrium, halvings of a step
    spec : the beam model (corot.BeamSpec; None: the packaged default, corot.DEFAULT_SPEC)
    """

    kappa: float = 1.0
    kappa_T: float = 1.0
    max_uzawa: int = 6
    gap_tol: float | None = None
    n_gp: int = 3
    n_tip: int = 4
    n_close: int = 3
    pull_step_m: float = 0.25e-3
    drop: float = 0.02
    slip_steps: int = 2
    rtol: float = 1e-9
    atol: float = 1e-10
    max_iter: int = 16
    max_cutbacks: int = 8
    spec: BeamSpec | None = None

    def __post_init__(self) -> None:
        for name, unit in (("kappa", "-"), ("kappa_T", "-"), ("pull_step_m", "m"), ("drop", "-"), ("rtol", "-"), ("atol", "N")):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise ValueError(f"controls {name} must be a positive number ({unit}), got {v!r}")
        if self.gap_tol is not None and not (math.isfinite(self.gap_tol) and self.gap_tol > 0):
            raise ValueError(f"controls gap_tol must be a positive length in m, got {self.gap_tol!r}")
        for name in ("max_uzawa", "n_gp", "n_tip", "n_close", "slip_steps", "max_iter", "max_cutbacks"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < (0 if name in ("max_uzawa", "n_tip",
                                                                                   "max_cutbacks") else 1):
                raise ValueError(f"controls {name} must be a whole number (count), got {v!r}")


@functools.lru_cache(maxsize=16)
def _part(side: str, design, spec: BeamSpec, n_gp: int, n_tip: int):
    model = build_model(design, spec)
    return make_part(side, model, contact_face(model, design, n_gp, n_tip))


def build_system(gripper, obstacle, mu_f: float, controls: BeamGraspControls, design=None, face=None,
                 sides=("right", "left"), mirror: bool = False):
    """The :class:`GraspSystem` of ``gripper`` (a geometry.gripper.Gripper), or of one finger of ``design`` in
    its own frame when ``gripper`` is None (its contact points ``face``, default :func:`contact_face`), with
    the law's penalty ε_N [N/m²] and the gap tolerance [m]."""
    spec = DEFAULT if controls.spec is None else controls.spec
    if gripper is None:
        sides, designs = ("single",), (design,)
    else:
        designs = tuple(gripper.design(s) for s in sides)
    parts = [_part(s, d, spec, controls.n_gp, controls.n_tip) for s, d in zip(sides, designs)]
    if face is not None:
        if gripper is not None:
            raise ValueError("a face of one's own is for one finger (gripper None)")
        parts = [make_part("single", parts[0].model, face)]
    d0 = designs[0]
    eps = controls.kappa * d0.E * d0.b / d0.h_front
    law = BeamContactLaw(eps_N=eps, eps_T=controls.kappa_T * d0.E * d0.b / d0.h_front, mu_f=float(mu_f))
    gap_tol = 1e-3 * d0.h_front if controls.gap_tol is None else controls.gap_tol
    return GraspSystem(parts, gripper, obstacle, law, mirror=mirror), eps, gap_tol


@dataclass
class State:
    """A converged (or trial) state of a grasp system: finger displacements, pose, contact histories, and
    the evaluation there (None before the first solve)."""

    us: list
    q: np.ndarray
    hists: list
    ev: object = None


def _newton(sysm: GraspSystem, st: State, stroke, load, q_free, ctl: BeamGraspControls, count):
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


def equilibrium(sysm: GraspSystem, st: State, stroke, load, q_free, ctl, gap_tol, count):
    """Newton with Uzawa augmentations from ``st``: (new State with advanced history, iterations,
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
        trial = State(us, q, [h.augmented(t.p) for h, t in zip(trial.hists, ev.tractions)])
    hists = [h.advanced(t, xi, ctl.max_uzawa > 0) for h, t, xi in zip(trial.hists, ev.tractions, ev.xi)]
    return State(us, q, hists, ev), its, k


def start_state(sysm: GraspSystem, q0: np.ndarray, stroke: float) -> State:
    """The unloaded fingers at ``stroke`` [m] and the object at pose ``q0``, no contact history yet."""
    us = [np.zeros(p.model.n_dof) for p in sysm.parts]
    ev = sysm.evaluate(us, q0, stroke, [ContactHistory.start(np.zeros((p.face.n, 2))) for p in sysm.parts],
                       np.zeros(3), tangent=False)
    return State(us, q0.copy(), [ContactHistory.start(xi) for xi in ev.xi])


class Counter:
    """Newton iterations and Uzawa augmentations spent on a path."""

    def __init__(self):
        self.iters = self.uzawa = 0

    def add(self, out):
        self.uzawa += out[2]
        return out[0]


def march(sysm, st, path, q_free, ctl, gap_tol, count, what: str, s0: float = 0.0):
    """Follow ``path(s)`` -> (stroke, q, load) for s from ``s0`` to 1 in ``ctl.n_close`` steps, halved on a
    failure, each step started from the secant predictor of the last: the final State or the reason.
    ``q_free`` (3,) bool, or a function of the last state giving it, says which pose components are free
    (the others follow the path)."""
    s, h, cuts, prev = s0, 0.25 * (1.0 - s0) / ctl.n_close, 0, None  # a gentle first contact
    while s < 1.0 - 1e-12:
        s_new = min(1.0, s + h)
        stroke, q, load = path(s_new)
        free = q_free(st) if callable(q_free) else q_free
        us, q_pred = st.us, np.where(free, st.q, q)
        if prev is not None:  # the secant predictor: the last step's change, scaled to this one
            a = (s_new - s) / (s - prev[0])
            us = [u + a * (u - up) for u, up in zip(st.us, prev[1])]
            q_pred = np.where(free, st.q + a * (st.q - prev[2]), q)
        out = equilibrium(sysm, State(us, q_pred, st.hists), stroke, load, free, ctl, gap_tol, count)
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


def contacts(sysm: GraspSystem, st: State, stroke: float) -> tuple:
    """The :class:`FingerContact` of every finger of ``sysm`` at ``st``."""
    R = Pose((0.0, 0.0), st.q[2]).R
    return tuple(finger_contact(p.side, sysm.placement(k, stroke)[0], p.face, st.ev.tractions[k], st.ev.x[k], R)
                 for k, p in enumerate(sysm.parts))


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
    st, here, count, found, states = start_state(sysm, q0, 0.0), np.zeros(3), Counter(), [], []
    held = np.zeros(3, bool)
    for j, target in enumerate(w):
        a = here.copy()
        out = march(sysm, st, lambda s, a=a, b=target: (0.0, q0 + a + s * (b - a), np.zeros(3)), held, ctl,
                     gap_tol, count, f"waypoint {j + 1}")
        if isinstance(out, str):
            return BeamPushResult(tuple(found), False, out, eps, tuple(states), count.iters, count.uzawa,
                                  time.perf_counter() - t0)
        st, here = out, target
        found.append(contacts(sysm, st, 0.0)[0])
        states.append(st.us[0].copy())
    return BeamPushResult(tuple(found), True, "", eps, tuple(states), count.iters, count.uzawa,
                          time.perf_counter() - t0)
