"""Arc-length continuation passes critical points and lands on the stable post-snap state.

The continuation (``reference_fem.arclength.follow_path``) is written once
over any residual and tangent; here it runs on von Mises two-bar trusses
with a spring in series, displacement-controlled at the spring's end, whose
critical points and post-snap states have closed forms:

- shallow truss, apex moving vertically (w, down): the bars' vertical
  resistance is P(w) = (EA/a³)·w(w − h)(w − 2h) (shallow strain
  ε = (w² − 2hw)/(2a²)); with the spring k and its end at v = λD the path is
  v = w + P(w)/k. It snaps back where P'(w) = −k (possible for k < EA·h²/a³),
  at w± = h ∓ sqrt(h² − (2h² + k·a³/EA)/3), and at λ = 1 beyond the fold
  the stable state is the real root of P(w) + k·w = k·D.
- steep truss (h = 2a), apex free in x and y, Green strain: on the symmetric
  path the horizontal stiffness vanishes at w_b = h − sqrt(h² − 2a²) (Green
  strain −a²/L0²) while the vertical one is still positive: a bifurcation,
  selected by an imperfection along its mode.

The last test runs the finger's tip case (node 9 pushed to 10 mm, quick
mesh): the path folds near 9.02 mm and is followed to a stable state.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from reference_fem.arclength import ArcOptions, follow_path
from reference_fem.linalg import Factor

EA, A_HALF, H = 1.0, 1.0, 1.0  # shallow truss: axial stiffness [N], half span, rise [m]
K_SPRING, D = 0.3, 3.0  # spring [N/m] (< EA·h²/a³ = 1: a snap-back), spring end travel at λ = 1 [m]


def _dense_factor(K):
    K = np.atleast_2d(K)
    return Factor(solve=lambda b: np.linalg.solve(K, b), n_negative=int(np.sum(np.linalg.eigvalsh(K) < 0)),
                  backend="dense")


class ShallowTruss:
    """The 1-DOF shallow truss with a spring in series (module docstring); x = [w]."""

    c = EA / A_HALF ** 3

    def P(self, w):
        return self.c * w * (w - H) * (w - 2 * H)

    def dP(self, w):
        return self.c * (3 * w * w - 6 * H * w + 2 * H * H)

    def evaluate(self, x, lam):
        w = float(x[0])
        Kt = np.array([[self.dP(w) + K_SPRING]])
        return SimpleNamespace(x=np.array(x, float), r=np.array([self.P(w) - K_SPRING * (lam * D - w)]),
                               g=np.array([-K_SPRING * D]), factor=_dense_factor(Kt), K=Kt, tol=1e-13,
                               reaction=np.array([K_SPRING * (lam * D - w)]))


def _closed_form():
    """(λ at the two limit points, reactions there, the post-snap w at λ = 1)."""
    tr = ShallowTruss()
    w_lim = H + np.array([-1.0, 1.0]) * np.sqrt(H * H - (2 * H * H + K_SPRING / tr.c) / 3)
    lam_lim = (w_lim + tr.P(w_lim) / K_SPRING) / D
    # P(w) + k w − k D = c w³ − 3 c h w² + (2 c h² + k) w − k D
    roots = np.roots([tr.c, -3 * tr.c * H, 2 * tr.c * H * H + K_SPRING, -K_SPRING * D])
    real = roots[np.abs(roots.imag) < 1e-10].real
    assert len(real) == 1  # λ = 1 lies beyond the snap range: a single equilibrium
    return lam_lim, tr.P(w_lim), float(real[0])


def _opts(**kw):
    base = dict(ds0=0.05, ds_min=1e-9, ds_max=0.2, ds_locate=1e-3)
    base.update(kw)
    return ArcOptions(**base)


def _check_against_closed_form(res):
    lam_lim, R_lim, w_end = _closed_form()
    assert res.reached, res.reason
    assert [c.kind for c in res.critical] == ["limit", "limit"]
    # located by halving to ds_locate = 1e-3 and a Hermite cubic through the two tangents: λ to ~1e-7
    assert [c.lam for c in res.critical] == pytest.approx(lam_lim, abs=1e-6)
    # reactions interpolated linearly over a step of at most 1e-3: error O(step²·P'') ~ 1e-6
    assert [c.reaction[0] for c in res.critical] == pytest.approx(R_lim, abs=1e-5)
    assert [(c.n_negative_before, c.n_negative_after) for c in res.critical] == [(0, 1), (1, 0)]
    assert res.stable
    # the landing is converged to tol = 1e-13 N on a tangent of order 1 N/m
    assert res.state.x[0] == pytest.approx(w_end, abs=1e-10)
    snap = res.snap
    assert snap is not None and snap.lam_from == pytest.approx(lam_lim[0], abs=1e-6)
    # after the snap: the state on the far branch at the same spring end travel v = λ_from·D
    roots = np.roots([ShallowTruss.c, -3 * ShallowTruss.c * H, 2 * ShallowTruss.c * H * H + K_SPRING,
                      -K_SPRING * D * lam_lim[0]])
    real = np.sort(roots[np.abs(roots.imag) < 1e-8].real)
    R_after = ShallowTruss().P(real[-1])  # the far (post-snap) root
    assert snap.reactions_after[0] == pytest.approx(R_after, abs=1e-5)
    assert snap.force_drop[0] == pytest.approx(R_lim[0] - R_after, abs=2e-5)


def test_limit_points_and_the_post_snap_state_match_the_closed_form():
    res = follow_path(ShallowTruss(), np.zeros(1), 0.0, _opts())
    _check_against_closed_form(res)


def test_a_silent_jump_over_the_snap_fails_the_closed_form_check():
    # without branch tracking (no angle, correction or locating control, one huge step) the corrector
    # converges beyond both folds in one step, reports no critical point and no snap: the check of the
    # test above must catch it
    res = follow_path(ShallowTruss(), np.zeros(1), 0.0,
                      _opts(ds0=2.0, ds_max=2.0, ds_locate=0.0, angle_max=np.pi, max_correction=np.inf))
    assert res.reached and res.critical == ()
    with pytest.raises(AssertionError):
        _check_against_closed_form(res)


# --- steep truss: a bifurcation ------------------------------------------------------------------
EA2, A2, H2 = 1.0, 1.0, 2.0  # steep: h² > 3a², the symmetric path stays stable vertically up to w_b
L0 = np.hypot(A2, H2)
K2, D2 = 0.5, 3.5


class SteepTruss:
    """Apex free in x (u) and y (w, down); bars with Green strain; a vertical spring to v = λ·D2."""

    anchors = np.array([[-A2, 0.0], [A2, 0.0]])

    def parts(self, x):
        u, w = x
        d = np.array([u, H2 - w]) - self.anchors  # (2 bars, 2)
        E = (np.sum(d * d, axis=1) - L0 ** 2) / (2 * L0 ** 2)
        J = np.diag([1.0, -1.0])  # ∂apex/∂(u, w)
        r = J @ np.sum((EA2 / L0) * E[:, None] * d, axis=0)
        K = sum((EA2 / L0) * (E[i] * np.eye(2) + np.outer(d[i], d[i]) / L0 ** 2) for i in range(2))
        return r, J @ K @ J

    def evaluate(self, x, lam):
        r, K = self.parts(np.asarray(x, float))
        f_spring = K2 * (lam * D2 - x[1])
        r = r - np.array([0.0, f_spring])
        K = K + np.diag([0.0, K2])
        return SimpleNamespace(x=np.array(x, float), r=r, g=np.array([0.0, -K2 * D2]), factor=_dense_factor(K),
                               K=K, tol=1e-13, reaction=np.array([f_spring]))

    def orient(self, phi):
        return phi if phi[0] > 0 else -phi  # the apex moves in +x along the mode


def _bifurcation_closed_form():
    w_b = H2 - np.sqrt(H2 ** 2 - 2 * A2 ** 2)
    E_b = -A2 ** 2 / L0 ** 2
    spring_force = -2 * (EA2 / L0) * E_b * (H2 - w_b)  # the bars' vertical resistance on the symmetric path
    return (w_b + spring_force / K2) / D2


@pytest.mark.parametrize("eps", [1e-5, 1e-4, 1e-3])
def test_a_bifurcation_is_passed_by_an_imperfection_and_the_post_snap_state_does_not_depend_on_it(eps):
    # near the second bifurcation, where the branch rejoins the symmetric path, the imperfect path turns
    # on a radius of order ε: small steps there (about 420 for ε = 1e-5, each a 2x2 solve)
    res = follow_path(SteepTruss(), np.zeros(2), 0.0, _opts(eps=eps, max_steps=3000))
    assert res.reached and res.stable, res.reason
    kinds = [c.kind for c in res.critical]
    assert kinds[0] == "bifurcation", kinds
    # located between two states at most ds_locate = 1e-3 apart by the lowest eigenvalue's zero
    assert res.critical[0].lam == pytest.approx(_bifurcation_closed_form(), abs=1e-4)
    assert res.state.x[0] > 0  # the branch the imperfection's sign selects
    # the perfect structure's equilibria at λ = 1: the imperfect one must be within O(ε) of one of
    # them, a stable one on the +x side: Newton on the perfect residual from the imperfect state
    x = res.state.x.copy()
    tr = SteepTruss()
    for _ in range(30):
        st = tr.evaluate(x, 1.0)
        x = x - np.linalg.solve(st.K, st.r)
    st = tr.evaluate(x, 1.0)
    assert np.linalg.norm(st.r) < 1e-12 and np.all(np.linalg.eigvalsh(st.K) > 0)
    # the imperfection is ε·‖R_c‖ on a structure of stiffness ~ EA/L0: the state moves by O(10·ε)
    assert np.linalg.norm(res.state.x - x) < 10 * eps * max(1.0, np.linalg.norm(x))
    # and the post-snap value, the spring's force at λ = 1, by less than 1e-4 relative over ε in 1e-5…1e-3
    # (the sideways offset u ~ 2.5·ε changes it only at second order)
    assert res.state.reaction[0] == pytest.approx(st.reaction[0], rel=1e-4)


# --- the finger's tip ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def quick_tip():
    """The tip (node 9) pushed 10 mm in one waypoint on the quick mesh with pads: (mesh, result)."""
    from reference_fem import build_mesh, solve_reference

    mesh = build_mesh(quick=True)
    return mesh, solve_reference(mesh, [9], disp=[10e-3], keep_field=False, return_states=True)


def test_the_quick_tip_case_lands_on_a_stable_post_snap_state_and_reports_the_snap(quick_tip):
    from reference_fem import solve_reference
    from reference_fem.linalg import _superlu
    from reference_fem.problem import PadProblem

    mesh, r = quick_tip
    assert r.converged, r.message
    assert r.displacements_m[0, 0] == pytest.approx(10e-3, abs=1e-12)  # prescribed
    assert r.stable is True
    # the first critical point is the fold a little past 9 mm where the stable path is lost (0 → 1
    # negative pivots, dλ/ds turning): docs/accuracy.md's 9.02–9.04 mm on every mesh with pads
    first = r.critical_points[0]
    assert first.kind == "limit" and (first.n_negative_before, first.n_negative_after) == (0, 1)
    assert 8.9e-3 < first.disp_m[0] < 9.2e-3
    # the inertia goes back to zero before the path lands: one more critical point at least
    assert r.critical_points[-1].n_negative_after == 0
    assert len(r.snaps) == 1
    snap = r.snaps[0]
    assert np.array_equal(snap.displacement_from, first.disp_m) and snap.force_drop[0] > 0
    # independently of the solver's own factorisation: the landed state is in equilibrium and its free
    # tangent, factorised by SuperLU with diagonal pivots, has no negative pivot
    pb = PadProblem(mesh, [9], "pad", "neo-hookean", r.plane, backend="superlu")
    ev = pb.evaluate(r.states[0])
    nf = pb.n_free("disp")
    assert np.linalg.norm(ev.reactions[:nf]) <= pb.atol() + 1e-9 * ev.scale
    assert pb.pad_forces(ev)[0] == pytest.approx(r.forces_N[0, 0], rel=1e-12)
    f = _superlu(pb.tangent(ev)[:nf, :nf])
    assert f.n_negative == 0
    # the post-snap force is smaller than the force at the fold (the finger carries less after it)
    assert 0 < r.forces_N[0, 0] < first.force_N[0]
    # the beam model, following its own path by its own continuation (corot/continuation.py), reaches the
    # same post-snap branch: the two models agree within 1 %, the size of their differences on the
    # tables' other cells (Table IV's largest |e| is below 2 %) plus the quick mesh's error against the
    # default one at this cell (0.05 %); a model that jumped to another branch would differ by
    # more than 60 % (the forces before and after the snap are 2.9 and 1.1 N)
    from corot import DEFAULT_SPEC, from_design, sense
    from geometry import FinRayDesign

    beam = sense(from_design(FinRayDesign()), [9], [10e-3])
    assert beam.converged and beam.post_snap and beam.stable
    assert beam.forces_N[0] == pytest.approx(r.forces_N[0, 0], rel=0.01)
    assert beam.critical_points[0].displacement[0] == pytest.approx(first.disp_m[0], rel=0.01)
    assert from_design(FinRayDesign()).spec == DEFAULT_SPEC
    # the tables' force job of the row (several columns released from their displacement-path states in
    # one job) finds the equilibrium under the beam's force next to the post-snap state at 10 mm, not
    # the pre-snap state of equal force near 3 mm: the post-snap state is unstable under force control
    # (its force falls as the push grows), so only a Newton started from it reaches it
    early = solve_reference(mesh, [9], disp=[3e-3], keep_field=False, return_states=True)
    forces = [[early.forces_N[0, 0]], [beam.forces_N[0]]]
    job = solve_reference(mesh, [9], force=forces, start_states=np.vstack([early.states, r.states]),
                          keep_field=False)
    assert job.converged, job.message
    assert job.displacements_m[0, 0] == pytest.approx(3e-3, abs=1e-9)  # its own force: its own state
    # next to D on the post-snap branch; the other branch at this force lies near 3 mm
    assert abs(job.displacements_m[1, 0] - 10e-3) < 0.5e-3, job.displacements_m[1, 0]


def test_one_case_has_one_verdict_whichever_waypoints_reach_it(quick_tip):
    # the tip pushed 10 mm in one waypoint (`finray reference --node 9 --disp 10mm`) follows the same
    # path as the tables' 2 mm waypoints: the same folds, the same post-snap state
    from reference_fem import solve_reference

    mesh, one = quick_tip
    steps = solve_reference(mesh, [9], disp=[[2e-3], [4e-3], [6e-3], [8e-3], [10e-3]], keep_field=False)
    assert one.converged and steps.converged, (one.message, steps.message)
    assert one.stable and steps.stable and steps.n_reached == 5
    # every critical point is located by regula falsi on the crossing eigenvalue to 20 µm of pad travel
    # (docs/formulas.md); the two paths take different substeps, so they agree to that, not to round-off
    assert [c.kind for c in one.critical_points] == [c.kind for c in steps.critical_points]
    for a, b in zip(one.critical_points, steps.critical_points):
        assert a.disp_m[0] == pytest.approx(b.disp_m[0], abs=20e-6)
        assert (a.n_negative_before, a.n_negative_after) == (b.n_negative_before, b.n_negative_after)
    # both land on λ = 1 converged to the default rtol: one state, whichever substeps led there
    assert one.forces_N[0, 0] == pytest.approx(steps.forces_N[-1, 0], rel=1e-7)
    # and the earlier waypoints are not post-snap (the fold lies past 9 mm)
    assert np.all(np.diff(steps.forces_N[:4, 0]) > 0)
