"""Force control and displacement control on the finger: inverse, exact, and honest about failures."""

import numpy as np
import pytest

from corot import (ModelError, contact_dofs, from_design, push, sense, solve_displacement_control,
                   solve_force_control)
from corot import NewtonControls, PaperControls, PathControls
from geometry import DesignError, FinRayDesign, beam_frame

DESIGN = FinRayDesign()
TIGHT = PathControls(n_inc=2, newton=NewtonControls(tol=1e-12))  # sense's 2 increments, converged to round-off
PUSH_TIGHT = PathControls(newton=NewtonControls(tol=1e-12))  # push's 10 increments
PAPER_TIGHT = PaperControls(n_inc=2, tol=1e-12)


@pytest.fixture(scope="module")
def model():
    return from_design(DESIGN, mesh="dense", length_model="rigid", mu=0.3, shear=True, axial="linear",
                       contact_point="centre")


def test_node_and_element_counts_of_the_paper_meshes():
    assert (beam_frame(DESIGN, "sparse").n_node, beam_frame(DESIGN, "sparse").n_elem) == (30, 38)
    assert (beam_frame(DESIGN, "dense").n_node, beam_frame(DESIGN, "dense").n_elem) == (68, 76)
    f = beam_frame(DESIGN, 3)  # 3 per front/back segment, 6 per crossbeam
    assert f.n_elem == 3 * 20 + 6 * 9
    # contact label k is node k at every density, on the front beam at y = k·H/10
    for mesh in ("sparse", "dense", 3):
        fr = beam_frame(DESIGN, mesh)
        assert np.allclose(fr.X[fr.contact_nodes], np.column_stack([np.zeros(9), np.arange(1, 10) * 8e-3]))


@pytest.mark.parametrize("labels, disp", [([5], [10e-3]), ([1], [10e-3]), ([9], [8e-3]),
                                          ([2, 3], [6e-3, 6e-3]), ([2, 5, 8], [2e-3, 6e-3, 10e-3])])
def test_sense_then_push_gives_the_displacements_back(model, labels, disp):
    s = sense(model, labels, disp, controls=TIGHT)
    assert s.converged, s.message
    assert np.allclose(s.achieved_m, disp, rtol=0, atol=1e-14)  # Dirichlet values: hit to round-off
    p = push(model, labels, s.forces_N, controls=PUSH_TIGHT)
    assert p.converged, p.message
    assert np.allclose(p.displacements_m[:, 0], disp, rtol=1e-8, atol=0)
    assert np.allclose(p.solve.u, s.solve.u, rtol=0, atol=1e-8 * max(disp))


def test_exact_and_paper_methods_agree_for_one_node(model):
    e = sense(model, [4], [8e-3], method="exact", controls=TIGHT)
    p = sense(model, [4], [8e-3], method="paper", controls=PAPER_TIGHT)
    assert p.converged and e.converged
    assert p.achieved_m[0] == pytest.approx(8e-3, rel=1e-9)
    assert p.forces_N[0] == pytest.approx(e.forces_N[0], rel=1e-8)


def test_exact_multi_node_control_hits_the_targets_and_paper_mode_reports_its_drift(model):
    D = [6e-3, 6e-3]
    e = sense(model, [2, 3], D, controls=TIGHT)
    p = sense(model, [2, 3], D, method="paper", controls=PAPER_TIGHT)
    assert np.allclose(e.achieved_m, D, atol=1e-14)
    drift = np.abs(p.achieved_m - D)
    assert drift.max() > 1e-2 * 6e-3  # the element-wise ratio of Eqs. (31), (38) misses the targets
    assert "drift" in p.message
    # but the paper's state is an equilibrium: its forces push the finger to its own reached displacements
    back = push(model, [2, 3], p.forces_N, controls=PUSH_TIGHT)
    assert np.allclose(back.displacements_m[:, 0], p.achieved_m, rtol=1e-7)


def test_two_exact_forms_agree_load_factors_per_dof_and_dirichlet(model):
    # form (a): one unit reference load per controlled DOF, factors from the m×m system,
    # iterated here independently with dense linear algebra
    from corot import assemble_sparse, assemble_vector, evaluate

    labels, D = [3, 7], np.array([5e-3, 9e-3])
    c = contact_dofs(model, labels)[:, 0]
    free = np.flatnonzero(~model.fixed)
    u = np.zeros(model.n_dof)
    lam = np.zeros(2)
    for step in range(1, 21):
        target = D * step / 20
        for _ in range(30):
            st = evaluate(model, u)
            K = assemble_sparse(model, st.K_t).toarray()[np.ix_(free, free)]
            R = -assemble_vector(model, st.F_int)
            R[c] += lam
            E = np.zeros((model.n_dof, 2))
            E[c, [0, 1]] = 1.0
            sol = np.linalg.solve(K, np.column_stack([R[free], E[free]]))
            ur, ue = np.zeros(model.n_dof), np.zeros((model.n_dof, 2))
            ur[free], ue[free] = sol[:, 0], sol[:, 1:]
            A = ue[c]  # A_ij = (K⁻¹ e_j)_i
            dl = np.linalg.solve(A, target - u[c] - ur[c])
            u = u + ur + ue @ dl
            lam = lam + dl
            if np.linalg.norm(ur) < 1e-15 and np.linalg.norm(dl) < 1e-12 * np.linalg.norm(lam):
                break
    s = sense(model, labels, D, controls=TIGHT)
    assert np.allclose(s.forces_N, lam, rtol=1e-8)


def test_pulling_contact_is_flagged(model):
    # pushing 2 and 8 alone moves node 5 past 6 mm (the Fin-Ray effect wraps the front beam),
    # so holding 5 at 6 mm together with 2 and 8 needs a pull there
    two = sense(model, [2, 8], [6e-3, 6e-3], controls=TIGHT)
    free_5 = two.solve.u[3 * model.contact_nodes[4]]
    three = sense(model, [2, 5, 8], [6e-3] * 3, controls=TIGHT)
    assert (free_5 > 6e-3) == (three.forces_N[1] < 0)
    assert (5 in three.tensile_labels) == (three.forces_N[1] < 0)
    assert all(f >= 0 for k, f in zip(three.labels, three.forces_N) if k not in three.tensile_labels)


def test_sticking_contact_holds_uy_and_reports_a_tangential_force(model):
    s = sense(model, [5], [8e-3], contact="sticking", controls=TIGHT)
    n5 = model.contact_nodes[4]
    assert abs(s.solve.u[3 * n5 + 1]) < 1e-15
    assert abs(s.tangential_N[0]) > 1e-3 * abs(s.forces_N[0])
    sl = sense(model, [5], [8e-3], controls=TIGHT)
    assert s.forces_N[0] != pytest.approx(sl.forces_N[0], rel=1e-3)


def test_warm_start_from_a_previous_equilibrium_matches_a_cold_solve(model):
    prev = sense(model, [4, 6], [7e-3, 7e-3], controls=TIGHT)
    warm = sense(model, [4, 6], [7.3e-3, 6.8e-3], start=prev, controls=PathControls.of(TIGHT, n_inc=1))
    cold = sense(model, [4, 6], [7.3e-3, 6.8e-3], controls=TIGHT)
    assert warm.converged
    assert np.allclose(warm.forces_N, cold.forces_N, rtol=1e-9)


def test_pushing_the_tip_10mm_passes_a_force_limit_and_the_result_says_so(model):
    # contact stiffness by central differences of the sensed force, independent of the Schur complement
    h = 1e-6  # small: the force curve bends sharply near the limit point
    for D in (8e-3, 10e-3):
        s = sense(model, [9], [D], controls=PathControls.of(TIGHT, n_inc=20))
        k_fd = (sense(model, [9], [D + h], controls=PathControls.of(TIGHT, n_inc=20)).forces_N[0]
                - sense(model, [9], [D - h], controls=PathControls.of(TIGHT, n_inc=20)).forces_N[0]) / (2 * h)
        assert s.contact_stiffness()[0, 0] == pytest.approx(k_fd, rel=1e-3)  # O(h²) truncation
        p = push(model, [9], s.forces_N, controls=PathControls.of(PUSH_TIGHT, n_inc=40))
        # below the limit, pushing with the sensed force returns D; beyond it, force control
        # lands on the rising branch at a smaller displacement
        assert s.beyond_force_limit() == (abs(p.displacements_m[0, 0] - D) > 1e-6)
    assert s.beyond_force_limit()  # at 10 mm the lowest crossbeam has buckled


@pytest.mark.parametrize("P", [0.5, 1.0])
def test_newton_converges_quadratically(P):
    # a frame whose force and moment residuals are of one scale (EA·L² ~ EI), so that the
    # residual norm measures the error; digits of accuracy double per iteration
    from conftest import cantilever

    c = cantilever(n_elem=10, EA=10.0, EI=1.0)
    F = np.zeros(c.n_dof)
    F[31] = P
    res = solve_force_control(c, F, controls=PathControls.of(n_inc=1, tol=1e-15, max_iter=30))
    assert res.n_inc == 1, res.message
    rho = res.residual_norms[0] / res.residual_norms[0][0]
    rho = rho[rho > 1e-12]  # above round-off
    orders = np.log(rho[2:]) / np.log(rho[1:-1])
    assert orders[-1] > 1.8


def test_non_convergence_is_reported_not_returned_as_a_number(model):
    F = np.zeros(model.n_dof)
    F[3 * model.contact_nodes[4]] = 50.0  # far beyond the finger's range
    res = solve_force_control(model, F, controls=PathControls.of(n_inc=2, max_iter=5, max_cutbacks=1))
    assert not res.converged
    assert "load level" in res.message and "cut-backs" in res.message
    assert res.lam < 1.0


def test_paper_per_element_rule_on_the_dense_mesh_names_the_element_that_vanishes():
    with pytest.raises(ModelError, match=r"element \d+ .*non-positive effective length"):
        from_design(DESIGN, mesh="dense", length_model="paper", mu=0.7)
    from_design(DESIGN, mesh="sparse", length_model="paper", mu=1.0)  # the paper's sparse model is valid


@pytest.mark.parametrize("kwargs, match", [
    (dict(width=-1.0), r"width must be positive \(in m\)"),
    (dict(E=0.0), r"E must be positive \(in Pa\)"),
    (dict(n_crossbeams=0), r"n_crossbeams"),
    (dict(alpha=-1.2), r"crossbeam \d+ leaves the finger"),
    (dict(h_cross=9e-3), r"h_cross = 9.000 mm is not smaller than the gap"),
    (dict(nu=0.5), r"nu"),
])
def test_invalid_designs_name_the_field_and_unit(kwargs, match):
    with pytest.raises(DesignError, match=match):
        FinRayDesign(**kwargs)


def test_bad_control_inputs_raise_specific_errors(model):
    with pytest.raises(ModelError, match="node label 10 does not exist"):
        sense(model, [10], [1e-3])
    with pytest.raises(ModelError, match="2 node labels but 1 displacements"):
        sense(model, [1, 2], [1e-3])
    with pytest.raises(ModelError, match="non-zero displacement"):
        sense(model, [5], [3e-3], contact="sticking", method="paper")
    with pytest.raises(ModelError, match="support"):
        solve_displacement_control(model, [0], [1e-3])
    with pytest.raises(ModelError, match="method"):
        sense(model, [5], [3e-3], method="arc")
    with pytest.raises(ModelError, match="n_inc"):
        sense(model, [5], [3e-3], controls=PathControls.of(n_inc=0))


def test_design_json_round_trip(tmp_path):
    d = FinRayDesign(width=45e-3, n_crossbeams=7, alpha=0.1)
    d.save(tmp_path / "d.json")
    assert FinRayDesign.load(tmp_path / "d.json") == d
    (tmp_path / "bad.json").write_text('{"widht": 1}')
    with pytest.raises(DesignError, match="unknown design field"):
        FinRayDesign.load(tmp_path / "bad.json")


def test_the_paper_methods_drift_to_the_wrong_side_of_a_prescription_is_no_solution():
    # the paper's Eqs. (29)-(42) reach the prescribed displacements only through the load ratios λ;
    # pushed 2 and 10 mm at nodes 1 and 2 of the default finger, node 1 drifts past 4 mm, which is
    # further from its 2 mm than its start: that is no solution of the case, whatever the residual says
    from corot import from_design, sense
    from geometry import FinRayDesign

    res = sense(from_design(FinRayDesign()), [1, 2], [2e-3, 10e-3], method="paper")
    miss = np.abs(res.achieved_m - res.prescribed_m)
    assert np.any(miss >= np.abs(res.prescribed_m))  # the claim, measured on the state it returns
    assert not res.converged and "no closer than its start" in res.message
