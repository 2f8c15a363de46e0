"""The outcome of a grasp: per substep resultants, per waypoint distributions along the face; JSON, VTU, figure.

Conventions: forces are those the obstacle exerts on the finger [N], x
(normal to the front face, into the finger) and y (along it, up). The point
of action is the reference height Y [m] (the arc length s on a straight face)
at which the normal force's moment balances: Y_c = Σ w p_x s / Σ w p_x. The
patch is the s-range [m] of the Gauss points in contact (``PointTraction.touch``: p > 0 on the sharp law).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .obstacles import Pose
from geometry.outputs import replacing, save_figure

__all__ = ["StepRecord", "step_record", "GraspResult", "write_grasp_vtu", "plot_grasp"]


def _nan_list(a):
    """Nested lists with NaN and infinities as None (valid JSON)."""
    a = np.asarray(a, dtype=float)
    if a.ndim == 0:
        return float(a) if math.isfinite(float(a)) else None
    return [_nan_list(x) for x in a]


@dataclass(frozen=True)
class StepRecord:
    """One converged substep: obstacle offset (dx, dy, dθ), waypoint index, resultants and solve counts."""

    offset: tuple
    waypoint: int
    force_N: tuple
    action_s_m: float
    patch_m: tuple
    max_penetration_m: float
    iterations: int
    n_uzawa: int
    n_negative: int | None
    n_stick: int
    n_slip: int
    base_N: tuple


def _resultants(pb, pt):
    """Total force (2,) [N], point of action s [m] and patch (s_min, s_max) [m] of a PointTraction."""
    w = pb.boundary.w.ravel()
    s = pb.boundary.s.ravel()
    F = (w[:, None] * pt.t).sum(axis=0)
    fx = w * pt.t[:, 0]
    act = pt.touch
    y_c = float((fx * s).sum() / fx.sum()) if act.any() and abs(fx.sum()) > 0 else math.nan
    patch = (float(s[act].min()), float(s[act].max())) if act.any() else (math.nan, math.nan)
    return F, y_c, patch


def step_record(pb, off, j, pt, extra, its, n_aug, n_neg) -> StepRecord:
    """The :class:`StepRecord` of a converged substep of ``GraspProblem`` pb."""
    F, y_c, patch = _resultants(pb, pt)
    f_int = extra[0]
    base = (float(f_int[2 * pb.base_s].sum()), float(f_int[2 * pb.base_s + 1].sum()))
    act = pt.touch
    return StepRecord(offset=tuple(float(v) for v in off), waypoint=int(j), force_N=(float(F[0]), float(F[1])),
                      action_s_m=y_c, patch_m=patch, max_penetration_m=float(max(0.0, -pt.g.min())),
                      iterations=int(its), n_uzawa=int(n_aug), n_negative=None if n_neg is None else int(n_neg),
                      n_stick=int(np.count_nonzero(pt.stick)), n_slip=int(np.count_nonzero(act & ~pt.stick))
                      if pb.law.mu_f > 0 else 0, base_N=base)


@dataclass(frozen=True, eq=False)
class GraspResult:
    """Outcome of ``solve_grasp``.

    Attributes
    ----------
    obstacle : the obstacle (``obstacles``); pose0 : its start pose; waypoints (n_way, 3) offsets (m, m, rad)
    mu_f, eps_N [Pa/m], kappa, gap_tol [m] : the contact law and its parameter
    steps : tuple of StepRecord, every converged substep
    force_N : (n_way, 2) total contact force on the finger at each waypoint [N] (NaN where not reached)
    action_s_m : (n_way,) point of action (reference height / arc length) [m]
    patch_m : (n_way, 2) contact patch extent along the face [m]
    s_m : (n_pts,) arc length of the Gauss points [m]; X_m : (n_pts, 2) their reference positions
    pressure_Pa, shear_Pa : (n_way, n_pts) p and t_T along the face at each waypoint [Pa]
    x_m : (n_way, n_pts, 2) their current positions [m]
    u : (n_way, n_dof) P2 displacement at each waypoint [m] (empty unless kept)
    points, triangles : the mesh; converged, message, wall_time_s, n_dof
    """

    obstacle: object
    pose0: object
    waypoints: np.ndarray
    mu_f: float
    eps_N: float
    kappa: float
    gap_tol: float
    steps: tuple
    force_N: np.ndarray
    action_s_m: np.ndarray
    patch_m: np.ndarray
    s_m: np.ndarray
    X_m: np.ndarray
    pressure_Pa: np.ndarray
    shear_Pa: np.ndarray
    x_m: np.ndarray
    u: np.ndarray
    points: np.ndarray
    triangles: np.ndarray
    vertex_dofs: np.ndarray
    converged: bool
    message: str
    wall_time_s: float
    n_dof: int
    material: str
    plane: str

    @classmethod
    def build(cls, pb, pose0, waypoints, records, way, message, wall, keep_fields) -> "GraspResult":
        n_way, n_pts = len(waypoints), pb.boundary.w.size
        F = np.full((n_way, 2), np.nan)
        yc = np.full(n_way, np.nan)
        patch = np.full((n_way, 2), np.nan)
        p = np.full((n_way, n_pts), np.nan)
        tT = np.full((n_way, n_pts), np.nan)
        x = np.full((n_way, n_pts, 2), np.nan)
        U = np.full((n_way, pb.disc.n_dof), np.nan) if keep_fields else np.empty((0, 0))
        for j, (u, pt) in enumerate(way):
            F[j], yc[j], patch[j] = _resultants(pb, pt)
            p[j], tT[j] = pt.p, pt.t_T
            x[j] = pb.boundary.positions(u).reshape(-1, 2)
            if keep_fields:
                U[j] = u
        if not message:
            its = sum(r.iterations for r in records)
            message = (f"converged: {n_way} waypoint(s) in {len(records)} substeps ({its} Newton iterations, "
                       f"{sum(r.n_uzawa for r in records)} Uzawa augmentations); largest penetration "
                       f"{max(r.max_penetration_m for r in records) * 1e6:.3g} um")
            negs = [r.n_negative for r in records if r.n_negative is not None]
            if negs and max(negs) > negs[0]:
                message += (f"; the tangent lost positive definiteness along the path ({max(negs)} negative "
                            "eigenvalue(s)): the grasp passed a stability limit (not followed by arc length)")
        return cls(obstacle=pb.obstacle, pose0=pose0, waypoints=waypoints, mu_f=pb.law.mu_f, eps_N=pb.law.eps_N,
                   kappa=pb.options.kappa, gap_tol=pb.gap_tol, steps=tuple(records), force_N=F, action_s_m=yc,
                   patch_m=patch, s_m=pb.boundary.s.ravel().copy(), X_m=pb.boundary.X.reshape(-1, 2).copy(),
                   pressure_Pa=p, shear_Pa=tT, x_m=x, u=U, points=pb.mesh.points, triangles=pb.mesh.triangles,
                   vertex_dofs=np.asarray(pb.disc.basis.nodal_dofs[0]), converged=len(way) == n_way and
                   not message.startswith("waypoint"), message=message, wall_time_s=wall, n_dof=pb.disc.n_dof,
                   material=pb.material, plane=pb.plane)

    @property
    def normal_N(self) -> np.ndarray:
        """(n_way,) x-force (normal to the front face, into the finger) [N]."""
        return self.force_N[:, 0]

    @property
    def tangential_N(self) -> np.ndarray:
        """(n_way,) y-force (along the front face, up) [N]."""
        return self.force_N[:, 1]

    def to_json(self) -> dict:
        """A JSON-ready dict (NaN → null) of the resultants, the distributions along the face and the solve."""
        ob = self.obstacle
        return {
            "object": ob.name, "radius_m": getattr(ob, "radius", None),
            "pose0": {"c_m": list(self.pose0.c), "theta_rad": self.pose0.theta},
            "waypoints": _nan_list(self.waypoints), "mu_f": self.mu_f, "eps_N_Pa_per_m": self.eps_N,
            "kappa": self.kappa, "gap_tol_m": self.gap_tol,
            "force_N": _nan_list(self.force_N), "action_s_m": _nan_list(self.action_s_m),
            "patch_m": _nan_list(self.patch_m), "s_m": _nan_list(self.s_m),
            "pressure_Pa": _nan_list(self.pressure_Pa), "shear_Pa": _nan_list(self.shear_Pa),
            "steps": [{"offset": list(r.offset), "waypoint": r.waypoint, "force_N": list(r.force_N),
                       "action_s_m": _nan_list(r.action_s_m), "patch_m": _nan_list(r.patch_m),
                       "max_penetration_m": r.max_penetration_m, "iterations": r.iterations,
                       "n_uzawa": r.n_uzawa, "n_negative": r.n_negative, "n_stick": r.n_stick,
                       "n_slip": r.n_slip, "base_N": list(r.base_N)} for r in self.steps],
            "converged": bool(self.converged), "message": self.message, "dofs": int(self.n_dof),
            "material": self.material, "plane": self.plane, "wall_time_s": float(self.wall_time_s),
        }

    def vertex_displacements(self, j: int = -1) -> np.ndarray:
        """(n_vertex, 2) displacement [m] at waypoint j (fields must have been kept)."""
        u = self.u[j]
        return np.column_stack([u[2 * self.vertex_dofs], u[2 * self.vertex_dofs + 1]])


def write_grasp_vtu(res: GraspResult, path, j: int = -1) -> None:
    """The deformed finger at waypoint j (point data ``displacement``) and, as a second file beside it
    (``<stem>_contact.vtu``), the contact points with their pressure and shear [Pa]."""
    import meshio
    from pathlib import Path

    pts = np.column_stack([res.points, np.zeros(len(res.points))])
    d = np.column_stack([res.vertex_displacements(j), np.zeros(len(res.points))])
    with replacing(path) as tmp:
        meshio.write(str(tmp), meshio.Mesh(pts, [("triangle", res.triangles)], point_data={"displacement": d}))
    xc = np.column_stack([res.x_m[j], np.zeros(len(res.s_m))])
    verts = np.arange(len(res.s_m)).reshape(-1, 1)
    p = Path(path)
    with replacing(p.with_name(p.stem + "_contact.vtu")) as tmp:
        meshio.write(str(tmp), meshio.Mesh(xc, [("vertex", verts)], point_data={
            "pressure_Pa": res.pressure_Pa[j], "shear_Pa": res.shear_Pa[j], "s_m": res.s_m}))


def plot_grasp(res: GraspResult, path, j: int = -1) -> None:
    """The finger wrapping the obstacle at waypoint j (deformed mesh, obstacle outline, pressure on the face)
    beside the pressure and shear along the face."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.tri import Triangulation

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 6), gridspec_kw={"width_ratios": [1.1, 1]})
    d = res.vertex_displacements(j)
    xy = (res.points + d) * 1e3
    ax.triplot(Triangulation(xy[:, 0], xy[:, 1], res.triangles), color="0.6", lw=0.2)
    off = res.waypoints[j]
    pose = Pose(tuple(np.asarray(res.pose0.c) + off[:2]), res.pose0.theta + off[2])
    ol = pose.to_space(res.obstacle.outline()) * 1e3
    ax.plot(ol[:, 0], ol[:, 1], "k-", lw=1.2)
    p = res.pressure_Pa[j]
    sc = ax.scatter(res.x_m[j][:, 0] * 1e3, res.x_m[j][:, 1] * 1e3, c=p * 1e-3, s=6, cmap="inferno_r")
    fig.colorbar(sc, ax=ax, label="contact pressure [kPa]")
    ax.set_aspect("equal")
    lo, hi = res.points.min(axis=0) * 1e3, res.points.max(axis=0) * 1e3
    ax.set_xlim(lo[0] - 0.6 * (hi[0] - lo[0]), hi[0] + 2)
    ax.set_ylim(lo[1] - 2, hi[1] + 2)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    bx.plot(res.s_m * 1e3, p * 1e-3, "-", label="pressure p")
    if res.mu_f > 0:
        bx.plot(res.s_m * 1e3, res.shear_Pa[j] * 1e-3, "-", label="shear t_T")
    bx.set_xlabel("arc length along the face s [mm]")
    bx.set_ylabel("traction [kPa]")
    F = res.force_N[j]
    bx.set_title(f"{res.obstacle.name}, mu_f = {res.mu_f:g}: F_n = {F[0]:.3f} N, F_t = {F[1]:.3f} N, "
                 f"action at {res.action_s_m[j] * 1e3:.2f} mm", fontsize=9)
    act = p > 0
    if act.any():
        s_a = res.s_m[act]
        pad = max(2e-3, s_a.max() - s_a.min())
        bx.set_xlim((s_a.min() - pad) * 1e3, (s_a.max() + pad) * 1e3)
    bx.legend()
    fig.tight_layout()
    save_figure(fig, str(path), dpi=130)
    plt.close(fig)
