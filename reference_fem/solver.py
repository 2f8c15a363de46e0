"""The public ``solve_reference``: a load path of waypoints on the pad problem.

By displacement, the pad displacements u0 are prescribed and the reaction
Tᵀ f_int at u0 is the pad force; by force, u0 is an unknown loaded by the
given force. Both solve the same equations (``problem.PadProblem``), so one
is the exact inverse of the other. A path of waypoints is followed in order
by ``continuation.march`` (substeps, cut-back, arc length through critical
points to a stable state at each waypoint),
each substep by ``newton.newton`` (consistent predictor, stability guard).
Three ways to reach force waypoints: plainly along the force path; guided
(displacement control to a nearby displacement, then release to the force);
or released from given start states (the states of a displacement path).
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np

from geometry.depth import DEFAULT_PLANE, plane_label
from geometry.design import MAX_FORCE_EBH

from .continuation import MarchResult, describe_snap, fmt_load, march, substep_of
from .material import cauchy_von_mises
from .mesh import ReferenceMesh, build_strip_mesh
from .newton import NewtonOptions, Point, newton, start_point
from .problem import PadProblem, PadSystem, pad_system
from .results import ReferenceResult
from .validity import max_log_strain

__all__ = ["solve_reference", "solve_strip", "PadSystem", "pad_system"]

log = logging.getLogger(__name__)

DEFAULT_MAX_STEP = 2e-3  # [m] largest pad displacement change per substep (see solve_reference)
DEFAULT_RTOL = 1e-9
DEFAULT_MAX_ITER = 25


def load_limits(mesh: ReferenceMesh) -> dict:
    """The largest |pad displacement| [m] and |pad force| [N] a solve on ``mesh`` accepts.

    A finger: its design's rule (:meth:`geometry.FinRayDesign.load_limits`, the beam model's and the
    CLI's too). A strip: its larger extent, and ``MAX_FORCE_EBH``·E·b·h with h its thickness.
    """
    design = getattr(mesh, "design", None)
    if design is not None:
        return design.load_limits()
    extent = np.ptp(mesh.points, axis=0)
    return {"m": float(extent.max()), "N": MAX_FORCE_EBH * float(mesh.E) * float(mesh.b) * float(extent.min())}


def _as_path(values, m: int, name: str, unit: str, limit: float | None = None) -> np.ndarray:
    """``values`` as a (n_way, m) path; ValueError naming ``name`` and ``unit`` for a wrong shape, a non-finite
    value, or a magnitude beyond ``limit`` (see ``load_limits``)."""
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numbers (in {unit}), got {values!r:.80}") from None
    if a.ndim == 0:
        a = a.reshape(1, 1)
    elif a.ndim == 1:
        a = a.reshape(1, -1)
    if a.ndim != 2 or a.shape[1] != m:
        raise ValueError(
            f"{name} must have shape (n_pad,) or (n_way, n_pad) with n_pad = {m} loaded nodes, got shape {np.shape(values)}"
        )
    if a.shape[0] == 0:
        raise ValueError(f"{name} must hold at least one waypoint")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite (in {unit}), got {values!r}")
    if limit is not None and np.abs(a).max() > limit:
        why = ("the finger's width: the pad would cross the back beam" if unit == "m" else
               f"{MAX_FORCE_EBH:g}·E·b·h with h the thinnest wall, a force that would double the wall's length")
        raise ValueError(f"{name} of {np.abs(a).max():.4g} {unit} is beyond what the model represents: "
                         f"|{name}| must be at most {limit:.4g} {unit} ({why})")
    return a


class _Record:
    """What a solve has found so far, waypoint by waypoint (filled in by the three loaders)."""

    def __init__(self, problem: PadProblem, n_way: int, return_states: bool):
        m = problem.m
        self.problem = problem
        self.forces = np.full((n_way, m), np.nan)
        self.disps = np.full((n_way, m), np.nan)
        self.tilts = np.full((n_way, m), np.nan)
        self.base = np.full((n_way, 2), np.nan)
        self.states = np.full((n_way, problem.pads.n_red), np.nan) if return_states else np.empty((0, 0))
        self.strains = np.full(n_way, np.nan)
        self.strain_at = np.full((n_way, 2), np.nan)
        self.messages = [""] * n_way
        self.substeps: list = []
        self.n_cut = self.n_arc = 0
        self.last: Point | None = None
        self.fold = None
        self.passed: list = []
        self.critical: list = []
        self.snaps: list = []

    def waypoint(self, j: int, point: Point) -> None:
        pb, ev = self.problem, point.ev
        ps = pb.pads
        self.forces[j] = pb.pad_forces(ev)
        self.disps[j] = ev.q[ps.i_u0]
        self.tilts[j] = ev.q[ps.i_phi] / pb.mesh.pad_half_length if len(ps.i_phi) else np.nan
        self.base[j] = [ev.f[2 * ps.base_s].sum(), ev.f[2 * ps.base_s + 1].sum()]
        if self.states.size:
            self.states[j] = ev.q
        self.strains[j], k = max_log_strain(ev.F, ev.state.lam3 if pb.f < 1.0 else None)
        mesh = pb.mesh
        self.strain_at[j] = mesh.points[mesh.triangles[k]].mean(axis=0)
        self.last = point

    def marched(self, res: MarchResult) -> None:
        self.substeps.extend(res.substeps)
        self.n_cut += res.n_cutbacks
        self.n_arc += res.n_arc_steps
        if res.fold is not None:
            self.fold = res.fold
        self.passed.extend(res.passed_folds)
        self.critical.extend(res.critical)
        if res.snap is not None:
            self.snaps.append(res.snap)
        if res.substeps:
            self.last = res.point


def _force_step_cap(problem: PadProblem, max_step: float) -> float:
    """The force equivalent [N] of ``max_step`` from the initial compliance ∂u0/∂F (kept per mesh and pads)."""
    mesh = problem.mesh
    key = ("compliance", tuple(problem.labels), problem.contact, problem.material, problem.plane, problem.f)

    def compliance():
        p0 = start_point(problem, problem.zero_state())
        rhs = np.zeros((problem.pads.n_red, problem.m))
        rhs[problem.i_u0, np.arange(problem.m)] = 1.0
        return float(np.abs(p0.factor("force").solve(rhs)[problem.i_u0]).sum(axis=1).max())

    return max_step / mesh.memo(key, compliance)


def _plain(problem, rec, path, loading, opts, cap, kw) -> str:
    """Waypoints in order along the load path from the unloaded state; "" or why the path stops."""
    point = start_point(problem, problem.zero_state())
    current = np.zeros(problem.m)
    for j, target in enumerate(path):
        left = kw["max_substeps"] - len(rec.substeps)
        res = march(point, current, target, loading, opts, cap, kw["max_cutbacks"], max(left, 1),
                    kw["arc_after"] if loading == "disp" else None)
        rec.marched(res)
        if not res.reached:
            head = (f"waypoint {j + 1} of {len(path)} ({loading} {fmt_load(target, loading)} at nodes "
                    f"{problem.labels}) not reached: stopped at {fmt_load(res.load, loading)}")
            if res.fold is not None:
                return f"{head}: {res.fold.message} (found by arc-length continuation after cut-backs)"
            return f"{head} ({res.reason})"
        point, current = res.point, target.copy()
        rec.waypoint(j, point)
    return ""


def _guided(problem, rec, path, guide, opts, force_cap, kw) -> str:
    """Each force waypoint: displacement control to its guide, then release to the force."""
    point = start_point(problem, problem.zero_state())
    for j in range(len(path)):
        res = march(point, point.q[problem.i_u0], guide[j], "disp", opts, opts.max_step, kw["max_cutbacks"])
        if not res.reached and j > 0:
            # near a buckling load the path from the previous force state can stall where the
            # displacement path from the unloaded finger passes: start the guide from there
            p0 = start_point(problem, problem.zero_state())
            res = march(p0, np.zeros(problem.m), guide[j], "disp", opts, opts.max_step, kw["max_cutbacks"])
        rec.marched(res)
        if res.reached:
            f_guide = problem.pad_forces(res.point.ev)
            # steps of the initial force step, or of half the force already carried (stiffened
            # states, e.g. node 1 stretching its base segment, carry tens of N)
            cap = max(force_cap, 0.5 * float(np.abs(f_guide).max()))
            res = march(res.point, f_guide, path[j], "force", opts, cap, kw["max_cutbacks"])
            rec.marched(res)
        if not res.reached:
            return (f"waypoint {j + 1} of {len(path)} (force {fmt_load(path[j], 'force')} guided by "
                    f"{fmt_load(guide[j], 'disp')} at nodes {problem.labels}) not reached: {res.reason}")
        point = res.point
        rec.waypoint(j, point)
    return ""


def _start_points(problem, starts, cache: dict):
    """start Point k (None where the state is missing or inverted), each evaluated and factorised once."""

    def get(k):
        if k not in cache:
            ok = np.all(np.isfinite(starts[k]))
            cache[k] = start_point(problem, starts[k]) if ok else None
        return cache[k]

    return get


def _nearest_on_path(problem, starts, get, load):
    """q on the path 0 → starts[0] → starts[1] … at the point nearest ``load`` in pad reactions (or None)."""
    pts_q, pts_f = [problem.zero_state()], [np.zeros(problem.m)]
    for k in range(len(starts)):
        p = get(k)
        if p is None:
            break
        pts_q.append(p.q)
        pts_f.append(problem.pad_forces(p.ev))
    best, best_d = None, np.inf
    for a in range(len(pts_q) - 1):
        fa, df = pts_f[a], pts_f[a + 1] - pts_f[a]
        den = float(df @ df)
        if den == 0:
            continue
        hi = 2.0 if a == len(pts_q) - 2 else 1.0  # extrapolate past the last state by one segment at most
        t = min(max(float((load - fa) @ df) / den, 0.0), hi)
        d = float(np.linalg.norm(fa + t * df - load))
        if d < best_d:
            best, best_d = pts_q[a] + t * (pts_q[a + 1] - pts_q[a]), d
    return best


def _released(problem, rec, path, starts, opts, force_cap, kw, cache, force_limit) -> str:
    """Each force waypoint j released from start state j (see ``solve_reference``); "" or the failures."""
    get = _start_points(problem, starts, cache)
    n_way, failures = len(path), []
    for j in range(n_way):
        why = _release_one(problem, rec, j, path[j], starts, get, opts, force_cap, kw, force_limit)
        if why:
            rec.messages[j] = f"waypoint {j + 1} of {n_way} (force {fmt_load(path[j], 'force')}): {why}"
            failures.append(rec.messages[j])
            log.warning(rec.messages[j])
    if not failures:
        return ""
    return f"{len(failures)} of {n_way} waypoint(s) not reached at nodes {problem.labels}: " + "; ".join(failures)


def _release_one(problem, rec, j, force, starts, get, opts, force_cap, kw, force_limit) -> str:
    """Waypoint j: modified Newton, then full Newton, from start state j, then Newton from the nearest path
    point, then the full march."""
    if force_limit is not None and problem.m == 1 and abs(float(force[0])) > force_limit:
        return (f"no equilibrium on the connected path: {abs(float(force[0])):.4g} N exceeds the largest force, "
                f"{force_limit:.4g} N, that the pad carries on its displacement path before it folds")
    if not np.all(np.isfinite(starts[j])):
        return "no start state"
    start = get(j)
    if start is None:
        return "element inversion (det F <= 0) in the start state"
    res = newton(start, force, "force", opts, fixed=start.factor("force"))
    if not res.converged:
        # full Newton from the same state: the equilibrium under the force next to it, also where the
        # state is unstable under force control (past a snap its force falls as the push grows, and
        # the modified iteration slows down there)
        res = newton(start, force, "force", opts)
    if not res.converged:
        # far from the state's own reactions: Newton from the point of the displacement path
        # (piecewise linear through the start states) whose pad reactions are nearest the force
        guess = _nearest_on_path(problem, starts, get, force)
        p_guess = None if guess is None else start_point(problem, guess)
        if p_guess is not None:
            res = newton(p_guess, force, "force", opts)
    if res.converged:
        rec.substeps.append(substep_of(res.point, force, res.iterations, res.residual))
        rec.waypoint(j, res.point)
        return ""
    f_start = problem.pad_forces(start.ev)
    cap = max(force_cap, 0.5 * float(np.abs(f_start).max()))
    march_res = march(start, f_start, force, "force", opts, cap, kw["max_cutbacks"], kw["max_substeps"])
    rec.marched(march_res)
    if not march_res.reached:
        return f"not reached from the state at {fmt_load(start.q[problem.i_u0], 'disp')}: {march_res.reason}"
    rec.waypoint(j, march_res.point)
    return ""


def solve_reference(
    mesh: ReferenceMesh,
    nodes,
    force=None,
    disp=None,
    material: str = "neo-hookean",
    plane: str | None = None,
    contact: str | None = None,
    max_step: float = DEFAULT_MAX_STEP,
    max_force_step: float | None = None,
    rtol: float = DEFAULT_RTOL,
    atol: float | None = None,
    max_iter: int = DEFAULT_MAX_ITER,
    max_cutbacks: int = 12,
    max_substeps: int = 200,
    arc_after: int = 4,
    keep_field: bool = True,
    guide_disp=None,
    start_states=None,
    return_states: bool = False,
    start_cache: dict | None = None,
    max_correction: float = 1.0,
    inertia_guard: bool = True,
    force_limit: float | None = None,
    backend: str | None = None,
    strain_weight: float | None = None,
) -> ReferenceResult:
    """Load pads of the reference finger by force or by displacement along a path.

    Parameters
    ----------
    mesh : ReferenceMesh
        From ``build_mesh`` (or ``build_strip_mesh``); reused across calls.
    nodes : sequence of int
        Contact labels of the loaded pads (others are traction free).
    force, disp : array_like
        Exactly one: shape (n_pad,) or (n_way, n_pad), the x-force on each
        pad [N] or its x-displacement u0 [m], +x into the finger. Rows are
        waypoints reached in order from the unloaded state.
    material : {"neo-hookean", "svk"}
    plane : {"depth", "stress", "strain"}, optional
        The 2D idealisation (``geometry.depth``): "depth" mixes the plane-stress and plane-strain
        energies by the depth law's weight f of the mesh's design (or ``strain_weight``); "stress"
        and "strain" are f = 0 and f = 1. Default: "depth" on a finger's mesh, "stress" on a strip
        (``build_strip_mesh``: no crossbeam spacing for the depth law; the beam-theory checks).
    contact : {"pad", "point"}, optional
        Default: ``mesh.contact``.
    max_step : float
        Largest change of any pad displacement per substep [m]. The
        stability guard sees a critical point that an iterate or the end of a
        substep passes, but a substep wider than an S-shaped pair of folds
        can converge on the far branch with every iterate stable (node 1 of
        the default finger folds at 9.26 mm and a 7 → 10 mm substep lands
        beyond it): the default 2 mm keeps substeps below the folds' width
        on the finger's paths.
    max_force_step : float, optional
        Largest change of any pad force in the first substep [N]; default
        max_step divided by the initial compliance (infinity norm). Later
        force steps never exceed it and shrink where the finger has softened,
        so that the pad displacement changes by at most about max_step.
    rtol, atol : float
        Newton stops when ‖r_free‖ <= atol + rtol·‖Tᵀ f_int‖ [N]; default
        atol = 1e-12·E·b·h with h the mesh size.
    max_iter : int
        Newton iterations per substep before the step is cut back.
    max_cutbacks : int
        Consecutive halvings of a substep before giving up.
    max_substeps : int
        Accepted substeps over the whole path before giving up.
    arc_after : int
        Under displacement control, after this many successive cut-backs
        switch to arc-length continuation for the rest of the segment (a
        fold of the path, where no nearby equilibrium exists for a slightly
        larger displacement).
    keep_field : bool
        Keep the displacement field and stresses in the result.
    guide_disp : array_like, optional
        Force loading only, same shape as ``force``: before each force
        waypoint the pads are first brought to these displacements [m] by
        displacement control, then released to carry the waypoint's force
        (Newton from there, with force substeps if needed). This finds the
        equilibrium under the force that lies next to the guide, also past a
        force limit point where plain force loading has no nearby
        equilibrium on its path (it would snap).
    start_states : array_like, optional
        Force loading only, shape (n_way, n_red): waypoint j is solved by
        Newton (force substeps from the state's own pad reactions, with
        cut-back) from the reduced state ``start_states[j]``, typically the
        ``states`` of a displacement-loaded solve on the same mesh, pads and
        contact at displacements near the answer. Each waypoint starts
        afresh, so one that fails (or whose row is NaN: no start state) does
        not stop the others. This is the guided solve with the guide path
        already computed, and shares one displacement path among many force
        vectors. Each waypoint first tries modified Newton with the start
        state's factorised tangent (the force is usually within a few % of
        the state's own pad reactions): at most 12 iterations, each
        reducing the residual at least threefold; then full Newton from
        the point of the displacement path (piecewise linear through the
        unloaded state and the start states) whose pad reactions are
        nearest the force; then the full march with cut-back from the start
        state.
    start_cache : dict, optional
        With ``start_states``: a dict shared by calls on the same states (and
        the same mesh, pads and material), in which each start state's
        residual and factorised tangent are kept, so that many force paths
        from one displacement path factorise each state once.
    return_states : bool
        Keep the reduced state at every waypoint in ``result.states``.
    max_correction : float
        Under displacement control a substep whose Newton corrections move
        the free unknowns further than its predictor did (norm ratio above
        this) is rejected and cut back (a secondary guard against leaving
        the connected path; ``inf`` disables it).
    inertia_guard : bool
        Under displacement control a substep is rejected when the tangent of
        an iterate or of the converged state has more negative eigenvalues
        (negative pivots of its factorisation) than the start state's: the
        step crosses a limit or bifurcation point. The cut-backs then hand
        the segment to arc-length continuation, which follows the path
        through every critical point to a stable state at the waypoint and
        reports them (``critical_points``, ``snaps``; docs/formulas.md).
    force_limit : float, optional
        With ``start_states`` on a single pad: the largest force [N] the pad
        carries on the connected displacement path before its first fold
        (``validation.run.reference.path_force_limit`` of a displacement solve that
        passed a fold or stopped at one). A force waypoint beyond it has no
        equilibrium on the connected force path and is reported at once,
        without a search.
    backend : {"cholmod", "superlu"}, optional
        Sparse factorisation (``linalg``); default CHOLMOD when installed.
    strain_weight : float, optional
        The plane-strain weight f in [0, 1] of ``plane="depth"``, instead of the depth law's.

    Returns
    -------
    ReferenceResult
        ``converged=False`` with a message (which waypoint, what load, why) and
        NaN for unreached waypoints when the path cannot be followed.

    Raises
    ------
    geometry.DesignError
        A node label that does not exist.
    ValueError
        Bad loading arguments (both or neither of force/disp, wrong shape,
        non-finite values, magnitudes beyond ``load_limits(mesh)``: a pad
        displacement beyond the finger's width, a force beyond
        ``MAX_FORCE_EBH``·E·b·h), unknown material/plane/contact, duplicate nodes.
    """
    t_start = time.perf_counter()
    contact = mesh.contact if contact is None else contact
    labels = _check_nodes(mesh, nodes)
    if (force is None) == (disp is None):
        raise ValueError("give exactly one of force (N) or disp (m)")
    if plane is None:
        plane = DEFAULT_PLANE if mesh.design is not None else "stress"
    problem = PadProblem(mesh, labels, contact, material, plane, backend=backend, strain_weight=strain_weight)
    loading = "force" if force is not None else "disp"
    path, guide, starts = _check_paths(problem, force if loading == "force" else disp, loading, guide_disp,
                                       start_states)
    if not (math.isfinite(max_step) and max_step > 0):
        raise ValueError(f"max_step must be a positive length in m, got {max_step!r}")
    opts = NewtonOptions(rtol=rtol, atol=problem.atol() if atol is None else atol, max_iter=max_iter,
                         max_correction=max_correction, inertia_guard=inertia_guard, max_step=float(max_step))
    kw = dict(max_cutbacks=max_cutbacks, max_substeps=max_substeps, arc_after=arc_after)
    force_cap = float("inf")
    if loading == "force":
        force_cap = float(max_force_step) if max_force_step is not None else _force_step_cap(problem, max_step)
    rec = _Record(problem, len(path), return_states)
    if starts is not None:
        message = _released(problem, rec, path, starts, opts, force_cap, kw,
                            {} if start_cache is None else start_cache, force_limit)
    elif guide is not None:
        message = _guided(problem, rec, path, guide, opts, force_cap, kw)
    else:
        message = _plain(problem, rec, path, loading, opts, force_cap if loading == "force" else max_step, kw)
    return _result(problem, rec, path, loading, message, keep_field, time.perf_counter() - t_start, starts is None)


def _check_nodes(mesh: ReferenceMesh, nodes) -> list:
    """The distinct contact labels of ``nodes`` (one label or a list); DesignError or ValueError otherwise."""
    if isinstance(nodes, (int, np.integer)) and not isinstance(nodes, bool):
        nodes = [nodes]
    labels = [mesh.check_label(k) for k in nodes]
    if not labels:
        raise ValueError("nodes must name at least one contact node")
    if len(set(labels)) != len(labels):
        raise ValueError(f"nodes must be distinct, got {labels}")
    return labels


def _check_paths(problem: PadProblem, values, loading: str, guide_disp, start_states):
    """(path, guide, starts) of ``solve_reference``: the load path (n_way, m) within ``load_limits``, the
    guiding displacements and the start states of a force path (or None); ValueError naming what is wrong."""
    m = problem.m
    limits = load_limits(problem.mesh)
    path = (_as_path(values, m, "force", "N", limits["N"]) if loading == "force"
            else _as_path(values, m, "disp", "m", limits["m"]))
    guide = None
    if guide_disp is not None:
        if loading != "force":
            raise ValueError("guide_disp (m) applies to force loading only")
        guide = _as_path(guide_disp, m, "guide_disp", "m", limits["m"])
        if guide.shape != path.shape:
            raise ValueError(f"guide_disp must have the shape of force {path.shape}, got {guide.shape}")
    starts = None
    if start_states is not None:
        if loading != "force" or guide is not None:
            raise ValueError("start_states applies to force loading without guide_disp")
        starts = np.asarray(start_states, dtype=float)
        if starts.shape != (len(path), problem.pads.n_red):
            raise ValueError(f"start_states must have shape (n_way, n_red) = {(len(path), problem.pads.n_red)} "
                             f"for these pads, got {starts.shape}")
    return path, guide, starts


def _result(problem, rec, path, loading, message, keep_field, wall, sequential) -> ReferenceResult:
    """The ReferenceResult of a finished solve."""
    reached = np.all(np.isfinite(rec.forces), axis=1)
    n_reached = int(np.argmin(reached)) if not reached.all() else len(path)
    converged = not message
    if message:
        log.warning(message)
        if sequential:
            rec.messages = ["" if j < n_reached else message for j in range(len(path))]
    else:
        iters = sum(s.iterations for s in rec.substeps)
        arcs = f", {rec.n_arc} arc-length steps" if rec.n_arc else ""
        message = (f"converged: {len(path)} waypoint(s) reached in {len(rec.substeps)} substeps ({iters} Newton "
                   f"iterations, {rec.n_cut} cut-backs{arcs}); {problem.material}, "
                   f"{plane_label(problem.plane, problem.f)}, {problem.contact} contact")
        if rec.critical:
            message += (f"; arc length passed {len(rec.critical)} critical point(s): "
                        + "; ".join(c.describe() for c in rec.critical))
        if rec.snaps:
            message += "; " + "; ".join(describe_snap(sn) for sn in rec.snaps)
    stable = None
    if loading == "disp" and rec.last is not None and n_reached:
        n_neg = rec.last.n_negative("disp")
        stable = None if n_neg is None else n_neg == 0
    if not sequential:
        n_reached = int(reached.sum())
    disc, mesh = problem.disc, problem.mesh
    vm = np.full(disc.n_elem, np.nan)
    u = np.zeros(disc.n_dof)
    if rec.last is not None:
        u = rec.last.ev.u
        vm = cauchy_von_mises(rec.last.ev.F, rec.last.ev.state).mean(axis=1)
    vdofs = disc.basis.nodal_dofs[0]
    vert_u = np.column_stack([u[2 * vdofs], u[2 * vdofs + 1]])
    m = problem.m
    subs = rec.substeps
    return ReferenceResult(
        nodes=tuple(problem.labels), forces_N=rec.forces, displacements_m=rec.disps, tilts_rad=rec.tilts,
        base_reaction_N=rec.base, converged=converged, message=message, n_reached=n_reached, loading=loading,
        targets=path, iterations=tuple(s.iterations for s in subs), residual_norms=tuple(s.residual for s in subs),
        substep_loads=np.array([s.load for s in subs], float).reshape(-1, m),
        substep_forces_N=np.array([s.pad_forces for s in subs], float).reshape(-1, m),
        fold_m=() if rec.fold is None else rec.fold.load, passed_folds_m=tuple(rec.passed),
        n_cutbacks=rec.n_cut, n_dof=disc.n_dof, n_elem=disc.n_elem, material=problem.material,
        plane=problem.plane, strain_weight=problem.f, contact=problem.contact, mesh_size=mesh.mesh_size, points=mesh.points,
        triangles=mesh.triangles, vertex_displacements=vert_u if keep_field else np.empty((0, 2)),
        u=u if keep_field else np.empty(0), von_mises_Pa=vm if keep_field else np.empty(0), wall_time_s=wall,
        states=rec.states, waypoint_messages=tuple(rec.messages), critical_points=tuple(rec.critical),
        snaps=tuple(rec.snaps), stable=stable, max_strain=rec.strains, strain_at_m=rec.strain_at,
    )

def solve_strip(
    length: float,
    thickness: float,
    E: float,
    nu: float,
    b: float,
    force=None,
    disp=None,
    mesh_size: float | None = None,
    pad_half_length: float | None = None,
    **kwargs,
) -> tuple[ReferenceResult, ReferenceMesh]:
    """Mesh and solve a straight strip clamped at y = 0 with one end pad (label 1).

    The strip is x_face <= x <= x_face + thickness, 0 <= y <= length; the pad
    on the face x = x_face is centred at y0 = length − c (c = pad half length,
    default thickness/2), so a pad force acts at arc length y0 (see
    ``mesh.build_strip_mesh``). Other keyword arguments go to
    ``solve_reference``.

    Returns
    -------
    (ReferenceResult, ReferenceMesh)
    """
    mesh = build_strip_mesh(length, thickness, E, nu, b, mesh_size=mesh_size, pad_half_length=pad_half_length)
    return solve_reference(mesh, [1], force=force, disp=disp, **kwargs), mesh
