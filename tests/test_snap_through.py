"""Displacement-controlled paths through critical points (docs/snap.md), against closed forms.

* a shallow von Mises truss loaded through a soft spring: the path of the
  spring's end snaps back; its limit points, the post-snap state and every
  point of the followed path against the closed-form equilibrium path;
* a pinned elastica under end shortening: a bifurcation, the imperfection
  rule, the post-buckling load against the elliptic-integral solution;
* the default finger's tip cases at 10 mm: a reported snap, a stable state
  (the dense tangent's eigenvalues), independence of ε, and a Sensor that
  flags the snap in the update where it happens.
"""

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

from corot import (
    FrameModel,
    FrameSpec,
    Sensor,
    assemble_sparse,
    assemble_vector,
    evaluate,
    from_design,
    sense,
    solve_frame,
    solve_path,
)
from corot import Loading, PathControls
from geometry import FinRayDesign

# ---------------------------------------------------------------- von Mises truss with a spring in series
A_HALF, RISE, EA_BAR, K_SPRING = 1.0, 0.1, 1e4, 50.0  # m, m, N, N/m
L_BAR = np.hypot(A_HALF, RISE)


def truss_force(w):
    """Upward force [N] of the two bars on the apex lowered by w [m] (Hooke on the chord, no bending)."""
    l = np.hypot(A_HALF, RISE - w)
    return 2 * EA_BAR * (L_BAR - l) / L_BAR * (RISE - w) / l


def spring_end(w):
    """Prescribed lowering δ [m] of the spring's free end in equilibrium with the apex at w: δ = w + F(w)/k."""
    return w + truss_force(w) / K_SPRING


def truss_slope(w, h=1e-7):
    return (truss_force(w + h) - truss_force(w - h)) / (2 * h)


@pytest.fixture(scope="module")
def truss():
    # k = 50 N/m is softer than the bars' steepest softening, |F'(w = rise)| = 2 EA (L - a)/(L a) = 99.5 N/m,
    # so δ(w) folds back: limit points where F'(w) = -k
    X = np.array([[-A_HALF, 0.0], [0.0, RISE], [A_HALF, 0.0], [0.0, RISE + 1.0]])
    fixed = np.zeros(12, bool)
    fixed[[0, 1, 6, 7, 9, 11]] = True  # pinned bases; the spring's end slides vertically, its rotation held
    # bars of negligible bending stiffness (the apex is a rigid joint: EI = 1e-9 EA a² moves the path by ~1e-7)
    model = FrameModel(X=X, conn=np.array([[0, 1], [1, 2], [1, 3]]), EA=[EA_BAR, EA_BAR, K_SPRING * 1.0],
                       EI=1e-9 * EA_BAR * A_HALF**2, kGA=None, arm=None, cut=None, fixed=fixed)
    w1 = brentq(lambda w: truss_slope(w) + K_SPRING, RISE * (1 - 1 / np.sqrt(3)), RISE)
    w2 = brentq(lambda w: truss_slope(w) + K_SPRING, RISE, 2 * RISE)
    target = 1.2 * spring_end(w1)  # beyond the snap: only the snapped-through branch exists there
    spec = FrameSpec(model=model, loads=np.zeros(12), controlled=np.array([10]), values=np.array([-target]), steps=10)
    return spec, w1, w2, target, solve_frame(spec)


def test_the_truss_path_passes_both_limit_points_where_the_closed_form_puts_them(truss):
    spec, w1, w2, target, r = truss
    assert r.converged and r.stable, r.message
    assert [cp.kind for cp in r.critical_points] == ["limit", "limit"]
    # 1e-5: the bars' residual bending (1e-9 EA a²) shifts the path by 2e-7 of δ; the points are located to 1e-9
    for cp, w in zip(r.critical_points, (w1, w2)):
        assert -cp.displacement[0] == pytest.approx(spring_end(w), rel=1e-5)
        assert cp.lam == pytest.approx(spring_end(w) / target, rel=1e-5)
        assert -cp.reactions[0] == pytest.approx(truss_force(w), rel=1e-5)


def test_the_truss_lands_on_the_snapped_through_branch_and_reports_the_snap(truss):
    spec, w1, w2, target, r = truss
    w_end = brentq(lambda w: spring_end(w) - target, w2, 3 * RISE)
    assert -r.u[4] == pytest.approx(w_end, rel=1e-5)  # the apex, beyond the flat position
    assert -r.F_ext[10] == pytest.approx(truss_force(w_end), rel=1e-5)
    assert r.post_snap
    w_after = brentq(lambda w: spring_end(w) - spring_end(w1), w2, 3 * RISE)
    assert -r.snap.displacement_from[0] == pytest.approx(spring_end(w1), rel=1e-5)
    assert -r.snap.reactions_before[0] == pytest.approx(truss_force(w1), rel=1e-5)
    assert -r.snap.reactions_after[0] == pytest.approx(truss_force(w_after), rel=1e-5)
    assert -r.snap.force_drop[0] == pytest.approx(truss_force(w1) - truss_force(w_after), rel=1e-5)


def test_every_point_of_the_truss_path_is_on_the_closed_form_path_with_no_gap(truss):
    # a silent branch jump (from w < w1 straight to w > w2) would leave the unstable part out
    spec, w1, w2, target, r = truss
    w = -r.path_u[:, 4]
    delta = -r.path_u[:, 10]
    np.testing.assert_allclose(delta, spring_end(w), rtol=0, atol=1e-5 * target)  # as above: residual bending
    assert np.all(np.diff(w) > 0)  # the apex goes down all the way: one connected path, followed in order
    assert np.max(np.diff(w)) < 0.25 * (w2 - w1)  # a jump over the unstable part would leave a gap of w2 - w1
    assert np.sum((w > w1) & (w < w2)) >= 5  # the unstable part, where δ goes back


def test_without_continuation_the_truss_path_stops_at_its_limit_point_and_says_so(truss):
    spec, w1, w2, target, _ = truss
    r = solve_frame(spec, PathControls(arc=None))
    assert not r.converged and "limit point" in r.message
    assert r.lam * target <= spring_end(w1) * (1 + 1e-6)


# ---------------------------------------------------------------- the elastica past its bifurcation
def column(n_elem, L=1.0, EI=1.0, EA=1e6):
    """A pinned column along y: the base pinned, the top on a roller (ux held), its uy prescribed."""
    X = np.column_stack([np.zeros(n_elem + 1), np.linspace(0.0, L, n_elem + 1)])
    conn = np.column_stack([np.arange(n_elem), np.arange(1, n_elem + 1)])
    fixed = np.zeros(3 * (n_elem + 1), bool)
    fixed[[0, 1, 3 * n_elem]] = True
    return FrameModel(X=X, conn=conn, EA=EA, EI=EI, kGA=None, arm=None, cut=None, fixed=fixed)


def elastica_load(shortening, P_guess, L=1.0, EI=1.0, EA=1e6):
    """Post-buckling load P and midspan deflection of the pinned elastica (Timoshenko & Gere §2.7).

    Δ/L = 2(1 − E(m)/K(m)) of the inextensible rod (the axial strain P/EA
    taken off the shortening first), P = (2K(m)/π)²·π²EI/L², w_mid = √m·L/K(m).
    """
    m = brentq(lambda m: 2 * (1 - ellipe(m) / ellipk(m)) - (shortening - P_guess * L / EA) / L, 1e-12, 0.99)
    return (2 * ellipk(m) / np.pi) ** 2 * np.pi**2 * EI / L**2, np.sqrt(m) * L / ellipk(m)


@pytest.fixture(scope="module")
def elastica():
    out = {}
    for n, eps in ((10, 1e-4), (20, 1e-4), (10, 1e-5), (10, 1e-3)):
        m = column(n)
        out[n, eps] = solve_path(m, Loading.of(m, controlled=[3 * n + 1], values=[-0.1]), PathControls.of(n_inc=10, eps=eps))
    return out


def test_the_elastica_bifurcates_at_the_euler_load_and_follows_the_post_buckled_branch(elastica):
    errors = []
    for n in (10, 20):
        r = elastica[n, 1e-4]
        assert r.converged and r.stable, r.message
        assert [cp.kind for cp in r.critical_points] == ["bifurcation"]
        assert not r.post_snap  # a stable-symmetric bifurcation: the load goes on rising, no snap
        # chord-based co-rotational beams carry the Euler load of a linear geometric stiffness:
        # P_h = P_E (1 + π²/(12 n²)) to leading order (0.8 % at n = 10)
        lead = np.pi**2 / (12 * n**2)
        P_E = np.pi**2
        assert -r.critical_points[0].reactions[0] == pytest.approx(P_E * (1 + lead), rel=0.02 * lead)
        assert -r.critical_points[0].displacement[0] == pytest.approx(P_E * (1 + lead) / 1e6, rel=0.02 * lead)
        P = -r.F_ext[3 * n + 1]
        P_cl, w_cl = elastica_load(0.1, P)
        errors.append(P / P_cl - 1)
        assert errors[-1] == pytest.approx(lead, rel=0.1)  # the same leading error past the bifurcation
        assert r.u[3 * (n // 2)] == pytest.approx(w_cl, rel=2 * lead)  # +x: the mode's largest translation
    rate = np.polyfit(np.log([1 / 10, 1 / 20]), np.log(errors), 1)[0]
    assert 1.8 < rate < 2.2  # second order in the element length


def test_the_elastica_does_not_depend_on_the_imperfection_factor(elastica):
    # the imperfection only selects the branch; it is taken off at λ = 1 (docs/snap.md), so ε leaves
    # no trace beyond Newton's round-off (1e-12 relative residuals, amplified by the condition)
    ref = elastica[10, 1e-4]
    for eps in (1e-5, 1e-3):
        r = elastica[10, eps]
        assert r.converged and r.stable
        assert r.F_ext[31] == pytest.approx(ref.F_ext[31], rel=1e-8)
        np.testing.assert_allclose(r.u, ref.u, rtol=0, atol=1e-9)


# ---------------------------------------------------------------- the default finger's tip cases
TIP_CASES = [(9,), (8, 9), (7, 8, 9)]


@pytest.fixture(scope="module")
def finger():
    return from_design(FinRayDesign())  # corot.DEFAULT_SPEC


@pytest.fixture(scope="module")
def tip_results(finger):
    return {labels: sense(finger, labels, [10e-3] * len(labels)) for labels in TIP_CASES}


def _free_tangent(model, res):
    K = assemble_sparse(model, evaluate(model, res.solve.u).K_t).toarray()
    free = ~model.fixed
    free[res.solve.controlled] = False
    return K[np.ix_(free, free)], free


@pytest.mark.parametrize("labels", TIP_CASES)
def test_a_tip_case_at_10mm_snaps_and_lands_on_a_stable_equilibrium(finger, tip_results, labels):
    r = tip_results[labels]
    assert r.converged and r.post_snap and r.stable, r.message
    np.testing.assert_array_equal(r.achieved_m, 10e-3)
    K_ff, free = _free_tangent(finger, r)
    assert np.linalg.eigvalsh(0.5 * (K_ff + K_ff.T))[0] > 0  # dense, independent of the banded factor
    F_int = assemble_vector(finger, evaluate(finger, r.solve.u).F_int)
    assert np.linalg.norm(F_int[free]) < 1e-9 * np.linalg.norm(r.forces_N)  # equilibrium at the free DOFs
    snap = r.snap
    assert 8e-3 < snap.displacement_from[0] < 10e-3
    assert np.sum(snap.force_drop) > 0  # the finger carries less in all after the snap
    assert r.critical_points[0].kind == "limit" and r.critical_points[0].n_negative == (0, 1)
    # the reported post-snap state at the snap's displacement lies on the branch the finger ends on:
    # warm-started back from 10 mm by plain increments
    back = sense(finger, labels, snap.displacement_from, start=r, controls=PathControls.of(n_inc=10))
    assert back.converged and not back.post_snap
    np.testing.assert_allclose(back.forces_N, snap.reactions_after, rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize("labels", [(8, 9), (7, 8, 9)])
def test_a_tip_case_does_not_depend_on_the_imperfection_factor(finger, tip_results, labels):
    # every critical point on these paths is a limit point (passed by arc length, no imperfection used),
    # so the post-snap state must be the same to round-off for any ε
    for eps in (1e-5, 1e-3):
        r = sense(finger, labels, [10e-3] * len(labels), controls=PathControls.of(n_inc=2, eps=eps))
        assert r.converged and r.post_snap
        np.testing.assert_allclose(r.forces_N, tip_results[labels].forces_N, rtol=1e-9, atol=1e-12)


def test_a_sensor_crossing_the_snap_flags_it_in_that_update(finger, tip_results):
    sensor = Sensor(finger, [8, 9])
    before = sensor.update([8e-3, 8e-3])
    assert before.converged and not before.snapped and not before.post_snap
    at = sensor.update([10e-3, 10e-3])
    assert at.converged and at.snapped and at.post_snap and at.stable
    np.testing.assert_allclose(at.snap_disp_m, tip_results[8, 9].snap_displacement_m, rtol=1e-9)
    np.testing.assert_allclose(at.forces_N, tip_results[8, 9].forces_N, rtol=1e-8)
    after = sensor.update([10.2e-3, 10.2e-3])
    assert after.converged and not after.snapped and after.post_snap
    assert after.to_json()["post_snap"] and after.to_json()["snap_disp_m"] == at.snap_disp_m.tolist()


# ---------------------------------------------------------------- what the results and the CLI say
def test_a_path_that_stops_gives_no_number_and_says_where(finger):
    # the first increment to 10 mm fails and may not be cut back; without continuation the path ends there
    r = sense(finger, [9], [10e-3], controls=PathControls.of(n_inc=1, max_cutbacks=0, continuation=False))
    assert not r.converged and r.forces_N is None and r.tangential_N is None  # never NaN
    assert "load level 0" in r.message and "failed" in r.message
    assert r.to_json()["forces_N"] is None
    assert "F = None N" in repr(r) and len(repr(r)) < 200


def test_the_cli_prints_the_snap_and_one_line_when_there_is_no_solution(monkeypatch, capsys):
    import json

    import corot
    from validation.cli import main

    case = ["sense", "--node", "8", "--node", "9", "--disp", "10mm", "--disp", "10mm", "--backend", "numba"]
    assert main(case) == 0
    out = capsys.readouterr().out
    assert main(case + ["--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["post_snap"] and d["stable"] and len(d["snap"]["force_drop"]) == 2
    assert len(d["critical_points"]) == out.count("critical point passed: limit point") >= 1
    snapped = ", ".join(f"{x * 1e3:.4f}" for x in d["snap_disp_m"])
    assert f"POST-SNAP BRANCH: the finger snapped at [{snapped}] mm" in out  # the text says what the JSON says
    real = corot.sense
    stop = corot.PathControls.of(n_inc=1, max_cutbacks=0, continuation=False)
    monkeypatch.setattr(corot, "sense", lambda *a, **k: real(*a, **dict(k, controls=stop)))
    assert main(["sense", "--node", "9", "--disp", "10mm"]) == 1
    cap = capsys.readouterr()
    assert cap.out == "" and len(cap.err.strip().splitlines()) == 1 and "no solution" in cap.err
