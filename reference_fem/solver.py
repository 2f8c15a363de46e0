"""Pad loading, Newton with load steps, and the public ``solve_reference``.

Pads (docs/formulas.md)
-----------------------
A frictionless pad that translates and tilts: every x-DOF on pad k is
u_x = u0_k + φ_k (Y − y0_k) with u0_k and φ_k new unknowns and Y the
reference height of the DOF; the y-DOFs stay free (no friction). This is a
transformation u = T q of the full P2 field u onto the reduced unknowns

    q = [regular free DOFs | ψ_1 .. ψ_m | u0_1 .. u0_m],  ψ = φ·R_node

(clamped base DOFs are dropped), so the reduced residual and tangent are
Tᵀ f_int and Tᵀ K T (the pattern with T folded in is precomputed, see
assembly.Pattern). The pad carries a force (the u0 component of Tᵀ f_int)
and no moment (φ is free), the analogue of the beam model prescribing u_x
only and letting the node rotate. ``contact="point"`` ties a single vertex
at the pad centre instead (u_x = u0_k at that vertex, no φ).

Loading
-------
By displacement, u0 is prescribed and the reaction Tᵀ f_int at u0 is the pad
force; by force, u0 is an unknown loaded by the given force. Both solve the
same equations, so one is the exact inverse of the other. A path of
waypoints is followed in order; each waypoint is reached with substeps no
larger than ``max_step`` [m] (or its force equivalent from the initial
compliance), cut back automatically when an element inverts (det F <= 0 at a
quadrature point) or Newton stalls, and grown again after easy steps.

Each substep starts with the consistent predictor: the prescribed increment
Δc enters through the tangent, K_ff Δq_f = −(r_f + K_fc Δc), rather than by
writing values into the constrained DOFs (that took ~160 iterations for one
2 mm step, docs/formulas.md). Convergence: ‖r_free‖ <= atol + rtol·‖Tᵀ f_int‖.
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .assembly import discretise, evaluate, make_pattern
from .material import MATERIALS, PLANES, cauchy_von_mises
from .mesh import CONTACTS, ReferenceMesh, build_strip_mesh
from .results import ReferenceResult

__all__ = ["solve_reference", "solve_strip", "PadSystem", "pad_system", "linear_solve"]

log = logging.getLogger(__name__)

DEFAULT_MAX_STEP = 2e-3  # [m] largest pad displacement change per substep
DEFAULT_RTOL = 1e-9
DEFAULT_MAX_ITER = 25


def factorize(K: sp.spmatrix):
    """SuperLU factors of K (``.solve(rhs)``).

    The tangent is symmetric: the minimum-degree ordering on Kᵀ + K with
    symmetric mode (diagonal pivots preferred) is ~2× faster than the default
    COLAMD ordering on the finger (benchmarks/bench_reference.py).
    """
    return spla.splu(
        sp.csc_matrix(K),
        permc_spec="MMD_AT_PLUS_A",
        diag_pivot_thresh=0.0,
        options={"SymmetricMode": True},
    )


def linear_solve(K: sp.spmatrix, rhs: np.ndarray) -> np.ndarray:
    """Solve K x = rhs with SuperLU (rhs (n,) or (n, m)); see ``factorize``."""
    return factorize(K).solve(rhs)


class PadSystem:
    """The reduced unknowns for a set of loaded pads (internal helper).

    Attributes
    ----------
    T : (n_dof, n_red) csr
        u = T q.
    Tt : (n_red, n_dof) csr
        Tᵀ, for the residual.
    pattern : assembly.Pattern
        Reduced tangent pattern.
    i_phi, i_u0 : (m,) int
        Indices of ψ_k = φ_k·R_node [m] and u0_k [m] in q (i_phi empty for
        point contact). Scaling φ by the pad half length keeps the tilt
        unknown in the unit and on the scale of u0.
    base_dofs : (n_base,) int
        Scalar DOFs on the clamped base.
    """

    def __init__(self, mesh: ReferenceMesh, labels: list[int], contact: str):
        disc = discretise(mesh)
        self.disc = disc
        n_dof = disc.n_dof
        base_s = disc.boundary_dofs(mesh, "base")
        clamped = np.concatenate([2 * base_s, 2 * base_s + 1])
        m = len(labels)
        pad_rows, pad_cols_u0, pad_Y = [], [], []
        for j, k in enumerate(labels):
            idx = int(np.nonzero(mesh.pad_labels == k)[0][0])
            if contact == "pad":
                s = disc.boundary_dofs(mesh, f"pad_{k}")
            else:
                s = np.array([int(disc.basis.nodal_dofs[0, mesh.pad_vertex[idx]])])
            pad_rows.append(2 * s)
            pad_cols_u0.append(np.full(len(s), j))
            # tilt unknown ψ = φ·R_node [m]: same unit and scale as u0 (conditioning)
            pad_Y.append((disc.doflocs[s, 1] - mesh.pad_y[idx]) / mesh.pad_half_length)
        pad_rows_all = np.concatenate(pad_rows)
        if len(np.unique(pad_rows_all)) != len(pad_rows_all) or np.intersect1d(pad_rows_all, clamped).size:
            raise ValueError("pads overlap each other or the clamped base")
        regular = np.setdiff1d(np.arange(n_dof), np.concatenate([clamped, pad_rows_all]))
        n_reg = len(regular)
        n_phi = m if contact == "pad" else 0
        n_red = n_reg + n_phi + m
        rows = [regular]
        cols = [np.arange(n_reg)]
        vals = [np.ones(n_reg)]
        for j in range(m):
            rows.append(pad_rows[j])
            cols.append(np.full(len(pad_rows[j]), n_reg + n_phi + j))
            vals.append(np.ones(len(pad_rows[j])))
            if n_phi:
                rows.append(pad_rows[j])
                cols.append(np.full(len(pad_rows[j]), n_reg + j))
                vals.append(pad_Y[j])
        T = sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n_dof, n_red)
        )
        self.T = T
        self.Tt = sp.csr_matrix(T.T)
        self.pattern = make_pattern(disc, T)
        self.i_phi = np.arange(n_reg, n_reg + n_phi)
        self.i_u0 = np.arange(n_reg + n_phi, n_red)
        self.n_red = n_red
        self.n_free_disp = n_red - m  # unknowns under displacement control
        self.base_s = base_s
        self.m = m


def pad_system(mesh: ReferenceMesh, labels, contact: str) -> PadSystem:
    """The cached PadSystem of ``mesh`` for these loaded labels and contact model."""
    key = ("pads", tuple(int(k) for k in labels), contact)
    if key not in mesh._cache:
        mesh._cache[key] = PadSystem(mesh, list(key[1]), contact)
    return mesh._cache[key]


def _as_path(values, m: int, name: str, unit: str) -> np.ndarray:
    a = np.asarray(values, dtype=float)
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
    return a


def _fmt(load: np.ndarray, loading: str) -> str:
    if loading == "disp":
        return "[" + ", ".join(f"{v * 1e3:.4g} mm" for v in load) + "]"
    return "[" + ", ".join(f"{v:.4g} N" for v in load) + "]"


def solve_reference(
    mesh: ReferenceMesh,
    nodes,
    force=None,
    disp=None,
    material: str = "neo-hookean",
    plane: str = "stress",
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
    plane : {"stress", "strain"}
        Plane stress (default, matches the beam model's E·b·h³/12) or plane strain.
    contact : {"pad", "point"}, optional
        Default: ``mesh.contact``.
    max_step : float
        Largest change of any pad displacement per substep [m].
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
        this) is rejected and cut back: Newton has left the connected path,
        as it can over a fold (the tip's path folds at 9.04 mm on the
        default mesh, and a 2 mm substep from 8 mm lands on a distant state
        at 10 mm); the cut-backs then hand the fold to arc-length
        continuation, which reports it.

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
        non-finite values), unknown material/plane/contact, duplicate nodes.
    """
    t_start = time.perf_counter()
    if material not in MATERIALS:
        raise ValueError(f"material must be one of {MATERIALS}, got {material!r}")
    if plane not in PLANES:
        raise ValueError(f"plane must be one of {PLANES}, got {plane!r}")
    contact = mesh.contact if contact is None else contact
    if contact not in CONTACTS:
        raise ValueError(f"contact must be one of {CONTACTS}, got {contact!r}")
    if isinstance(nodes, (int, np.integer)) and not isinstance(nodes, bool):
        nodes = [nodes]
    labels = [mesh.check_label(k) for k in nodes]
    if not labels:
        raise ValueError("nodes must name at least one contact node")
    if len(set(labels)) != len(labels):
        raise ValueError(f"nodes must be distinct, got {labels}")
    if (force is None) == (disp is None):
        raise ValueError("give exactly one of force (N) or disp (m)")
    m = len(labels)
    loading = "force" if force is not None else "disp"
    path = _as_path(force, m, "force", "N") if loading == "force" else _as_path(disp, m, "disp", "m")
    if not (math.isfinite(max_step) and max_step > 0):
        raise ValueError(f"max_step must be a positive length in m, got {max_step!r}")

    ps = pad_system(mesh, labels, contact)
    disc = ps.disc
    E, nu = mesh.E, mesh.nu
    if atol is None:
        atol = 1e-12 * E * mesh.b * mesh.mesh_size
    nf = ps.n_free_disp if loading == "disp" else ps.n_red
    T, Tt = ps.T, ps.Tt
    i_u0 = ps.i_u0

    def residual_parts(q, load, mode=None, tangent=True):
        mode = mode or loading
        u = T @ q
        F, state, f, Ke = evaluate(disc, u, E, nu, material, plane, tangent=tangent)
        detF = F[..., 0, 0] * F[..., 1, 1] - F[..., 0, 1] * F[..., 1, 0]
        if not np.all(detF > 0) or not np.all(np.isfinite(state.P)):
            return None
        r = Tt @ f
        if mode == "force":
            r[i_u0] -= load
        return u, F, state, f, Ke, r

    def newton(q0, load, prev_load, mode=None):
        """One substep from the converged state q0 to ``load``; (q, info) or (None, reason)."""
        mode = mode or loading
        nf = ps.n_free_disp if mode == "disp" else ps.n_red
        q = q0.copy()
        parts = residual_parts(q, prev_load, mode)
        if parts is None:
            return None, "element inversion (det F <= 0) at the start of the step"
        u, F, state, f, Ke, r = parts
        K = ps.pattern.matrix(Ke)
        if mode == "disp":
            dc = load - q[i_u0]
            rhs = -(r[:nf] + K[:nf, nf:] @ dc)
            q[:nf] += linear_solve(K[:nf, :nf], rhs)
            q[i_u0] = load
            q_pred = q[:nf].copy()
            pred_step = float(np.linalg.norm(q_pred - q0[:nf]))
        else:
            r[i_u0] += prev_load - load
            q += linear_solve(K, -r)
        norms = []
        for it in range(1, max_iter + 1):
            parts = residual_parts(q, load, mode)
            if parts is None:
                return None, f"element inversion (det F <= 0 at a quadrature point) in Newton iteration {it}"
            u, F, state, f, Ke, r = parts
            rn = float(np.linalg.norm(r[:nf]))
            scale = float(np.linalg.norm(Tt @ f))
            norms.append(rn)
            log.debug("iteration %d: |r| = %.3e N (scale %.3e N)", it, rn, scale)
            if not math.isfinite(rn):
                return None, f"non-finite residual in Newton iteration {it}"
            if rn <= atol + rtol * scale:
                if mode == "disp" and pred_step > 0:
                    corr = float(np.linalg.norm(q[:nf] - q_pred))
                    if corr > max_correction * pred_step:
                        return None, (f"Newton left the connected path (corrections {corr / pred_step:.3g} times "
                                      "the predictor step: over a fold, to a distant equilibrium)")
                return q, dict(iterations=it, residual=rn, u=u, F=F, state=state, f=f, r=r)
            if mode == "disp" and pred_step > 0 and \
                    float(np.linalg.norm(q[:nf] - q_pred)) > 3 * max_correction * pred_step:
                return None, (f"Newton leaving the connected path in iteration {it} (corrections over "
                              f"{3 * max_correction:g} times the predictor step: over a fold)")
            if it >= 4 and rn > 1e3 * min(norms):
                return None, f"Newton diverging: residual {rn:.3e} N at iteration {it}"
            if mode == "force" and it >= 8 and rn > 0.5 * norms[-5]:
                # under force control a residual that has not halved in four iterations is stalling
                # at a force limit (no equilibrium nearby): cut back now, not after max_iter
                return None, (f"Newton stalled: residual {rn:.3e} N at iteration {it}, {norms[-5]:.3e} N four "
                              "iterations earlier (near a force limit point)")
            K = ps.pattern.matrix(Ke)
            q[:nf] += linear_solve(K[:nf, :nf], -r[:nf])
        return None, f"Newton stalled: residual {norms[-1]:.3e} N after {max_iter} iterations"

    def arc_length(q0, start, delta, s0, ds_len, n_steps_max):
        """Follow the displacement-controlled path through a fold (snap-back).

        The prescribed pad displacements are c(λ) = start + λ·delta; λ
        becomes an unknown and the step is measured along the path (Riks–Ramm
        normal-plane arc length on the free unknowns). Returns
        (q, λ, info, n_steps) at the first converged point with λ >= 1 after
        landing exactly on λ = 1, or (None, λ, reason, n_steps).
        """
        q, lam = q0.copy(), s0
        lam_max = s0
        t_prev = None
        n_steps = 0
        while n_steps < n_steps_max:
            parts = residual_parts(q, None)
            if parts is None:
                return None, lam, "element inversion at the start of an arc-length step", n_steps
            _, _, _, _, Ke, r = parts
            K = ps.pattern.matrix(Ke)
            Kfc_d = K[:nf, nf:] @ delta
            b0 = linear_solve(K[:nf, :nf], -Kfc_d)  # dq_f/dλ
            t = np.concatenate([b0, [1.0]])
            t /= np.linalg.norm(t)
            if t_prev is not None and t @ t_prev < 0:
                t = -t
            for _ in range(8):  # step cut-backs
                x = np.concatenate([q[:nf], [lam]]) + ds_len * t
                ok, it, reason = False, 0, ""
                for it in range(1, max_iter + 1):
                    qt = q.copy()
                    qt[:nf] = x[:nf]
                    qt[i_u0] = start + x[-1] * delta
                    parts = residual_parts(qt, None)
                    if parts is None:
                        reason = "element inversion"
                        break
                    u, F, state, f, Ke, r = parts
                    rn = float(np.linalg.norm(r[:nf]))
                    if not math.isfinite(rn):
                        reason = "non-finite residual"
                        break
                    if rn <= atol + rtol * float(np.linalg.norm(Tt @ f)):
                        ok = True
                        break
                    K = ps.pattern.matrix(Ke)
                    sol = linear_solve(K[:nf, :nf], np.column_stack([-r[:nf], -(K[:nf, nf:] @ delta)]))
                    a, bb = sol[:, 0], sol[:, 1]
                    # stay on the normal plane through the predictor: t·δx = 0
                    dlam = -(t[:nf] @ a) / (t[:nf] @ bb + t[-1])
                    x[:nf] += a + dlam * bb
                    x[-1] += dlam
                if ok:
                    break
                ds_len *= 0.5
            else:
                return None, lam, f"arc-length step failed ({reason or 'no convergence'})", n_steps
            n_steps += 1
            info = dict(iterations=it, residual=rn, u=u, F=F, state=state, f=f, r=r)
            lam_new = x[-1]
            log.info("arc length: λ %.6f → %.6f in %d iterations", lam, lam_new, it)
            if lam_new >= 1.0:
                # land on λ = 1 by displacement control from the nearer end
                for qs, ls in ((qt, lam_new), (q, lam)):
                    q_end, inf2 = newton(qs, start + delta, start + ls * delta)
                    if q_end is not None:
                        return q_end, 1.0, inf2, n_steps
                return None, lam, "could not land on the waypoint after the arc-length step", n_steps
            if lam_new < s0 - 0.25:
                # the path turned back well below where it started: a snap-back,
                # the waypoint lies on another branch
                return None, lam, (
                    f"the displacement-controlled path folds back (snap-back) near "
                    f"{_fmt(start + lam_max * delta, loading)}: no nearby equilibrium beyond it"
                ), n_steps
            lam_max = max(lam_max, lam_new)
            q, lam, t_prev = qt, lam_new, t
            iters.append(it)
            res_norms.append(rn)
            sub_loads.append(start + lam * delta)
            if it <= 5:
                ds_len *= 1.5
        return None, lam, f"arc-length limit of {n_steps_max} steps", n_steps

    q = np.zeros(ps.n_red)
    n_way = path.shape[0]
    forces = np.full((n_way, m), np.nan)
    disps = np.full((n_way, m), np.nan)
    tilts = np.full((n_way, m), np.nan)
    base_R = np.full((n_way, 2), np.nan)
    iters, res_norms, sub_loads = [], [], []
    n_cut = 0

    if loading == "force":
        if max_force_step is None:
            # force equivalent of max_step from the initial compliance C = ∂u0/∂F (kept per mesh and pads)
            ckey = ("compliance", tuple(labels), contact, material, plane)
            if ckey not in mesh._cache:
                _, _, _, Ke0 = evaluate(disc, np.zeros(disc.n_dof), E, nu, material, plane)
                K0 = ps.pattern.matrix(Ke0)
                rhs = np.zeros((ps.n_red, m))
                rhs[i_u0, np.arange(m)] = 1.0
                mesh._cache[ckey] = float(np.abs(linear_solve(K0, rhs)[i_u0]).sum(axis=1).max())
            max_force_step = max_step / mesh._cache[ckey]
        step_cap = float(max_force_step)
    else:
        step_cap = float(max_step)

    current = np.zeros(m)
    last = None
    q_prev_f = None
    n_arc_steps = 0
    message = ""
    converged = True
    n_reached = 0
    guide = None
    if guide_disp is not None:
        if loading != "force":
            raise ValueError("guide_disp (m) applies to force loading only")
        guide = _as_path(guide_disp, m, "guide_disp", "m")
        if guide.shape != path.shape:
            raise ValueError(f"guide_disp must have the shape of force {path.shape}, got {guide.shape}")

    def march(q, last, start, target, mode, cap):
        """Substeps with cut-back from load ``start`` to ``target``; (q, last, reason or "")."""
        span = float(np.abs(target - start).max())
        s, ds, cuts, prev = 0.0, (1.0 if span == 0 else min(1.0, cap / span)), 0, start
        while s < 1.0 - 1e-12:
            ds = min(ds, 1.0 - s)
            s_new = 1.0 if s + ds >= 1.0 - 1e-12 else s + ds
            trial = target.copy() if s_new == 1.0 else start + s_new * (target - start)
            q_new, info = newton(q, trial, prev, mode)
            if q_new is None:
                cuts += 1
                if cuts > max_cutbacks or len(iters) >= max_substeps:
                    return q, last, f"{info} (after {cuts - 1} cut-backs, {mode} {_fmt(trial, mode)})"
                ds *= 0.5
                continue
            q, last, s, prev, cuts = q_new, info, s_new, trial, 0
            iters.append(info["iterations"])
            res_norms.append(info["residual"])
            sub_loads.append(trial.copy())
            if len(iters) >= max_substeps and s < 1.0 - 1e-12:
                return q, last, f"substep limit ({max_substeps}) reached at {mode} {_fmt(trial, mode)}"
            if info["iterations"] <= 5:
                ds = min(2 * ds, cap / span if span else 1.0)
        return q, last, ""

    starts = None
    if start_states is not None:
        if loading != "force" or guide is not None:
            raise ValueError("start_states applies to force loading without guide_disp")
        starts = np.asarray(start_states, dtype=float)
        if starts.shape != (n_way, ps.n_red):
            raise ValueError(f"start_states must have shape (n_way, n_red) = {(n_way, ps.n_red)} for these pads, "
                             f"got {starts.shape}")
    states = np.full((n_way, ps.n_red), np.nan) if return_states else np.empty((0, 0))

    def record(j, q, last, load):
        """Store waypoint j's pad forces (reactions + applied ``load``), displacements, tilts, base reaction."""
        forces[j] = last["r"][i_u0] + load
        disps[j] = q[i_u0]
        tilts[j] = q[ps.i_phi] / mesh.pad_half_length if len(ps.i_phi) else np.nan
        base_R[j] = [last["f"][2 * ps.base_s].sum(), last["f"][2 * ps.base_s + 1].sum()]
        if return_states:
            states[j] = q
    failures = []
    way_msgs = [""] * n_way
    def modified_newton(q0, r0, lu, load):
        """Force-controlled Newton from q0 with the fixed factors ``lu``; (q, info) or None if slow."""
        q = q0.copy()
        r = r0.copy()
        r[i_u0] -= load
        prev = float(np.linalg.norm(r))
        for it in range(1, 13):
            q -= lu.solve(r)
            parts = residual_parts(q, load, "force", tangent=False)
            if parts is None:
                return None
            u, F, state, f, _, r = parts
            rn = float(np.linalg.norm(r))
            if rn <= atol + rtol * float(np.linalg.norm(Tt @ f)):
                return q, dict(iterations=it, residual=rn, u=u, F=F, state=state, f=f, r=r)
            if not math.isfinite(rn) or rn > prev / 3.0:
                return None
            prev = rn
        return None

    cache = {} if start_cache is None else start_cache

    def start_entry(k):
        """(residual parts, factorised tangent) of start state k, computed once; parts None on inversion."""
        if k not in cache:
            pk = residual_parts(starts[k], np.zeros(m), "disp")
            cache[k] = (pk, None if pk is None else factorize(ps.pattern.matrix(pk[4])))
        return cache[k]

    def interpolated_state(load):
        """q on the path 0 → starts[0] → starts[1] … at the point nearest ``load`` in pad reactions (or None)."""
        pts_q, pts_f = [np.zeros(ps.n_red)], [np.zeros(m)]
        for k in range(n_way):
            if not np.all(np.isfinite(starts[k])):
                break
            pk = start_entry(k)[0]
            if pk is None:
                break
            pts_q.append(starts[k])
            pts_f.append(pk[5][i_u0])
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

    for j in range(n_way if starts is not None else 0):
        # force waypoint released from its own starting state
        if not np.all(np.isfinite(starts[j])):
            failures.append(f"waypoint {j + 1} of {n_way} (force {_fmt(path[j], 'force')}): no start state")
            way_msgs[j] = failures[-1]
            continue
        parts, lu = start_entry(j)
        if parts is None:
            failures.append(f"waypoint {j + 1} of {n_way}: element inversion (det F <= 0) in the start state")
            way_msgs[j] = failures[-1]
            continue
        f_start = parts[5][i_u0].copy()
        quick = modified_newton(starts[j], parts[5], lu, path[j])
        if quick is None:
            # far from the state's own reactions: Newton from the point of the displacement path
            # (piecewise linear through the start states) whose pad reactions are nearest the force
            guess = interpolated_state(path[j])
            if guess is not None:
                q_g, info_g = newton(guess, path[j], path[j], "force")
                quick = None if q_g is None else (q_g, info_g)
        if quick is not None:
            qj, lastj = quick
            iters.append(lastj["iterations"])
            res_norms.append(lastj["residual"])
            sub_loads.append(path[j].copy())
            reason = ""
        else:
            cap = max(float(max_force_step or np.inf), 0.5 * float(np.abs(f_start).max()))
            qj, lastj, reason = march(starts[j].copy(), dict(r=parts[5], f=parts[3], u=parts[0], F=parts[1],
                                                              state=parts[2]), f_start, path[j], "force", cap)
        if reason:
            failures.append(f"waypoint {j + 1} of {n_way} (force {_fmt(path[j], 'force')} from the state at "
                            f"{_fmt(starts[j][i_u0], 'disp')}) not reached: {reason}")
            log.warning(failures[-1])
            way_msgs[j] = failures[-1]
            continue
        q, last = qj, lastj
        record(j, q, last, path[j])
        n_reached += 1
    if failures:
        converged = False
        message = f"{len(failures)} of {n_way} waypoint(s) not reached at nodes {labels}: " + "; ".join(failures)

    for j in range(n_way if guide is not None else 0):
        # guided force waypoint: displacement control to the guide, then release to the force
        q_keep, last_keep = q, last
        q, last, reason = march(q, last, q[i_u0].copy(), guide[j], "disp", float(max_step))
        if reason and j > 0:
            # near a buckling load the path from the previous force state can stall where the
            # displacement path from the unloaded finger passes: start the guide from there
            log.info("guide from the previous waypoint failed (%s); guiding from the unloaded state", reason)
            q, last, reason = march(np.zeros_like(q_keep), None, np.zeros(m), guide[j], "disp", float(max_step))
            if reason:
                q, last = q_keep, last_keep
        if not reason:
            f_guide = last["r"][i_u0].copy()  # pad reactions at the guide displacements
            # steps of the initial force step, or of half the force already carried (stiffened
            # states, e.g. node 1 stretching its base segment, carry tens of N)
            cap = max(float(max_force_step or np.inf), 0.5 * float(np.abs(f_guide).max()))
            q, last, reason = march(q, last, f_guide, path[j], "force", cap)
        if reason:
            converged = False
            message = (f"waypoint {j + 1} of {n_way} (force {_fmt(path[j], 'force')} guided by "
                       f"{_fmt(guide[j], 'disp')} at nodes {labels}) not reached: {reason}")
            log.warning(message)
            break
        current = path[j].copy()
        record(j, q, last, path[j])
        n_reached = j + 1

    for j in range(n_way if guide is None and starts is None else 0):
        target = path[j]
        start = current.copy()
        delta = target - start
        span = float(np.abs(delta).max())
        s = 0.0
        ds = 1.0 if span == 0 else min(1.0, step_cap / span)
        cuts_here = 0
        reason = ""
        arc_note = fold = ""
        while s < 1.0 - 1e-12:
            ds = min(ds, 1.0 - s)
            s_new = s + ds
            if s_new >= 1.0 - 1e-12:
                s_new, trial = 1.0, target.copy()
            else:
                trial = start + s_new * delta
            q_new, info = newton(q, trial, current)
            if q_new is None:
                reason = info
                n_cut += 1
                cuts_here += 1
                log.info("substep to %s rejected (%s); cutting back", _fmt(trial, loading), info)
                if loading == "disp" and cuts_here == arc_after and last is not None:
                    # repeated failures of small displacement steps: a fold of the
                    # equilibrium path (snap-back, e.g. past a crossbeam's buckling
                    # load); follow it by arc length to the waypoint
                    log.info("switching to arc-length continuation at %s", _fmt(current, loading))
                    len0 = max(float(np.linalg.norm(q[:nf] - q_prev_f)) if q_prev_f is not None else 0.0, 1e-6)
                    q_arc, lam, info_arc, n_arc = arc_length(q, start, delta, s, 0.5 * len0, 40)
                    n_arc_steps += n_arc
                    if q_arc is not None:
                        q, last, s, current = q_arc, info_arc, 1.0, target.copy()
                        iters.append(info_arc["iterations"])
                        res_norms.append(info_arc["residual"])
                        sub_loads.append(target.copy())
                        break
                    reason = f"{reason}; then {info_arc} at {_fmt(start + lam * delta, loading)}"
                    arc_note = f"arc-length continuation from {_fmt(current, loading)}: {info_arc}"
                    if "folds back" in info_arc:  # arc_length's snap-back verdict
                        fold = f"{info_arc} (found by arc-length continuation after {cuts_here} cut-backs)"
                        break  # the fold is established: smaller steps cannot pass it
                if cuts_here > max_cutbacks:
                    break
                ds *= 0.5
                continue
            q_prev_f = q[:nf].copy()
            du = float(np.abs(q_new[i_u0] - q[i_u0]).max())
            q, last = q_new, info
            s = s_new
            current = trial
            cuts_here = 0
            iters.append(info["iterations"])
            res_norms.append(info["residual"])
            sub_loads.append(trial.copy())
            if len(iters) >= max_substeps and s < 1.0 - 1e-12:
                reason = f"substep limit ({max_substeps}) reached"
                break
            if info["iterations"] <= 5:
                if loading == "disp":
                    ds = min(2 * ds, step_cap / span if span else 1.0)
                else:
                    # at most the initial force step (a larger one can jump to another
                    # equilibrium branch past a crossbeam's buckling load), and less
                    # where the finger has softened so that u0 changes by <= max_step
                    ds = min(2 * ds, step_cap / span, ds * max_step / du if du > 0 else 2 * ds)
        if s < 1.0 - 1e-12:
            converged = False
            message = (
                f"waypoint {j + 1} of {n_way} ({loading} {_fmt(target, loading)} at nodes {labels}) not reached: "
                + (f"stopped at {_fmt(current, loading)}: {fold}" if fold else
                   f"stopped at {_fmt(current, loading)} ({reason if reason.startswith('substep limit') else f'{max_cutbacks} successive cut-backs; last failure: {reason}'})"
                   + (f"; {arc_note}" if arc_note else ""))
            )
            log.warning(message)
            break
        record(j, q, last, target if loading == "force" else 0.0)
        n_reached = j + 1

    if starts is None and not converged:
        way_msgs = ["" if j < n_reached else message for j in range(n_way)]
    if converged:
        message = (
            f"converged: {n_way} waypoint(s) reached in {len(iters)} substeps "
            f"({sum(iters)} Newton iterations, {n_cut} cut-backs"
            f"{f', {n_arc_steps} arc-length steps through a fold' if n_arc_steps else ''}); {material}, "
            f"{'plane stress' if plane == 'stress' else 'plane strain'}, {contact} contact"
        )
    vm = np.full(disc.n_elem, np.nan)
    u = np.zeros(disc.n_dof)
    if last is not None:
        u = last["u"]
        vm = cauchy_von_mises(last["F"], last["state"]).mean(axis=1)
    vdofs = disc.basis.nodal_dofs[0]
    vert_u = np.column_stack([u[2 * vdofs], u[2 * vdofs + 1]])
    return ReferenceResult(
        nodes=tuple(labels),
        forces_N=forces,
        displacements_m=disps,
        tilts_rad=tilts,
        base_reaction_N=base_R,
        converged=converged,
        message=message,
        n_reached=n_reached,
        loading=loading,
        targets=path,
        iterations=tuple(iters),
        residual_norms=tuple(res_norms),
        substep_loads=np.array(sub_loads).reshape(-1, m),
        n_cutbacks=n_cut,
        n_dof=disc.n_dof,
        n_elem=disc.n_elem,
        material=material,
        plane=plane,
        contact=contact,
        mesh_size=mesh.mesh_size,
        points=mesh.points,
        triangles=mesh.triangles,
        vertex_displacements=vert_u if keep_field else np.empty((0, 2)),
        u=u if keep_field else np.empty(0),
        von_mises_Pa=vm if keep_field else np.empty(0),
        wall_time_s=time.perf_counter() - t_start,
        states=states,
        waypoint_messages=tuple(way_msgs),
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
