"""The compiled (numba) path of corot.solve_path agrees with the numpy path.

The numpy path (corot/element.py, LAPACK pbtrf and gbsv) is the independent
solution here: the compiled kernel re-implements the element formulas, the
banded Cholesky and the banded LU, so agreement on forces, displacements and iteration counts checks both
the transcription and the reporting around it.
"""

import numpy as np
import pytest

pytest.importorskip("numba")

from conftest import cantilever  # noqa: E402
from corot import ModelError, from_design, sense, solve_path  # noqa: E402
from corot import Loading, PathControls  # noqa: E402
from geometry import FinRayDesign  # noqa: E402

# both backends run the same Newton iterations; they differ only by the
# round-off of the linear solves, amplified by the condition of the tangent
RTOL = 1e-10


def _noise_floor(model) -> float:
    """Round-off of a force [N]: about ε·EA (axial) or ε·4EI/L0² (bending) per element, summed in
    quadrature over the elements, with a factor 16 of headroom (corot.control module docstring)."""
    L0 = np.hypot(*(model.X[model.conn[:, 1]] - model.X[model.conn[:, 0]]).T)
    stiffness = max(float(np.max(model.EA)), float(np.max(4.0 * model.EI / L0**2)))
    return 16.0 * np.finfo(float).eps * np.sqrt(model.n_elem) * stiffness


@pytest.fixture(scope="module")
def finger():
    return from_design(FinRayDesign(), mesh="dense", length_model="rigid", mu=0.387, shear=True, axial="linear",
                       contact_point="centre")


def _predictor_round_off(model, res, n) -> float:
    """ε·cond(K_ff)·‖K_ff‖₂·‖Δu_f‖ [N] at the start of increment ``n`` of ``res`` (see ``_agree``)."""
    from corot.assembly import assemble_sparse, evaluate

    free = ~model.fixed
    free[res.controlled] = False
    K = assemble_sparse(model, evaluate(model, res.path_u[n]).K_t).toarray()[np.ix_(free, free)]
    s = np.linalg.svd(K, compute_uv=False)
    du = np.linalg.norm((res.path_u[n + 1] - res.path_u[n])[free])
    return float(np.finfo(float).eps * (s[0] / s[-1]) * s[0] * du)


def _agree(a, b, model):
    assert a.converged and b.converged
    assert a.message == b.message
    assert a.n_inc == b.n_inc and a.lam == b.lam
    np.testing.assert_array_equal(a.n_iter, b.n_iter)
    np.testing.assert_array_equal(a.path_lam, b.path_lam)
    # forces carry the round-off of the element forces, about ε·EA per element,
    # whatever their size (corot.control module docstring): the noise floor is added
    floor = _noise_floor(model)
    for name in ("u", "F_ext", "path_u", "path_F"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape
        atol = floor if name.endswith("F") or name == "F_ext" else 0.0
        assert np.max(np.abs(x - y)) <= RTOL * np.max(np.abs(y)) + atol, name
    for n, (ra, rb) in enumerate(zip(a.residual_norms, b.residual_norms)):
        assert len(ra) == len(rb)
        # the first norm of an increment is the residual after the predictor, F - F_int(u_pred), which
        # cancels element forces of order EA·|u|: it carries the difference of the two predictors, solved
        # with two Cholesky implementations (corot.fast's, LAPACK pbtrf). The forward error of such a
        # solve is at most about ε·cond(K_ff)·|Δu| and the residual moves by ‖K_ff‖ times that
        # (Higham, Accuracy and Stability, Thm. 10.4): the bound, computed here at the increment's start;
        # the later norms only lie below the convergence threshold they passed
        np.testing.assert_allclose(ra[0], rb[0], rtol=0, atol=_predictor_round_off(model, a, n))
    np.testing.assert_array_equal(a.controlled, b.controlled)
    assert a.method == b.method


def _both(fn, **kw):
    """``fn(controls)`` on each backend, the controls the flat names ``kw`` (:meth:`corot.PathControls.of`)."""
    return fn(PathControls.of(backend="numba", **kw)), fn(PathControls.of(backend="numpy", **kw))


@pytest.mark.parametrize(
    "labels, disp, contact",
    [([5], [10e-3], "sliding"), ([2, 5, 8], [2e-3, 6e-3, 10e-3], "sliding"), ([3, 7], [4e-3, 8e-3], "sticking")],
)
def test_sense_backends_agree(finger, labels, disp, contact):
    a, b = _both(lambda c: sense(finger, labels, disp, contact=contact, controls=c), n_inc=2)
    _agree(a.solve, b.solve, finger)
    np.testing.assert_allclose(a.forces_N, b.forces_N, rtol=RTOL, atol=_noise_floor(finger))
    np.testing.assert_allclose(a.tangential_N, b.tangential_N, rtol=RTOL, atol=_noise_floor(finger))


def test_neo_hookean_axial_law_backends_agree():
    # node 1 at 10 mm stretches the base segment by a quarter, where the two axial laws differ
    nh = from_design(FinRayDesign(), mesh="dense", length_model="rigid", mu=0.387, shear=True, axial="neo-hookean",
                     contact_point="centre")
    a, b = (sense(nh, (1, 2), (0.01, 0.006), controls=PathControls.of(n_inc=2, backend=be)) for be in ("numba", "numpy"))
    _agree(a.solve, b.solve, nh)


def test_warm_start_backends_agree(finger):
    start = sense(finger, [5], [6e-3], controls=PathControls.of(n_inc=2, backend="numpy"))
    a, b = _both(lambda c: sense(finger, [5], [6.3e-3], start=start, controls=c), n_inc=1)
    _agree(a.solve, b.solve, finger)


def test_force_control_backends_agree(finger):
    from corot import contact_dofs

    F = np.zeros(finger.n_dof)
    F[contact_dofs(finger, [4, 6])[:, 0]] = [0.5, 0.8]
    a, b = _both(lambda c: solve_path(finger, Loading.of(finger, loads=F), c), n_inc=5)
    _agree(a, b, finger)
    assert a.method == "force"


@pytest.mark.parametrize("kGA", [None, 50.0])
def test_cantilever_frame_backends_agree(kGA):
    model = cantilever(n_elem=12, EI=1.0, kGA=kGA, angle=0.3)
    F = np.zeros(model.n_dof)
    F[-2] = 2.0  # a large tip load: rotations of order 0.5 rad
    F[-1] = 0.3
    _agree(*_both(lambda c: solve_path(model, Loading.of(model, loads=F), c), n_inc=8), model)
    c = [model.n_dof - 2]  # tip deflection prescribed
    _agree(*_both(lambda o: solve_path(model, Loading.of(model, controlled=c, values=[0.4]), o), n_inc=6), model)


def test_non_convergence_is_reported_by_both(finger):
    # one increment of 60 mm with two corrector iterations and no cut-back cannot converge
    # (the increments alone: continuation=False; past them both backends run the same numpy continuation)
    a, b = _both(lambda c: sense(finger, [5], [60e-3], controls=c), n_inc=1, max_iter=2, max_cutbacks=0,
              continuation=False)
    assert not a.converged and not b.converged
    assert a.message == b.message
    assert a.solve.n_inc == b.solve.n_inc == 0


def test_cut_back_path_is_the_numpy_one(finger):
    a, b = _both(lambda c: sense(finger, [5], [20e-3], controls=c), n_inc=1, max_iter=3)
    assert a.message == b.message and a.solve.n_inc == b.solve.n_inc
    np.testing.assert_array_equal(a.solve.path_lam, b.solve.path_lam)


def test_backend_switch(finger, monkeypatch):
    with pytest.raises(ModelError, match="backend"):
        sense(finger, [5], [1e-3], controls=PathControls.of(n_inc=2, backend="fortran"))
    monkeypatch.setenv("FINRAY_BACKEND", "numpy")
    a = sense(finger, [5], [1e-3])
    b = sense(finger, [5], [1e-3], controls=PathControls.of(n_inc=2, backend="numba"))
    _agree(a.solve, b.solve, finger)
