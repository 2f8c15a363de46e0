"""Friction in the marker estimator: an oblique force between nodes, solved forward here, is recovered from
side-face markers, and the frame harness that the frictional reference will feed scores what it is given."""

import numpy as np
import pytest

import corot
from corot import Finger
from corot.estimate import MarkerEstimator
from corot.markers import MarkerSet, front_face_point, locate, marker_kinematics, point_load
from corot import Loading, PathControls
from geometry import FinRayDesign
from validation.studies.marker_friction import ContactTruth, beam_model_sampler, friction_frames, points_sampler

DESIGN = FinRayDesign()


@pytest.fixture(scope="module")
def model():
    return corot.from_design(DESIGN)


def side_markers(sigma):
    members = ("front",) * 8 + ("back",) * 4 + ("cross 1", "cross 2", "cross 3", "cross 4")
    s = np.r_[np.linspace(6e-3, 76e-3, 8), np.linspace(20e-3, 80e-3, 4), 14e-3, 8e-3, 6e-3, 6e-3]
    n = len(s)
    return MarkerSet(member=members, s_m=s, offset_m=np.zeros(n), disp_m=np.zeros((n, 2)),
                     sigma_m=np.full((n, 2), sigma))


def test_an_oblique_force_between_nodes_is_recovered(model):
    ms = side_markers(5e-5)
    F, T, y = 0.6, -0.3, 43.3e-3  # T at the sliding limit of mu_f = 0.5, between contact nodes 5 and 6
    fm = front_face_point(model, DESIGN, [y])
    B, _ = point_load(model, fm)
    loads = np.zeros(model.n_dof)
    np.add.at(loads, fm.dofs[0], B[0].T @ np.array([F, T]))
    u = corot.solve_path(model, Loading.of(model, loads=loads), PathControls.of(n_inc=8, tol=1e-12)).u
    x, _ = marker_kinematics(model, locate(model, ms, DESIGN), u, jacobian=False)
    est = MarkerEstimator(Finger.of(model), ms, friction=True)
    e = est.update(x - ms.material_points(DESIGN))
    assert e.ok and e.n_contacts == 1
    # noise-free data of the same model: the fit's convergence (1e-5 of its σ, σ_T ~ 0.1 N here) is what is left
    assert e.forces_N[0] == pytest.approx(F, abs=1e-5) and e.tangential_N[0] == pytest.approx(T, abs=1e-5)
    assert e.heights_m[0] == pytest.approx(y, abs=1e-7)
    # the tangential force is the least determined unknown: its standard deviation exceeds the normal force's
    assert e.tangential_sigma_N[0] > 3 * e.force_sigma_N[0]


def test_frames_of_a_sampler_of_points_are_scored_against_the_truth(model):
    truth = ContactTruth((0.5,), (0.2,), (28.4e-3,))
    beam = beam_model_sampler(model, DESIGN, truth)
    sigma = 5e-6  # 5 µm
    ms = side_markers(sigma)
    # the reference's interface: displacements at undeformed points (here the beam model's, looked up by point)
    table = {tuple(np.round(p, 12)): d for p, d in zip(ms.material_points(DESIGN), beam(ms))}
    sample = points_sampler(lambda pts: np.array([table[tuple(np.round(p, 12))] for p in pts]), DESIGN)
    res = friction_frames(sample, truth, ms, model, DESIGN, n_frames=3, sigma=sigma)
    assert res.count_ok.all() and res.within() == 1.0
    # the errors are the noise's: within four of the standard deviations the estimator reports (a frame outside
    # them once in 1.6e4 if they are right), and these are small (T to a few percent of F at 5 µm noise)
    assert np.all(np.abs(res.t_err) < 4 * res.t_sig) and res.t_sig.max() < 0.05
    # the normal force is correlated with T (measured errors 0.7-1 % here), the height is not
    assert np.abs(res.f_err).max() < 0.03 and np.abs(res.y_err).max() < 0.1e-3
    res_t = friction_frames(sample, ContactTruth((0.5,), (0.4,), (28.4e-3,)), ms, model, DESIGN, n_frames=1,
                            sigma=sigma)
    assert res_t.within() == 0.0 and abs(res_t.t_err[0, 0] + 0.4) < 4 * res_t.t_sig[0, 0]  # a wrong truth is seen


def test_the_grasp_hook_reads_a_displaced_finger_by_points():
    from validation.studies.marker_friction import friction_on_grasp

    # an undisplaced finger is no contact: the frames have the wrong count for a truth of one contact
    res = friction_on_grasp(lambda pts: np.zeros((len(pts), 2)), ContactTruth((0.5,), (0.2,), (36e-3,)),
                            n_markers=12, n_frames=2)
    assert res.count_ok.shape == (2,) and not res.count_ok.any() and res.within() == 0.0
