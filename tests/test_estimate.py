"""The marker estimator recovers contacts that an independent forward solve put on the beam model, chooses the
number of contacts, reports intervals that cover as often as they claim, and refuses what the markers cannot
determine."""

import numpy as np
import pytest

import corot
from corot import Finger
from corot.estimate import MarkerEstimator, estimate_contacts
from corot.markers import MarkerSet, marker_kinematics
from corot import Loading, PathControls
from geometry import FinRayDesign

DESIGN = FinRayDesign()
Y = DESIGN.front_junctions()[:, 1]  # contact node heights [m]


@pytest.fixture(scope="module")
def model():
    return corot.from_design(DESIGN)


def front(n=12, sigma=5e-5):
    s = np.linspace(4e-3, 76e-3, n)
    return MarkerSet(member=("front",) * n, s_m=s, offset_m=np.zeros(n), disp_m=np.zeros((n, 2)),
                     sigma_m=np.full((n, 2), sigma))


def frame(model, est, u):
    x, _ = marker_kinematics(model, est.mm, u, jacobian=False)
    return x - est.X


def test_one_contact_at_a_node_from_push(model):
    est = MarkerEstimator(Finger.of(model), front())
    pushed = corot.push(model, [5], [0.8])  # the nodal push: its own load vector and force-control path
    e = est.update(frame(model, est, pushed.solve.u))
    assert e.ok and e.n_contacts == 1
    # noise-free data of the same model: only the fit's convergence (1e-5 σ) and the push's round-off remain
    assert e.forces_N[0] == pytest.approx(0.8, rel=1e-6)
    assert e.heights_m[0] == pytest.approx(Y[4], abs=1e-8)
    assert e.chi2 < 1e-8 and e.consistent


def test_two_contacts_and_friction_from_push(model):
    est = MarkerEstimator(Finger.of(model), front())
    pushed = corot.push(model, [3, 7], [0.5, 0.4])
    e = est.update(frame(model, est, pushed.solve.u))
    assert e.ok and e.n_contacts == 2  # one contact is rejected by its chi-square, three add nothing
    assert np.allclose(e.forces_N, [0.5, 0.4], rtol=1e-6) and np.allclose(e.heights_m, Y[[2, 6]], atol=1e-8)
    est_f = MarkerEstimator(Finger.of(model), front(), max_contacts=1, friction=True)
    sticky = corot.push(model, [6], [0.6], tangential=[-0.1])
    e = est_f.update(frame(model, est_f, sticky.solve.u))
    assert e.ok and e.n_contacts == 1
    assert e.forces_N[0] == pytest.approx(0.6, rel=1e-6) and e.tangential_N[0] == pytest.approx(-0.1, rel=1e-5)


def test_no_load_is_no_contact(model):
    e = estimate_contacts(Finger.of(model), front())
    assert e.ok and e.n_contacts == 0 and e.chi2 == 0.0


def test_intervals_cover_as_often_as_they_claim(model):
    """Between nodes, σ = 0.05 mm: the 1σ interval of force and height covers the truth in ~68 % of frames."""
    est = MarkerEstimator(Finger.of(model), front())
    p = np.array([0.55, 43.3])  # N, mm: between nodes 5 and 6
    F, _ = est._loads(p, 1)
    u = corot.solve_path(model, Loading.of(model, loads=F), PathControls.of(n_inc=5)).u
    clean = frame(model, est, u)
    rng = np.random.default_rng(3)
    n = 200
    hits_f = hits_y = 0
    for _ in range(n):
        e = est.update(clean + rng.normal(0, 5e-5, clean.shape))
        assert e.ok and e.n_contacts == 1
        hits_f += abs(e.forces_N[0] - 0.55) <= e.force_sigma_N[0]
        hits_y += abs(e.heights_m[0] - 43.3e-3) <= e.height_sigma_m[0]
    # binomial: for a true rate of 0.683 over 200 frames the standard deviation is 0.033; ±4 of them (0.55-0.81)
    # fails a calibrated estimator once in 10⁴ runs, and an interval off by 40 % (coverage 0.48 or 0.87) is caught
    assert 0.55 < hits_f / n < 0.815
    assert 0.55 < hits_y / n < 0.815


def test_warm_frames_agree_with_cold_ones(model):
    est = MarkerEstimator(Finger.of(model), front())
    cold = MarkerEstimator(Finger.of(model), front())
    for i, f in enumerate((0.2, 0.35, 0.5)):
        d = frame(model, est, corot.push(model, [4], [f]).solve.u)
        w, c = est.update(d), cold.update(d)
        cold.reset()
        # both converge to the same minimum (1e-5 of its σ, about 1e-8 N); from the second frame on the warm
        # one starts from the frame before and needs fewer beam-model solves
        assert w.forces_N[0] == pytest.approx(c.forces_N[0], abs=1e-7)
        assert i == 0 or w.n_solves < c.n_solves


@pytest.mark.parametrize("members, s, why", [
    (("back",), [10e-3], "2 observations for 2 unknowns"),
    (("back",) * 3, [2e-3, 3e-3, 4e-3], "is not significant"),
])
def test_refuses_what_the_markers_cannot_determine(model, members, s, why):
    n = len(s)
    ms = MarkerSet(member=members, s_m=np.array(s), offset_m=np.zeros(n), disp_m=np.zeros((n, 2)),
                   sigma_m=np.full((n, 2), 5e-5))
    est = MarkerEstimator(Finger.of(model), ms)
    u = corot.push(model, [5], [0.6]).solve.u
    e = est.update(frame(model, est, u))
    assert e.status == "undetermined" and why in e.message
    assert e.to_json()["forces_N"] is None  # never numbers for a refusal
