"""The reference solid reproduces beam theory on a slender clamped strip.

The strip is meshed and solved with the same machinery as the finger
(gmsh → P2 total-Lagrangian solid → tilting frictionless pad). Its pad
carries no moment about its centre y0, so the load acts at arc length
a = y0 = L − c on the face x = −h/2.
"""

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from reference_fem import solve_strip

L, h, E, nu, b = 40e-3, 1e-3, 2e7, 0.4, 20e-3  # slenderness L/h = 40
EI = E * b * h**3 / 12  # plane stress: the beam's E·b·h³/12
G = E / (2 * (1 + nu))
KAPPA = 5 / 6


@pytest.mark.parametrize("mesh_size", [h / 2, h / 4])
@pytest.mark.parametrize("material", ["neo-hookean", "svk"])
def test_small_end_load_matches_timoshenko(mesh_size, material):
    P = 1e-4  # [N]: tip deflection ≈ 6e-5 m = 1.5e-3 L, linear regime
    res, mesh = solve_strip(L, h, E, nu, b, force=[P], mesh_size=mesh_size, material=material, plane="stress")
    assert res.converged, res.message
    a = mesh.pad_y[0]
    delta = P * a**3 / (3 * EI) + P * a / (KAPPA * G * b * h)
    # 1 %: the beam's clamp and the parabolic-shear assumption differ from the
    # continuum's fully fixed base section by O(h/L); the measured gap is < 0.2 %
    assert res.displacements_m[0, 0] == pytest.approx(delta, rel=1e-2)


@pytest.mark.parametrize("f", [0.3, 0.7, 1.0])
def test_the_depth_law_bends_a_strip_with_the_beams_modulus(f):
    """The depth-aware strip bends as a beam of E_eff = E·modulus_factor(f, ν) with the shear modulus G."""
    from geometry.depth import modulus_factor

    P = 1e-4
    res, mesh = solve_strip(L, h, E, nu, b, force=[P], mesh_size=h / 4, plane="depth", strain_weight=f)
    assert res.converged, res.message
    a = mesh.pad_y[0]
    EI_eff = E * modulus_factor(f, nu) * b * h**3 / 12
    delta = P * a**3 / (3 * EI_eff) + P * a / (KAPPA * G * b * h)
    # 0.5 %: the clamp and shear assumptions as above (measured 0.1–0.2 %); the mix of the two moduli,
    # (1 − f)E + fE/(1 − ν²), is 2.5 % and 2.0 % softer than E_eff at f = 0.3 and 0.7 and fails it
    assert res.displacements_m[0, 0] == pytest.approx(delta, rel=5e-3)


def _elastica_face_deflection(P, a, offset):
    """Deflection of the loaded face point of an inextensible elastica.

    θ(s) angle of the centre line from the y axis, clamped θ(0) = 0; a dead
    load P in +x acts at the face point offset by ``offset`` from the centre
    line across the section, which rotates with θ: its height above the
    centre-line end is offset·sin θ(a), so EI θ'(a) = P·offset·sin θ(a).
    """

    def rhs(s, Y):
        th, k, x, y = Y
        return np.vstack([k, -P / EI * np.cos(th), np.sin(th), np.cos(th)])

    def bc(Ya, Yb):
        return np.array([Ya[0], Ya[2], Ya[3], Yb[1] - P * offset * np.sin(Yb[0]) / EI])

    s = np.linspace(0, a, 201)
    guess = np.zeros((4, s.size))
    guess[3] = s
    sol = solve_bvp(rhs, bc, s, guess, tol=1e-10, max_nodes=100000)
    assert sol.success
    th, _, x, _ = sol.sol(a)
    # face point x-displacement: x(a) − offset·cos θ + offset
    return x + offset * (1 - np.cos(th)), th


def test_large_deflection_matches_elastica():
    c = h / 2
    a = L - c
    alphas = np.array([1.0, 2.0, 3.0])  # P a² / EI: tip rotation up to ≈ 58°
    P = alphas * EI / a**2
    res, mesh = solve_strip(L, h, E, nu, b, force=P[:, None], mesh_size=h / 2, plane="stress")
    assert res.converged, res.message
    assert mesh.pad_y[0] == pytest.approx(a)
    for Pi, u in zip(P, res.displacements_m[:, 0]):
        u_ela, theta = _elastica_face_deflection(Pi, a, h / 2)
        assert theta > 0.4  # large rotation indeed
        # 0.2 %: the continuum's shear and stretch at L/h = 40 are ~0.1 % of the deflection (measured
        # differences 0.01-0.04 %); a tolerance near the effect, so that a 1 % error in the solid fails
        assert u == pytest.approx(u_ela, rel=2e-3)
