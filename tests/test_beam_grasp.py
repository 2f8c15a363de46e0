"""The beam model grasps (corot.grasp): claims checked against independent solutions.

* one frictionless contact point at a contact node, pressed by a flat plate, is the paper's sliding
  pad: ``corot.sense`` with the node's displacement gives the same force, ``corot.push`` with the
  contact force the same displacement;
* a two-finger grasp of a free object: the object is in equilibrium (the fingers' resultants add up
  to its weight), mirrored fingers with a centred cylinder give mirrored contacts and a centred pose,
  the one-finger shortcut of a mirrored grasp is the same grasp, and each finger of a frictionless
  grasp carries the force of a single finger pushed to the same place; pulled out, the grasp slips
  within the bound friction and the wrap allow;
* the penalty: without augmentations the force converges as 1/κ (the fitted rate), with them it does
  not depend on κ;
* Coulomb friction: a cylinder pressed and dragged along the face sticks (|F_t| < μ_f N, rising with
  the drag) and then slips at μ_f N;
* the result's JSON is strict.
"""

import json

import numpy as np
import pytest

import corot
from corot.grasp import BeamGraspControls, Face, solve_beam_grasp, solve_beam_push
from corot.markers import MarkerMap
from geometry.design import FinRayDesign
from geometry.gripper import GraspSetup, Gripper
from geometry.obstacles import Cylinder, Plate, Pose

DESIGN = FinRayDesign()
MODEL = corot.from_design(DESIGN)


def _node_face(label: int) -> Face:
    """One contact point at contact node ``label``: the end (ξ = 1) of the front element that ends there,
    offset back from its centre line to the face (where the default model's node sits)."""
    node = int(MODEL.contact_nodes[label - 1])
    e = int(np.flatnonzero((MODEL.conn[:, 1] == node) & np.char.startswith(np.asarray(MODEL.member), "front"))[0])
    o = np.array([[-DESIGN.h_front / 2, 0.0]])
    pts = MarkerMap(elem=np.array([e]), xi=np.ones(1), o=o, dofs=MODEL.dofs[[e]])
    X = MODEL.X[[node]]
    return Face(points=pts, w=np.full(1, 1e-3), s=X[:, 1].copy(), X=X, on_tip=np.zeros(1, bool))


def test_one_contact_point_is_the_sliding_pad_of_sense_and_push():
    label, D = 5, 3e-3
    face = _node_face(label)
    x0 = float(face.X[0, 0])
    ctl = BeamGraspControls(gap_tol=1e-10, n_close=4)
    res = solve_beam_push(DESIGN, Plate(), Pose((x0 - 1e-4, float(face.s[0]))), [[D + 1e-4, 0.0]], 0.0, ctl, face)
    assert res.converged, res.message
    node = int(MODEL.contact_nodes[label - 1])
    ux = float(res.u[-1][3 * node])
    F = res.contacts[-1].force_local_N
    assert abs(ux - D) <= 1e-10  # the plate's face is where the node is, to the gap tolerance
    assert abs(F[1]) <= 1e-12  # a flat plate pushes along its normal only
    s = corot.sense(MODEL, [label], [ux], controls=corot.PathControls(n_inc=4))
    # both are Newton solutions of the same equations to ~1e-9 of the force
    assert s.forces_N[0] == pytest.approx(F[0], rel=1e-7)
    p = corot.push(MODEL, [label], [F[0]], controls=corot.PathControls(n_inc=4))
    assert p.displacements_m[0, 0] == pytest.approx(ux, rel=1e-7)


@pytest.fixture(scope="module")
def two_finger():
    """A cylinder r 20 mm centred between mirrored fingers at 50 mm, stroke 6 mm, μ_f 0.3, with a weight."""
    setup = GraspSetup(obstacle=Cylinder(0.02), y_m=0.04, strokes_m=(6e-3,), mu_f=0.3, weight_N=0.02,
                       gripper=Gripper(opening_m=0.05))
    # both fingers solved (symmetry=False): the mirror symmetry is a result here, not an assumption
    return setup, solve_beam_grasp(setup, BeamGraspControls(n_close=2), symmetry=False)


def test_the_free_object_is_in_equilibrium(two_finger):
    setup, res = two_finger
    assert res.converged, res.message
    assert res.weight_held
    total = sum(np.array(f.force_world_N) for f in res.fingers)  # forces on the fingers
    # the object: −(forces on the fingers) + weight = 0, to Newton's tolerance (1e-9 of the contact force)
    assert np.abs(total - np.array([0.0, -setup.weight_N])).max() <= 1e-8 * res.grip_force_N
    assert 2 * setup.mu_f * res.grip_force_N > setup.weight_N  # friction can hold the weight


def test_mirrored_fingers_hold_a_centred_cylinder_symmetrically(two_finger):
    _, res = two_finger
    r, l = res.finger("right"), res.finger("left")
    assert abs(res.pose[0]) <= 1e-12 and abs(res.pose[2]) <= 1e-9  # centred, not turned
    assert r.force_world_N[0] == pytest.approx(-l.force_world_N[0], rel=1e-9)
    assert r.force_world_N[1] == pytest.approx(l.force_world_N[1], rel=1e-9)
    assert r.action_s_m == pytest.approx(l.action_s_m, abs=1e-12)
    assert r.force_local_N == pytest.approx(l.force_local_N, rel=1e-9)


def test_the_mirrored_shortcut_is_the_two_finger_solution(two_finger):
    """A mirror-symmetric grasp is solved on the right finger alone by default: the same grasp."""
    setup, full = two_finger
    half = solve_beam_grasp(setup, BeamGraspControls(n_close=2))
    assert half.converged and half.mirrored and not full.mirrored, half.message
    assert half.grip_force_N == pytest.approx(full.grip_force_N, rel=1e-8)  # Newton's tolerance, 1e-9
    assert half.pose == pytest.approx(full.pose, abs=1e-10)
    for side in ("right", "left"):
        assert half.finger(side).force_world_N == pytest.approx(full.finger(side).force_world_N, rel=1e-8, abs=1e-12)


def test_penalty_converges_as_one_over_kappa_and_uzawa_removes_it():
    ob, y0 = Cylinder(0.02), 4.5 * DESIGN.crossbeam_spacing
    pose0 = Pose((-DESIGN.h_front / 2 - 0.02, y0))

    def force(kappa, n_aug):
        ctl = BeamGraspControls(kappa=kappa, max_uzawa=n_aug, gap_tol=1e-10, n_close=2)
        res = solve_beam_push(DESIGN, ob, pose0, [[3e-3, 0.0]], 0.0, ctl)
        assert res.converged, res.message
        return res.contacts[-1].force_local_N[0]

    exact = force(1.0, 12)
    kappas = np.array([3.0, 10.0, 20.0])  # one contact point at these: the asymptotic range
    err = np.array([abs(force(k, 0) - exact) for k in kappas])
    rate = np.polyfit(np.log(kappas), np.log(err), 1)[0]
    assert -1.2 < rate < -0.8  # a penalty's error falls as 1/ε
    assert force(0.1, 12) == pytest.approx(exact, rel=1e-6)  # gap_tol 1e-10 m of a 3 mm indentation  # with the augmentations κ does not matter


def test_stick_then_slip_at_mu_f_N():
    """Pressed in, the face already slides up the cylinder (it deflects under the push): F_t = +μ_f N. Dragged
    back down the contact sticks (|F_t| < μ_f N, changing in proportion to the drag), then slips at −μ_f N."""
    mu = 0.3
    ob, y0 = Cylinder(0.02), 5 * DESIGN.crossbeam_spacing
    pose0 = Pose((-DESIGN.h_front / 2 - 0.02, y0))
    drags = [-1e-7, -2e-7, -3e-3]  # the sticking point slips past about 0.6 µm (ε_T w = 1.8e5 N/m)
    res = solve_beam_push(DESIGN, ob, pose0, [[3e-3, 0.0]] + [[3e-3, d] for d in drags], mu,
                          BeamGraspControls(n_close=2))
    assert res.converged, res.message
    pressed, small, twice, far = res.contacts
    assert pressed.tangential_N == pytest.approx(mu * pressed.normal_N, rel=1e-9)
    for c in (small, twice):
        assert c.n_stick > 0 and abs(c.tangential_N) < mu * c.normal_N
    d1, d2 = small.tangential_N - pressed.tangential_N, twice.tangential_N - pressed.tangential_N
    assert d1 < 0 and d2 / d1 == pytest.approx(2.0, rel=0.05)  # elastic stick: linear in the drag
    assert far.n_stick == 0 and far.tangential_N == pytest.approx(-mu * far.normal_N, rel=1e-9)


def test_grasp_json_is_strict(two_finger):
    _, res = two_finger
    text = json.dumps(res.to_json(), allow_nan=False)
    back = json.loads(text)
    assert back["grip_force_N"] == pytest.approx(res.grip_force_N)
    assert back["pull"] is None and back["pull_out_N"] is None


def test_the_pull_stops_at_gross_slip_and_holds_no_more_than_friction_allows():
    """Pulled along the fingers, the grasp slips once every touching point slides; the pull-out force is the
    largest pull held before that, and no more than friction's μ_f Σ N plus the frictionless grasp's own
    resistance (the wrap): its pull-out, in the same grasp without friction."""
    g = Gripper(opening_m=0.05)
    out = {}
    for mu in (0.0, 0.3):
        setup = GraspSetup(obstacle=Cylinder(0.02), y_m=0.04, strokes_m=(6e-3,), mu_f=mu, pull_m=3e-3, gripper=g)
        out[mu] = solve_beam_grasp(setup, BeamGraspControls(n_close=2))
        assert out[mu].converged and out[mu].slipped, out[mu].message
    res = out[0.3]
    normal = sum(f.normal_N for f in res.fingers)
    assert res.pull_out_N == max(res.pull.force_N)
    assert not any(res.pull.past_slip[: res.pull.force_N.index(res.pull_out_N) + 1])  # no held force past slip
    assert 0.5 * 0.3 * normal < res.pull_out_N <= 1.1 * (0.3 * normal + out[0.0].pull_out_N)


def test_each_finger_of_a_frictionless_grasp_is_a_push_to_the_same_place():
    """Frictionless contact has no history: each finger of a two-finger grasp (both solved) carries the force
    of one finger against the object moved straight to the same place in that finger's frame."""
    g = Gripper(opening_m=0.05)
    setup = GraspSetup(obstacle=Cylinder(0.02), y_m=0.04, strokes_m=(6e-3,), mu_f=0.0, gripper=g)
    ctl = BeamGraspControls(n_close=2, gap_tol=1e-10, max_uzawa=12)  # both free of the penalty's error
    res = solve_beam_grasp(setup, ctl, symmetry=False)
    assert res.converged, res.message
    for side in ("right", "left"):
        c_local = g.to_local(side, [res.pose[:2]], 6e-3)[0]
        start = Pose((c_local[0] - 3e-3, c_local[1]))
        push = solve_beam_push(DESIGN, Cylinder(0.02), start, [[3e-3, 0.0]], 0.0, ctl)
        assert push.converged, push.message
        assert push.contacts[-1].force_local_N[0] == pytest.approx(res.finger(side).force_local_N[0], rel=1e-6)
        assert push.contacts[-1].action_s_m == pytest.approx(res.finger(side).action_s_m, abs=1e-9)
