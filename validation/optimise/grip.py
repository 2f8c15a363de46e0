"""The grip objective behind one small interface: a grip model turns (beam model, design, task) into a
:class:`GripState`.

:class:`NodeContactGrip` is the paper's way of a grasp on the beam model. The object (a
:mod:`geometry.obstacles` shape, pose angle 0: a cylinder's apex, a box's edge or a plate's face
towards +x) first touches the front face at the task's height and is pressed ``stroke`` in +x. A
labelled contact node whose face point lies behind the object's surface is held on it: its push is
the surface's x at the node's undeformed height minus the point's x (``corot.sense``, sliding
contact). The contact set is found by an active-set loop: nodes the object reaches are pushed; a
pushed node whose force pulls (< 0) is released; a free node that the deformed finger brings behind
the surface is added; until the set no longer changes. The grip force is the sum of the pushed
nodes' normal forces (the object on the finger, +x).

Approximations, stated: the object touches the finger only at the labelled contact nodes (the front
beam between them may cross the surface, most where the pitch is long against the object's radius);
each node is held at the surface's x at its undeformed height (a sliding node moves by u_y, small
against the surface's curvature at these strokes: |u_y| is reported); friction is zero; the path
is solved from the unloaded finger to the final contact set's pushes in proportion, so a snap is one
of that path (``snapped``).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from corot.controls import PathControls
from corot.finger import contact_dofs, sense
from corot.grasp import BeamGraspControls, solve_beam_push
from corot.validity import strain_check
from geometry.obstacles import Pose, make_obstacle, spatial_gap

__all__ = ["GripState", "NodeContactGrip", "BeamGraspGrip", "GRIP_MODELS", "surface_push", "object_pose"]

log = logging.getLogger(__name__)

#: Load increments of the beam model's path from the unloaded finger to the stroke.
N_INC = 4
#: Passes of the active-set loop before a contact set that still changes is reported as not settled.
MAX_PASSES = 12
#: A free node counts as behind the surface when it lies this far behind it [m] (a thousandth of a
#: micrometre: round-off of the solve, far below any stroke).
PENETRATION_TOL_M = 1e-9


@dataclass(frozen=True)
class GripState:
    """The beam model holding the object at the stroke.

    Attributes
    ----------
    converged : the state was found (False: ``message`` says why; no force)
    force_N : grip force, the sum of the contact nodes' normal forces [N] (None if not converged)
    nodes : labels of the nodes in contact; disp_m : their pushes (m); forces_N : their forces [N]
    height_m : the normal forces' centroid on the face [m]
    snapped : the path to the stroke passed a snap (or ends on a post-snap branch)
    stable : the final state is stable with the contacts held (None if not checked)
    strain : the largest member surface strain of the final state [-] (corot.validity)
    max_slide_m : the largest |u_y| of a contact node [m] (the approximation's measure)
    result : the underlying corot.SenseResult or corot.grasp.BeamPushResult (not serialised)
    u : (n_dof,) the finger's displacements at the stroke [m, rad] (not serialised)
    """

    converged: bool
    message: str
    force_N: float | None = None
    nodes: tuple = ()
    disp_m: tuple = ()
    forces_N: tuple = ()
    height_m: float | None = None
    snapped: bool = False
    stable: bool | None = None
    strain: float | None = None
    max_slide_m: float | None = None
    result: object = field(default=None, repr=False, compare=False)
    u: object = field(default=None, repr=False, compare=False)

    def to_json(self) -> dict:
        return {"converged": self.converged, "message": self.message, "force_N": self.force_N,
                "nodes": list(self.nodes), "disp_m": list(self.disp_m), "forces_N": list(self.forces_N),
                "height_m": self.height_m, "snapped": self.snapped, "stable": self.stable, "strain": self.strain,
                "max_slide_m": self.max_slide_m}


def _surface_x(obstacle, height: float, y: np.ndarray):
    """The x [m] of the object's surface on each horizontal line at ``y`` (n,) with its body origin at (0,
    ``height``), and where the object reaches that line at all (n,) bool. Bisection on the signed distance
    along x: the shapes are convex, so each line crosses the surface once on its +x side."""
    pose = Pose((0.0, height))
    hi = np.full(len(y), float(obstacle.apex()[0]) + 1e-3)  # beyond the apex: outside
    # inside wherever the object reaches that height: a cylinder's centre line, 10 cm behind a plate's face or
    # a box's edge (the box's faces open at ±45°, so it is 20 cm wide there)
    lo = np.full(len(y), 0.0 if obstacle.name == "cylinder" else -0.1)
    reached = spatial_gap(obstacle, pose, np.column_stack([lo, y]))[0] < 0
    for _ in range(60):  # 0.1 m / 2^60: below round-off
        mid = 0.5 * (lo + hi)
        g = spatial_gap(obstacle, pose, np.column_stack([mid, y]))[0]
        lo, hi = np.where(g < 0, mid, lo), np.where(g < 0, hi, mid)
    return 0.5 * (lo + hi), reached


def surface_push(task, points: np.ndarray, stroke: float | None = None) -> np.ndarray:
    """Per point (n, 2) [m] of the undeformed front face (one x), the push in +x [m] that brings it onto the
    surface of the task's object at ``stroke`` (default the task's) at the point's height; −inf where the
    object does not reach that height.

    The object's surface point at the task's height touches the face when the stroke is 0, so the push there
    is the stroke (:func:`object_pose` places it so).
    """
    s = task.stroke_m if stroke is None else stroke
    obstacle = make_obstacle(task.shape, task.radius_m)
    x_s, reached = _surface_x(obstacle, task.height_m, np.append(points[:, 1], task.height_m))
    return np.where(reached[:-1], x_s[:-1] - x_s[-1] + s, -np.inf)


def object_pose(task, x_face: float, stroke: float | None = None):
    """(the :class:`geometry.obstacles.Pose` of the task's object at ``stroke`` (default the task's) against a
    front face at x = ``x_face`` [m], as :func:`surface_push` places it; the obstacle)."""
    obstacle = make_obstacle(task.shape, task.radius_m)
    s = task.stroke_m if stroke is None else stroke
    x_top = _surface_x(obstacle, task.height_m, np.array([task.height_m]))[0][0]
    return Pose((x_face - x_top + s, task.height_m)), obstacle


@dataclass(frozen=True)
class NodeContactGrip:
    """The paper's way of a grasp on the beam model (module docstring)."""

    name: str = "node contact (the paper's way: the contact nodes held on the object's surface)"
    backend: str = "auto"

    def solve(self, model, design, task) -> GripState:
        """The :class:`GripState` of ``model`` (of ``design``) holding ``task``'s object at its stroke."""
        points = model.X[model.contact_nodes]
        d = surface_push(task, points)
        labels = np.arange(1, len(points) + 1)
        active = d > 0
        if not active.any():
            return GripState(False, f"the object ({task.label()}) reaches no contact node of the design")
        ux_dofs = contact_dofs(model, labels)
        seen = set()
        for _ in range(MAX_PASSES):
            lab = labels[active]
            r = sense(model, lab, d[active], controls=PathControls(n_inc=N_INC, backend=self.backend))
            if not r.converged:
                return GripState(False, f"beam model at the stroke, contact nodes {lab.tolist()}: {r.message}")
            ux = r.solve.u[ux_dofs[:, 0]]
            behind = ~active & (ux < d - PENETRATION_TOL_M)
            pulls = np.zeros_like(active)
            pulls[lab - 1] = r.forces_N < 0
            if not behind.any() and not pulls.any():
                return self._state(r, lab, d[active], design, ux_dofs[active])
            seen.add(tuple(active.tolist()))
            active = (active & ~pulls) | behind
            if not active.any() or tuple(active.tolist()) in seen:
                break
        return GripState(False, f"the contact set did not settle in {MAX_PASSES} passes (last {lab.tolist()})")

    def _state(self, r, lab, disp, design, dofs) -> GripState:
        F = np.asarray(r.forces_N, float)
        total = float(F.sum())
        y = design.crossbeam_spacing * lab
        snapped = bool(r.solve.snaps) or r.post_snap
        slide = float(np.max(np.abs(r.solve.u[dofs[:, 1]])))
        return GripState(True, r.message, total, tuple(int(k) for k in lab), tuple(float(v) for v in disp),
                         tuple(float(f) for f in F), float(np.sum(F * y) / total) if total > 0 else None,
                         snapped, r.stable, float(r.strain.max_strain), slide, r, r.solve.u)


@dataclass(frozen=True)
class BeamGraspGrip:
    """The beam model's own grasp (``corot.grasp.solve_beam_push``): the front face (Gauss points of the outer
    face) meets the object, frictionless, the object pressed in +x through ``n_steps`` equal strokes to the
    task's, as each finger of a closing gripper meets an object held at its centre (docs/beam_grasp.md).

    The grip force is the finger's resultant normal force (x into the finger), its height the point of
    action. ``snapped``: the grip force falls from one stroke step to the next (a limit point of the path;
    the grasp's Newton steps do not report critical points). ``nodes``/``disp_m`` are the labelled contact
    nodes within the contact patch and their pushes at the stroke (the continuum checks' pads)."""

    name: str = "beam-model grasp (corot.grasp: the front face meets the object, frictionless)"
    n_steps: int = 3

    def solve(self, model, design, task) -> GripState:
        """The :class:`GripState` of ``model`` (of ``design``) holding ``task``'s object at its stroke."""
        x_face = float(model.X[model.contact_nodes][0, 0])
        pose, obstacle = object_pose(task, x_face, stroke=0.0)
        steps = [(task.stroke_m * j / self.n_steps, 0.0, 0.0) for j in range(1, self.n_steps + 1)]
        res = solve_beam_push(design, obstacle, pose, steps, 0.0, BeamGraspControls(spec=model.spec))
        if not res.converged:
            return GripState(False, f"beam-model grasp: {res.message}")
        path = [float(c.force_local_N[0]) for c in res.contacts]
        c = res.contacts[-1]
        if c.patch_m is None or not path[-1] > 0:
            return GripState(False, f"the object ({task.label()}) does not touch the face")
        u = res.u[-1]
        dofs = contact_dofs(model, np.arange(1, len(model.contact_nodes) + 1))
        y = model.X[model.contact_nodes][:, 1]
        lo, hi = c.patch_m
        inside = (y >= lo - 0.25 * design.crossbeam_spacing) & (y <= hi + 0.25 * design.crossbeam_spacing)
        if not inside.any():
            inside[np.argmin(np.abs(y - c.action_s_m))] = True
        lab = np.flatnonzero(inside) + 1
        drops = bool(np.any(np.diff(path) < 0))
        return GripState(True, f"{len(path)} strokes, {res.n_iter} Newton iterations", path[-1],
                         tuple(int(k) for k in lab), tuple(float(v) for v in u[dofs[inside, 0]]),
                         (), float(c.action_s_m), drops, None, float(strain_check(model, u).max_strain),
                         float(np.max(np.abs(u[dofs[inside, 1]]))), res, u)


#: The grip models a question may name (``finray optimise --grip``).
GRIP_MODELS = {"beam-grasp": BeamGraspGrip, "node": NodeContactGrip}
