"""``geometry.gripper``: the object as each finger sees it (the left one mirrored) is the world object, and the
touching gripper's faces meet the object at stroke 0; ``GraspSetup`` rejects bad input naming field and unit."""

import numpy as np
import pytest

from geometry.gripper import GraspSetup, Gripper, touching_gripper
from geometry.obstacles import Cylinder, Ellipse, Pose, RoundedBox, spatial_gap


@pytest.mark.parametrize("side", ["right", "left"])
def test_object_in_a_finger_is_the_world_object(side):
    ob, pose, stroke = Ellipse(18e-3, 9e-3), Pose((1.5e-3, 0.04), 0.35), 2e-3
    grip = Gripper(opening_m=0.05)
    rng = np.random.default_rng(0)
    xw = pose.to_space(ob.outline(50)[:-1]) + rng.uniform(-1e-3, 1e-3, (49, 2))
    g, n, H = spatial_gap(ob, pose, xw)
    shape, lpose = grip.object_in_finger(side, ob, pose, stroke)
    gl, nl, Hl = spatial_gap(shape, lpose, grip.to_local(side, xw, stroke))
    assert np.allclose(gl, g, atol=1e-15)
    assert np.allclose(grip.vector_to_world(side, nl), n, atol=1e-12)
    M = np.diag([1.0, 1.0]) if side == "right" else np.diag([-1.0, 1.0])
    assert np.allclose(M @ Hl @ M, H, atol=1e-9 * np.abs(H).max())


@pytest.mark.parametrize("ob,theta", [(Cylinder(20e-3), 0.0), (RoundedBox(30e-3, 20e-3, 3e-3), 0.0),
                                      (Ellipse(20e-3, 10e-3), 0.3)])
def test_touching_gripper_faces_meet_the_object_at_stroke_0(ob, theta):
    grip = touching_gripper(ob, theta=theta)
    pose = Pose((0.0, 0.04), theta)
    ys = 0.04 + np.linspace(-0.03, 0.03, 6001)
    for side in ("right", "left"):
        face = np.column_stack([np.full_like(ys, grip.face_x(side)), ys])
        # the closest approach is zero to the outline's resolution (4000 points: < 0.1 um on these sizes)
        assert abs(spatial_gap(ob, pose, face)[0].min()) < 1e-7


@pytest.mark.parametrize("bad,word", [(dict(strokes_m=(2e-3, 1e-3)), "strokes_m"), (dict(strokes_m=()), "strokes_m"),
                                      (dict(mu_f=-0.1), "mu_f"), (dict(pull_m=-1e-3), "pull_m"),
                                      (dict(pull_dir=(0.0, 0.0)), "pull_dir"), (dict(fingers=("up",)), "fingers"),
                                      (dict(y_m=float("nan")), "y_m")])
def test_grasp_setup_rejects_bad_input(bad, word):
    kw = dict(obstacle=Cylinder(20e-3), y_m=0.04, strokes_m=(2e-3,))
    kw.update(bad)
    with pytest.raises(ValueError, match=word):
        GraspSetup(**kw)
