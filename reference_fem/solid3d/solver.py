"""Pads spanning the depth, supports, Newton with substeps, and ``solve_solid3d``.

Unknowns (u = T q, as in the 2D reference's ``solver.py``)
----------------------------------------------------------
Every x-DOF on pad k, on every node plane through the depth, follows the
rigid pad: u_x = u0_k + φ_k (Y − y0_k), ψ_k = φ_k·R_node; its y- and
z-DOFs are free (frictionless). The pad tilts about the depth axis only:
tilt about Y would be antisymmetric in Z and vanishes by the mid-plane
symmetry. The base Y = 0 is clamped (all three components, over the whole
depth), the mid-plane Z = 0 has u_z = 0 (symmetry), and so has Z = b/2 with
``outer_face="slide"``. q = [regular DOFs | ψ_1..ψ_m | u0_1..u0_m].

The half-depth model carries half of every pad force: the forces reported
(and those prescribed) are the whole finger's, 2 × the half model's.

Loading
-------
By displacement (u0 prescribed, the reactions are the pad forces) or by
force, along waypoints, each reached in substeps of at most ``max_step`` of
pad displacement (or its force equivalent from the initial compliance),
halved when an element inverts, Newton stalls, or its corrections move the
state further than its predictor did (Newton left the connected path, as
near a fold); a substep starts from the consistent predictor
K_ff Δq_f = −(r_f + K_fc Δc), with K_fc Δc formed element by element.
Convergence: ‖r_free‖ <= atol + rtol·‖Tᵀ f_int‖.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from reference_fem.solid3d.material import Solid3DState

from ..results import ReferenceResult
from ..validity import max_log_strain
from .assembly import (
    Evaluation,
    element_matvec,
    evaluate,
    lower_pattern,
    neo_hookean_tangent,
)
from .linalg import METHODS, Factor, SymmetricSolver
from .material import von_mises_3d
from .mesh import ExtrudedMesh

__all__ = ["PadProblem", "pad_problem", "solve_solid3d"]

log = logging.getLogger(__name__)

DEFAULT_MAX_STEP = 2e-3  # [m]
DEFAULT_RTOL = 1e-8
DEFAULT_MAX_ITER = 30
#: refactorise when the current factor would need more than this many further iterations: a tangent
#: and its factorisation cost about ten residual evaluations, and a fresh factor still needs two or three
_REFACTOR_COST = 6.0


@dataclass(eq=False)
class PadProblem:
    """The reduced system of one extruded mesh with a set of loaded pads (owns its patterns and factors).

    T : (n_dof, n_red) csr, u = T q; Tt its transpose; i_phi, i_u0 : (m,) indices of ψ and u0 in q;
    base_x, base_y : clamped vector DOFs (for the base reaction);
    method : the CHOLMOD factorisation, "ldlt" (exact inertia) or "llt" (``linalg.py``).
    """

    mesh: ExtrudedMesh
    labels: tuple
    T: sp.csr_matrix
    Tt: sp.csr_matrix
    i_phi: np.ndarray
    i_u0: np.ndarray
    base_x: np.ndarray
    base_y: np.ndarray
    method: str = "ldlt"
    _solvers: dict = field(default_factory=dict, repr=False)

    @property
    def m(self) -> int:
        return len(self.labels)

    @property
    def n_red(self) -> int:
        return self.T.shape[1]

    def n_free(self, mode: str) -> int:
        return self.n_red - self.m if mode == "disp" else self.n_red

    def solver(self, mode: str) -> SymmetricSolver:
        """The solver of the free block (disp: u0 excluded; force: all of q), pattern built once."""
        if mode not in self._solvers:
            t0 = time.perf_counter()
            Tf = self.T[:, : self.n_free(mode)]
            self._solvers[mode] = SymmetricSolver(lower_pattern(self.mesh.edofs, Tf), method=self.method)
            log.info("3D %s pattern: %.1f s", mode, time.perf_counter() - t0)
        return self._solvers[mode]

    def factor(self, mode: str, Ke: np.ndarray) -> Factor:
        """The free block's tangent from element tangents Ke (n_elem, 54, 54), factorised (with its inertia)."""
        s = self.solver(mode)
        return s.factor(s.pattern.data(Ke))


def pad_problem(mesh: ExtrudedMesh, labels, method: str = "ldlt") -> PadProblem:
    """Build u = T q for pads ``labels`` on ``mesh`` (module docstring); ``method`` as ``PadProblem``."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    base = mesh.base
    planes = np.arange(mesh.n_plane)
    clamped = np.concatenate([mesh.vector_dofs(mesh.base_s2, planes, i) for i in range(3)])
    sym_planes = [0, mesh.n_plane - 1] if mesh.outer_face == "slide" else [0]
    sym = mesh.vector_dofs(np.arange(mesh.n_s2), sym_planes, 2)
    pad_rows, pad_y = [], []
    for k in labels:
        j = int(np.nonzero(base.pad_labels == k)[0][0])
        s2 = mesh.pad_s2[int(k)]
        pad_rows.append(mesh.vector_dofs(s2, planes, 0))
        Y = np.tile(mesh.doflocs2[s2, 1], mesh.n_plane)
        pad_y.append((Y - base.pad_y[j]) / base.pad_half_length)
    pad_all = np.concatenate(pad_rows)
    fixed = np.union1d(clamped, sym)
    if len(np.unique(pad_all)) != len(pad_all) or np.intersect1d(pad_all, fixed).size:
        raise ValueError("pads overlap each other or the clamped base")
    regular = np.setdiff1d(np.arange(mesh.n_dof), np.concatenate([fixed, pad_all]))
    n_reg, m = len(regular), len(labels)
    rows, cols, vals = [regular], [np.arange(n_reg)], [np.ones(n_reg)]
    for j in range(m):
        n = len(pad_rows[j])
        rows += [pad_rows[j], pad_rows[j]]
        cols += [np.full(n, n_reg + m + j), np.full(n, n_reg + j)]
        vals += [np.ones(n), pad_y[j]]
    n_red = n_reg + 2 * m
    T = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(mesh.n_dof, n_red))
    return PadProblem(mesh=mesh, labels=tuple(int(k) for k in labels), T=T, Tt=sp.csr_matrix(T.T),
                      i_phi=np.arange(n_reg, n_reg + m), i_u0=np.arange(n_reg + m, n_red),
                      base_x=mesh.vector_dofs(mesh.base_s2, planes, 0), base_y=mesh.vector_dofs(mesh.base_s2, planes, 1),
                      method=method)


@dataclass(frozen=True)
class _Controls:
    mode: str
    rtol: float
    atol: float
    max_iter: int
    max_cutbacks: int
    max_correction: float
    max_step: float
    stability: bool


@dataclass(frozen=True, eq=False)
class _Start:
    """A converged state q (n_red,) with its tangent (ev.Ke) and that tangent's factor for the loading mode."""

    q: np.ndarray
    ev: Evaluation
    factor: Factor


def _evaluate(pb: PadProblem, q: np.ndarray, tangent: bool = True) -> Evaluation | None:
    ev = evaluate(pb.mesh, pb.T @ q, tangent=tangent)
    if not (np.all(ev.state.J > 0) and np.all(np.isfinite(ev.state.P))):
        return None
    return ev


def _residual(pb: PadProblem, ev: Evaluation, load: np.ndarray, mode: str) -> np.ndarray:
    """Tᵀ f_int, minus the half-model pad load under force control [N]."""
    r = pb.Tt @ ev.f
    if mode == "force":
        r[pb.i_u0] -= load
    return r


def _stale_iterations(rn: float, rn_prev: float, tol: float) -> float:
    """Iterations the current factor still needs to reach ``tol`` [N] at its observed linear rate rn / rn_prev."""
    rate = rn / rn_prev
    if not rate < 1.0:
        return math.inf
    return math.log(tol / rn) / math.log(rate) if rn > tol else 0.0


def start_point(pb: PadProblem, q: np.ndarray, mode: str, ev: Evaluation | None = None) -> _Start:
    """The tangent at the converged state q factorised for ``mode``: a substep's predictor and its stability.

    ``ev``: the evaluation at q if already made (its F gives the tangent; no second residual).
    """
    if ev is not None and ev.Ke is None:
        ev = dataclasses.replace(ev, Ke=neo_hookean_tangent(pb.mesh, ev.F, ev.state.J))
    ev = _evaluate(pb, q) if ev is None else ev
    if ev is None:
        raise ValueError("the start state has an inverted element (det F <= 0)")
    return _Start(q=q, ev=ev, factor=pb.factor(mode, ev.Ke))


def _substep(pb: PadProblem, st: _Start, c_from, c_to, ctl: _Controls):
    """Newton from the converged start ``st`` at load c_from to c_to: (q, ev, iterations, |r|) or (None, reason).

    Quasi-Newton: the predictor uses the start's factor, the predicted state
    (whose member rotations leave a residual of several N on the finger at a
    1 mm step) gets its own, and later the tangent is refactorised only when
    the current factor's observed rate |r_k| / |r_k-1| would need more than
    ``_REFACTOR_COST`` further iterations to reach the tolerance (or does not
    contract): a factorisation with its tangent costs about ten residual
    evaluations on the finger (2.6–3.3 s against 0.3 s at 140 k DOFs).
    """
    mode, nf = ctl.mode, pb.n_free(ctl.mode)
    q = st.q.copy()
    solve = st.factor
    r = _residual(pb, st.ev, c_to, mode)
    if mode == "disp":
        du_c = pb.T[:, pb.i_u0] @ (c_to - c_from)
        r = r + pb.Tt @ element_matvec(pb.mesh, st.ev.Ke, du_c)
        q[pb.i_u0] = c_to
    dq = solve(-r[:nf])
    q[:nf] += dq
    pred = float(np.linalg.norm(dq))
    corr = np.zeros(nf)
    rn_prev, n_fact = math.inf, 1
    for it in range(1, ctl.max_iter + 1):
        ev = _evaluate(pb, q, tangent=False)
        if ev is None:
            return None, f"element inversion (det F <= 0) in Newton iteration {it}"
        r = _residual(pb, ev, c_to, mode)
        rn = float(np.linalg.norm(r[:nf]))
        tol = ctl.atol + ctl.rtol * float(np.linalg.norm(pb.Tt @ ev.f))
        log.debug("3D Newton iteration %d: |r| = %.3g N, tolerance %.3g N (%d factorisations)", it, rn, tol, n_fact)
        if rn <= tol:
            return q, ev, it, rn
        if not math.isfinite(rn) or (n_fact > 4 and rn > rn_prev):
            return None, f"Newton diverging (residual {rn:.3g} N after {it} iterations)"
        if it == 1 or _stale_iterations(rn, rn_prev, tol) > _REFACTOR_COST:
            Ke = neo_hookean_tangent(pb.mesh, ev.F, ev.state.J)  # at the state just evaluated
            solve, n_fact = pb.factor(mode, Ke), n_fact + 1
            del Ke
        rn_prev = rn
        dq = solve(-r[:nf])
        q[:nf] += dq
        corr += dq
        if mode == "disp" and float(np.linalg.norm(corr)) > ctl.max_correction * pred:
            return None, "Newton corrections exceed the predictor (left the connected path, e.g. at a fold)"
    return None, f"no convergence in {ctl.max_iter} iterations (residual {rn:.3g} N)"


def _fmt(c: np.ndarray, mode: str) -> str:
    """A load in the whole finger's units (disp in mm, force = 2 × half-model force in N)."""
    return "[" + ", ".join(f"{v * 1e3:.4g} mm" if mode == "disp" else f"{2 * v:.4g} N" for v in c) + "]"


def _march(pb, q, ev, st, c_start, c_target, cap, ctl: _Controls, log_steps: list, cutbacks: list):
    """Substeps from c_start (converged at q, ev) to c_target; returns (q, ev, st, c_reached, reason).

    ``st`` is the start point (``start_point``) of q if already factorised, else None; the one
    returned belongs to the returned q or is None. Accepted substeps are appended to
    ``log_steps`` as (iterations, |r|, load), rejected ones to ``cutbacks``.
    """
    span = float(np.abs(c_target - c_start).max())
    s, ds, cuts, c_cur, reason = 0.0, 1.0 if span == 0 else min(1.0, cap / span), 0, c_start.copy(), ""
    while s < 1.0 - 1e-12:
        s_new = min(1.0, s + ds)
        trial = c_target.copy() if s_new >= 1.0 - 1e-12 else c_start + s_new * (c_target - c_start)
        if st is None:
            st = start_point(pb, q, ctl.mode, ev)
        elif not st.factor.current:  # a rejected substep refactorised in place: the start's tangent again
            st = _Start(q=st.q, ev=st.ev, factor=pb.factor(ctl.mode, st.ev.Ke))
        out = _substep(pb, st, c_cur, trial, ctl)
        if out[0] is None:
            reason, cuts = out[1], cuts + 1
            cutbacks.append(reason)
            log.info("3D substep to %s rejected (%s); cutting back", _fmt(trial, ctl.mode), reason)
            if cuts > ctl.max_cutbacks:
                return q, ev, st, c_cur, f"{ctl.max_cutbacks} successive cut-backs; last failure: {reason}"
            ds *= 0.5
            continue
        du = float(np.abs(out[0][pb.i_u0] - q[pb.i_u0]).max())
        q, ev, it, rn = out
        st, s, c_cur, cuts = None, s_new, trial, 0
        log_steps.append((it, rn, trial.copy()))
        log.info("3D substep to %s: %d iterations", _fmt(trial, ctl.mode), it)
        if it <= 8:
            grow = 2 * ds if ctl.mode == "disp" or du == 0 else min(2 * ds, ds * ctl.max_step / du)
            ds = min(grow, cap / span)
    return q, ev, st, c_cur, ""


def _check_path(values, m: int, name: str, unit: str) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    a = a.reshape(1, -1) if a.ndim <= 1 else a
    if a.ndim != 2 or a.shape[1] != m or a.shape[0] == 0:
        raise ValueError(f"{name} must have shape (n_pad,) or (n_way, n_pad) with n_pad = {m}, got {np.shape(values)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite (in {unit}), got {values!r}")
    return a


def _initial_force_cap(pb: PadProblem, st: _Start, max_step: float) -> float:
    """Half-model force step [N] that moves a pad by about max_step from the unloaded state (st: force mode)."""
    E = np.zeros((pb.n_red, pb.m))
    E[pb.i_u0, np.arange(pb.m)] = 1.0
    C = np.column_stack([st.factor(E[:, j]) for j in range(pb.m)])[pb.i_u0]
    return max_step / float(np.abs(C).sum(axis=1).max())


def solve_solid3d(
    mesh: ExtrudedMesh,
    nodes,
    force=None,
    disp=None,
    max_step: float = DEFAULT_MAX_STEP,
    rtol: float = DEFAULT_RTOL,
    atol: float | None = None,
    max_iter: int = DEFAULT_MAX_ITER,
    max_cutbacks: int = 6,
    max_correction: float = 1.0,
    keep_field: bool = True,
    problem: PadProblem | None = None,
    stability: bool = False,
) -> ReferenceResult:
    """Push pads of the extruded finger by force or displacement along waypoints.

    Parameters
    ----------
    mesh : ExtrudedMesh
        From ``extrude(build_mesh(design, ...))``.
    nodes : sequence of int
        Loaded contact labels; the other pads are traction free.
    force, disp : array_like
        Exactly one, shape (n_pad,) or (n_way, n_pad): the whole finger's x-force
        on each pad [N] or the pad x-displacement u0 [m], +x into the finger.
    max_step : float
        Largest pad-displacement change per substep [m] (under force control
        converted with the initial compliance).
    rtol, atol : float
        Newton tolerance ‖r_free‖ <= atol + rtol‖Tᵀ f_int‖ [N]; default atol = 1e-12·E·b·h.
    max_iter, max_cutbacks, max_correction
        Newton iterations per substep; successive halvings before giving up;
        largest ratio of accumulated Newton corrections to the predictor (disp).
    problem : PadProblem, optional
        A ``pad_problem(mesh, nodes)`` reused across calls (keeps its patterns and symbolic
        factorisations; its ``method`` chooses the factorisation).
    stability : bool
        Displacement control: factorise the free tangent at each reached waypoint's state
        (the next substep's predictor reuses it; at the last waypoint it costs one more
        factorisation, about a sixth of a one-substep solve) and report whether it is
        positive definite. Off by default, as before: ``stable`` is then None.

    Returns
    -------
    ReferenceResult
        ``plane="3d"``; ``n_dof``/``n_elem`` count the 3D field and wedges;
        ``points``/``triangles``/``vertex_displacements`` are the mid-plane Z = 0
        and ``von_mises_Pa`` the mid-plane layer's element means, so the 2D
        plotting and export apply. Unreached waypoints are NaN, with the reason.
        ``stable``: the free tangent at the last reached waypoint positive definite
        (None under force control, without ``stability``, or unknown); the message
        names any earlier reached waypoint whose tangent was not.
    """
    t0 = time.perf_counter()
    pb, mode, path, ctl = _setup(mesh, nodes, force, disp, max_step, rtol, atol, max_iter, max_cutbacks,
                                 max_correction, problem, stability)
    w = _walk(pb, path, ctl)
    iters = tuple(s[0] for s in w.steps)
    message = w.message
    if w.n_reached == len(path):
        message = (f"converged: {len(path)} waypoint(s) reached in {len(w.steps)} substeps ({sum(iters)} Newton "
                   f"iterations, {w.n_cutbacks} cut-backs); neo-hookean, 3D solid ({mesh.describe()}), pad contact")
    n_neg = [k for k in w.n_negative[: w.n_reached] if k is not None]
    stable = None if not w.n_reached or w.n_negative[w.n_reached - 1] is None else w.n_negative[w.n_reached - 1] == 0
    bad = [j + 1 for j, k in enumerate(w.n_negative[: w.n_reached]) if k]
    if bad:
        message += f"; free tangent not positive definite at waypoint(s) {bad}"
    elif n_neg and len(n_neg) == w.n_reached:
        message += "; free tangent positive definite at every reached waypoint"
    u = pb.T @ w.q
    vm = von_mises_3d(w.ev.F[: mesh.n_tri], _layer0(w.ev.state, mesh.n_tri)).mean(axis=1)
    vert = mesh.vertex_s2
    vert_u = np.column_stack([u[3 * vert], u[3 * vert + 1]])
    m = pb.m
    return ReferenceResult(
        nodes=pb.labels, forces_N=w.forces, displacements_m=w.disps, tilts_rad=w.tilts, base_reaction_N=w.base_R,
        converged=w.n_reached == len(path), message=message, n_reached=w.n_reached, loading=mode, targets=path,
        iterations=iters, residual_norms=tuple(s[1] for s in w.steps),
        substep_loads=np.array([s[2] * (2 if mode == "force" else 1) for s in w.steps]).reshape(-1, m),
        n_cutbacks=w.n_cutbacks, n_dof=mesh.n_dof, n_elem=mesh.n_elem, material="neo-hookean", plane="3d",
        contact="pad", mesh_size=mesh.base.mesh_size, points=mesh.base.points, triangles=mesh.base.triangles,
        vertex_displacements=vert_u if keep_field else np.empty((0, 2)), u=u if keep_field else np.empty(0),
        von_mises_Pa=vm if keep_field else np.empty(0), wall_time_s=time.perf_counter() - t0,
        waypoint_messages=w.messages, max_strain=w.strains, strain_at_m=w.strain_at, stable=stable,
    )


def _setup(mesh, nodes, force, disp, max_step, rtol, atol, max_iter, max_cutbacks, max_correction, problem,
           stability):
    """Checked inputs of ``solve_solid3d``: (problem, mode, path (n_way, m), controls)."""
    base = mesh.base
    nodes = [nodes] if isinstance(nodes, (int, np.integer)) and not isinstance(nodes, bool) else nodes
    labels = [base.check_label(k) for k in nodes]
    if not labels or len(set(labels)) != len(labels):
        raise ValueError(f"nodes must name distinct contact nodes, got {labels}")
    if (force is None) == (disp is None):
        raise ValueError("give exactly one of force (N) or disp (m)")
    mode = "force" if force is not None else "disp"
    path = _check_path(force if mode == "force" else disp, len(labels), mode, "N" if mode == "force" else "m")
    if not (math.isfinite(max_step) and max_step > 0):
        raise ValueError(f"max_step must be a positive length in m, got {max_step!r}")
    pb = pad_problem(mesh, labels) if problem is None else problem
    if pb.mesh is not mesh or pb.labels != tuple(labels):
        raise ValueError("problem was built for another mesh or other pads")
    atol = 1e-12 * base.E * base.b * base.mesh_size if atol is None else atol
    ctl = _Controls(mode, rtol, atol, max_iter, max_cutbacks, max_correction, max_step, bool(stability))
    return pb, mode, path, ctl


@dataclass
class _Walk:
    """The waypoints' outcome: per waypoint (n_way, m) forces [N], pad displacements [m], tilts [rad],
    base reaction (n_way, 2) [N], largest log strain and where, free-tangent negative pivots (or None);
    the final state q, ev; the substeps (iterations, |r|, load), cut-backs and messages."""

    forces: np.ndarray
    disps: np.ndarray
    tilts: np.ndarray
    base_R: np.ndarray
    strains: np.ndarray
    strain_at: np.ndarray
    n_negative: list
    q: np.ndarray
    ev: Evaluation
    steps: list
    n_cutbacks: int = 0
    n_reached: int = 0
    message: str = ""
    messages: tuple = ()


def _walk(pb: PadProblem, path: np.ndarray, ctl: _Controls) -> _Walk:
    """March through the waypoints ``path`` (n_way, m) (whole-finger units), recording each reached one."""
    mesh, base, mode, m = pb.mesh, pb.mesh.base, ctl.mode, pb.m
    n_way = path.shape[0]
    load = path / 2 if mode == "force" else path  # half-depth model
    q = np.zeros(pb.n_red)
    st = start_point(pb, q, mode)
    cap = ctl.max_step if mode == "disp" else _initial_force_cap(pb, st, ctl.max_step)
    w = _Walk(*(np.full((n_way, m), np.nan) for _ in range(3)), np.full((n_way, 2), np.nan), np.full(n_way, np.nan),
              np.full((n_way, 2), np.nan), [None] * n_way, q, st.ev, [], messages=("",) * n_way)
    cutbacks, c_cur, ev = [], np.zeros(m), st.ev
    for j in range(n_way):
        q, ev, st, c_cur, reason = _march(pb, q, ev, st, c_cur, load[j], cap, ctl, w.steps, cutbacks)
        if reason:
            w.message = (f"waypoint {j + 1} of {n_way} ({mode} {_fmt(load[j], mode)} at nodes {list(pb.labels)}) "
                         f"not reached: stopped at {_fmt(c_cur, mode)} ({reason})")
            log.warning("3D reference: %s", w.message)
            w.messages = ("",) * j + (w.message,) * (n_way - j)
            break
        if mode == "disp" and ctl.stability:
            st = start_point(pb, q, mode, ev) if st is None else st
            w.n_negative[j] = st.factor.n_negative
        r = pb.Tt @ ev.f
        w.forces[j] = 2 * r[pb.i_u0]
        w.disps[j], w.tilts[j] = q[pb.i_u0], q[pb.i_phi] / base.pad_half_length
        w.base_R[j] = [2 * ev.f[pb.base_x].sum(), 2 * ev.f[pb.base_y].sum()]
        w.strains[j], k = max_log_strain(ev.F)
        w.strain_at[j] = base.points[base.triangles[k % mesh.n_tri]].mean(axis=0)  # layers of the in-plane mesh
        w.n_reached = j + 1
    w.q, w.ev, w.n_cutbacks = q, ev, len(cutbacks)
    return w


def _layer0(state, n_tri: int):

    return Solid3DState(P=state.P[:n_tri], A=None, J=state.J[:n_tri])
