"""The co-rotational cantilever matches the exact elastica under a dead tip load.

The reference is computed here two independent ways: scipy's solve_bvp on
EI·θ'' = -P·cos θ, and the closed form in elliptic integrals.
"""

import numpy as np
import pytest
from scipy.integrate import solve_bvp
from scipy.optimize import brentq
from scipy.special import ellipeinc, ellipkinc

from conftest import cantilever
from corot import solve_force_control
from corot import PathControls


def elastica_bvp(alpha):
    """Tip (x, y)/L of a cantilever under a transverse dead tip load, alpha = P L²/EI."""

    def f(s, y):
        th, k, x, w = y
        return np.vstack([k, -alpha * np.cos(th), np.cos(th), np.sin(th)])

    def bc(ya, yb):
        return np.array([ya[0], yb[1], ya[2], ya[3]])

    s = np.linspace(0, 1, 201)
    guess = np.zeros((4, s.size))
    guess[2] = s
    sol = solve_bvp(f, bc, s, guess, tol=1e-10, max_nodes=100000)
    assert sol.success
    return sol.y[2, -1], sol.y[3, -1]


def elastica_elliptic(alpha):
    """Same, from elliptic integrals (Bisshopp & Drucker 1945), θ0 the tip angle."""

    def tip_angle_residual(th0):
        k = np.sqrt((1 + np.sin(th0)) / 2)
        psi = np.arcsin(1 / (np.sqrt(2) * k))
        m = k * k
        return ellipkinc(np.pi / 2, m) - ellipkinc(psi, m) - np.sqrt(alpha)

    th0 = brentq(tip_angle_residual, 1e-9, np.pi / 2 - 1e-12)
    k = np.sqrt((1 + np.sin(th0)) / 2)
    m = k * k
    psi = np.arcsin(1 / (np.sqrt(2) * k))
    y = 1 - 2 / np.sqrt(alpha) * (ellipeinc(np.pi / 2, m) - ellipeinc(psi, m))  # 1 - δ_x/L... axial shortening
    x_tip = np.sqrt(2 * np.sin(th0)) / np.sqrt(alpha)
    # x_tip here is the horizontal projection; y is the transverse deflection measured from the tip
    return x_tip, th0, y


def test_two_independent_elastica_references_agree():
    for alpha in (1.0, 5.0, 10.0):
        xb, yb = elastica_bvp(alpha)
        x_e, _, w_e = elastica_elliptic(alpha)
        assert xb == pytest.approx(x_e, rel=1e-6)
        assert yb == pytest.approx(w_e, rel=1e-6)


@pytest.mark.parametrize("alpha", [0.5, 2.0, 5.0, 10.0])
def test_tip_displacement_within_0p2_percent_at_20_elements(alpha):
    L, EI = 1.0, 1.0
    model = cantilever(n_elem=20, L=L, EA=1.2e5, EI=EI)  # slenderness L/h = 100
    P = alpha * EI / L**2
    F = np.zeros(model.n_dof)
    F[3 * 20 + 1] = P
    res = solve_force_control(model, F, controls=PathControls.of(n_inc=20, tol=1e-10))
    assert res.converged, res.message
    x_ref, y_ref = elastica_bvp(alpha)
    ux, uy = res.u[60], res.u[61]
    tip_ref = np.hypot(x_ref - L, y_ref)  # exact tip displacement magnitude
    err = np.hypot(L + ux - x_ref, uy - y_ref) / tip_ref
    assert err <= 2e-3  # the acceptance: <= 0.2 % at 20 elements


def test_tip_deflection_converges_at_second_order():
    # successive differences remove the (small) extensibility bias of the model
    alpha = 5.0
    ns = [4, 8, 16, 32, 64]
    tips = []
    for n in ns:
        model = cantilever(n_elem=n, EA=1.2e5, EI=1.0)
        F = np.zeros(model.n_dof)
        F[3 * n + 1] = alpha
        res = solve_force_control(model, F, controls=PathControls.of(n_inc=10, tol=1e-12))
        assert res.converged, res.message
        tips.append(res.u[3 * n + 1])
    diffs = np.abs(np.diff(tips))
    rate = -np.polyfit(np.log(ns[1:]), np.log(diffs), 1)[0]
    assert rate > 1.8  # element chords of a smooth curve: O(h²)
