"""The beam model's contact face and the grasp system's tangent, against finite differences.

* ``hessian_contracted`` (λ·∂²x/∂q², the geometric part of the contact tangent) equals central
  differences of the marker kinematics' exact Jacobian (``corot.markers.marker_kinematics``);
* the whole bordered tangent of a two-finger grasp (finger blocks, finger–pose couplings, the pose
  block) equals central differences of its residual, frictionless and with friction (stick and slip);
* the face's points lie on the front beam's outer face at u = 0 and their weights add up to its length
  (plus the tip's quarter circle).
"""

import numpy as np
import pytest

import corot
from corot.assembly import matvec_elements
from corot.grasp import BeamContactLaw, ContactHistory, GraspSystem, contact_face, hessian_contracted
from corot.grasp.system import make_part
from corot.markers import MarkerMap, marker_kinematics
from geometry.design import FinRayDesign
from geometry.gripper import Gripper
from geometry.obstacles import BoxCorner, Cylinder


@pytest.fixture(scope="module")
def finger():
    design = FinRayDesign()
    model = corot.from_design(design)
    return design, model, contact_face(model, design)


def _random_u(model, rng, scale):
    u = np.zeros(model.n_dof)
    u[~model.fixed] = rng.normal(0.0, scale, int((~model.fixed).sum()))
    u[2::3] *= 20.0  # rotations of some 0.001-0.01 rad per 1e-4 m
    u[model.fixed] = 0.0
    return u


def test_face_lies_on_the_outer_face(finger):
    design, model, face = finger
    straight = ~face.on_tip
    assert np.allclose(face.X[straight, 0], -design.h_front / 2, atol=1e-12)  # the outer face, x = -h/2
    assert np.allclose(face.X[straight, 1], face.s[straight], atol=1e-12)  # s is the height there
    # the front beam's length plus the quarter circle of radius h/2 at the tip
    assert face.w.sum() == pytest.approx(float(np.hypot(*design.tip)) + np.pi / 4 * design.h_front, rel=1e-12)


def test_hessian_matches_differences_of_the_jacobian(finger):
    design, model, face = finger
    rng = np.random.default_rng(0)
    u = _random_u(model, rng, 1e-3)
    lam = rng.normal(size=(face.n, 2))
    G = hessian_contracted(model, face.points, u, lam)
    h = 1e-7
    for i in range(0, face.n, 13):
        p = face.points
        one = MarkerMap(elem=p.elem[i:i + 1], xi=p.xi[i:i + 1], o=p.o[i:i + 1], dofs=p.dofs[i:i + 1])
        fd = np.zeros((6, 6))
        for j, dof in enumerate(p.dofs[i]):
            up, um = u.copy(), u.copy()
            up[dof] += h
            um[dof] -= h
            fd[:, j] = lam[i] @ (marker_kinematics(model, one, up)[1][0] - marker_kinematics(model, one, um)[1][0]) / (2 * h)
        # central differences of the Jacobian: truncation ~h² and round-off ~1e-16/h leave ~1e-7 of its size
        assert np.abs(fd - G[i]).max() <= 1e-6 * np.abs(G[i]).max() + 1e-12


@pytest.mark.parametrize("mu_f, obstacle", [(0.0, Cylinder(0.0262)), (0.3, Cylinder(0.0262)), (0.3, BoxCorner(2e-3))])
def test_grasp_tangent_matches_finite_differences(finger, mu_f, obstacle):
    design, model, face = finger
    parts = [make_part(s, model, face) for s in ("right", "left")]
    eps = design.E * design.b / design.h_front
    sysm = GraspSystem(parts, Gripper(opening_m=0.06), obstacle, BeamContactLaw(eps, eps, mu_f))
    rng = np.random.default_rng(1)
    us = [_random_u(model, rng, 5e-5) for _ in range(2)]
    q = np.array([2e-4, 0.04, 0.1]) if isinstance(obstacle, Cylinder) else np.array([-0.0247, 0.04, 0.05])
    stroke = 3.5e-3
    start = [ContactHistory.start(np.zeros((face.n, 2)))] * 2
    ev0 = sysm.evaluate(us, q, stroke, start, np.zeros(3), tangent=False)
    # a history with multipliers, tangential tractions and a slip since the last state: stick and slip points
    hists = [ContactHistory(lam_N=np.abs(rng.normal(0, 50, face.n)), t_T=rng.normal(0, 20, face.n),
                            xi_old=ev0.xi[k] + rng.normal(0, 1e-5, (face.n, 2))) for k in range(2)]
    ev = sysm.evaluate(us, q, stroke, hists, np.zeros(3))
    assert sum(int(t.active.sum()) for t in ev.tractions) > 0
    if mu_f and isinstance(obstacle, Cylinder):
        assert any(t.stick.any() for t in ev.tractions) and any((t.active & ~t.stick).any() for t in ev.tractions)
    h = 1e-9
    for _ in range(3):
        dus = [np.where(model.fixed, 0.0, rng.normal(size=model.n_dof)) for _ in range(2)]
        dq = rng.normal(size=3)
        evp = sysm.evaluate([u + h * du for u, du in zip(us, dus)], q + h * dq, stroke, hists, np.zeros(3), False)
        evm = sysm.evaluate([u - h * du for u, du in zip(us, dus)], q - h * dq, stroke, hists, np.zeros(3), False)
        for k in range(2):
            fd = (evp.r_u[k] - evm.r_u[k]) / (2 * h)
            an = matvec_elements(model, ev.K_e[k], dus[k]) + ev.K_uq[k] @ dq
            free = ~model.fixed
            # central differences at h = 1e-9 m: ~1e-8 of the largest entry (round-off of N-sized residuals)
            assert np.abs(fd[free] - an[free]).max() <= 1e-6 * np.abs(an[free]).max()
        fd_q = (evp.r_q - evm.r_q) / (2 * h)
        an_q = ev.K_qq @ dq + sum(ev.K_qu[k] @ dus[k] for k in range(2))
        assert np.abs(fd_q - an_q).max() <= 1e-6 * np.abs(an_q).max()
