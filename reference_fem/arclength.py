"""Arc-length continuation through critical points, written once over any residual and tangent.

The path is the set of equilibria r(x, λ) = 0 of n free unknowns x and a
load factor λ (under displacement control the controlled displacements are
c₀ + λ·Δc, the target at λ = 1). ``follow_path`` follows it from a converged
stable state by Riks–Ramm steps (normal plane) in the scaled space
y = (x, α·λ), α = ‖∂x/∂λ‖ at the start (so both parts weigh alike), through
every critical point, until it lands on λ = 1 on a **stable** state (the
free tangent positive definite); a crossing of λ = 1 on an unstable state
does not count.

Branch tracking
---------------
- the predictor's tangent t ∝ (∂x/∂λ, α) from K v = −∂r/∂λ, oriented so
  that t·t_prev > 0 (the first one so that λ grows);
- the step length follows the angle between successive tangents (towards
  ``angle_target``); a step whose tangent turns by more than ``angle_max``,
  whose chord makes an angle above ``angle_max`` with either end tangent
  (on a smooth arc it lies between them; across to another branch not),
  whose corrector moves further than ``max_correction``·ds from the
  predictor, or whose end state has a negative-pivot count differing from
  its start's by more than one, is rejected and halved: one critical point
  per step at most, and no jump across to another branch;
- critical points are where the inertia (``Factor.n_negative``) changes
  between two accepted states: a **limit point** when dλ/ds changes sign
  with it, a **bifurcation** when it keeps its sign, or when the path has
  a kink there: the tangent turns by more than ``angle_target`` across it
  and three halvings of the step leave the turn more than half as large
  (over a fold the turn shrinks with the step; branches crossing, on a
  mesh not exactly symmetric a pair of folds closer than the steps
  resolve, do not). A limit point is passed
  by the arc length itself. At a bifurcation the branch is selected by an
  imperfection along the critical mode φ (the eigenvector of the free
  tangent for the eigenvalue nearest zero, by shift-invert Lanczos with the
  state's own factorisation): the constant force
  f = ε·‖R_c‖·φ/max|φ_translation| on the free unknowns (R_c the controlled
  reactions there), and the path is followed again from the last stable
  state before it.

The system
----------
``follow_path`` asks of ``system`` only:

``evaluate(x, lam)``
    a state (or None if inadmissible, e.g. an inverted element) with
    attributes ``r`` (n,) the residual [force], ``g`` (n,) = ∂r/∂λ,
    ``factor`` (``linalg.Factor`` of the free tangent: ``solve``,
    ``n_negative``), ``K`` (n, n) the free tangent (for the mode),
    ``tol`` the absolute residual tolerance of the path's states (optionally
    ``tol_final``, a tighter one for the landing at λ = 1), ``reaction`` (m,) the
    controlled reactions, ``x`` the free unknowns it was evaluated at.
``orient(phi)``, ``max_translation(phi)``, ``where(phi)``
    optional: the sign convention of a mode, its largest translation
    (default max|φ|), and a description of where it lives.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from geometry.critical import CriticalPoint, Snap

__all__ = ["ArcOptions", "CriticalPoint", "Snap", "PathResult", "follow_path", "lowest_mode"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ArcOptions:
    """Step control of ``follow_path`` (lengths in the scaled space of x and α·λ).

    - ds0 : first step length
    - ds_min : below this a rejected step is not halved again: the branch is lost
    - ds_max : the largest step
    - ds_locate : a step across which the inertia changes is shortened (a secant on the lowest eigenvalue
      of the free tangent) until it is no longer than this (default: no locating): a critical point
      is never passed by a large step, and its kind (dλ/ds changing sign or not) is read off
      tangents close to it
    - angle_target, angle_max : [rad] between successive tangents: the steps aim at the first, a step
      turning by more than the second is rejected
    - max_correction : reject a step whose corrector moves further than this times ds from the predictor
    - max_iter : corrector iterations
    - max_steps : accepted steps (with ``budget`` the stated arc-length budget)
    - budget : total arc length allowed, as a multiple of α·|1 − λ₀| (the straight path's λ part)
    - eps : the imperfection's size ε (see the module docstring)
    - max_restarts : bifurcations resolved by an imperfection before giving up
    """

    ds0: float
    ds_min: float
    ds_max: float
    ds_locate: float = 0.0
    angle_target: float = 0.25
    angle_max: float = 0.5
    max_correction: float = 1.0
    max_iter: int = 12
    max_steps: int = 400
    budget: float = 50.0
    eps: float = 1e-4
    max_restarts: int = 2


@dataclass(frozen=True, eq=False)
class PathResult:
    """Outcome of ``follow_path``: the state at λ = 1 (None if not reached) and what was passed.

    ``states`` are the accepted states in order with their λ (``lams``) and
    corrector iterations (``iterations``), the start first;
    ``stable`` tells whether the final state's free tangent is positive
    definite; ``imperfection`` the constant force on the free unknowns that
    the final path carries (None without a bifurcation).
    """

    state: object
    reached: bool
    reason: str
    critical: tuple = ()
    snap: Snap | None = None
    stable: bool | None = None
    states: tuple = field(default=(), repr=False)
    lams: tuple = ()
    iterations: tuple = ()
    n_steps: int = 0
    arc_length: float = 0.0
    imperfection: np.ndarray | None = field(default=None, repr=False)


def lowest_mode(state, n_free: int):
    """(μ, φ): the free tangent's eigenvalue nearest zero and its unit eigenvector (shift-invert Lanczos,
    σ = 0, with the state's own factorisation)."""
    import scipy.sparse.linalg as spla

    if n_free <= 2:
        w, v = np.linalg.eigh(np.asarray(state.K.todense() if hasattr(state.K, "todense") else state.K))
        i = int(np.argmin(np.abs(w)))
        return float(w[i]), v[:, i]
    op = spla.LinearOperator((n_free, n_free), matvec=lambda z: state.factor.solve(np.asarray(z).ravel()),
                             dtype=float)
    w, v = spla.eigsh(state.K, k=1, sigma=0.0, which="LM", OPinv=op, tol=1e-8)
    return float(w[0]), v[:, 0]


def _tangent(state, alpha: float, t_prev=None):
    """Unit tangent (n+1,) in the scaled space, oriented along t_prev (or with λ growing)."""
    v = state.factor.solve(-state.g)
    t = np.concatenate([v, [alpha]])
    t /= np.linalg.norm(t)
    ref = t[-1] if t_prev is None else float(t @ t_prev)
    return -t if ref < 0 else t


def _corrector(system, y0, t, ds, alpha, f, opts):
    """One Riks–Ramm step from y0 along t (full Newton on the normal plane): (state, y, iterations) or
    (None, why)."""
    y = y0 + ds * t
    y_pred = y.copy()
    for it in range(1, opts.max_iter + 1):
        st = system.evaluate(y[:-1], y[-1] / alpha)
        if st is None:
            return None, "inadmissible state (e.g. element inversion)"
        r = st.r - f
        rn = float(np.linalg.norm(r))
        if not np.isfinite(rn):
            return None, "non-finite residual"
        if float(np.linalg.norm(y - y_pred)) > opts.max_correction * ds:
            return None, "the corrector left the predictor's neighbourhood (towards another branch)"
        if rn <= st.tol:
            if st.factor.n_negative is None:
                return None, "inertia unknown (the factorisation pivoted off the diagonal)"
            return (st, y, it), ""
        sol = st.factor.solve(np.column_stack([-r, -st.g]))
        a, b = sol[:, 0], sol[:, 1]
        dlam = -(t[:-1] @ a) / (t[:-1] @ b + t[-1] * alpha)
        y[:-1] += a + dlam * b
        y[-1] += alpha * dlam
    return None, "no convergence"


def _newton_at(system, x, lam, f, opts):
    """Newton at fixed λ from x: the converged state or None."""
    x = np.array(x, float)
    for _ in range(opts.max_iter):
        st = system.evaluate(x, lam)
        if st is None:
            return None
        r = st.r - f
        if np.linalg.norm(r) <= getattr(st, "tol_final", st.tol):
            return st
        x = x + st.factor.solve(-r)
    return None


def _land(system, a, b, lam_a, lam_b, f, opts, lam=1.0):
    """The stable state at ``lam`` between the stable states a and b: Newton at ``lam`` from the tangent
    predictor of the nearer end, then of the other, then from the chord (None if none is stable)."""
    guesses = [st.x + st.factor.solve(-st.g) * (lam - l) for st, l in
               sorted(((a, lam_a), (b, lam_b)), key=lambda p: abs(lam - p[1]))]
    tau = (lam - lam_a) / (lam_b - lam_a)
    guesses.append(a.x + tau * (b.x - a.x))
    for x in guesses:
        st = _newton_at(system, x, lam, f, opts)
        if st is not None and st.factor.n_negative == 0:
            return st
    return None


def _hermite_extremum(h, l0, l1, d0, d1):
    """Parameter s* in [0, h] where the cubic Hermite interpolant of λ(s) has zero slope (d0, d1 of
    opposite signs)."""
    # λ'(s) of the cubic through (0, l0, d0), (h, l1, d1) is quadratic in τ = s/h
    a = 3 * (d0 + d1) * h - 6 * (l1 - l0)
    b = 6 * (l1 - l0) - (4 * d0 + 2 * d1) * h
    c = d0 * h
    roots = np.roots([a, b, c]) if abs(a) > 1e-14 * (abs(b) + abs(c)) else np.array([-c / b])
    roots = [float(z.real) for z in np.atleast_1d(roots) if abs(z.imag) < 1e-12 and -1e-9 <= z.real <= 1 + 1e-9]
    tau = min(roots, key=lambda z: abs(z - 0.5)) if roots else d0 / (d0 - d1)
    return tau


def _critical(system, a, b, ya, yb, ta, tb, alpha, mode, kink: bool):
    """The critical point between accepted states a and b (inertia differs by one); ``mode(state)``
    gives (μ, φ) of a state (``lowest_mode``)."""
    na, nb = a.factor.n_negative, b.factor.n_negative
    h = float(np.linalg.norm(yb - ya))
    mu_a, phi_a = mode(a)
    mu_b, phi_b = mode(b)
    if np.sign(ta[-1]) != np.sign(tb[-1]) and not kink:
        kind = "limit"
        # dλ/ds of the unit tangents in the scaled space, λ scaled by α
        tau = _hermite_extremum(h, ya[-1], yb[-1], ta[-1], tb[-1])
        s = tau * h
        lam = (ya[-1] + ta[-1] * s + (3 * (yb[-1] - ya[-1]) / h - 2 * ta[-1] - tb[-1]) * s ** 2 / h
               + (ta[-1] + tb[-1] - 2 * (yb[-1] - ya[-1]) / h) * s ** 3 / h ** 2) / alpha
    else:
        kind = "bifurcation"
        tau = mu_a / (mu_a - mu_b) if mu_a != mu_b else 0.5
        lam = (ya[-1] + tau * (yb[-1] - ya[-1])) / alpha
    phi = phi_a if abs(mu_a) <= abs(mu_b) else phi_b
    where = system.where(phi) if hasattr(system, "where") else ""
    R = (1 - tau) * np.asarray(a.reaction, float) + tau * np.asarray(b.reaction, float)
    # the controlled values are the caller's (a pad path knows its loads at λ: PadPath.critical)
    cp = CriticalPoint(kind, float(lam), (), R, (na, nb), where)
    log.info("critical point: %s at λ = %.6f (negative pivots %d → %d; mode: %s)", kind, lam, na, nb, where)
    return cp, phi, R


def _imperfection(system, phi, R, eps):
    """f = ε·‖R_c‖·φ/max|φ_translation|, φ oriented by ``system.orient``."""
    phi = system.orient(phi) if hasattr(system, "orient") else phi
    big = system.max_translation(phi) if hasattr(system, "max_translation") else float(np.abs(phi).max())
    return eps * float(np.linalg.norm(R)) * phi / big


def follow_path(system, x0, lam0: float, opts: ArcOptions, earlier=()) -> PathResult:
    """Follow r(x, λ) = 0 from the stable equilibrium (x0, λ0) to a stable state at λ = 1.

    Parameters
    ----------
    system : see the module docstring
    x0 : (n,) a converged equilibrium at λ0 with a positive definite free tangent
    lam0 : float
    opts : ArcOptions
    earlier : sequence of (x, λ)
        Stable equilibria before (x0, λ0), oldest first: where the path is
        followed again with an imperfection when every stable state of its
        own lies too close to the bifurcation (Newton with the imperfection
        fails there, the tangent nearly singular).

    Returns
    -------
    PathResult; ``reached=False`` with the reason (where and why) when the
    path cannot be followed to a stable λ = 1 within the budget.
    """
    f = np.zeros(len(x0))
    restarts, passed_all = 0, []
    start = system.evaluate(np.asarray(x0, float), lam0)
    if start is None:
        return PathResult(None, False, f"the start state at λ = {lam0:.6g} is inadmissible")
    while True:
        res = _follow(system, start, lam0, f, opts, passed_all)
        if not isinstance(res, tuple):
            log.info("arc length: %s after %d steps, arc length %.4g (%s)", "reached" if res.reached else "stopped",
                     res.n_steps, res.arc_length, res.reason or "stable at λ = 1")
            return res
        # a bifurcation: an imperfection along its mode, the path again from the last stable state
        phi, R, stable_states, cp = res
        restarts += 1
        if restarts > opts.max_restarts:
            return PathResult(None, False, f"bifurcation at λ = {cp.lam:.6g} met again after {opts.max_restarts} "
                              "imperfections along its mode", tuple(passed_all + [cp]))
        f = f + _imperfection(system, phi, R, opts.eps)
        passed_all.append(cp)
        start = None
        # the last stable state before it whose neighbour with the imperfection is stable too (near a
        # limit point the imperfection may shift the limit below the last state)
        for x_stable, lam0 in reversed(list(earlier) + stable_states):
            start = _newton_at(system, x_stable, lam0, f, opts)
            if start is not None and start.factor.n_negative == 0:
                break
            start = None
        if start is None:
            return PathResult(None, False, f"no stable equilibrium with the imperfection before the bifurcation at "
                              f"λ = {cp.lam:.6g}", tuple(passed_all))


def _follow(system, start, lam0, f, opts, passed_before):
    """One run of the continuation with imperfection f: a PathResult, or at a bifurcation the tuple
    (φ, R_c, the stable states (x, λ) before it, the CriticalPoint)."""
    n = len(start.r)
    v0 = start.factor.solve(-start.g)
    alpha = max(float(np.linalg.norm(v0)), 1e-300)
    a_state, a_y = start, np.concatenate([start.x, [alpha * lam0]])
    a_t = _tangent(start, alpha)
    ds, total = opts.ds0, 0.0
    budget = opts.budget * alpha * max(abs(1.0 - lam0), 1e-3)
    crit, snap_from, snap, snap_dir, n_crit = list(passed_before), None, None, 0.0, 0
    stable_states = [(a_y[:-1].copy(), lam0)] if start.factor.n_negative == 0 else []
    locating, ds_cap = False, opts.ds_max
    states, lams, iters = [start], [lam0], [0]

    modes: dict = {}

    def mode(st):
        if id(st) not in modes:
            modes[id(st)] = (lowest_mode(st, n), st)  # the state kept with it: ids stay unique
        return modes[id(st)][0]

    def out(state, reached, reason, stable=None):
        return PathResult(state, reached, reason, tuple(crit), snap, stable, tuple(states), tuple(lams),
                          tuple(iters), len(states) - 1, total, f if np.any(f) else None)

    for _ in range(opts.max_steps):
        if total > budget:
            return out(None, False, f"arc-length budget ({opts.budget:g} times the λ span) used up at λ = "
                       f"{a_y[-1] / alpha:.6g} without a stable state at λ = 1")
        step, ds, locating, ds_cap, kink, why = _next_step(system, a_state, a_y, a_t, ds, alpha, f, opts, mode,
                                                           locating, ds_cap)
        if step is None:
            return out(None, False, f"arc-length step below its minimum at λ = {a_y[-1] / alpha:.6g} ({why}): "
                       "the branch cannot be followed further")
        b_state, b_y, b_it, b_t, angle, dneg = step
        lam_a, lam_b = a_y[-1] / alpha, b_y[-1] / alpha
        total += ds
        log.debug("arc-length step %.3g: λ %.6g → %.6g, %d iterations, tangent turned %.3g rad, negative pivots %d",
                  ds, lam_a, lam_b, b_it, angle, b_state.factor.n_negative)
        if dneg != 0:
            cp, phi, R = _critical(system, a_state, b_state, a_y, b_y, a_t, b_t, alpha, mode, kink)
            if cp.kind == "bifurcation":
                return phi, R, stable_states, cp
            crit.append(cp)
            if snap_from is None and a_state.factor.n_negative == 0:
                snap_from, snap_dir, n_crit = cp, np.sign(a_t[-1]), len(crit)
        if b_state.factor.n_negative == 0:
            stable_states.append((b_y[:-1].copy(), lam_b))
            if snap_from is not None and snap is None and (lam_b - snap_from.lam) * snap_dir >= 0 \
                    and len(crit) > n_crit:
                snap = _snap_to(system, snap_from, a_state, b_state, a_y, b_y, alpha, f, opts)
        states.append(b_state)
        lams.append(lam_b)
        iters.append(b_it)
        if (lam_a - 1.0) * (lam_b - 1.0) <= 0 and lam_a != lam_b:
            if a_state.factor.n_negative == 0 and b_state.factor.n_negative == 0:
                land = _land(system, a_state, b_state, lam_a, lam_b, f, opts)
                if land is not None:
                    states.append(land)
                    lams.append(1.0)
                    iters.append(0)
                    return out(land, True, "", True)
            log.info("path crosses λ = 1 on an unstable state (%s negative pivots): continuing",
                     b_state.factor.n_negative)
        grown = float(np.clip(ds * np.clip(opts.angle_target / max(angle, 1e-12), 0.5, 2.0), opts.ds_min,
                              opts.ds_max))
        if dneg != 0:
            locating = False
            ds = grown
        else:
            # short of a critical point being located: grow, but not beyond the step that crossed it
            ds = min(grown, ds_cap) if locating else grown
        a_state, a_y, a_t = b_state, b_y, b_t
    return out(None, False, f"arc-length step limit ({opts.max_steps}) reached at λ = {a_y[-1] / alpha:.6g} "
               "without a stable state at λ = 1")


def _next_step(system, a_state, a_y, a_t, ds, alpha, f, opts, mode, locating, ds_cap):
    """The next accepted arc-length step from the accepted state (a_state, a_y, a_t), cutting ``ds`` back as the
    step screens of :func:`_follow` ask (tangent turn, chord angle, inertia jump, a critical point to locate).

    Returns (step, ds, locating, ds_cap, kink, why): ``step`` = (b_state, b_y, iterations, b_t, tangent turn,
    change of negative pivots), or None with ``why`` when ``ds`` fell to its minimum; ``kink``: the step
    crosses a sharp turn that does not shrink with the step (read as a bifurcation).
    """
    turns, kink = [], False
    while True:
        step, why = _corrector(system, a_y, a_t, ds, alpha, f, opts)
        if step is not None:
            b_state, b_y, b_it = step
            b_t = _tangent(b_state, alpha, a_t)
            angle = float(np.arccos(np.clip(a_t @ b_t, -1.0, 1.0)))
            dneg = b_state.factor.n_negative - a_state.factor.n_negative
            lam_a, lam_b = a_y[-1] / alpha, b_y[-1] / alpha
            lands_unsure = (lam_a - 1.0) * (lam_b - 1.0) <= 0 and dneg != 0
            chord = (b_y - a_y) / max(float(np.linalg.norm(b_y - a_y)), 1e-300)
            skew = float(np.arccos(np.clip(min(chord @ a_t, chord @ b_t), -1.0, 1.0)))
            if angle > opts.angle_max:
                why = f"tangent turned by {angle:.3g} rad"
            elif skew > opts.angle_max:
                # on a smooth arc the chord lies between the end tangents; across to another
                # branch it does not
                why = f"chord at {skew:.3g} rad to the end tangents (a jump to another branch)"
            elif abs(dneg) > 1:
                why = f"inertia changed by {dneg} in one step"
            elif lands_unsure and ds > 4 * opts.ds_min:
                why = "a critical point inside the step that crosses λ = 1"
            elif dneg != 0 and ds > max(opts.ds_locate, opts.ds_min):
                # a secant on the lowest eigenvalue μ(s) aims just beyond the critical point
                mu_a, mu_b = mode(a_state)[0], mode(b_state)[0]
                tau = mu_a / (mu_a - mu_b) if mu_a != mu_b else 0.5
                ds = float(min(max(ds * tau, 0.0) + 0.5 * opts.ds_locate, 0.95 * ds))
                locating = True
                log.debug("arc-length step across a critical point: retried with %.3g", ds)
                continue
            elif dneg != 0 and angle > opts.angle_target and not kink:
                # short, but the path turns sharply: two folds may hide in the step (dλ/ds turning
                # twice reads as a bifurcation); its kind is read only off a step that turns little.
                # Over a fold the turn shrinks with the step; where halving the step three times
                # leaves it more than half as large, the path has a kink (branches crossing)
                turns.append(angle)
                kink = (len(turns) >= 4 and turns[-1] > 0.5 * turns[-4]) or ds <= 2 * opts.ds_min
                if kink:
                    return (b_state, b_y, b_it, b_t, angle, dneg), ds, locating, ds_cap, kink, ""
                why, locating = f"tangent turned by {angle:.3g} rad across a critical point", True
            else:
                return (b_state, b_y, b_it, b_t, angle, dneg), ds, locating, ds_cap, kink, ""
        log.debug("arc-length step of %.3g rejected: %s", ds, why)
        if locating:
            ds_cap = ds
        if ds <= opts.ds_min:
            return None, ds, locating, ds_cap, kink, why
        ds = max(0.5 * ds, opts.ds_min)


def _snap_to(system, frm: CriticalPoint, a, b, ya, yb, alpha, f, opts) -> Snap:
    """The snap from the limit point ``frm`` to the stable path where it passes λ_from again (between
    accepted states a and b: Newton at λ_from, ``_land``), or at b if the path became stable only
    beyond it."""
    lam_a, lam_b = ya[-1] / alpha, yb[-1] / alpha
    if a.factor.n_negative == 0 and (lam_a - frm.lam) * (lam_b - frm.lam) <= 0 and lam_a != lam_b:
        st = _land(system, a, b, lam_a, lam_b, f, opts, lam=frm.lam)
        if st is not None:
            return _snap(frm, frm.lam, st)
    return _snap(frm, float(lam_b), b)


def _snap(frm: CriticalPoint, lam_to: float, after) -> Snap:
    """The :class:`geometry.critical.Snap` from the limit point ``frm`` to the state ``after`` at ``lam_to``, in
    λ (a caller that knows the controlled displacements at λ fills them in)."""
    return Snap(displacement_from=None, displacement_to=None, reactions_before=frm.reaction,
                reactions_after=tuple(float(v) for v in after.reaction), lam_from=frm.lam, lam_to=lam_to)
