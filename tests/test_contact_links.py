"""Contact points on rigid links (``contact_point="face"``, ``corot.add_contact_links``).

The link's mechanics is checked against an elastica computed here with
scipy's solve_bvp: a cantilever loaded through a rigid arm at its tip by a
dead force, whose moment about the tip grows with the tip's rotation.
"""

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from conftest import cantilever
from corot import ModelError, add_contact_links, from_design, sense, solve_force_control
from corot import PathControls
from geometry import FinRayDesign


def arm_elastica(F, a, L=1.0, EI=1.0):
    """Inextensible cantilever along +y, clamped at the origin; a dead force F·e_x acts at the end of a
    rigid arm (-a, 0) fixed to the tip (it turns with the tip). Returns the arm end's (ux, uy)."""

    def f(s, y, p):
        x, yy, th = y
        return np.vstack([-np.sin(th), np.cos(th), -F * (p[0] - yy) / EI])

    def bc(ya, yb, p):
        # p = y of the arm end: y(L) - a·sin θ(L)
        return np.array([ya[0], ya[1], ya[2], p[0] - (yb[1] - a * np.sin(yb[2]))])

    s = np.linspace(0.0, L, 401)
    guess = np.zeros((3, s.size))
    guess[1] = s
    sol = solve_bvp(f, bc, s, guess, p=[L], tol=1e-10, max_nodes=200000)
    assert sol.success, sol.message
    xL, yL, thL = sol.y[:, -1]
    return np.array([xL - a * np.cos(thL) + a, yL - a * np.sin(thL) - L])


def arm_cantilever(a, n_elem=40):
    model = cantilever(n_elem=n_elem, L=1.0, EA=1e7, EI=1.0, angle=np.pi / 2)
    model = dataclasses.replace(model, contact_nodes=np.array([n_elem]))
    return add_contact_links(model, [[-a, 0.0]])


@pytest.mark.parametrize("F", [0.5, 2.0])
def test_push_through_a_rigid_arm_matches_the_elastica(F):
    a = 0.1
    model = arm_cantilever(a)
    end = model.contact_nodes[0]
    loads = np.zeros(model.n_dof)
    loads[3 * end] = F
    res = solve_force_control(model, loads, controls=PathControls.of(n_inc=10, tol=1e-11))
    assert res.converged, res.message
    got = res.u[3 * end: 3 * end + 2]
    want = arm_elastica(F, a)
    assert np.allclose(got, want, rtol=0, atol=2e-4 * np.abs(want).max())
    # the arm matters: without it the tip moves measurably differently (so the check above can fail)
    plain = arm_elastica(F, 0.0)
    assert np.abs(plain - want).max() > 20 * 2e-4 * np.abs(want).max()


@pytest.mark.parametrize("F", [2.0])
def test_the_rigid_arm_is_exact_its_error_is_the_beams_discretisation(F):
    # a stiff link element would leave an error floor of order 1/stiffness; the exact offset leaves
    # only the beam's own discretisation error, which falls as h² (ratio 4 per halving)
    a = 0.1
    want = arm_elastica(F, a)
    err = []
    for n in (10, 20, 40):
        model = arm_cantilever(a, n_elem=n)
        end = model.contact_nodes[0]
        loads = np.zeros(model.n_dof)
        loads[3 * end] = F
        res = solve_force_control(model, loads, controls=PathControls.of(n_inc=10))
        assert res.converged, res.message
        err.append(np.abs(res.u[3 * end: 3 * end + 2] - want).max())
    rate = np.polyfit(np.log([10, 20, 40]), np.log(err), 1)[0]
    assert rate < -1.9  # second order: h² (a floor from a finite link stiffness would flatten it)


def test_face_contact_adds_no_unknowns():
    # the contact point is the node itself (moved to the face), not an extra node on a link
    design = FinRayDesign()
    centre = from_design(design, contact_point="centre")
    face = from_design(design, contact_point="face")
    assert face.n_dof == centre.n_dof and face.n_elem == centre.n_elem
    assert np.allclose(face.X[face.contact_nodes] - centre.X[centre.contact_nodes], [-design.h_front / 2, 0.0])


def test_face_and_centre_contact_agree_to_first_order():
    # a horizontal push at the face has the centre-line push's line of action: the two differ only
    # through the front beam's rotation, at second order in the push
    design = FinRayDesign()
    kw = dict(mesh="dense", length_model="rigid", mu=0.4, shear=True, axial="linear")
    centre = from_design(design, contact_point="centre", **kw)
    face = from_design(design, contact_point="face", **kw)

    def rel(D):
        fc, ff = (sense(m, [5], [D], controls=PathControls.of(n_inc=2, tol=1e-12)).forces_N[0] for m in (centre, face))
        return ff / fc - 1

    assert abs(rel(1e-5)) < 1e-5
    # the relative difference grows in proportion to the push (second order in the forces)
    r3, r4 = rel(1e-3), rel(1e-4)
    assert 5 < r3 / r4 < 20


def test_bad_contact_point_options_name_the_field():
    design = FinRayDesign()
    with pytest.raises(ModelError, match="contact_point"):
        from_design(design, contact_point="surface")
    model = from_design(design, contact_point="centre")
    with pytest.raises(ModelError, match="contact offsets"):
        add_contact_links(model, [[0.0, 1e-3]])
    with pytest.raises(ModelError, match="zero length"):
        add_contact_links(model, np.zeros((len(model.contact_nodes), 2)))
