"""A rotational spring at an element's root adds its rotation to beam theory's, exactly.

A cantilever of length L clamped at node 0 with a root spring of compliance c
between the clamp and the beam: under a tip load P (small, linear regime)
the tip deflects by P·L³/(3EI) + P·L²·c (the root turns by M·c = P·L·c and
carries the beam with it), and a tip moment M turns it by M·L/EI + M·c. The
spring in series is also exact for a large rotation: the co-rotated element
carries it. The crossbeam springs of the finger model (``joint_spring``) are
checked to soften the finger and to vanish with κ = 0.
"""

import dataclasses

import numpy as np
import pytest

from conftest import cantilever
from corot import from_design, solve_force_control
from corot import PathControls
from geometry import FinRayDesign

EI, L = 2.0, 1.0


def _tip(model, load):
    F = np.zeros(model.n_dof)
    F[-3:] = load
    res = solve_force_control(model, F, controls=PathControls.of(n_inc=1))
    assert res.converged, res.message
    return res.u[-3:]


@pytest.mark.parametrize("c", [0.0, 0.05, 0.5])
def test_root_spring_adds_its_rotation(c):
    m = cantilever(n_elem=10, L=L, EA=1e9, EI=EI)
    root = np.zeros((m.n_elem, 2))
    root[0, 0] = c
    m = dataclasses.replace(m, root=root)
    P = 1e-6  # linear: deflection ~1e-7 L
    ux, uy, th = _tip(m, [0.0, P, 0.0])
    # beam theory (Euler-Bernoulli elements are exact for an end load) + the rigid rotation of the spring
    assert uy == pytest.approx(P * L**3 / (3 * EI) + P * L**2 * c, rel=1e-6)
    M = 1e-6
    _, _, th = _tip(m, [0.0, 0.0, M])
    assert th == pytest.approx(M * L / EI + M * c, rel=1e-6)


def test_root_springs_soften_the_finger_and_vanish_at_zero():
    d = FinRayDesign()
    base = from_design(d)
    soft = from_design(d, spec=base.spec.replace(joint_spring=2.0))
    assert soft.root is not None and base.root is None
    np.testing.assert_array_equal(from_design(d, spec=base.spec.replace(joint_spring=0.0)).constants.Kb,
                                  base.constants.Kb)
    ends = np.flatnonzero(soft.root.any(axis=1))
    assert len(ends) == 2 * d.n_crossbeams  # one at each end of every crossbeam
    assert np.all(np.linalg.eigvalsh(soft.constants.Kb) > 0)
    assert np.all(np.linalg.eigvalsh(base.constants.Kb[ends] - soft.constants.Kb[ends]) > -1e-12)
