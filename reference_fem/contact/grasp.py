"""A rigid obstacle pressed into the reference finger along a prescribed path: the grasp solve.

The obstacle (``obstacles``) is placed against the front face at a height and
an angle (:func:`place_against`) and moved by displacement along waypoints
of its pose relative to that placement (translation [m], rotation [rad]),
each in substeps of at most ``max_step`` translation. At every substep

1. Newton (semi-smooth: the active set and stick/slip follow the iterate) on
   r(u) = f_int(u) − f_c(u) = 0 over the finger's free DOFs (the base is
   clamped), with the consistent tangent K_int + K_c (``forms``);
2. Uzawa augmentations λ_N ← p, each a Newton solve, until the largest
   penetration is below ``gap_tol`` (or ``max_uzawa`` augmentations);
3. the contact history (tangential traction, positions, pose) advances.

A substep whose Newton fails (inversion, divergence, no convergence in
``max_iter``) is halved, up to ``max_cutbacks`` times; the history of a
rejected substep is never kept.

Stability: frictionless contact has a symmetric tangent, factorised by
LDLᵀ (``linalg.SymmetricSolver``), whose negative pivots count its negative
eigenvalues; the count at every converged substep is kept (``n_negative``) and
a grasp whose count rises is reported as passing a stability limit. Arc-length
continuation is not run on a grasp (a path of frictional contact depends on its
history); the message says where a count rose.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..assembly import discretise, evaluate, make_pattern
from ..linalg import SymmetricSolver
from ..material import MATERIALS
from ..mesh import ReferenceMesh
from ..problem import mesh_strain_weight
from .boundary import ContactBoundary, contact_boundary
from .forms import ContactLaw, ContactState, advanced, augmented, contact_force, initial_state
from .obstacles import Pose, spatial_gap
from .results import GraspResult, StepRecord, step_record

__all__ = ["GraspOptions", "GraspProblem", "solve_grasp", "place_against", "DEFAULT_KAPPA"]

log = logging.getLogger(__name__)

#: the penalty ε_N = κ E*/h_c (h_c the contact facets' median length, E* = E/(1−ν²)); with the
#: Uzawa augmentations the answer does not depend on it (tests/test_contact_hertz.py, run with --runslow)
DEFAULT_KAPPA = 10.0


@dataclass(frozen=True)
class GraspOptions:
    """Solver settings of a grasp.

    kappa : penalty factor κ, ε_N = ε_T = κ E*/h_c [-]
    max_uzawa : augmentations per substep (0: pure penalty)
    gap_tol : largest penetration accepted [m] (default 1e-4·h_c)
    max_step : largest obstacle translation per substep [m]
    rtol, atol : Newton stops at ‖r‖ <= atol + rtol·‖f_c‖ [N] (atol default 1e-12·E·b·h_c)
    max_iter, max_cutbacks : Newton iterations per solve, halvings of a substep
    rough_m : width δ [m] of the pressure's exponential onset (``forms``: a rough surface); 0 the sharp penalty
        ramp; None 1e-4·h_c (what a flat object flush with the face needs, ``gripper``)
    """

    kappa: float = DEFAULT_KAPPA
    max_uzawa: int = 8
    gap_tol: float | None = None
    max_step: float = 1e-3
    rtol: float = 1e-8
    atol: float | None = None
    max_iter: int = 30
    max_cutbacks: int = 8
    rough_m: float | None = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.kappa) and self.kappa > 0):
            raise ValueError(f"kappa (the penalty factor, dimensionless) must be positive, got {self.kappa!r}")
        if not (math.isfinite(self.max_step) and self.max_step > 0):
            raise ValueError(f"max_step must be a positive length in m, got {self.max_step!r}")
        if self.max_uzawa < 0:
            raise ValueError(f"max_uzawa must be >= 0, got {self.max_uzawa!r}")
        if self.rough_m is not None and not (math.isfinite(self.rough_m) and self.rough_m >= 0):
            raise ValueError(f"rough_m must be a length >= 0 in m (or None), got {self.rough_m!r}")


class GraspProblem:
    """The finger (free DOFs, internal force and tangent) and the contact boundary, law and obstacle.

    Parameters
    ----------
    mesh : ReferenceMesh (its ``base`` clamped)
    obstacle : ``obstacles.Cylinder``, ``Plate`` or ``BoxCorner``
    mu_f : Coulomb coefficient [-]
    material, plane, strain_weight : as ``solve_reference``
    boundary : ContactBoundary, optional (default: the front face, ``boundary.contact_boundary``)
    options : GraspOptions
    fixed : dict, optional
        Named boundaries and the displacement components held at zero there (0: x, 1: y); default
        ``{"base": (0, 1)}``, the clamp (a block's patch test puts rollers on two faces).
    """

    def __init__(self, mesh: ReferenceMesh, obstacle, mu_f: float, material: str, plane: str,
                 options: GraspOptions, boundary: ContactBoundary | None = None, strain_weight: float | None = None,
                 fixed: dict | None = None):
        if material not in MATERIALS:
            raise ValueError(f"material must be one of {MATERIALS}, got {material!r}")
        self.mesh, self.obstacle, self.material, self.plane = mesh, obstacle, material, plane
        self.f = mesh_strain_weight(mesh, plane, strain_weight)
        self.disc = discretise(mesh)
        self.boundary = contact_boundary(mesh) if boundary is None else boundary
        base = self.disc.boundary_dofs(mesh, "base")
        fixed = {"base": (0, 1)} if fixed is None else fixed
        clamped = np.concatenate([2 * self.disc.boundary_dofs(mesh, name) + i for name, comps in fixed.items()
                                  for i in comps])
        self.free = np.setdiff1d(np.arange(self.disc.n_dof), clamped)
        self.base_s = base
        n_free = len(self.free)
        T = sp.csr_matrix((np.ones(n_free), (self.free, np.arange(n_free))), shape=(self.disc.n_dof, n_free))
        self.T = T
        self.pattern = make_pattern(self.disc, T)
        seg = np.linalg.norm(mesh.points[self.boundary.edges[:, 1]] - mesh.points[self.boundary.edges[:, 0]], axis=1)
        self.h_c = float(np.median(seg))
        E_star = mesh.E / (1.0 - mesh.nu ** 2)
        eps = options.kappa * E_star / self.h_c
        rough = 1e-4 * self.h_c if options.rough_m is None else float(options.rough_m)
        self.law = ContactLaw(eps_N=eps, eps_T=eps, mu_f=float(mu_f), rough_m=rough)
        self.options = options
        self.gap_tol = 1e-4 * self.h_c if options.gap_tol is None else float(options.gap_tol)
        self.atol = 1e-12 * mesh.E * mesh.b * self.h_c if options.atol is None else float(options.atol)
        self._layout()
        self._solver = SymmetricSolver()

    def _layout(self) -> None:
        """One sparsity pattern for K_int + K_c with every contact facet in it (active or not), so that the
        symmetric factorisation is analysed once per grasp: the slots of both parts in that pattern."""
        n_free = len(self.free)
        red = np.full(self.disc.n_dof, -1, dtype=np.int64)
        red[self.free] = np.arange(n_free)
        dofs = red[self.boundary.dofs()]
        r = np.repeat(dofs, 6, axis=1).ravel()
        c = np.tile(dofs, (1, 6)).ravel()
        self._kc_keep = (r >= 0) & (c >= 0)
        pat = self.pattern
        rows_int = np.repeat(np.arange(n_free), np.diff(pat.indptr))
        keys = np.concatenate([rows_int * n_free + pat.indices, r[self._kc_keep] * n_free + c[self._kc_keep]])
        ukeys, inv = np.unique(keys, return_inverse=True)
        self._slot_int = inv[: len(pat.indices)]
        self._slot_c = inv[len(pat.indices):]
        self._indices = (ukeys % n_free).astype(np.int32)
        self._indptr = np.concatenate([[0], np.cumsum(np.bincount(ukeys // n_free, minlength=n_free))]).astype(np.int32)

    def _tangent(self, Ke, Ke_c) -> sp.csr_matrix:
        n = len(self.free)
        data = np.bincount(self._slot_int, weights=self.pattern.matrix(Ke).data, minlength=len(self._indices))
        data += np.bincount(self._slot_c, weights=Ke_c.ravel()[self._kc_keep], minlength=len(self._indices))
        return sp.csr_matrix((data, self._indices, self._indptr), shape=(n, n))

    def residual(self, u, pose: Pose, state: ContactState, tangent: bool = True):
        """(r_free (n_free,) [N], K_free csr [N/m] or None, PointTraction, f_int) at u; None if an element inverts."""
        F, mstate, f_int, Ke = evaluate(self.disc, u, self.mesh.E, self.mesh.nu, self.material, self.plane,
                                        tangent=tangent, f=self.f)
        detF = F[..., 0, 0] * F[..., 1, 1] - F[..., 0, 1] * F[..., 1, 0]
        if not np.all(detF > 0) or not np.all(np.isfinite(mstate.P)):
            return None
        f_c, K_c, pt = contact_force(self.boundary, self.law, self.obstacle, pose, state, u, self.disc.n_dof, tangent)
        r = (f_int - f_c)[self.free]
        K = self._tangent(Ke, K_c) if tangent else None
        return r, K, pt, (f_int, f_c, F, mstate)

    def factor(self, K):
        """A solve with K: LDLᵀ with its negative pivot count when frictionless (symmetric), else LU."""
        if self.law.mu_f == 0.0:
            return self._solver.factor(K)
        lu = spla.splu(sp.csc_matrix(K))
        return _LU(lu.solve)


@dataclass(frozen=True)
class _LU:
    solve: object
    n_negative: int | None = None


def place_against(boundary: ContactBoundary, obstacle, y0: float, angle: float = 0.0, x_face: float | None = None
                  ) -> Pose:
    """The pose that puts ``obstacle``'s apex against the boundary at height ``y0`` [m], its +ξ axis (the approach
    direction) at ``angle`` [rad] from +x, backed off along that axis until no boundary point penetrates it."""
    X = boundary.X.reshape(-1, 2)
    if x_face is None:
        x_face = float(X[np.argmin(np.abs(X[:, 1] - y0)), 0])
    R = Pose((0.0, 0.0), angle).R
    c = np.array([x_face, y0]) - R @ obstacle.apex()
    d = R[:, 0]
    for _ in range(4):
        g, _, _ = spatial_gap(obstacle, Pose(tuple(c), angle), X)
        g_min = float(g.min())
        if g_min >= -1e-12:
            break
        c = c + g_min * d * 1.0000001
    return Pose(tuple(c), angle)


def _newton(pb: GraspProblem, u0, pose, state):
    """Newton from u0 to equilibrium at ``pose`` with history ``state``: (u, pt, its, rn, extra, K) or a reason.

    A correction that more than doubles the residual is halved (up to 5 times): an active set that
    changes over a whole step can otherwise cycle."""
    u = u0.copy()
    opts, norms = pb.options, []
    out = pb.residual(u, pose, state)
    for it in range(1, opts.max_iter + 1):
        if out is None:
            return f"element inversion (det F <= 0) in Newton iteration {it}"
        r, K, pt, extra = out
        rn = float(np.linalg.norm(r))
        norms.append(rn)
        if not math.isfinite(rn):
            return f"non-finite residual in Newton iteration {it}"
        scale = float(np.linalg.norm(extra[1][pb.free]))
        if rn <= pb.atol + opts.rtol * scale:
            return u, pt, it, rn, extra, K
        if it >= 6 and rn > 1e3 * min(norms):
            return f"Newton diverging: residual {rn:.3e} N in iteration {it}"
        du = pb.factor(K).solve(-r)
        for _ in range(6):
            trial = u.copy()
            trial[pb.free] += du
            out = pb.residual(trial, pose, state)
            if out is not None and float(np.linalg.norm(out[0])) <= 2.0 * rn:
                break
            du = 0.5 * du
        u = trial
    return f"Newton did not converge in {opts.max_iter} iterations (residual {norms[-1]:.3e} N)"


def _substep(pb: GraspProblem, u0, pose: Pose, state: ContactState):
    """Newton with Uzawa augmentations at ``pose``: (u, pt, new history, iterations, augmentations) or a reason."""
    shape = pb.boundary.w.shape
    trial, its = state, 0
    for k in range(pb.options.max_uzawa + 1):
        out = _newton(pb, u0, pose, trial)
        if isinstance(out, str):
            return out
        u, pt, it, _, extra, K = out
        its += it
        pen = float(max(0.0, -pt.g.min()))
        if pen <= pb.gap_tol or k == pb.options.max_uzawa:
            break
        trial = augmented(trial, pt, shape)
        u0 = u
    new = advanced(trial, pb.boundary, pt, u, pose, uzawa=pb.options.max_uzawa > 0)
    return u, pt, new, its, k, extra, K


def _pose_at(pose0: Pose, offset) -> Pose:
    return pose0.moved(offset[:2], offset[2])


def _march(pb: GraspProblem, pose0: Pose, waypoints: np.ndarray, records: list, way_states: list):
    """All waypoints in substeps with cut-back; '' or why the path stops. Appends StepRecords and waypoint fields.

    The substep length (obstacle travel [m]) starts at max_step/8, doubles after a substep of at most
    8 Newton iterations up to max_step and halves on a failure; each substep starts from the secant
    predictor (the last substep's displacement increment per travel), across waypoints."""
    u = np.zeros(pb.disc.n_dof)
    state = initial_state(pb.boundary, pose0)
    here = np.zeros(3)
    h = pb.options.max_step / 8
    du_rate = None  # displacement increment per unit travel [m/m] of the last substep
    for j, target in enumerate(waypoints):
        span = float(np.linalg.norm(target[:2] - here[:2]))
        span = span if span > 0 else 1.0  # a rotation only: steps of the parameter
        s, cuts, start = 0.0, 0, here.copy()
        while s < 1.0 - 1e-12:
            s_new = min(1.0, s + h / span)
            off = start + s_new * (target - start)
            travel = (s_new - s) * span
            u_pred = u if du_rate is None else u + du_rate * travel
            out = _substep(pb, u_pred, _pose_at(pose0, off), state)
            if isinstance(out, str):
                cuts += 1
                if cuts > pb.options.max_cutbacks:
                    return (f"waypoint {j + 1} of {len(waypoints)} not reached: at obstacle offset "
                            f"{_fmt(start + s * (target - start))} the substep to {_fmt(off)} failed after "
                            f"{pb.options.max_cutbacks} halvings ({out})")
                h *= 0.5
                du_rate = None
                continue
            du_rate = (out[0] - u) / travel
            u, pt, state, its, n_aug, extra, K = out
            n_neg = pb.factor(K).n_negative if pb.law.mu_f == 0.0 else None
            records.append(step_record(pb, off, j, pt, extra, its, n_aug, n_neg))
            s, cuts = s_new, 0
            if its <= 8 * (n_aug + 1):
                h = min(2 * h, pb.options.max_step)
        here = target.copy()
        way_states.append((u.copy(), pt))
    return ""


def _fmt(off) -> str:
    return f"({off[0] * 1e3:.4g} mm, {off[1] * 1e3:.4g} mm, {math.degrees(off[2]):.4g} deg)"


def _check_waypoints(waypoints) -> np.ndarray:
    try:
        w = np.asarray(waypoints, float)
    except (TypeError, ValueError):
        raise ValueError(f"waypoints must be numbers (dx [m], dy [m], dtheta [rad]) per row, got {waypoints!r:.80}"
                         ) from None
    if w.ndim == 1:
        w = w.reshape(1, -1)
    if w.ndim != 2 or w.shape[1] not in (2, 3) or len(w) == 0:
        raise ValueError(f"waypoints must have shape (n_way, 2) or (n_way, 3): dx [m], dy [m], dtheta [rad]; "
                         f"got shape {np.shape(waypoints)}")
    if w.shape[1] == 2:
        w = np.column_stack([w, np.zeros(len(w))])
    if not np.all(np.isfinite(w)):
        raise ValueError("waypoints must be finite (m, m, rad)")
    return w


def solve_grasp(mesh: ReferenceMesh, obstacle, pose0: Pose, waypoints, mu_f: float = 0.0,
                material: str = "neo-hookean", plane: str | None = None, options: GraspOptions | None = None,
                boundary: ContactBoundary | None = None, strain_weight: float | None = None,
                keep_fields: bool = True, fixed: dict | None = None) -> GraspResult:
    """Move a rigid ``obstacle`` from ``pose0`` through ``waypoints`` into the finger (or a block) and follow the
    contact, frictional (``mu_f`` > 0) or not.

    Parameters
    ----------
    mesh : ReferenceMesh
        Its ``base`` is clamped; the contact boundary defaults to the front face (``boundary.front_face_edges``).
    obstacle : Cylinder, Plate or BoxCorner
    pose0 : Pose
        The start pose, typically :func:`place_against`.
    waypoints : array_like (n_way, 2 or 3)
        Offsets of the pose from ``pose0``: translation dx, dy [m] and rotation dθ [rad], reached in order.
    mu_f : float
        Coulomb coefficient [-].
    material, plane, strain_weight : as ``solve_reference`` (plane default "depth" on a finger, "stress" else)
    options : GraspOptions
    keep_fields : keep the displacement field at every waypoint
    fixed : the supports, as ``GraspProblem`` (default: the base clamped)

    Returns
    -------
    GraspResult
        ``converged=False`` with a message saying which waypoint failed, where and why.
    """
    t0 = time.perf_counter()
    w = _check_waypoints(waypoints)
    if plane is None:
        plane = "depth" if mesh.design is not None else "stress"
    pb = GraspProblem(mesh, obstacle, mu_f, material, plane, options or GraspOptions(), boundary, strain_weight,
                      fixed)
    records: list[StepRecord] = []
    way: list = []
    message = _march(pb, pose0, w, records, way)
    return GraspResult.build(pb, pose0, w, records, way, message, time.perf_counter() - t0, keep_fields)
