"""Classical checks of the co-rotational element against closed-form solutions."""

import numpy as np
import pytest

from conftest import cantilever
from corot import KAPPA, evaluate, solve_force_control
from corot import PathControls


def tip_load(model, node, Fx=0.0, Fy=0.0, Mz=0.0):
    F = np.zeros(model.n_dof)
    F[3 * node : 3 * node + 3] = Fx, Fy, Mz
    return F


def test_end_moment_2pi_EI_over_L_rolls_the_beam_into_a_closed_circle():
    n, L, EI = 20, 1.0, 2.0
    model = cantilever(n_elem=n, L=L, EA=1e5, EI=EI)
    res = solve_force_control(model, tip_load(model, n, Mz=2 * np.pi * EI / L), controls=PathControls.of(n_inc=20, tol=1e-12))
    assert res.converged, res.message
    ux, uy, th = res.u[3 * n : 3 * n + 3]
    # the tip returns to the clamp: ux = -L, uy = 0, and has turned a full 2π
    assert abs(L + ux) < 1e-9 * L
    assert abs(uy) < 1e-9 * L
    assert th == pytest.approx(2 * np.pi, rel=1e-10)
    # every node lies on the circle of circumradius of the inscribed polygon
    X = model.X + res.u.reshape(-1, 3)[:, :2]
    R = (L / n) / (2 * np.sin(np.pi / n))
    centre = np.array([0.0, R])
    assert np.allclose(np.hypot(*(X - centre).T), R, rtol=1e-9)


@pytest.mark.parametrize("n_elem", [1, 4])
def test_small_load_tip_deflection_is_PL3_over_3EI(n_elem):
    L, EI, P = 0.3, 5.0, 1e-6
    model = cantilever(n_elem=n_elem, L=L, EA=1e6, EI=EI)
    res = solve_force_control(model, tip_load(model, n_elem, Fy=P), controls=PathControls.of(n_inc=1, tol=1e-12))
    assert res.u[3 * n_elem + 1] == pytest.approx(P * L**3 / (3 * EI), rel=1e-6)
    assert res.u[3 * n_elem + 2] == pytest.approx(P * L**2 / (2 * EI), rel=1e-6)


def test_small_load_timoshenko_tip_deflection_adds_PL_over_kappa_GA():
    # a stubby beam, L/h = 4, where shear adds about 10 %
    E, nu, b, h, L, P = 2e7, 0.4, 0.02, 0.01, 0.04, 1e-4
    A, I, G = b * h, b * h**3 / 12, E / (2 * (1 + nu))
    model = cantilever(n_elem=3, L=L, EA=E * A, EI=E * I, kGA=KAPPA * G * A)
    res = solve_force_control(model, tip_load(model, 3, Fy=P), controls=PathControls.of(n_inc=1, tol=1e-12))
    expected = P * L**3 / (3 * E * I) + P * L / (KAPPA * G * A)
    assert res.u[3 * 3 + 1] == pytest.approx(expected, rel=1e-6)
    assert expected > 1.05 * P * L**3 / (3 * E * I)  # the shear term is material here


def test_pure_axial_bar_stretches_by_PL_over_EA():
    L, EA, P = 2.0, 3e4, 60.0
    for angle in (0.0, 0.7):
        model = cantilever(n_elem=5, L=L, EA=EA, EI=1.0, angle=angle)
        d = np.array([np.cos(angle), np.sin(angle)])
        res = solve_force_control(model, tip_load(model, 5, *(P * d)), controls=PathControls.of(n_inc=3, tol=1e-12))
        assert res.u[15:17] @ d == pytest.approx(P * L / EA, rel=1e-9)
        assert abs(d[0] * res.u[16] - d[1] * res.u[15]) < 1e-12  # no transverse drift


def test_rigid_end_arms_stiffen_like_the_shorter_flexible_cantilever():
    L, EI, EA, P = 1.0, 1.0, 1e6, 1e-6
    a_i, a_j = 0.2, 0.1
    # one element with rigid arms at both ends, against the closed form of
    # a rigid arm a_i, a flexible span l and a rigid arm a_j
    model = cantilever(n_elem=1, L=L, EA=EA, EI=EI, arm=[[a_i, a_j]])
    res = solve_force_control(model, tip_load(model, 1, Fy=P), controls=PathControls.of(n_inc=1, tol=1e-12))
    l = L - a_i - a_j
    lever = l + a_j
    w_flex = P * l**3 / (3 * EI) + P * a_j * l**2 / (2 * EI)
    th_flex = P * l**2 / (2 * EI) + P * a_j * l / EI
    # the root arm turns nothing (clamped); the tip arm carries the end rotation
    assert res.u[4] == pytest.approx(w_flex + a_j * th_flex, rel=1e-6)
    assert res.u[5] == pytest.approx(th_flex, rel=1e-6)
    # axial: the arms do not stretch
    res = solve_force_control(model, tip_load(model, 1, Fx=1e-3), controls=PathControls.of(n_inc=1, tol=1e-12))
    assert res.u[3] == pytest.approx(1e-3 * l / EA, rel=1e-9)
    assert lever > 0


def test_root_arm_cantilever_follows_the_elastica_of_the_shorter_span():
    from test_elastica import elastica_bvp

    n, L, EI, a = 20, 1.0, 1.0, 0.025
    l = L - a
    alpha = 5.0  # P l² / EI of the flexible span
    arm = np.zeros((n, 2))
    arm[0, 0] = a  # a rigid zone at the clamp only
    model = cantilever(n_elem=n, L=L, EA=1.2e5, EI=EI, arm=arm)
    res = solve_force_control(model, tip_load(model, n, Fy=alpha * EI / l**2), controls=PathControls.of(n_inc=10, tol=1e-12))
    assert res.converged, res.message
    x_ref, y_ref = elastica_bvp(alpha)
    tip = np.array([L + res.u[3 * n], res.u[3 * n + 1]])
    exact = np.array([a + l * x_ref, l * y_ref])
    # same 0.2 % discretisation budget as the plain elastica test
    assert np.linalg.norm(tip - exact) < 2e-3 * np.linalg.norm(exact - [L, 0])
    # and clearly stiffer than the full-length cantilever under the same load
    plain = solve_force_control(cantilever(n_elem=n, L=L, EA=1.2e5, EI=EI), tip_load(model, n, Fy=alpha * EI / l**2), controls=PathControls.of(n_inc=10, tol=1e-12))
    assert plain.u[3 * n + 1] > res.u[3 * n + 1] * 1.02


def test_zero_offsets_give_back_the_plain_element():
    rng = np.random.default_rng(1)
    plain = cantilever(n_elem=3, EA=1e4, EI=2.0)
    zero = cantilever(n_elem=3, EA=1e4, EI=2.0, arm=np.zeros((3, 2)))
    u = rng.normal(scale=0.05, size=plain.n_dof)
    sp, sz = evaluate(plain, u), evaluate(zero, u)
    assert np.array_equal(sp.F_int, sz.F_int) and np.array_equal(sp.K_t, sz.K_t)


@pytest.mark.parametrize("angle", [0.3, 2.0, -2.9])
def test_large_rigid_rotation_gives_zero_internal_force(angle):
    model = cantilever(n_elem=4, L=1.0, EA=1e4, EI=1.0, kGA=5e3, arm=np.full((4, 2), 0.02))
    Rm = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    d = model.X @ Rm.T - model.X
    u = np.column_stack([d, np.full(model.n_node, angle)]).ravel()
    st = evaluate(model, u)
    assert np.abs(st.F_int).max() < 1e-9 * 1e4  # round-off of EA·ε scale
    assert np.allclose(st.L, 0.25)
