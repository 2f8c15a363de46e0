"""Following a load path: substeps with cut-back, and arc length through critical points.

``march`` takes a converged Point from one load to another along the straight
line between them, in substeps that start as large as ``cap`` allows, are
halved when Newton rejects them (inversion, divergence, a stall, or the
stability guard of ``newton``) and grow again after easy steps. Under
displacement control, after ``arc_after`` successive rejections at the same
place it hands the rest of the segment to arc-length continuation
(``arclength.follow_path`` over the pad problem, ``PadPath``): the path is
followed through every critical point (a fold of the path, where λ turns
back: a snap under displacement control; a bifurcation) until it reaches the
target on a stable state, and the critical points and the snap are
reported. Only when that fails (budget, a lost branch) is the result a
failure, with a ``Fold`` naming the first limit point if one was passed.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field

import numpy as np

from geometry.critical import CriticalPoint, Snap
from geometry.outline import continuum_outline

from .arclength import ArcOptions, follow_path
from .newton import NewtonOptions, Point, newton, start_point

__all__ = ["Fold", "Substep", "MarchResult", "march", "fmt_load", "substep_of", "PadPath", "PadCritical",
           "describe_snap", "ARC_BUDGET"]

log = logging.getLogger(__name__)

_END = 1.0 - 1e-12
#: [m] the arc-length budget of a segment, as pad travel (the scaled arc length, ``arclength``, divided
#: by α/span): a path that has not reached a stable state at the target after this is not followed
#: further (the tip's path, 9.02 → 7.84 → 12.5 → 6.24 → 10 mm, is about 16 mm of pad travel)
ARC_BUDGET = 0.2
#: relative residual tolerance of the states along an arc-length path (the landing at the target is
#: converged to the solve's own ``rtol``): enough to follow the branch and count the tangent's
#: negative pivots, and it saves a Newton iteration or two per step
ARC_RTOL = 1e-6
#: [m] arc length starts this much pad travel before the state where the cut-backs gave up (``march``)
ARC_BACKOFF = 0.25e-3
#: [m] the first arc-length step, as pad travel
ARC_DS0 = 0.5e-3
#: the imperfection's size ε at a bifurcation (``arclength.ArcOptions.eps``; snap_rule: 1e-4)
ARC_EPS = 1e-4
#: [m] a step across a critical point is at most as long as this much pad travel (``ArcOptions.ds_locate``)
ARC_LOCATE = 20e-6
#: [m] the longest arc-length step, as pad travel (``ArcOptions.ds_max``)
ARC_STEP_MAX = 3e-3


def fmt_load(load, mode: str) -> str:
    """Pad loads for messages: "[10 mm]" or "[0.5 N]"."""
    if mode == "disp":
        return "[" + ", ".join(f"{v * 1e3:.4g} mm" for v in load) + "]"
    return "[" + ", ".join(f"{v:.4g} N" for v in load) + "]"


@dataclass(frozen=True)
class Fold:
    """The displacement-controlled path folds back near ``load`` [m] and could not be followed to the target."""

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
    passed a fold of the path but could not follow it to the target;
    ``passed_folds`` are the pad loads of the limit points it passed,
    ``critical`` every critical point passed (``PadCritical``), ``snap`` the
    snap (:class:`geometry.critical.Snap`) if the path lost stability at a limit point.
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
    critical: tuple = ()
    snap: "Snap | None" = None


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
    i_u0 = start.problem.i_u0
    accepted = [(0.0, start)]  # (s, Point) of the accepted substeps, the start first
    while s < _END:
        ds = min(ds, 1.0 - s)
        s_new = 1.0 if s + ds >= _END else s + ds
        trial = target.copy() if s_new == 1.0 else load0 + s_new * delta
        res = newton(point, trial, mode, opts)
        if not res.converged:
            reason, cuts, n_cut = res.reason, cuts + 1, n_cut + 1
            log.info("substep to %s rejected (%s); cutting back", fmt_load(trial, mode), res.reason)
            if mode == "disp" and arc_after is not None and cuts == arc_after:
                # the cut-backs creep up to the critical point, where the tangent is dominated by its
                # mode: arc length starts from the last state ARC_BACKOFF of pad travel before it (or
                # the segment's start), so that it approaches the critical point the same way whichever
                # waypoints led there
                k = max([i for i, (s_i, _) in enumerate(accepted) if (s - s_i) * span >= ARC_BACKOFF] or [0])
                s_k, p_k = accepted[k]
                del subs[k:]  # accepted[i] is subs[i - 1]: the arc re-follows the path from there
                arc = arc_through(p_k, load0, delta, s_k, opts, subs, ds_len=ARC_DS0 * _per_m(p_k, delta),
                                  earlier=_earlier(start, p_k, load0, delta))
                n_arc += arc.n_steps
                if arc.point is not None:
                    return MarchResult(arc.point, target.copy(), True, "", None, tuple(subs), n_cut, n_arc,
                                       arc.passed, arc.critical, arc.snap)
                reason = f"{reason}; then {arc.reason}"
                return MarchResult(point, current, False, reason, arc.fold, tuple(subs), n_cut, n_arc,
                                   arc.passed, arc.critical, arc.snap)
            if cuts > max_cutbacks:
                return MarchResult(point, current, False, f"{max_cutbacks} successive cut-backs; last failure: "
                                   f"{reason}", None, tuple(subs), n_cut, n_arc)
            ds *= 0.5
            continue
        du = float(np.abs(res.point.q[i_u0] - point.q[i_u0]).max())
        point, current, s, cuts = res.point, trial, s_new, 0
        subs.append(substep_of(point, trial, res.iterations, res.residual))
        accepted.append((s, point))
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




#: the reference's name of a critical point of a pad path, kept for one release
#: (:class:`geometry.critical.CriticalPoint`, shared by both models)
PadCritical = CriticalPoint


def describe_snap(sn: Snap) -> str:
    """The sentence of the snap ``sn`` of a pad path: :meth:`geometry.critical.Snap.describe`, the one sentence
    of both models (kept as a name for one release)."""
    return sn.describe()


class _PadState:
    """A state of the pad problem at free unknowns x and λ (see ``arclength``'s system)."""

    def __init__(self, path: "PadPath", point: Point, x: np.ndarray):
        self.point, self.x, self._path = point, x, path
        self._g = None
        pb = point.problem
        self.r = point.ev.reactions[: path.nf]
        self.tol_final = path.opts.atol + path.opts.rtol * point.ev.scale
        self.tol = path.opts.atol + max(path.opts.rtol, ARC_RTOL) * point.ev.scale
        self.reaction = pb.pad_forces(point.ev)

    @property
    def factor(self):
        return self.point.factor("disp")

    @property
    def g(self) -> np.ndarray:
        if self._g is None:
            self._g = self.point.K[: self._path.nf, self._path.nf:] @ self._path.delta
        return self._g

    @property
    def K(self):
        nf = self._path.nf
        return self.point.K[:nf, :nf]


class PadPath:
    """The displacement-controlled path of a pad problem, c(λ) = load0 + λ·delta [m], as an
    ``arclength`` system: x the free unknowns, r = Tᵀ f_int on them, ∂r/∂λ = K_fc·delta."""

    def __init__(self, problem, load0, delta, opts: NewtonOptions):
        self.problem, self.opts = problem, opts
        self.load0, self.delta = np.asarray(load0, float), np.asarray(delta, float)
        self.nf = problem.n_free("disp")
        self._n_red = problem.pads.n_red

    def load(self, lam: float) -> np.ndarray:
        return self.load0 + lam * self.delta

    def evaluate(self, x, lam):
        q = np.empty(self._n_red)
        q[: self.nf] = x
        q[self.problem.i_u0] = self.load(lam)
        ev = self.problem.evaluate(q)
        return None if ev is None else _PadState(self, Point(self.problem, ev), q[: self.nf].copy())

    def state_at(self, point: Point) -> _PadState:
        return _PadState(self, point, point.q[: self.nf].copy())

    def _field(self, phi):
        """(n_node, 2) translations of the P2 nodes for a free-unknown vector φ."""
        T = self.problem.pads.T
        u = T[:, : self.nf] @ phi
        return u.reshape(-1, 2)

    def max_translation(self, phi) -> float:
        return float(np.linalg.norm(self._field(phi), axis=1).max())

    def orient(self, phi):
        """φ with the front beam's tip moving in +x (into the finger), else by the back beam's tip."""
        uv = self._field(phi)
        locs = self.problem.disc.doflocs
        mesh = self.problem.mesh
        design = mesh.design
        if design is None:  # a strip: its top end
            ref = [locs[:, 1].argmax()]
        else:

            back = next(m for m in continuum_outline(design).members if m.family == "back")
            tip = np.asarray(design.tip, float)
            below = tip + 2 * design.R_node * (np.asarray(back.start) - tip) / np.linalg.norm(np.subtract(back.start, tip))
            ref = [int(np.argmin(np.linalg.norm(locs - p, axis=1))) for p in (tip, below)]
        big = float(np.abs(uv).max())
        for i in ref:
            if abs(uv[i, 0]) >= 1e-6 * big:
                return phi if uv[i, 0] > 0 else -phi
        return phi

    def where(self, phi) -> str:
        """The member (and the point [mm]) where φ's translation is largest."""
        uv = self._field(phi)
        i = int(np.argmax(np.linalg.norm(uv, axis=1)))
        p = self.problem.disc.doflocs[i]
        at = f"at ({p[0] * 1e3:.1f}, {p[1] * 1e3:.1f}) mm"
        design = self.problem.mesh.design
        if design is None:
            return at

        best, name, n_cross = np.inf, "", 0
        for m in continuum_outline(design).members:
            n_cross += m.family == "cross"
            a, b = np.asarray(m.start, float), np.asarray(m.end, float)
            t = float(np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0))
            d = float(np.linalg.norm(a + t * (b - a) - p))
            if d < best:
                best, name = d, (f"crossbeam {n_cross}" if m.family == "cross" else f"{m.family} beam")
        return f"on the {name} {at}"

    def critical(self, cp: CriticalPoint) -> CriticalPoint:
        """``cp`` with the pad displacements at its λ as its controlled values."""
        return dataclasses.replace(cp, values=self.load(cp.lam))

    def snap(self, sn: Snap | None) -> Snap | None:
        """``sn`` (in λ) with the pad displacements at its two states."""
        if sn is None:
            return None
        return dataclasses.replace(sn, displacement_from=tuple(float(v) for v in self.load(sn.lam_from)),
                                   displacement_to=tuple(float(v) for v in self.load(sn.lam_to)))


def _per_m(point: Point, delta) -> float:
    """α/span: the scaled arc length per metre of pad travel at ``point`` on the line along ``delta``."""
    pb = point.problem
    nf = pb.n_free("disp")
    v = point.factor("disp").solve(-(point.K[:nf, nf:] @ delta))
    return float(np.linalg.norm(v)) / float(np.abs(delta).max())


def _earlier(start: Point, point: Point, load0, delta) -> list:
    """Stable states before ``point`` on the line load0 + λ·delta, oldest first, as (Point, λ): the
    unloaded finger if the line passes through it, and the segment's start."""
    out = []
    k = int(np.argmax(np.abs(delta)))
    lam0 = -float(load0[k]) / float(delta[k])
    if lam0 < 0 and np.allclose(load0 + lam0 * delta, 0.0, atol=1e-12):
        zero = start_point(start.problem, start.problem.zero_state())
        if zero is not None:
            out.append((zero, lam0))
    if start is not point:
        out.append((start, 0.0))
    return out


@dataclass(frozen=True, eq=False)
class _Arc:
    point: Point | None
    n_steps: int
    reason: str = ""
    fold: Fold | None = None
    passed: tuple = ()
    critical: tuple = ()
    snap: Snap | None = None


def arc_through(start: Point, load0, delta, s0: float, opts: NewtonOptions, subs: list,
                ds_len: float, earlier=()) -> _Arc:
    """Follow the displacement-controlled path c(λ) = load0 + λ·delta from the stable ``start`` at λ = s0
    through every critical point to a stable state at λ = 1 (``arclength.follow_path``).

    Accepted steps are appended to ``subs``. The first step has length
    ``ds_len`` in the free unknowns [m]; steps are as long as ``ARC_STEP_MAX``
    of pad travel at most and a millionth of that at least (below that the
    branch is lost), steps across a critical point ``ARC_LOCATE``.
    ``earlier`` are (Point, λ) of stable states before ``start`` on the
    segment (where a bifurcation's imperfect path may start).
    """
    path = PadPath(start.problem, load0, delta, opts)
    st0 = path.state_at(start)
    # step lengths per metre of pad displacement, so that a path split into other waypoints is
    # followed by the same steps (the scaled λ part α·λ is then the pad displacement times α/span)
    per_m = _per_m(start, delta)
    aopts = ArcOptions(ds0=min(ds_len, ARC_STEP_MAX * per_m), ds_min=1e-6 * ARC_STEP_MAX * per_m,
                       ds_max=ARC_STEP_MAX * per_m, ds_locate=ARC_LOCATE * per_m, max_iter=opts.max_iter, eps=ARC_EPS,
                       budget=ARC_BUDGET / (float(np.abs(delta).max()) * max(abs(1.0 - s0), 1e-3)))
    back = [(p.q[: path.nf].copy(), lam) for p, lam in earlier if p.n_negative("disp") == 0]
    res = follow_path(path, st0.x, s0, aopts, earlier=back)
    for st, lam, it in zip(res.states[1:], res.lams[1:], res.iterations[1:]):
        subs.append(substep_of(st.point, path.load(lam), it, float(np.linalg.norm(st.r))))
    crit = tuple(path.critical(c) for c in res.critical)
    passed = tuple(c.disp_m for c in crit if c.kind == "limit")
    snap = path.snap(res.snap)
    if res.reached:
        return _Arc(res.state.point, res.n_steps, "", None, passed, crit, snap)
    fold = None
    if passed:
        at = passed[0]
        fold = Fold(at, f"the displacement-controlled path folds back (snap-back) near {fmt_load(at, 'disp')} "
                        f"and was not followed to a stable state at the target: {res.reason}")
    why = f"arc-length continuation through critical points failed: {res.reason}"
    return _Arc(None, res.n_steps, why if fold is None else fold.message, fold, passed, crit, snap)
