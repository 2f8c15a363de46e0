"""The outcome of a beam-model grasp: each finger's contact, the object's pose, the pull-out force; strict JSON.

Conventions: forces on a finger are those the object exerts on it [N]. A finger's resultant is given
in its own frame (x normal to the front face, into the finger; y along it, up: the continuum
reference's convention, ``reference_fem.contact.results``) and in the world frame of the gripper. The
point of action is the height along the face s [m] at which the normal force's moment balances,
s_c = Σ w t_x s / Σ w t_x (the reference's definition); the patch is the s-range of the points in
contact. The grip force is the fingers' mean normal force (into each finger, local x) [N], the
continuum reference's definition (its gripper grasp, on branch grasp-ref). The pull-out force is the
largest pull along the fingers (+y, out of the gripper) held on a displacement-controlled pull before
the grasp slips (every touching point sliding); a state past slip is flagged, never given as held.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from geometry.outputs import json_values

__all__ = ["FingerContact", "PullPath", "BeamGraspResult", "finger_contact", "mirrored", "strict"]


#: ``x`` (numbers, arrays, tuples, dicts) as JSON values, non-finite numbers as None (the one rule,
#: :func:`geometry.outputs.json_values`)
strict = json_values


@dataclass(frozen=True)
class FingerContact:
    """One finger's contact at a state.

    Attributes
    ----------
    side : "right", "left" (or "single", one finger in its own frame)
    force_local_N : (2,) resultant on the finger in its frame (x into the finger, y up) [N]
    force_world_N : (2,) the same in the world frame [N]
    normal_N, tangential_N : Σ w p and Σ w t_T, the normal and tangential resultants along the object's
        normal and tangent [N]
    action_s_m : point of action, height along the face [m] (None without contact)
    action_world_m : (2,) the face point at that height in the world frame [m] (None without contact)
    patch_m : (s_min, s_max) of the points in contact [m] (None without contact)
    n_active, n_stick : points in contact, of them sticking
    max_penetration_m : largest penetration of a face point into the object [m]
    """

    side: str
    force_local_N: tuple
    force_world_N: tuple
    normal_N: float
    tangential_N: float
    action_s_m: float | None
    action_world_m: tuple | None
    patch_m: tuple | None
    n_active: int
    n_stick: int
    max_penetration_m: float

    def to_json(self) -> dict:
        return strict({"side": self.side, "force_local_N": self.force_local_N, "force_world_N": self.force_world_N,
                       "normal_N": self.normal_N, "tangential_N": self.tangential_N,
                       "action_s_m": self.action_s_m, "action_world_m": self.action_world_m,
                       "patch_m": self.patch_m, "n_active": self.n_active, "n_stick": self.n_stick,
                       "max_penetration_m": self.max_penetration_m})


def finger_contact(side: str, sig: float, face, tr, x_world, R) -> FingerContact:
    """The :class:`FingerContact` of a finger (mirror sign ``sig``) from its traction ``tr`` (body frame) at
    face points ``x_world`` (n, 2), the object's rotation ``R``."""
    w = face.w
    t_w = tr.t @ R.T
    F_w = (w[:, None] * t_w).sum(axis=0)
    F_loc = np.array([sig * F_w[0], F_w[1]])
    act = tr.active
    fx = w * sig * t_w[:, 0]
    if act.any() and abs(fx.sum()) > 0:
        s_c = float((fx * face.s).sum() / fx.sum())
        xa = np.array([np.interp(s_c, face.s, x_world[:, 0]), np.interp(s_c, face.s, x_world[:, 1])])
        patch = (float(face.s[act].min()), float(face.s[act].max()))
    else:
        s_c, xa, patch = None, None, None
    return FingerContact(side=side, force_local_N=tuple(F_loc.tolist()), force_world_N=tuple(F_w.tolist()),
                         normal_N=float((w * tr.p).sum()), tangential_N=float((w * tr.t_T).sum()),
                         action_s_m=s_c, action_world_m=None if xa is None else tuple(xa.tolist()),
                         patch_m=patch, n_active=int(act.sum()), n_stick=int(tr.stick.sum()),
                         max_penetration_m=float(max(0.0, -tr.g[act].min())) if act.any() else 0.0)


def mirrored(right: FingerContact) -> FingerContact:
    """The left finger's contact of a mirror-symmetric grasp: the right finger's, mirrored about x = 0."""
    fw = right.force_world_N
    xa = right.action_world_m
    return replace(right, side="left", force_world_N=(-fw[0], fw[1]),
                   action_world_m=None if xa is None else (-xa[0], xa[1]))


@dataclass(frozen=True)
class PullPath:
    """The displacement-controlled pull: object travel along +y [m], the pull force there [N] (the
    reaction on the held c_y), the sticking points, and whether the state lies past slip (gross slip
    reached, or the force fallen below its largest value)."""

    travel_m: tuple
    force_N: tuple
    n_stick: tuple
    past_slip: tuple

    def to_json(self) -> dict:
        # a state past slip holds no load: its force is the sliding resistance, reported as such
        return strict({"travel_m": self.travel_m, "force_N": self.force_N, "n_stick": self.n_stick,
                       "past_slip": self.past_slip})


@dataclass(frozen=True)
class BeamGraspResult:
    """Outcome of :func:`corot.grasp.solve_beam_grasp` on a :class:`geometry.gripper.GraspSetup`.

    Attributes
    ----------
    converged, message : the closing (and the weight's hand-over) reached equilibrium; why not otherwise
    strokes_m : the closing waypoints reached [m]; grip_path_N : the grip force at each [N]
    mu_f [-]; eps_N [N/m²], kappa [-], gap_tol [m] : the contact law and its parameter
    fingers : tuple of FingerContact at the grasp (closed; the weight on when there is one and no pull)
    pose : (c_x [m], c_y [m], θ [rad]) of the object at the grasp
    grip_force_N : the fingers' mean normal force (into each finger) at the end of closing [N], None if
        not converged
    hold_N : (3,) the load [N, N, N·m] that held the object's held coordinates at the end of closing
        (the support; zero along its free ones)
    weight_held : True/False whether the grip held the weight (None: no weight, or a pull)
    pull : PullPath or None; pull_out_N : the largest pull held before gross slip [N], None when the pull
        did not reach slip (``pull_max_N`` is then a lower bound) or there was none; slipped : it did
    pull_message : where the grasp slipped, or why no pull-out is given
    mirrored : the grasp is mirror-symmetric and was solved on the right finger alone
    n_iter, n_uzawa, wall_time_s : Newton iterations (every one, converged or not), augmentations, time
    """

    converged: bool
    message: str
    strokes_m: tuple
    grip_path_N: tuple
    mu_f: float
    eps_N: float
    kappa: float
    gap_tol: float
    fingers: tuple
    pose: tuple
    grip_force_N: float | None
    hold_N: tuple
    weight_held: bool | None
    pull: PullPath | None
    pull_out_N: float | None
    pull_max_N: float | None
    slipped: bool
    pull_message: str
    mirrored: bool
    n_iter: int
    n_uzawa: int
    wall_time_s: float

    def __post_init__(self) -> None:
        if self.converged and self.grip_force_N is None:
            raise ValueError("a converged grasp must carry its grip force (N)")
        if self.pull_out_N is not None and not self.slipped:
            raise ValueError("a pull-out force is the largest pull held before slip: the pull must have slipped")

    def finger(self, side: str) -> FingerContact:
        for f in self.fingers:
            if f.side == side:
                return f
        raise KeyError(f"no finger on side {side!r}")

    def to_json(self) -> dict:
        """A dict that a strict JSON parser accepts (no NaN: None, with the messages saying why)."""
        return strict({"model": "beam", "converged": self.converged, "message": self.message,
                       "strokes_m": self.strokes_m, "grip_path_N": self.grip_path_N, "mu_f": self.mu_f,
                       "eps_N_N_per_m2": self.eps_N, "kappa": self.kappa, "gap_tol_m": self.gap_tol,
                       "fingers": [f.to_json() for f in self.fingers], "pose": self.pose,
                       "grip_force_N": self.grip_force_N, "hold_N": self.hold_N, "weight_held": self.weight_held,
                       "pull": None if self.pull is None else self.pull.to_json(),
                       "pull_out_N": self.pull_out_N, "pull_max_N": self.pull_max_N, "slipped": self.slipped,
                       "pull_message": self.pull_message, "mirrored": self.mirrored,
                       "n_iter": self.n_iter, "n_uzawa": self.n_uzawa, "wall_time_s": self.wall_time_s})
