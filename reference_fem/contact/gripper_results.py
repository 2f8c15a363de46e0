"""The outcome of a gripper grasp: per substep and waypoint each finger's resultant, its point of action, the
object's pose, the grip and pull forces; strict JSON (null with a reason, never NaN), VTU, a figure.

Conventions (world frame, ``geometry.gripper``): a finger's force is the one the object exerts on it [N]; its
normal force is the component into the finger (local +x), its tangential one along it (local +y, up). The grip
force is the mean of the fingers' normal forces. The point of action is the pressure's centroid on the deformed
face (world) and, beside it, the reference height s at which the normal force's moment balances (as
``results``). The pull force P is the puller's force on the object along the pull direction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from geometry.obstacles import Pose
from geometry.outputs import save_figure

__all__ = ["GripperResult", "finger_summary", "write_gripper_vtu", "plot_gripper"]


def _num(v):
    v = float(v)
    return v if math.isfinite(v) else None


def finger_summary(finger, u, pt, q, stroke: float) -> dict:
    """A finger's resultant, point of action, patch and stick/slip counts at field u (JSON-ready)."""
    pb, grip = finger.pb, finger.setup.gripper
    w, s = pb.boundary.w.ravel(), pb.boundary.s.ravel()
    x = pb.boundary.positions(u).reshape(-1, 2)
    F = (w[:, None] * pt.t).sum(axis=0)
    touch = pt.touch
    wp = w * pt.p
    out = {"side": finger.side, "force_world_N": [float(v) for v in grip.vector_to_world(finger.side, F)[0]],
           "normal_N": float(F[0]), "tangential_N": float(F[1]),
           "n_touch": int(touch.sum()), "n_stick": int((pt.stick & touch).sum()),
           "n_slip": int((touch & ~pt.stick).sum()) if pb.law.mu_f > 0 else 0,
           "max_penetration_m": float(max(0.0, -pt.g.min()))}
    if touch.any() and wp.sum() > 0:
        xc = (wp[:, None] * x).sum(axis=0) / wp.sum()
        fx = w * pt.t[:, 0]
        out["action_world_m"] = [float(v) for v in grip.to_world(finger.side, xc, stroke)[0]]
        out["action_s_m"] = _num((fx * s).sum() / fx.sum()) if abs(fx.sum()) > 0 else None
        out["patch_m"] = [float(s[touch].min()), float(s[touch].max())]
    else:
        out.update(action_world_m=None, action_s_m=None, patch_m=None, reason="no contact")
    return out


def _step_json(solver, step: dict) -> dict:
    a = solver.A[:, 0]
    fingers = [finger_summary(f, u, pt, step["q"], step["stroke"])
               for f, u, pt in zip(solver.fingers, step["us"], step["pts"])]
    held = [k for k in range(3) if k not in step["free"]]
    reaction = solver.A.T @ step["r_o"]  # the support's or puller's generalized force, in (s_a, s_perp, phi)
    return {"phase": step["phase"], "stroke_m": float(step["stroke"]),
            "pull_m": float(step["lam"]) if step["phase"] == "pull" else 0.0,
            "pose": {"x_m": float(step["q"][0]), "y_m": float(step["q"][1]), "theta_rad": float(step["q"][2])},
            "fingers": fingers, "grip_N": float(np.mean([f["normal_N"] for f in fingers])),
            "pull_force_N": float(a @ step["r_o"]),
            "held": {["along_pull_N", "across_N", "moment_N_m"][k]: float(reaction[k]) for k in held},
            "iterations": int(step["its"])}


@dataclass(frozen=True, eq=False)
class GripperResult:
    """Outcome of ``gripper.solve_gripper``.

    steps, ways : per converged substep / waypoint (closing strokes, pull records), JSON-ready dicts
    fields : per waypoint, per finger, (u (n_dof,) or None, p (n_pts,) [Pa], t_T [Pa], x_world (n_pts, 2) [m])
    grip_N : the grip force at the end of closing [N] (None if closing did not end)
    pull_out_N : the largest pull force held [N]; None with ``pull_note`` saying why (no pull, or no slip
        within the pull's travel: then ``pull_max_N`` is a lower bound)
    slipped : the pull reached gross slip; converged, message, wall_time_s
    """

    setup: object
    steps: tuple
    ways: tuple
    fields: tuple
    grip_N: float | None
    pull_out_N: float | None
    pull_max_N: float | None
    pull_note: str
    slipped: bool
    converged: bool
    message: str
    wall_time_s: float
    n_dof: tuple
    meshes: tuple
    law: dict

    @classmethod
    def build(cls, solver, log, wall: float) -> "GripperResult":
        steps = tuple(_step_json(solver, s) for s in log.steps)
        ways = tuple(_step_json(solver, s) for s in log.ways)
        keep = log.keep
        fields = tuple(tuple((s["us"][k] if keep else None, pt.p.copy(), pt.t_T.copy(),
                              f.setup.gripper.to_world(f.side, f.pb.boundary.positions(s["us"][k]).reshape(-1, 2),
                                                       s["stroke"]))
                             for k, (f, pt) in enumerate(zip(solver.fingers, s["pts"]))) for s in log.ways)
        closing = [w for w in ways if w["phase"] == "close"]
        grip = closing[-1]["grip_N"] if log.closed and closing else None
        pull_out, pull_max, note, slipped = None, None, "no pull", False
        if solver.setup.pull_m > 0 and log.closed:
            pull_max = log.pull.get("max_N")
            slipped = bool(log.pull.get("slipped"))
            if slipped:
                pull_out = pull_max
                note = (f"slipped at {log.pull['travel_m'] * 1e3:.3g} mm of pull ({log.pull['slipped']}); the largest "
                        f"pull held was at {log.pull['at_m'] * 1e3:.3g} mm")
            elif log.pull.get("failed"):
                note = f"the pull stopped before slip ({log.pull['failed']}): the largest pull held is a lower bound"
            else:
                note = (f"no slip within the pull's {solver.setup.pull_m * 1e3:g} mm: the largest pull held is a "
                        "lower bound of the pull-out force")
        if solver.setup.weight_N > 0 and log.closed:
            held = log.weight.get("held")
            note = ("the grip holds the weight" if held else
                    f"the grip does not hold the weight (it slipped at {log.weight.get('factor', 0.0):.3g} of it)"
                    ) + ("" if note == "no pull" else "; " + note)
        message = log.message or (f"converged: {len(log.steps)} substeps, "
                                  f"{sum(s['its'] for s in log.steps)} Newton iterations")
        pb = solver.fingers[0].pb
        law = {"kappa": pb.options.kappa, "eps_N_Pa_per_m": pb.law.eps_N, "rough_m": pb.law.rough_m,
               "gap_tol_m": pb.gap_tol, "mu_f": pb.law.mu_f}
        meshes = tuple((f.side, f.pb.mesh.points, f.pb.mesh.triangles, np.asarray(f.pb.disc.basis.nodal_dofs[0]))
                       for f in solver.fingers)
        return cls(setup=solver.setup, steps=steps, ways=ways, fields=fields, grip_N=grip, pull_out_N=pull_out,
                   pull_max_N=pull_max, pull_note=note, slipped=slipped, converged=not log.message,
                   message=message, wall_time_s=wall, n_dof=tuple(f.pb.disc.n_dof for f in solver.fingers),
                   meshes=meshes, law=law)

    def final(self) -> dict:
        """The last waypoint (JSON-ready), or {} when none was reached."""
        return self.ways[-1] if self.ways else {}

    def closed(self) -> dict:
        """The waypoint at the end of closing (JSON-ready), or {}."""
        c = [w for w in self.ways if w["phase"] == "close"]
        return c[-1] if c and len(c) == len(self.setup.strokes_m) else {}

    def to_json(self) -> dict:
        """Strict JSON: every number finite, a missing one null with its reason beside it."""
        s = self.setup
        ob = s.obstacle
        sizes = {k: getattr(ob, k) for k in ("radius", "a", "b", "width", "height") if isinstance(getattr(ob, k, None),
                                                                                                  float)}
        return {"label": s.label, "object": {"shape": ob.name, **{f"{k}_m": v for k, v in sizes.items()}},
                "pose0": {"x_m": s.x_m, "y_m": s.y_m, "theta_rad": s.theta_rad}, "strokes_m": list(s.strokes_m),
                "opening_m": s.gripper.opening_m, "fingers": list(s.fingers), "mu_f": s.mu_f, "pull_m": s.pull_m,
                "pull_dir": list(s.pull_dir), "weight_N": s.weight_N, "law": self.law,
                "grip_N": self.grip_N, "grip_reason": None if self.grip_N is not None else self.message,
                "pull_out_N": self.pull_out_N, "pull_max_N": self.pull_max_N, "pull_note": self.pull_note,
                "slipped": self.slipped, "waypoints": list(self.ways), "steps": list(self.steps),
                "converged": self.converged, "message": self.message, "wall_time_s": self.wall_time_s,
                "dofs": list(self.n_dof)}


def _deformed(res: GripperResult, j: int):
    """Per finger (side, world points (n_vertex, 2) of the deformed mesh, triangles) at waypoint j."""
    grip, stroke = res.setup.gripper, res.ways[j]["stroke_m"]
    out = []
    for k, (side, pts, tri, vd) in enumerate(res.meshes):
        u = res.fields[j][k][0]
        d = np.zeros_like(pts) if u is None else np.column_stack([u[2 * vd], u[2 * vd + 1]])
        out.append((side, grip.to_world(side, pts + d, stroke), tri, grip.vector_to_world(side, d)))
    return out


def write_gripper_vtu(res: GripperResult, path, j: int = -1) -> None:
    """Both deformed fingers in the world frame (point data ``displacement``, ``finger`` 0 right / 1 left) in
    ``path``, their contact points with pressure and shear in ``<stem>_contact.vtu``, the object's outline in
    ``<stem>_object.vtu``."""
    import meshio
    from pathlib import Path

    parts, off = [], 0
    for k, (side, xy, tri, d) in enumerate(_deformed(res, j)):
        parts.append((xy, tri + off, d, np.full(len(xy), k)))
        off += len(xy)
    pts = np.vstack([p[0] for p in parts])
    z = np.zeros((len(pts), 1))
    meshio.write(str(path), meshio.Mesh(np.hstack([pts, z]), [("triangle", np.vstack([p[1] for p in parts]))],
                                        point_data={"displacement": np.hstack([np.vstack([p[2] for p in parts]), z]),
                                                    "finger": np.concatenate([p[3] for p in parts])}))
    p = Path(path)
    xc = np.vstack([f[3] for f in res.fields[j]])
    pr = np.concatenate([f[1] for f in res.fields[j]])
    sh = np.concatenate([f[2] for f in res.fields[j]])
    meshio.write(str(p.with_name(p.stem + "_contact.vtu")),
                 meshio.Mesh(np.column_stack([xc, np.zeros(len(xc))]), [("vertex", np.arange(len(xc))[:, None])],
                             point_data={"pressure_Pa": pr, "shear_Pa": sh}))
    pose = res.ways[j]["pose"]
    ol = Pose((pose["x_m"], pose["y_m"]), pose["theta_rad"]).to_space(res.setup.obstacle.outline())
    lines = np.column_stack([np.arange(len(ol) - 1), np.arange(1, len(ol))])
    meshio.write(str(p.with_name(p.stem + "_object.vtu")),
                 meshio.Mesh(np.column_stack([ol, np.zeros(len(ol))]), [("line", lines)]))


def plot_gripper(res: GripperResult, path, j: int = -1) -> None:
    """The fingers wrapping the object at waypoint j (deformed meshes, the object, the pressure on the faces)
    beside the pressure along each face."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.tri import Triangulation

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 6), gridspec_kw={"width_ratios": [1.3, 1]})
    for side, xy, tri, _ in _deformed(res, j):
        ax.triplot(Triangulation(xy[:, 0] * 1e3, xy[:, 1] * 1e3, tri), color="0.65", lw=0.15)
    w = res.ways[j]
    pose = Pose((w["pose"]["x_m"], w["pose"]["y_m"]), w["pose"]["theta_rad"])
    ol = pose.to_space(res.setup.obstacle.outline()) * 1e3
    ax.fill(ol[:, 0], ol[:, 1], color="0.85", zorder=1)
    ax.plot(ol[:, 0], ol[:, 1], "k-", lw=1.0)
    vmax = max(float(np.max(f[1])) for f in res.fields[j]) * 1e-3 or 1.0
    for k, f in enumerate(res.fields[j]):
        touch = f[1] > 1e-6 * vmax * 1e3
        sc = ax.scatter(f[3][touch, 0] * 1e3, f[3][touch, 1] * 1e3, c=f[1][touch] * 1e-3, s=5, cmap="inferno_r",
                        vmin=0, vmax=vmax, zorder=3)
        side = w["fingers"][k]["side"]
        bx.plot(f[3][:, 1] * 1e3, f[1] * 1e-3, "-", label=f"{side} finger: pressure")
        if res.setup.mu_f > 0:
            bx.plot(f[3][:, 1] * 1e3, f[2] * 1e-3, ":", label=f"{side} finger: shear")
    fig.colorbar(sc, ax=ax, label="contact pressure [kPa]")
    y_on = np.concatenate([f[3][f[1] > 1e-3 * vmax * 1e3, 1] for f in res.fields[j]])
    if len(y_on):
        pad = max(3e-3, 0.5 * (y_on.max() - y_on.min()))
        bx.set_xlim((y_on.min() - pad) * 1e3, (y_on.max() + pad) * 1e3)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    bx.set_xlabel("height along the face y [mm]")
    bx.set_ylabel("traction [kPa]")
    bx.legend(fontsize=8)
    title = f"{res.setup.obstacle.name}, mu_f = {res.setup.mu_f:g}, stroke {w['stroke_m'] * 1e3:g} mm"
    title += f": grip {w['grip_N']:.3f} N"
    if w["phase"] == "pull":
        title += f", pull {w['pull_m'] * 1e3:.3g} mm, P = {w['pull_force_N']:.3f} N"
    bx.set_title(title, fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, dpi=130)
    plt.close(fig)
