"""Where a path stops at a singular tangent, the message says which kind and where (closed-form checks)."""

import numpy as np
import pytest

from conftest import cantilever
from corot import FrameModel, from_design, sense
from corot.assembly import evaluate
from corot.control import singular_point, solve_path
from corot import Loading, PathControls
from geometry import FinRayDesign


def test_a_force_limit_point_is_named_at_the_closed_form_limit_load():
    # shallow two-bar (von Mises) truss, pinned bases, apex pushed down by force control past its
    # limit load; bars of negligible EI: F(w) = 2 EA (L0 - l)/L0 (h - w)/l, l = sqrt(a² + (h - w)²)
    a, h, EA = 1.0, 0.1, 1e4
    X = np.array([[-a, 0.0], [0.0, h], [a, 0.0]])
    fixed = np.zeros(9, bool)
    fixed[[0, 1, 6, 7]] = True
    m = FrameModel(X=X, conn=np.array([[0, 1], [1, 2]]), EA=EA, EI=1e-6 * EA * a**2, kGA=None,
                   arm=np.zeros((2, 2)), cut=np.zeros((2, 2)), fixed=fixed)
    L0 = np.hypot(a, h)
    w = np.linspace(0.0, h, 200001)
    l = np.hypot(a, h - w)
    F_max = float(np.max(2 * EA * (L0 - l) / L0 * (h - w) / l))
    loads = np.zeros(9)
    loads[4] = -1.5 * F_max
    r = solve_path(m, Loading.of(m, loads=loads), PathControls.of(n_inc=20, tol=1e-10))
    assert not r.converged
    assert r.lam * 1.5 * F_max == pytest.approx(F_max, rel=5e-3)
    assert "a limit point" in r.message and "would snap" in r.message
    assert "element 0 (50 %)" in r.message and "element 1 (50 %)" in r.message


def test_an_euler_column_is_a_bifurcation_at_the_euler_load():
    # cantilever column compressed by a prescribed tip displacement: the straight path stays
    # straight, and its tangent turns singular at P = pi² EI / (4 L²)
    EA, EI, L = 1e5, 1.0, 1.0
    m = cantilever(n_elem=20, L=L, EA=EA, EI=EI)
    P_cr = np.pi**2 * EI / (4 * L**2)
    c = [3 * 20]
    free = ~m.fixed
    free[c] = False
    lowest = {}
    for f in (0.9, 0.995, 1.005):
        d = -f * P_cr * L / EA
        # continuation=False: the straight path itself, past the bifurcation (the arc-length path would
        # take the buckled branch there: tests/test_snap_through.py)
        r = solve_path(m, Loading.of(m, controlled=c, values=[d]), PathControls.of(n_inc=10, tol=1e-12, continuation=False))
        assert r.converged
        assert -r.F_ext[c[0]] == pytest.approx(f * P_cr, rel=1e-6)
        lowest[f] = singular_point(m, evaluate(m, r.u), free, c, [d], np.zeros(m.n_dof))
    assert lowest[0.9] == ""  # 10 % below the Euler load: not singular
    assert "a bifurcation" in lowest[0.995] and "tangent is singular" in lowest[0.995]
    assert "a bifurcation" in lowest[1.005] and "past singular (indefinite)" in lowest[1.005]


def test_the_finger_names_the_member_that_buckles():
    # node 9 pushed to 10 mm on the dense mesh: the connected path ends at a singular point
    # before 10 mm; the message says it is a bifurcation and which members carry the mode
    m = from_design(FinRayDesign(), mesh="dense", length_model="rigid", mu=0.376, shear=True, axial="neo-hookean",
                    contact_point="centre")
    s = sense(m, (9,), (10e-3,), controls=PathControls.of(n_inc=2, tol=1e-9, continuation=False))  # stop there (by arc length it snaps on)
    assert not s.converged
    assert "a bifurcation" in s.message
    assert "crossbeam 1" in s.message or "back beam, node 1 to node 2" in s.message
