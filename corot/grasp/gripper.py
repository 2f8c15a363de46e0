"""Two beam fingers close on a free rigid object, then pull it out: the beam model's gripper grasp.

The grasp is a :class:`geometry.gripper.GraspSetup` (the record both models read: the object, its start
pose, the closing strokes, μ_f, the pull, the weight, the gripper and which fingers are on). The load path
is the continuum reference's (its gripper grasp, on branch grasp-ref):

1. **close**: the bases travel by the strokes (displacement control, each waypoint in ``n_close`` steps
   from the stroke at which the faces reach the object). Until every finger touches, the object is
   held (nothing else locates it); then c_x and θ are free (θ stays held on a cylinder: a turn changes
   nothing but the friction, and frictionless it is indeterminate), and with friction c_y too (the
   fingers carry the object along as they wrap it); frictionless, c_y stays held (the object rests on
   a support along the pull, whose reaction ``hold_N`` reports). One finger alone holds the object.
2. **pull** (``pull_m`` > 0): c_y is prescribed (displacement control out of the gripper, +y), its
   reaction is the pull force P. The pull stops at gross slip (every touching point of every finger
   slipping on ``slip_steps`` consecutive steps, or P fallen by ``drop`` below its largest value); the
   **pull-out force** is the largest P held on the way. A pull that ends before slip says so, and its
   largest P is only a lower bound (``pull_max_N``).
3. **weight** (``weight_N`` > 0 and no pull): the support is released (c_y free) and its reaction handed
   over to the weight in steps; a weight the grip cannot hold ends the path (``weight_held`` False).

A mirror-symmetric grasp (the same design on both sides, the object symmetric about x = 0) is solved on
the right finger alone unless ``symmetry`` is False; the tests check the two agree.
"""

from __future__ import annotations

import math
import time

import numpy as np

from geometry.obstacles import Cylinder, Mirrored, spatial_gap

from .loadpath import BeamGraspControls, Counter, build_system, contacts, equilibrium, first_touch, march, start_state
from .results import BeamGraspResult, PullPath, mirrored

__all__ = ["solve_beam_grasp", "mirror_symmetric"]


def mirror_symmetric(setup) -> bool:
    """True when ``setup`` (a GraspSetup) is its own mirror image about the centre line x = 0: both fingers on,
    the same design on both sides, the object's outline symmetric about x = 0 at its pose (checked on rings of
    points about it)."""
    g = setup.gripper
    if tuple(setup.fingers) != ("right", "left") or g.left != g.right:
        return False
    pose = setup.pose0
    a = np.tile(np.linspace(0.0, 2 * np.pi, 48, endpoint=False), 3)
    r = np.repeat([2e-3, 1e-2, 3e-2], 48)
    P = np.asarray(pose.c) + np.column_stack([r * np.cos(a), r * np.sin(a)])
    if abs(pose.c[0]) > 0.0:
        return False
    g_p = spatial_gap(setup.obstacle, pose, P)[0]
    g_m = spatial_gap(setup.obstacle, pose, P * np.array([-1.0, 1.0]))[0]
    return bool(np.allclose(g_p, g_m, rtol=0.0, atol=1e-12))


def _is_cylinder(obstacle) -> bool:
    return isinstance(obstacle.shape if isinstance(obstacle, Mirrored) else obstacle, Cylinder)


def _grip(fingers) -> float:
    return float(np.mean([f.force_local_N[0] for f in fingers]))


def solve_beam_grasp(setup, controls: BeamGraspControls | None = None, symmetry: bool = True) -> BeamGraspResult:
    """The beam model's grasp of ``setup`` (a :class:`geometry.gripper.GraspSetup`): close, then pull or hang
    the weight (module docstring). Returns a :class:`BeamGraspResult`; ``converged=False`` with a message
    saying where and why."""
    t0 = time.perf_counter()
    ctl = BeamGraspControls() if controls is None else controls
    if setup.pull_m > 0 and not np.allclose(setup.pull_dir, (0.0, 1.0)):
        raise ValueError(f"the beam model pulls along the fingers, pull_dir (0, 1); got {setup.pull_dir!r}")
    mirror = symmetry and mirror_symmetric(setup)
    sides = ("right",) if mirror else tuple(setup.fingers)
    sysm, eps, gap_tol = build_system(setup.gripper, setup.obstacle, setup.mu_f, ctl, sides=sides, mirror=mirror)
    q0 = np.array([*setup.pose0.c, setup.pose0.theta])
    count = Counter()
    two = len(setup.fingers) == 2
    after = np.array([two and not mirror, two and setup.mu_f > 0, two and not mirror and not _is_cylinder(
        setup.obstacle)])
    out = _close(sysm, q0, setup, after, ctl, gap_tol, count)
    base = dict(mu_f=setup.mu_f, eps_N=eps, kappa=ctl.kappa, gap_tol=gap_tol, mirrored=mirror)
    if isinstance(out, str):
        return _failed(out, base, count, t0)
    st, strokes, grips = out
    stroke = setup.strokes_m[-1]
    fingers = _fingers(sysm, st, stroke, mirror)
    grip = _grip(fingers)
    hold = tuple(float(v) for v in np.where(after, 0.0, -st.ev.f_q))
    pull, pull_out, pull_max, slipped, pull_msg, weight_held = None, None, None, False, "no pull asked", None
    if setup.pull_m > 0:
        pull, pull_out, pull_max, slipped, pull_msg = _pull(sysm, st, stroke, after, setup, ctl, gap_tol, count)
    elif setup.weight_N > 0 and two:
        st_w = _hang(sysm, st, stroke, q0, after, setup, ctl, gap_tol, count)
        weight_held = not isinstance(st_w, str)
        pull_msg = "the grip holds the weight" if weight_held else f"the grip does not hold the weight: {st_w}"
        if weight_held:
            st, fingers = st_w, _fingers(sysm, st_w, stroke, mirror)
    return BeamGraspResult(converged=True, message="", strokes_m=strokes, grip_path_N=grips, fingers=fingers,
                           pose=tuple(float(v) for v in st.q), grip_force_N=grip, hold_N=hold,
                           weight_held=weight_held, pull=pull, pull_out_N=pull_out, pull_max_N=pull_max,
                           slipped=slipped, pull_message=pull_msg, n_iter=count.iters, n_uzawa=count.uzawa,
                           wall_time_s=time.perf_counter() - t0, **base)


def _fingers(sysm, st, stroke, mirror: bool) -> tuple:
    fingers = contacts(sysm, st, stroke)
    return (fingers[0], mirrored(fingers[0])) if mirror else fingers


def _close(sysm, q0, setup, after, ctl, gap_tol, count):
    """Close through the strokes: (State, strokes reached, grip at each) or the reason it stopped."""
    s_max = setup.strokes_m[-1]
    s0 = first_touch(sysm, q0, s_max) * s_max
    if s0 >= s_max:
        return f"the fingers do not reach the object within the stroke {s_max * 1e3:.4g} mm"
    st = start_state(sysm, q0, s0)

    def free(state):  # held until every finger touches
        touching = state.ev is not None and all(t.active.any() for t in state.ev.tractions)
        return after if touching else np.zeros(3, bool)

    here, strokes, grips = s0, [], []
    for target in setup.strokes_m:
        if target > here:
            a = here
            st = march(sysm, st, lambda s, a=a, b=target: (a + s * (b - a), q0, np.zeros(3)), free, ctl, gap_tol,
                       count, f"closing to {target * 1e3:.4g} mm")
            if isinstance(st, str):
                return st
            here = target
        if st.ev is not None:
            strokes.append(float(target))
            grips.append(_grip(contacts(sysm, st, target)))
    return st, tuple(strokes), tuple(grips)


def _hang(sysm, st, stroke, q0, after, setup, ctl, gap_tol, count):
    """The support released and its reaction handed over to the weight: the final State or the reason."""
    free = after.copy()
    free[1] = True
    held = np.where(after, 0.0, -st.ev.f_q) * np.array([0.0, 1.0, 0.0])
    weight = np.array([0.0, -setup.weight_N, 0.0])
    return march(sysm, st, lambda s: (stroke, q0, (1.0 - s) * held + s * weight), free, ctl, gap_tol, count,
                 "the weight")


def _pull(sysm, st, stroke, after, setup, ctl, gap_tol, count):
    """The displacement-controlled pull from the closed grasp ``st``: (PullPath, pull-out [N] or None, the
    largest pull [N], slipped, message)."""
    q_free = after & np.array([True, False, True])
    load = np.array([0.0, -setup.weight_N, 0.0]) if setup.weight_N > 0 else np.zeros(3)
    recs = [(0.0, _pull_force(st, load), _all_slip(st), _n_stick(st))]
    y0, y, h, prev, cuts, slips = st.q[1], 0.0, ctl.pull_step_m, None, 0, 0
    while y < setup.pull_m - 1e-12:
        y_new = min(setup.pull_m, y + h)
        us, q = st.us, st.q.copy()
        if prev is not None:  # the secant predictor of the last step
            a = (y_new - y) / (y - prev[0])
            us, q = [u + a * (u - up) for u, up in zip(st.us, prev[1])], st.q + a * (st.q - prev[2])
        q[1] = y0 + y_new
        out = equilibrium(sysm, type(st)(us, q, st.hists), stroke, load, q_free, ctl, gap_tol, count)
        if isinstance(out, str):
            cuts += 1
            if cuts > ctl.max_cutbacks:
                return _pull_result(recs, False, f"the pull stopped at {y * 1e3:.4g} mm before slip: {out}")
            h, prev = 0.5 * h, None
            continue
        prev, cuts = (y, st.us, st.q), 0
        st, y = count.add(out), y_new
        recs.append((y, _pull_force(st, load), _all_slip(st), _n_stick(st)))
        slips = slips + 1 if recs[-1][2] else 0
        top = max(r[1] for r in recs)
        if slips >= ctl.slip_steps or recs[-1][1] < (1.0 - ctl.drop) * top:
            return _pull_result(recs, True, "")
        if out[1] <= 5 * (out[2] + 1):
            h = min(1.5 * h, 4 * ctl.pull_step_m)
    return _pull_result(recs, False, f"no slip within the pull's {setup.pull_m * 1e3:.4g} mm")


def _pull_force(st, load) -> float:
    return float(-st.ev.f_q[1] - load[1])  # the reaction on the held c_y: what the puller carries [N]


def _n_stick(st) -> int:
    return int(sum(int(t.stick.sum()) for t in st.ev.tractions))


def _all_slip(st) -> bool:
    """Every touching point of every finger slips (gross slip); False without contact."""
    act = [t.active for t in st.ev.tractions]
    return bool(any(a.any() for a in act) and all(not (t.stick & a).any() for t, a in zip(st.ev.tractions, act)))


def _pull_result(recs, slipped: bool, why: str):
    force = [r[1] for r in recs]
    top = int(np.argmax(force))
    past = tuple(k > top for k in range(len(recs)))  # after the largest pull held: the grasp had slipped
    path = PullPath(travel_m=tuple(r[0] for r in recs), force_N=tuple(force), n_stick=tuple(r[3] for r in recs),
                    past_slip=past)
    if slipped:
        return path, force[top], force[top], True, (f"slipped: the largest pull held was {force[top]:.4g} N at "
                                                     f"{recs[top][0] * 1e3:.4g} mm of travel")
    return path, None, force[top], False, f"{why}: the largest pull held, {force[top]:.4g} N, is a lower bound"


def _failed(message, base, count, t0) -> BeamGraspResult:
    return BeamGraspResult(converged=False, message=message, strokes_m=(), grip_path_N=(), fingers=(),
                           pose=(math.nan,) * 3, grip_force_N=None, hold_N=(math.nan,) * 3, weight_held=None,
                           pull=None, pull_out_N=None, pull_max_N=None, slipped=False,
                           pull_message="the grasp did not converge", n_iter=count.iters, n_uzawa=count.uzawa,
                           wall_time_s=time.perf_counter() - t0, **base)
