"""Marker placement by the estimator's covariance: its sensitivities are the derivatives of an independent forward
solve, and the layout it chooses on the whole side face has a smaller covariance than evenly spaced front
markers of the same number, at loads it was not designed on."""

import numpy as np
import pytest

import corot
from corot import ModelError
from corot import Finger
from corot.estimate import MarkerEstimator
from corot.markers import MarkerSet, front_face_point, locate, marker_kinematics, point_load
from corot.placement import candidate_points, place_markers, representative_loads
from corot import Loading, PathControls
from geometry import FinRayDesign

DESIGN = FinRayDesign()
SIGMA = 0.05e-3


@pytest.fixture(scope="module")
def model():
    return corot.from_design(DESIGN)


def uniform_front(n):
    return MarkerSet(member=("front",) * n, s_m=np.linspace(4e-3, 76e-3, n), offset_m=np.zeros(n),
                     disp_m=np.zeros((n, 2)), sigma_m=np.full((n, 2), SIGMA))


def forward(model, markers, F, y):
    """Marker displacements (n, 2) [m] under normal forces F (k,) [N] at face heights y (k,) [m]: the consistent
    point loads assembled here and a force-controlled solve, nothing of the estimator."""
    fm = front_face_point(model, DESIGN, y)
    B, _ = point_load(model, fm)
    loads = np.zeros(model.n_dof)
    np.add.at(loads, fm.dofs, np.einsum("kij,ki->kj", B, np.column_stack([F, np.zeros(len(F))])))
    res = corot.solve_path(model, Loading.of(model, loads=loads), PathControls.of(n_inc=8, tol=1e-12))
    assert res.converged
    x, _ = marker_kinematics(model, locate(model, markers, DESIGN), res.u, jacobian=False)
    return x - markers.material_points(DESIGN)


def fd_jacobian(model, markers, F, y, hF=1e-4, hy=1e-5):
    """Whitened ∂d/∂[F, y] (2n, 2k) by central differences of :func:`forward` (steps 1e-4 N and 10 µm: the
    truncation error, h² d''', is below 1e-6 of the derivatives, the solves' round-off far below that)."""
    cols = []
    for i, h in [(i, hF) for i in range(len(F))] + [(len(F) + i, hy) for i in range(len(y))]:
        p = np.r_[F, y]
        pp, pm = p.copy(), p.copy()
        pp[i] += h
        pm[i] -= h
        k = len(F)
        d = (forward(model, markers, pp[:k], pp[k:]) - forward(model, markers, pm[:k], pm[k:])) / (2 * h)
        cols.append((d / SIGMA).ravel())
    return np.column_stack(cols)


def scaled_trace(J, F):
    """tr(W C W), C = (JᵀJ)⁻¹ the Cramér-Rao covariance, W = diag(1/(0.05 F), 1/1 mm): each unknown's variance in
    units of its target (5 % of a force, 1 mm of a height)."""
    C = np.linalg.inv(J.T @ J)
    w = np.r_[1 / (0.05 * np.asarray(F)), np.full(len(F), 1e3)]
    return float(np.sum(np.diag(C) * w**2))


def test_sensitivity_is_the_derivative_of_the_forward_solve(model):
    ms = MarkerSet(member=("front", "back", "cross 1", "cross 4"), s_m=np.array([30e-3, 60e-3, 12e-3, 6e-3]),
                   offset_m=np.zeros(4), disp_m=np.zeros((4, 2)), sigma_m=np.full((4, 2), SIGMA))
    F, y = np.array([0.5, 0.35]), np.array([18.3e-3, 42.7e-3])  # between nodes
    J = MarkerEstimator(Finger.of(model), ms).sensitivity(F, y)
    Jfd = fd_jacobian(model, ms, F, y)
    assert np.abs(J - Jfd).max() < 1e-4 * np.abs(Jfd).max()  # the forward solves converge to 1e-12


def test_placement_beats_evenly_spaced_front_markers_on_held_out_loads(model):
    n = 12
    placed = place_markers(model, DESIGN, n, sigma=SIGMA)
    assert placed.markers.n == n and len(set(zip(placed.markers.member, placed.markers.s_m))) == n
    assert len(placed.members()) > 1  # the side face: more than the front beam
    # loads the design did not use (its loads: 0.4 / 0.3 N, pairs from 8 mm every 6 mm): other forces and heights
    held_out = [((0.5, 0.35), (12e-3, 36e-3)), ((0.5, 0.35), (30e-3, 62e-3)), ((0.5, 0.35), (40e-3, 64e-3)),
                ((0.5,), (13e-3,)), ((0.5,), (69e-3,))]
    both = MarkerSet(member=placed.markers.member + ("front",) * n,
                     s_m=np.r_[placed.markers.s_m, uniform_front(n).s_m], offset_m=np.zeros(2 * n),
                     disp_m=np.zeros((2 * n, 2)), sigma_m=np.full((2 * n, 2), SIGMA))
    tr_placed, tr_front = [], []
    for F, y in held_out:
        J = fd_jacobian(model, both, np.array(F), np.array(y))
        tr_placed.append(scaled_trace(J[:2 * n], F))
        tr_front.append(scaled_trace(J[2 * n:], F))
    # measured: 2.55 against 3.37 on average (the trace lower by a quarter); the margin of 10 % is
    # far above the finite differences' error (1e-4 of a derivative)
    assert np.mean(tr_placed) < 0.9 * np.mean(tr_front)


def test_candidates_lie_on_every_member_and_bad_counts_are_refused(model):
    cand = candidate_points(DESIGN)
    assert set(cand.member) == {"front", "back"} | {f"cross {k}" for k in range(1, 10)}
    locate(model, cand, DESIGN)  # every candidate is a point of the beam model
    assert all(len(c.forces_N) in (1, 2) for c in representative_loads(DESIGN))
    for bad in (1, 61, 2.5, True):
        with pytest.raises(ModelError, match="number of markers"):
            place_markers(model, DESIGN, bad)
    with pytest.raises(ModelError, match="candidate points"):
        place_markers(model, DESIGN, 30, members=["cross 9"])
