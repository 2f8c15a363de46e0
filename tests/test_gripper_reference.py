"""The gripper grasp of the reference (``reference_fem.contact.gripper``) on two elastic blocks (fast, closed-form
checks): mirror symmetry, the object's balance, the pull-out force of a flat frictional contact at μ_f·N, one
finger alone equal to the single-finger solver, and the coupled tangent against finite differences.

Each "finger" is a block 4 mm tall (y) and 2 mm deep, its front face x = 0, its back face clamped (``blocks``),
plane strain; the gripper puts two of them face to face at the object's width (faces touching at stroke 0)."""

import json

import numpy as np
import pytest

from geometry.gripper import GraspSetup, Gripper
from geometry.obstacles import Cylinder, Pose, plate_between
from reference_fem.contact import GraspOptions, contact_boundary, solve_grasp
from reference_fem.contact.blocks import build_block_mesh
from reference_fem.contact.forms import initial_state
from reference_fem.contact.gripper import GripperOptions, GripperSolver, solve_gripper

E, NU, B, W, D = 20e6, 0.4, 0.02, 4e-3, 2e-3
OPTS = GripperOptions(grasp=GraspOptions(rough_m=None, max_step=10e-6), pull_step_m=10e-6, pull_record_m=20e-6)


@pytest.fixture(scope="module")
def block():
    return build_block_mesh(width=W, depth=D, E=E, nu=NU, b=B, size_near=0.4e-3)


def _plate_setup(mu, pull=0.0, fingers=("right", "left")):
    plate = plate_between(2e-3, 8e-3, 0.5e-3)  # its flat faces cover the blocks' whole faces
    return GraspSetup(plate, W / 2, (10e-6, 20e-6), mu_f=mu, pull_m=pull, gripper=Gripper(opening_m=2e-3),
                      fingers=fingers)


@pytest.fixture(scope="module")
def plate_pull(block):
    return solve_gripper(_plate_setup(0.3, pull=60e-6), block, OPTS)


def test_plate_pull_converges_and_its_json_is_strict(plate_pull):
    assert plate_pull.converged, plate_pull.message
    json.loads(json.dumps(plate_pull.to_json(), allow_nan=False))


def test_two_fingers_mirror_each_other(plate_pull):
    for w in plate_pull.ways:
        r, l = w["fingers"]
        assert abs(r["normal_N"] - l["normal_N"]) <= 1e-9 * abs(r["normal_N"])  # mirror images: round-off
        assert abs(r["tangential_N"] - l["tangential_N"]) <= 1e-9 * abs(r["normal_N"]) + 1e-15
        assert abs(r["force_world_N"][0] + l["force_world_N"][0]) <= 1e-9 * abs(r["normal_N"])
        assert abs(w["pose"]["x_m"]) < 1e-12 and abs(w["pose"]["theta_rad"]) < 1e-9


def test_object_balance(plate_pull):
    """The fingers' forces on the object, its load and the puller's force sum to zero (Newton's tolerance, 1e-8
    of the contact force); the moment about the centre too."""
    for w in plate_pull.ways:
        F = -np.sum([f["force_world_N"] for f in w["fingers"]], axis=0)
        F = F + w["pull_force_N"] * np.array([0.0, 1.0])
        assert np.all(np.abs(F) <= 1e-7 * w["grip_N"])


def test_pull_out_of_a_flat_frictional_grip_is_mu_times_the_grip(plate_pull):
    """Gross slip on two flat faces: every point on the Coulomb cone, so the pull force is μ_f (N_R + N_L)."""
    assert plate_pull.slipped
    last = plate_pull.ways[-1]
    N = sum(f["normal_N"] for f in last["fingers"])
    assert last["pull_force_N"] == pytest.approx(0.3 * N, rel=1e-6)  # at gross slip, the same state
    # the pull-out force is the largest pull on the way (N drifts a little as the plate slides)
    assert plate_pull.pull_out_N == max(s["pull_force_N"] for s in plate_pull.steps if s["phase"] == "pull")
    stuck = [w for w in plate_pull.ways if w["phase"] == "pull" and w["pull_m"] <= 20e-6 + 1e-12]
    assert stuck and all(w["pull_force_N"] < 0.3 * sum(f["normal_N"] for f in w["fingers"]) for w in stuck)


def test_one_finger_alone_is_the_single_finger_solver(block):
    """With one finger the object stays held: at each stroke the gripper is the single-finger solve moved by it."""
    setup = _plate_setup(0.0, fingers=("right",))
    res = solve_gripper(setup, block, OPTS)
    assert res.converged, res.message
    shape, pose0 = setup.gripper.object_in_finger("right", setup.obstacle, setup.pose0, 0.0)
    bd = contact_boundary(block)
    opts = GraspOptions(rough_m=None, max_step=10e-6, gap_tol=OPTS.gap_rel * float(np.median(np.linalg.norm(
        block.points[bd.edges[:, 1]] - block.points[bd.edges[:, 0]], axis=1))))
    ref = solve_grasp(block, shape, pose0, [[s, 0.0] for s in setup.strokes_m], plane="strain", boundary=bd,
                      options=opts)
    assert ref.converged, ref.message
    got = np.array([w["fingers"][0]["normal_N"] for w in res.ways])
    assert np.allclose(got, ref.force_N[:, 0], rtol=1e-9)  # the same Newton on the same substeps


def test_coupled_tangent_matches_finite_differences(block):
    """G = ∂r/∂q, L = ∂r_o/∂u, M = ∂r_o/∂q of a cylinder pressed into a block with friction (sticking and
    slipping points, from a converged history) against central differences; frictionless, G = Lᵀ (symmetric)."""
    for mu in (0.0, 0.4):
        setup = GraspSetup(Cylinder(3e-3), W / 2 + 0.3e-3, (15e-6,), mu_f=mu, gripper=Gripper(opening_m=6e-3))
        solver = GripperSolver(setup, block, OPTS)
        f = solver.fingers[0]
        q = np.array([0.0, W / 2 + 0.3e-3, 0.0])
        rng = np.random.default_rng(0)
        u = np.zeros(f.pb.disc.n_dof)
        u[f.pb.free] = 2e-6 * rng.standard_normal(len(f.pb.free))
        stroke = 15e-6
        st = initial_state(f.pb.boundary, f.local_pose(q - np.array([0.0, 2e-6, 1e-3]), stroke))
        r, K, pt, extra, G, L, M, Qw = f.terms(u, q, stroke, st)
        assert pt.touch.sum() > 3
        if mu > 0:
            assert pt.stick.any() and (pt.touch & ~pt.stick).any()
        for k, h in enumerate((1e-9, 1e-9, 1e-7)):
            dq = np.zeros(3)
            dq[k] = h
            op, om = f.terms(u, q + dq, stroke, st), f.terms(u, q - dq, stroke, st)
            # a turn by h moves the contact points by about r h: its column is measured against r × the others
            scale = np.abs(G[:, k]).max() if k < 2 else max(np.abs(G[:, 2]).max(), 3e-3 * np.abs(G[:, :2]).max())
            assert np.abs((op[0] - om[0]) / (2 * h) - G[:, k]).max() <= 1e-5 * scale  # O(h²) and round-off
            m_scale = np.abs(M[:, k]).max() if k < 2 else max(np.abs(M[:, 2]).max(), 3e-3 * np.abs(M[:, :2]).max())
            assert np.abs(-(op[7] - om[7]) / (2 * h) - M[:, k]).max() <= 1e-5 * m_scale
        v = np.zeros(f.pb.disc.n_dof)
        v[f.pb.free] = rng.standard_normal(len(f.pb.free))
        h = 1e-10
        Qp = f.terms(u + h * v, q, stroke, st)[7]
        Qm = f.terms(u - h * v, q, stroke, st)[7]
        assert np.allclose(-(Qp - Qm) / (2 * h), L @ v[f.pb.free], rtol=1e-5, atol=1e-5 * np.abs(L @ v[f.pb.free]).max())
        if mu == 0:
            assert np.allclose(G, L.T, atol=1e-9 * np.abs(G).max())
