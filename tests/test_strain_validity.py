"""The largest member strain of a state is measured as beam theory says and flags states beyond the model.

The strain measure (corot/validity.py) is checked against closed forms: the
root of a cantilever under a small tip load (|M| = P·L, ε = M·(h/2)/EI) and a
bar in tension (ε = N/EA). A frame loaded far beyond its strength converges
as a set of equations but is flagged; the paper's own cases on the default
finger are not.
"""

from __future__ import annotations

import numpy as np
import pytest

from corot import from_design, push, sense
from corot.frame_io import parse_frame, solve_frame
from corot.validity import STRAIN_LIMIT, strain_check
from corot import PathControls
from geometry import FinRayDesign

E, b, h, L = 2e11, 0.01, 0.002, 0.5  # steel strip [Pa, m, m, m]
A, I = b * h, b * h**3 / 12


def _cantilever(load):
    n = 9
    return parse_frame({"nodes": [[L * k / (n - 1), 0.0] for k in range(n)],
                        "elements": [[k, k + 1] for k in range(n - 1)], "E": E, "A": A, "I": I,
                        "supports": [[0, [1, 1, 1]]], "loads": [[n - 1, load]], "steps": 1})


def test_bending_strain_of_a_cantilever_root_is_M_c_over_EI():
    P = 0.1  # [N]
    delta = P * L**3 / (3 * E * I)  # [m] tip deflection, 3.1 mm = 0.6 % of L
    # the root moment's arm is L less the tip's shortening 3δ²/(5L) (∫ w'²/2 of the cubic deflection line);
    # the next term is of order (δ/L)⁴ ~ 1e-9, the axial part |N|/EA of the tilted load ~ 1e-12
    expected = P * (L - 3 * delta**2 / (5 * L)) * (h / 2) / (E * I)
    res = solve_frame(_cantilever([0.0, -P, 0.0]))
    assert res.converged
    assert res.strain.max_strain == pytest.approx(expected, rel=1e-6)
    assert res.strain.element == 0  # the root element carries the largest moment
    assert res.strain.ok


def test_axial_strain_of_a_bar_in_tension_is_N_over_EA():
    N = 1e4  # [N]
    res = solve_frame(_cantilever([N, 0.0, 0.0]))
    # a straight bar in tension has no moment; its axial law is linear: ε = N/EA exactly up to round-off
    assert res.strain.max_strain == pytest.approx(N / (E * A), rel=1e-9)


def test_a_load_far_beyond_the_frames_strength_is_flagged_not_returned_as_valid():
    res = solve_frame(_cantilever([0.0, -1e9, 0.0]))  # 1e9 N on a 10 × 2 mm steel strip
    assert not res.strain.ok and res.strain.max_strain > STRAIN_LIMIT
    assert "beyond the beam model's validity" in res.strain.message
    assert res.strain.to_json()["within_validity"] is False


@pytest.fixture(scope="module")
def finger():
    return from_design(FinRayDesign())


def test_the_papers_table_ii_pushes_lie_within_the_models_validity(finger):
    # node 1 pushed 10 mm is the most strained cell of the tables (docs/conventions.md)
    for label in range(1, 10):
        res = sense(finger, [label], [8e-3])
        assert res.converged and res.strain.ok, (label, res.strain.message)


def test_sense_and_push_results_carry_the_check_and_it_measures_the_state(finger):
    res = sense(finger, [5], [6e-3])
    check = strain_check(finger, res.solve.u)
    assert res.strain == check and res.to_json()["strain"]["within_validity"] is True
    back = push(finger, [5], res.forces_N)
    # the same state from the other side: the strains agree to the round trip's accuracy
    assert back.strain.max_strain == pytest.approx(check.max_strain, rel=1e-6)
    assert np.isfinite(back.to_json()["strain"]["max_strain"])


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_every_sensor_reading_carries_the_check_of_its_state(finger, backend):
    from corot import Sensor

    pytest.importorskip("numba") if backend == "numba" else None
    sensor = Sensor(finger, [1], controls=PathControls.of(n_inc=1, backend=backend))
    for d in np.arange(1.0, 17.0) * 1e-3:  # node 1, the tables' most strained cell, pushed on to 16 mm
        r = sensor.update([d])
        assert r.converged, r.message
        # the numba reading takes the kernel's own local forces; the check here evaluates the state afresh
        # with the numpy element code (corot/element.py)
        fresh = strain_check(finger, sensor.u)
        assert r.strain.element == fresh.element
        assert r.strain.max_strain == pytest.approx(fresh.max_strain, rel=1e-9)
        assert r.valid == (fresh.max_strain <= STRAIN_LIMIT)
    # the paper's 10 mm lies inside the validity; 16 mm on node 1 does not (the measure grows with the push)
    assert not r.valid and r.forces_N is not None and "beyond validity" in repr(r)
    assert r.to_json()["strain"]["within_validity"] is False


# --- the continuum reference ---------------------------------------------------------------------------
def _principal_log_strains_2x2(F):
    """|ln λ| of the two in-plane principal stretches, from the closed-form eigenvalues of C = FᵀF."""
    C = np.einsum("...ki,...kj->...ij", F, F)
    half_tr = 0.5 * (C[..., 0, 0] + C[..., 1, 1])
    det = C[..., 0, 0] * C[..., 1, 1] - C[..., 0, 1] ** 2
    root = np.sqrt(np.maximum(half_tr**2 - det, 0.0))
    return np.maximum(np.abs(0.5 * np.log(half_tr + root)), np.abs(0.5 * np.log(half_tr - root)))


def test_the_reference_measure_is_the_largest_principal_log_strain_whatever_the_rotation():
    from reference_fem.validity import max_log_strain

    rng = np.random.default_rng(3)
    F = np.eye(2) + 0.3 * rng.standard_normal((40, 3, 2, 2))
    F[F[..., 0, 0] * F[..., 1, 1] - F[..., 0, 1] * F[..., 1, 0] <= 0] = np.eye(2)
    value, k = max_log_strain(F)
    expected = _principal_log_strains_2x2(F).max(axis=1)
    assert value == pytest.approx(expected.max(), rel=1e-12) and k == int(np.argmax(expected))
    # a stretch of 3 along 30° in a rigid rotation: ln 3, whatever the rotation
    a, t = np.pi / 6, 1.1
    R = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    n = np.array([np.cos(a), np.sin(a)])
    U = np.eye(2) + 2.0 * np.outer(n, n)
    assert max_log_strain((R @ U)[None, None])[0] == pytest.approx(np.log(3.0), rel=1e-12)
    # plane stress: the out-of-plane stretch counts too
    assert max_log_strain(np.tile(np.eye(2), (2, 1, 1, 1)), lam3=np.array([[1.0], [0.3]])) == \
        (pytest.approx(-np.log(0.3), rel=1e-12), 1)


@pytest.fixture(scope="module")
def quick_mesh():
    from reference_fem import build_mesh

    return build_mesh(quick=True)


def test_the_reference_flags_a_push_beyond_its_material_laws_validity(quick_mesh):
    from reference_fem import solve_reference
    from reference_fem.problem import PadProblem
    from reference_fem.validity import STRAIN_LIMIT

    # node 1, the tables' most strained cell, at the paper's 10 mm and pushed on to 16 mm
    r = solve_reference(quick_mesh, [1], disp=[[10e-3], [16e-3]], keep_field=False, return_states=True)
    assert r.converged, r.message
    pb = PadProblem(quick_mesh, [1], "pad", "neo-hookean", "stress")
    for j in range(2):
        ev = pb.evaluate(r.states[j], tangent=False)
        fresh = max(_principal_log_strains_2x2(ev.F).max(), np.abs(np.log(ev.state.lam3)).max())
        assert r.max_strain[j] == pytest.approx(fresh, rel=1e-9)
    assert r.max_strain[0] < STRAIN_LIMIT < r.max_strain[1]
    assert not r.within_validity and "beyond the material law's validity" in r.strain_message()
    js = r.to_json()
    assert js["within_validity"] is False and js["max_log_strain"][1] == pytest.approx(r.max_strain[1])
    # the most strained point is at the front beam's root, by the clamp (x, y within 1 mm of the origin)
    assert np.all(np.abs(r.strain_at_m[1]) < 1e-3)


def test_the_compiled_measure_is_the_numpy_one_and_a_nan_is_named_not_passed(finger):
    fast = pytest.importorskip("corot.fast")
    from corot.validity import check_at, element_strains, section_factors

    rng = np.random.default_rng(7)
    q = rng.standard_normal((finger.n_elem, 3)) * [10.0, 1e-3, 1e-3]
    value, e = fast.max_strain(q, *section_factors(finger))
    eps = element_strains(finger, None, q)
    assert e == int(np.argmax(eps)) and value == pytest.approx(eps.max(), rel=1e-14)
    q[17, 2] = np.nan
    check = check_at(finger, *fast.max_strain(q, *section_factors(finger)))
    assert check.element == 17 and not check.ok and check.max_strain == np.inf
