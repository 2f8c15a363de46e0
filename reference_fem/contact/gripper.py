"""Two fingers close on a free rigid object, then pull it out: the gripper grasp of the continuum reference.

A :class:`geometry.gripper.GraspSetup` puts one or two reference fingers face to face (the left one the mirror
image, solved in its own frame where it sees the object mirrored, ``Gripper.object_in_finger``). The unknowns
are both fingers' displacements u_s and the object's pose q = (c_x, c_y, θ) (world). Written in the
coordinates p = (s_a, s_⊥, φ) of the pull direction a, across it, and the turn (q = q₀ + A p), each object
coordinate is either **held** (prescribed; its reaction is the load the support or the puller carries) or
**free** (the object's balance holds there). The equations at a substep are

    r_s(u_s, q) = f_int(u_s) − f_c(u_s, q_s(q)) = 0        each finger (free DOFs; its base at its stroke)
    A_Fᵀ r_o = 0,   r_o = −(Σ_s D_s Q_s + F_ext)            the object, along its free coordinates

with Q_s = −Σ w (t, (x − c) × t) the contact force and moment on the object in finger s's frame and
D_s = diag(σ, 1, σ) its mirror (σ = −1 on the left). The linearisation is consistent: besides K_s and the
traction's ∂t/∂x (``forms``), the traction moves with the object as ∂t/∂c = −∂t/∂x and
∂t/∂θ = J t − (∂t/∂x) J (x − c) (it depends on the points relative to the object's body, its friction
history carried with it). Newton eliminates the fingers (one factorisation each, 1 + n_free right-hand
sides) and solves the object's Schur complement (at most 3 × 3). Uzawa augmentations and the friction
history advance per substep as in ``grasp``.

The load path (``solve_gripper``)
---------------------------------
1. **close**: the bases travel by the strokes (displacement control). Until every finger touches, the
   object is held (nothing else locates it); then s_⊥ and φ are free (φ stays held on a cylinder: a turn
   changes nothing but the friction, and frictionless it is indeterminate), and with friction s_a too (the
   fingers carry the object along as they wrap it); frictionless, s_a stays held (the object rests on a
   support along the pull, whose reaction is reported).
2. **pull**: s_a is prescribed (displacement control of the object along a) and its reaction P is the pull
   force. Frictional sliding is a limit point of P(s_a), so load control cannot pass it; displacement
   control can. The pull stops at gross slip (every touching point of every finger slipping on two
   consecutive substeps, or P fallen by 2 % from its largest value); the **pull-out force** is the largest
   P held on the way. A pull that ends before it says so, and the largest P is then only a lower bound.
3. **weight** (``weight_N`` > 0 and no pull): the support is released (s_a free) and the weight ramped
   on; a weight the grip cannot hold ends the path with the load factor it reached.

The rough contact law (``GraspOptions.rough_m``, default here 1e-4 h_c): a plate flush with the front face
touches it everywhere at once, and the true contact (patches at the crossbeam junctions, the spans between
them lifted by fractions of a micrometre) is found by semi-smooth Newton a few Gauss points per iteration,
so the first substep never converges (``finray grasp --object plate`` on main: residual 4.7e-4 N). The
pressure's onset is therefore exponential over δ (a rough surface, p = w ln(1 + e^{p_tr/w}), w = ε_N δ,
``forms``): C¹, with forces unchanged to 1e-5 at δ = 1e-4 h_c (docs/gripper.md).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np

from geometry.gripper import GraspSetup
from geometry.obstacles import Cylinder, Pose
from ..mesh import ReferenceMesh
from .forms import advanced, augmented, initial_state
from .grasp import GraspOptions, GraspProblem
from .gripper_path import Controls, march
from .gripper_results import GripperResult

__all__ = ["GripperOptions", "solve_gripper", "GripperSolver"]

log = logging.getLogger(__name__)

_J = np.array([[0.0, -1.0], [1.0, 0.0]])
_SIGN = {"right": 1.0, "left": -1.0}


@dataclass(frozen=True)
class GripperOptions:
    """Settings of a gripper grasp.

    grasp : each finger's contact and Newton settings (``GraspOptions``; ``rough_m`` None: 1e-4 h_c; ``gap_tol``
        None: ``gap_rel`` h_c)
    gap_rel : the largest penetration accepted, relative to the contact facets' length h_c [-]: 1e-3 (0.5 um on
        the quick mesh) lets the multipliers carried from substep to substep meet it without a second Newton
        solve in most substeps; the forces move by the penetration times the contact stiffness (about 1e-4)
    pull_step_m : the pull's largest substep [m]; pull_record_m : records of the pull every this travel [m]
    slip_drop : relative fall of the pull force from its largest value taken as slip [-]
    """

    grasp: GraspOptions = GraspOptions(rough_m=None, max_step=1e-3)
    pull_step_m: float = 0.5e-3
    pull_record_m: float = 1e-3
    slip_drop: float = 0.02
    weight_steps: int = 4
    gap_rel: float = 1e-3

    def __post_init__(self) -> None:
        for name in ("pull_step_m", "pull_record_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive length in m, got {v!r}")
        if not (0 < self.slip_drop < 1):
            raise ValueError(f"slip_drop must be a fraction in (0, 1), got {self.slip_drop!r}")


class _Finger:
    """One finger of the gripper: its problem in its own frame (the object seen mirrored on the left)."""

    def __init__(self, side: str, setup: GraspSetup, mesh: ReferenceMesh, options: "GripperOptions"):
        self.side, self.sigma = side, _SIGN[side]
        self.D = np.diag([self.sigma, 1.0, self.sigma])
        shape, _ = setup.gripper.object_in_finger(side, setup.obstacle, setup.pose0, 0.0)
        plane = "depth" if mesh.design is not None else "strain"  # a block (tests): plane strain
        self.pb = GraspProblem(mesh, shape, setup.mu_f, "neo-hookean", plane, options.grasp)
        if options.grasp.gap_tol is None:
            self.pb.gap_tol = options.gap_rel * self.pb.h_c
        self.setup = setup

    def local_pose(self, q: np.ndarray, stroke: float) -> Pose:
        return self.setup.gripper.object_in_finger(self.side, self.setup.obstacle, Pose(tuple(q[:2]), q[2]),
                                                   stroke)[1]

    def terms(self, u, q, stroke, state):
        """(r, K, pt, extra, G, L, M, Q_w) at u and world pose q, or None on an inverted element (module docstring:
        G = ∂r/∂q (n_free, 3), L = ∂r_o/∂u (3, n_free), M = ∂r_o/∂q (3, 3), Q_w the world force and moment)."""
        pb = self.pb
        pose = self.local_pose(q, stroke)
        out = pb.residual(u, pose, state)
        if out is None:
            return None
        r, K, pt, extra = out
        x = pb.boundary.positions(u).reshape(-1, 2)
        w = pb.boundary.w.ravel()
        t, dt = pt.t, pt.dt
        rv = x - np.asarray(pose.c)
        Tq = np.concatenate([-dt, (t @ _J.T - np.einsum("nij,nj->ni", dt, rv @ _J.T))[:, :, None]], axis=2)
        m_x = np.column_stack([t[:, 1], -t[:, 0]]) + rv[:, :1] * dt[:, 1, :] - rv[:, 1:] * dt[:, 0, :]
        m_q = np.concatenate([-np.column_stack([t[:, 1], -t[:, 0]]), np.zeros((len(t), 1))], axis=1)
        m_q = m_q + rv[:, :1] * Tq[:, 1, :] - rv[:, 1:] * Tq[:, 0, :]
        Q = -np.array([*(w @ t), float(w @ (rv[:, 0] * t[:, 1] - rv[:, 1] * t[:, 0]))])
        E = -(w[:, None, None] * np.concatenate([Tq, m_q[:, None, :]], axis=1)).sum(axis=0)
        dQdx = -w[:, None, None] * np.concatenate([dt, m_x[:, None, :]], axis=1)  # (n, 3, 2)
        nf, ng = pb.boundary.w.shape
        N = pb.boundary.N
        Bf = np.einsum("qa,fqik->faik", N, (w[:, None, None] * Tq).reshape(nf, ng, 2, 3)).reshape(nf * 6, 3)
        Cf = np.einsum("qa,fqki->faik", N, dQdx.reshape(nf, ng, 3, 2)).reshape(nf * 6, 3)
        dofs = pb.boundary.dofs().ravel()
        red = np.full(pb.disc.n_dof, -1, dtype=np.int64)
        red[pb.free] = np.arange(len(pb.free))
        rows = red[dofs]
        keep = rows >= 0
        n_free = len(pb.free)
        B = np.zeros((n_free, 3))
        C = np.zeros((n_free, 3))
        np.add.at(B, rows[keep], Bf[keep])
        np.add.at(C, rows[keep], Cf[keep])
        D = self.D
        G = -B @ D  # r = f_int − f_c, f_c = Σ w N t
        L = -(D @ C.T)  # r_o = −Σ D Q
        M = -(D @ E @ D)
        return r, K, pt, extra, G, L, M, D @ Q


class GripperSolver:
    """The coupled Newton of both fingers and the object (module docstring) for one :class:`GraspSetup`."""

    def __init__(self, setup: GraspSetup, mesh: ReferenceMesh, options: GripperOptions | None = None):
        self.setup, self.mesh = setup, mesh
        self.options = options or GripperOptions()
        self.fingers = [_Finger(side, setup, mesh, self.options) for side in setup.fingers]
        a = np.asarray(setup.pull_dir)
        self.A = np.array([[a[0], -a[1], 0.0], [a[1], a[0], 0.0], [0.0, 0.0, 1.0]])
        self.q0 = np.array([setup.x_m, setup.y_m, setup.theta_rad])
        self.turn_free = not isinstance(setup.obstacle, Cylinder)
        self.gap_tol = max(f.pb.gap_tol for f in self.fingers)

    def q_of(self, p) -> np.ndarray:
        return self.q0 + self.A @ np.asarray(p, float)

    def free_after_touch(self, phase: str = "pull") -> tuple:
        """The object's free coordinates once every finger touches it: across the pull and the turn (held on a
        cylinder); while closing with friction also along the pull (friction locates it there; frictionless it
        rests on its support)."""
        if len(self.fingers) < 2:
            return ()
        free = (1, 2) if self.turn_free else (1,)
        return ((0,) + free) if phase == "close" and self.setup.mu_f > 0 else free

    def _evaluate(self, us, p, ctl: Controls, states):
        q = self.q_of(p)
        outs = [f.terms(u, q, ctl.stroke, st) for f, u, st in zip(self.fingers, us, states)]
        if any(o is None for o in outs):
            return None
        r_o = -(sum(o[7] for o in outs) + ctl.F_ext)
        return outs, r_o

    def newton(self, us, p, ctl: Controls, states):
        """Newton from (us, p) at the controls ``ctl``: (us, p, outs, r_o, iterations) or a reason (str)."""
        opts = self.options.grasp
        F = list(ctl.free)
        AF = self.A[:, F]
        us = [u.copy() for u in us]
        p = np.asarray(p, float).copy()
        ev = self._evaluate(us, p, ctl, states)
        norms = []
        for it in range(1, opts.max_iter + 1):
            if ev is None:
                return f"element inversion (det F <= 0) in Newton iteration {it}"
            outs, r_o = ev
            rn = [float(np.linalg.norm(o[0])) for o in outs]
            ro = float(np.linalg.norm(AF.T @ r_o)) if F else 0.0
            scale = max(max(float(np.linalg.norm(o[3][1][f.pb.free])) for o, f in zip(outs, self.fingers)), 1e-300)
            atol = max(f.pb.atol for f in self.fingers)
            total = math.sqrt(sum(v * v for v in rn) + ro * ro)
            norms.append(total)
            if not math.isfinite(total):
                return f"non-finite residual in Newton iteration {it}"
            if max(rn) <= atol + opts.rtol * scale and ro <= atol + opts.rtol * scale:
                return us, p, outs, r_o, it
            if it >= 6 and total > 1e3 * min(norms):
                return f"Newton diverging: residual {total:.3e} N in iteration {it}"
            du, dz = self._step(outs, r_o, AF)
            if du is None:
                return f"singular object balance in Newton iteration {it} (a free coordinate with no stiffness)"
            for _ in range(6):
                trial_u = [u.copy() for u in us]
                for f, tu, d in zip(self.fingers, trial_u, du):
                    tu[f.pb.free] += d
                trial_p = p.copy()
                trial_p[F] += dz
                ev = self._evaluate(trial_u, trial_p, ctl, states)
                if ev is not None and _norm(ev, AF) <= 2.0 * total:
                    break
                du = [0.5 * d for d in du]
                dz = 0.5 * dz
            us, p = trial_u, trial_p
        return f"Newton did not converge in {opts.max_iter} iterations (residual {norms[-1]:.3e} N)"

    def _step(self, outs, r_o, AF):
        """The Newton correction by elimination of the fingers: (du per finger, dz) or (None, None)."""
        k = AF.shape[1]
        S = np.zeros((k, k))
        rhs = -(AF.T @ r_o) if k else np.zeros(0)
        ys, Xs = [], []
        for f, o in zip(self.fingers, outs):
            r, K, G, L, M = o[0], o[1], o[4], o[5], o[6]
            fac = f.pb.factor(K)
            sol = fac.solve(np.column_stack([r, G @ AF]) if k else r[:, None])
            sol = sol.reshape(len(r), -1)
            y, X = sol[:, 0], sol[:, 1:]
            ys.append(y)
            Xs.append(X)
            if k:
                S += -(AF.T @ L @ X)
                rhs += AF.T @ L @ y
        if k:
            S += AF.T @ sum(o[6] for o in outs) @ AF
            if not np.all(np.isfinite(S)) or abs(np.linalg.det(S)) <= 1e-300:
                return None, None
            dz = np.linalg.solve(S, rhs)
        else:
            dz = np.zeros(0)
        du = [-(y + X @ dz) for y, X in zip(ys, Xs)]
        return du, dz

    def substep(self, us, p, ctl: Controls, states):
        """Newton with Uzawa augmentations on every finger: (us, p, outs, r_o, new states, its, n_aug) or a reason."""
        trial, its = list(states), 0
        for k in range(self.options.grasp.max_uzawa + 1):
            out = self.newton(us, p, ctl, trial)
            if isinstance(out, str):
                return out
            us, p, outs, r_o, it = out
            its += it
            pen = max(float(max(0.0, -o[2].g.min())) for o in outs)
            if pen <= self.gap_tol or k == self.options.grasp.max_uzawa:
                break
            trial = [augmented(st, o[2], f.pb.boundary.w.shape) for st, o, f in zip(trial, outs, self.fingers)]
        q = self.q_of(p)
        new = [advanced(st, f.pb.boundary, o[2], u, f.local_pose(q, ctl.stroke), uzawa=True)
               for st, o, f, u in zip(trial, outs, self.fingers, us)]
        return us, p, outs, r_o, new, its, k

    def initial(self):
        us = [np.zeros(f.pb.disc.n_dof) for f in self.fingers]
        states = [initial_state(f.pb.boundary, f.local_pose(self.q0, 0.0)) for f in self.fingers]
        return us, np.zeros(3), states


def _norm(ev, AF) -> float:
    outs, r_o = ev
    ro = float(np.linalg.norm(AF.T @ r_o)) if AF.shape[1] else 0.0
    return math.sqrt(sum(float(np.linalg.norm(o[0])) ** 2 for o in outs) + ro * ro)


def _touching(outs) -> bool:
    return all(bool(np.any(o[2].touch)) for o in outs)


def solve_gripper(setup: GraspSetup, mesh: ReferenceMesh, options: GripperOptions | None = None,
                  keep_fields: bool = True) -> GripperResult:
    """Close the gripper of ``setup`` on its object by the strokes, then pull (``pull_m``) or load it by its weight,
    on the reference ``mesh`` (each finger's, the same for mirror images). Returns a :class:`GripperResult`
    (``converged=False`` with the reason where a phase stops; the pull-out force only where the pull got there)."""
    t0 = time.perf_counter()
    solver = GripperSolver(setup, mesh, options)
    log_ = march(solver, keep_fields)
    return GripperResult.build(solver, log_, time.perf_counter() - t0)
