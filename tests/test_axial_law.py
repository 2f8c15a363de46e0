"""The neo-Hookean axial law of the beam element against the continuum's material law.

The independent solution is the reference solid's own constitutive code
(reference_fem.material, true plane stress): a homogeneous deformation
F = diag(λ₁, t) whose lateral stretch t is found by root-finding so that the
lateral stress vanishes, i.e. uniaxial stress, from which P₁₁(λ₁) is read.
"""

import dataclasses

import numpy as np
import pytest
from scipy.optimize import brentq

from conftest import cantilever
from corot import ModelError, from_design, sense, solve_force_control
from corot.element import neo_hookean_uniaxial
from corot import PathControls
from geometry import FinRayDesign
from reference_fem.material import stress_and_tangent

E, NU = 2e7, 0.4


def uniaxial_P11(l1, E=E, nu=NU):
    """P11 [Pa] of the continuum law under uniaxial stress, by root-finding on P22 = 0."""

    def P(t):
        F = np.array([[[l1, 0.0], [0.0, t]]])
        return stress_and_tangent(F, E, nu, "neo-hookean", "stress", tangent=False).P[0]

    t = brentq(lambda t: P(t)[1, 1], 0.2, 3.0, xtol=1e-15)
    return P(t)[0, 0]


@pytest.mark.parametrize("l1", [0.8, 0.95, 1.01, 1.1, 1.25, 1.5])
def test_uniaxial_stress_matches_the_continuum_law(l1):
    P, dP, _ = neo_hookean_uniaxial(np.array([l1]), NU)
    assert P[0] == pytest.approx(uniaxial_P11(l1) / E, rel=1e-9, abs=1e-12)
    h = 1e-6
    slope = (uniaxial_P11(l1 + h) - uniaxial_P11(l1 - h)) / (2 * h * E)
    assert dP[0] == pytest.approx(slope, rel=1e-6)


def test_first_order_is_hookes_law_and_large_stretch_is_softer():
    P, dP, t = neo_hookean_uniaxial(np.array([1.0, 1.25]), NU)
    assert P[0] == 0.0 and dP[0] == pytest.approx(1.0, rel=1e-12) and t[0] == pytest.approx(1.0)
    # at 25 % stretch the continuum carries 0.2082·E against Hooke's 0.25·E (hand value, 1/(2(1+nu)) etc.)
    assert P[1] == pytest.approx(0.2082, abs=5e-4)


def test_bar_under_axial_force_stretches_as_the_continuum():
    # a cantilever bar pulled along its axis: uniform uniaxial stress, N = A·P11(λ)
    A, L = 2e-5, 0.01
    bar = cantilever(n_elem=4, L=L, EA=E * A, EI=E * 0.02 * 1e-9 / 12)
    bar = dataclasses.replace(bar, axial_nu=NU)
    for F in (10.0, 60.0, 150.0):
        loads = np.zeros(bar.n_dof)
        loads[-3] = F
        r = solve_force_control(bar, loads, controls=PathControls.of(n_inc=10, tol=1e-12))
        assert r.converged, r.message
        l1 = brentq(lambda s: A * uniaxial_P11(s) - F, 1.0, 3.0, xtol=1e-14)
        assert 1 + r.u[-3] / L == pytest.approx(l1, rel=1e-9)
        # Hooke's law would give a smaller stretch at the same force
        assert r.u[-3] / L > F / (E * A)


def test_the_law_changes_only_the_large_stretch_states():
    d = FinRayDesign()
    lin = from_design(d, mesh="dense", length_model="rigid", mu=0.37, shear=True, axial="linear", contact_point="centre")
    nh = from_design(d, mesh="dense", length_model="rigid", mu=0.37, shear=True, axial="neo-hookean", contact_point="centre")
    small = [sense(m, (5,), (0.01,)).forces_N[0] for m in (lin, nh)]
    assert small[1] == pytest.approx(small[0], rel=2e-3)  # members stretch well below 1 % at node 5
    # node 1 at 10 mm: the 8 mm base segment stretches by about a quarter
    big = [sense(m, (1,), (0.01,)).forces_N[0] for m in (lin, nh)]
    assert big[1] < 0.9 * big[0]


def test_invalid_poisson_ratio_is_named():
    with pytest.raises(ModelError, match="axial_nu.*Poisson"):
        dataclasses.replace(cantilever(), axial_nu=0.5)
    with pytest.raises(ModelError, match="axial must be one of"):
        from_design(FinRayDesign(), axial="mooney")
