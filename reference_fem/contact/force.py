"""The obstacle loaded by force: its translation along a direction is an unknown, the push a given force.

With the obstacle at pose0 moved by τ·d (d a unit direction, τ [m] unknown), the equations are the
finger's r(u, τ) = f_int(u) − f_c(u, τ) = 0 and the obstacle's balance r_F = d·F(u, τ) − F_app = 0, F
the total contact force on the finger. The traction depends on x − τ d only (a rigid translation of
the obstacle, its friction history carried with it), so ∂t/∂τ = −(∂t/∂x) d, and Newton solves the
bordered system

    [ K   b ] [Δu]     [ r  ]        b = Σ w N_a (∂t/∂x) d,   c = Σ w N_b dᵀ(∂t/∂x),
    [ cᵀ  e ] [Δτ] = − [ r_F ],      e = −Σ w dᵀ(∂t/∂x) d

by block elimination with the factorisation of K (two solves). Before any point touches, e − cᵀK⁻¹b
vanishes: the obstacle is then advanced by a hundredth of a facet until it does. Uzawa augmentations
and the friction history follow each substep as under displacement control (``grasp``).
"""

from __future__ import annotations

import math
import time

import numpy as np

from .forms import advanced, augmented, initial_state
from .grasp import GraspOptions, GraspProblem
from .obstacles import Pose
from .results import GraspResult, step_record

__all__ = ["solve_grasp_force"]


def _coupling(pb: GraspProblem, pt, d: np.ndarray):
    """(b, c) on the free DOFs and e of the bordered system (module docstring)."""
    nf, ng = pb.boundary.w.shape
    w = pb.boundary.w.reshape(nf, ng, 1)
    dtd = (pt.dt @ d).reshape(nf, ng, 2)  # (∂t/∂x) d
    dTdt = (d @ pt.dt).reshape(nf, ng, 2)  # dᵀ (∂t/∂x)
    dofs = pb.boundary.dofs().ravel()
    be = np.einsum("fq,qa,fqi->fai", w[..., 0], pb.boundary.N, dtd).ravel()
    ce = np.einsum("fq,qa,fqi->fai", w[..., 0], pb.boundary.N, dTdt).ravel()
    n = pb.disc.n_dof
    b = np.bincount(dofs, weights=be, minlength=n)[pb.free]
    c = np.bincount(dofs, weights=ce, minlength=n)[pb.free]
    e = -float((w[..., 0].ravel() * np.einsum("ni,ni->n", dTdt.reshape(-1, 2), np.tile(d, (nf * ng, 1)))).sum())
    return b, c, e


def _newton_force(pb: GraspProblem, u0, tau0: float, pose0: Pose, d, F_app: float, state):
    """Bordered Newton: (u, τ, pt, its, extra, K) or a reason (str)."""
    u, tau = u0.copy(), float(tau0)
    opts = pb.options
    for it in range(1, opts.max_iter + 1):
        out = pb.residual(u, pose0.moved(tau * d), state)
        if out is None:
            return f"element inversion (det F <= 0) in Newton iteration {it}"
        r, K, pt, extra = out
        F = (pb.boundary.w.ravel()[:, None] * pt.t).sum(axis=0)
        r_F = float(d @ F) - F_app
        scale = float(np.linalg.norm(extra[1][pb.free]))
        if np.linalg.norm(r) <= pb.atol + opts.rtol * scale and abs(r_F) <= pb.atol + opts.rtol * abs(F_app):
            return u, tau, pt, it, extra, K
        b, c, e = _coupling(pb, pt, d)
        fac = pb.factor(K)
        x1, x2 = fac.solve(-r), fac.solve(b)
        schur = e - float(c @ x2)
        if not np.any(pt.p > 0) or abs(schur) <= 1e-12 * abs(e) + 1e-300:
            dtau = 0.01 * pb.h_c * math.copysign(1.0, F_app)  # no contact yet: move the obstacle in
            du = np.zeros_like(x1)
        else:
            dtau = (-r_F - float(c @ x1)) / schur
            dtau = max(-opts.max_step, min(opts.max_step, dtau))
            du = x1 - x2 * dtau
        u = u.copy()
        u[pb.free] += du
        tau += dtau
    return f"Newton did not converge in {opts.max_iter} iterations under force control"


def _substep_force(pb, u0, tau0, pose0, d, F_app, state):
    """Newton with Uzawa augmentations at force ``F_app``: (u, τ, pt, new history, its, n_aug, extra, K) or a reason."""
    trial, its = state, 0
    for k in range(pb.options.max_uzawa + 1):
        out = _newton_force(pb, u0, tau0, pose0, d, F_app, trial)
        if isinstance(out, str):
            return out
        u, tau, pt, it, extra, K = out
        its += it
        if float(max(0.0, -pt.g.min())) <= pb.gap_tol or k == pb.options.max_uzawa:
            break
        trial = augmented(trial, pt, pb.boundary.w.shape)
        u0, tau0 = u, tau
    new = advanced(trial, pb.boundary, pt, u, pose0.moved(tau * d), uzawa=pb.options.max_uzawa > 0)
    return u, tau, pt, new, its, k, extra, K


def solve_grasp_force(mesh, obstacle, pose0: Pose, forces, angle: float = 0.0, mu_f: float = 0.0,
                      material: str = "neo-hookean", plane: str | None = None, options: GraspOptions | None = None,
                      boundary=None, fixed: dict | None = None, n_sub: int = 4) -> GraspResult:
    """Push ``obstacle`` from ``pose0`` along the direction at ``angle`` [rad] from +x with the forces ``forces``
    [N] (waypoints, the component along that direction of the force on the finger), each in ``n_sub`` equal
    force substeps (halved on a failure). Returns a :class:`GraspResult` whose waypoints are the obstacle
    translations reached (dx, dy, 0) [m]; arguments otherwise as ``grasp.solve_grasp``."""
    t0 = time.perf_counter()
    F_way = np.atleast_1d(np.asarray(forces, float))
    if F_way.ndim != 1 or not np.all(np.isfinite(F_way)) or len(F_way) == 0:
        raise ValueError(f"forces must be finite numbers in N (one per waypoint), got {forces!r:.80}")
    if plane is None:
        plane = "depth" if mesh.design is not None else "stress"
    pb = GraspProblem(mesh, obstacle, mu_f, material, plane, options or GraspOptions(), boundary, None, fixed)
    d = np.array([math.cos(angle), math.sin(angle)])
    u, tau, state = np.zeros(pb.disc.n_dof), 0.0, initial_state(pb.boundary, pose0)
    records, way, reached, message, F_now = [], [], [], "", 0.0
    for j, F_target in enumerate(F_way):
        dF, cuts = (F_target - F_now) / n_sub, 0
        while abs(F_target - F_now) > 1e-15 * max(1.0, abs(F_target)):
            F_next = F_now + dF if abs(F_target - F_now) > abs(dF) * (1 + 1e-12) else F_target
            out = _substep_force(pb, u, tau, pose0, d, F_next, state)
            if isinstance(out, str):
                cuts += 1
                if cuts > pb.options.max_cutbacks:
                    message = (f"waypoint {j + 1} of {len(F_way)} (force {F_target:.4g} N) not reached: the substep "
                               f"from {F_now:.4g} N to {F_next:.4g} N failed after {cuts - 1} halvings ({out})")
                    break
                dF *= 0.5
                continue
            u, tau, pt, state, its, n_aug, extra, _ = out
            records.append(step_record(pb, (tau * d[0], tau * d[1], 0.0), j, pt, extra, its, n_aug, None))
            F_now, cuts = F_next, 0
        if message:
            break
        way.append((u.copy(), pt))
        reached.append([tau * d[0], tau * d[1], 0.0])
    offsets = np.full((len(F_way), 3), np.nan)
    offsets[: len(reached)] = reached
    return GraspResult.build(pb, pose0, offsets, records, way, message, time.perf_counter() - t0, True)
