"""Properties of the beam model over random valid designs, beam models and loads (Hypothesis).

For every design Hypothesis draws (inside the ranges below, each checked by
``FinRayDesign`` itself) and moderate pushes of one or two contact nodes:

- a converged result holds no NaN or infinity (forces, displacements, path);
- exact displacement control reaches its prescription to round-off;
- the compiled (numba) and numpy backends agree;
- ``push`` of the forces ``sense`` found puts the nodes back where ``sense`` pushed them, where
  the forces rose all along the sense path (see the test).

These are claims of internal consistency that hold whatever the design is:
the exact method imposes the displacements as Dirichlet values, the two
backends run the same Newton iterations, and force control and
displacement control solve the same equilibrium equations. Pushes stay at
most 4 mm (a tenth of the default finger's width), below the tip's
buckling at 9 mm, so that every draw has a connected path; a draw that
still does not converge must say why (a message, exit 1 on the CLI), which
is asserted instead of the properties.

Found on the way (open questions for the beam model): where a force limit lies on the
path, ``push`` from the unloaded finger reaches another equilibrium under the same forces (node 1
of a 62.5 mm, 9-crossbeam finger at 3.9 mm: 3.69 mm with 10 increments, 3.906 mm with 50), and on
a finger with descending crossbeams (alpha = -0.125, h_cross = 0.8 mm) ``sense`` of node 1 at
0.5 mm gives 0.568 N with 10 increments and 0.513 N with 50, both "converged".

The runs are derandomised (the same examples every run) so that CI is
reproducible; ``--hypothesis-seed`` or removing ``derandomize`` explores
further.
"""

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, assume, event, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from corot import ModelError, contact_dofs, from_design, push, sense  # noqa: E402
from corot import PathControls  # noqa: E402
from geometry import DesignError, FinRayDesign  # noqa: E402

# Newton's relative tolerance for the property runs (the default 1e-3 is a control-loop setting):
# at 1e-10 the equilibrium error of a force is ~1e-10 of the largest internal force
TOL = 1e-10

SETTINGS = settings(max_examples=100, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])

mm = 1e-3


@st.composite
def designs(draw):
    kw = dict(
        width=draw(st.floats(30 * mm, 50 * mm)),
        height=draw(st.floats(60 * mm, 100 * mm)),
        n_crossbeams=draw(st.integers(3, 9)),
        b=draw(st.floats(10 * mm, 30 * mm)),
        h_front=draw(st.floats(0.8 * mm, 1.5 * mm)),
        h_back=draw(st.floats(0.8 * mm, 1.5 * mm)),
        h_cross=draw(st.floats(0.8 * mm, 1.5 * mm)),
        E=draw(st.floats(1e7, 5e7)),
        nu=draw(st.floats(0.3, 0.45)),
        R_node=draw(st.floats(0.4 * mm, 0.9 * mm)),
        alpha=draw(st.floats(-0.2, 0.2)),
    )
    try:
        return FinRayDesign(**kw)
    except DesignError:  # e.g. joints that do not fit between crossbeams: not a valid design
        assume(False)


@st.composite
def cases(draw):
    design = draw(designs())
    model = dict(mesh=draw(st.sampled_from(["sparse", 2, 3])),
                 length_model=draw(st.sampled_from(["rigid", "none"])),
                 shear=draw(st.booleans()),
                 axial=draw(st.sampled_from(["linear", "neo-hookean"])),
                 contact_point=draw(st.sampled_from(["centre", "face"])))
    labels = draw(st.lists(st.integers(1, design.n_crossbeams), min_size=1, max_size=2, unique=True))
    disp = [draw(st.floats(0.5 * mm, 4 * mm)) for _ in labels]
    return design, model, sorted(labels), np.array(disp)


def _noise_floor(model) -> float:
    """Round-off of a force [N]: ε·EA (axial) or ε·4EI/L0² (bending) per element, in quadrature over the
    elements, with a factor 16 of headroom (the same bound as tests/test_fast_backend.py)."""
    L0 = np.hypot(*(model.X[model.conn[:, 1]] - model.X[model.conn[:, 0]]).T)
    stiffness = max(float(np.max(model.EA)), float(np.max(4.0 * model.EI / L0**2)))
    return 16.0 * np.finfo(float).eps * np.sqrt(model.n_elem) * stiffness


def _model(design, opts):
    try:
        return from_design(design, **opts)
    except ModelError:  # e.g. rigid end zones longer than the elements of a fine mesh: refused with the reason
        assume(False)


def _rises(model, res) -> bool:
    """Every contact force rises strictly along the sense path (no force limit passed on the way)."""
    F = res.solve.path_F[:, contact_dofs(model, res.labels)[:, 0]]
    return bool(np.all(np.diff(F, axis=0) > 0))


def _finite(res) -> bool:
    s = res.solve
    return all(np.all(np.isfinite(a)) for a in (res.forces_N, s.u, s.F_ext, s.path_u, s.path_F))


@SETTINGS
@given(cases())
def test_sense_is_finite_exact_and_closes_its_round_trip(case):
    design, opts, labels, disp = case
    model = _model(design, opts)
    res = sense(model, labels, disp, controls=PathControls.of(n_inc=2, tol=TOL, backend="numpy"))
    event("converged" if res.converged else "not converged")
    DRAWS["sense"].append(bool(res.converged))
    if not res.converged:
        assert res.message  # never a silent failure
        return
    assert _finite(res)
    # exact control: the prescribed values are imposed as Dirichlet values, hit to round-off
    np.testing.assert_allclose(res.achieved_m, disp, rtol=0, atol=1e-12 * float(np.abs(disp).max()))
    # push starts from the unloaded finger: it returns to the state of sense only if that state is the
    # one the force path reaches first, i.e. if the forces rose all along the sense path (no force limit
    # passed, so no other equilibrium under the same forces lies on the connected path before it)
    rises = _rises(model, res)
    event("round trip" if rises else "a force limit on the path")
    assume(rises)
    back = push(model, labels, res.forces_N, controls=PathControls.of(tol=TOL, backend="numpy"))
    if not back.converged:
        # rising forces rule out a limit point, not a bifurcation of the force-controlled path: a member
        # that buckles in a mode orthogonal to the load (which displacement control of the contacts
        # passes) stops force control at the singular point, and push must say so by name
        assert "bifurcation" in back.message, back.message
        event("a bifurcation under force control")
        return
    assert np.all(np.isfinite(back.displacements_m))
    # the same equilibrium from the other side: the displacements agree to the Newton tolerance
    # amplified by the condition of the contact stiffness; 1e-6 relative leaves a factor 1e4 to TOL
    np.testing.assert_allclose(back.displacements_m[:, 0], disp, rtol=1e-6)


#: converged or not, per draw of the round-trip property (read by the test that bounds the failures)
DRAWS = {"sense": []}
#: at most this fraction of the draws may end unconverged (with a message): pushes of at most 4 mm on
#: valid designs should nearly always converge, so a solver that fails every draw with a message fails here
MAX_FAILED_FRACTION = 0.05


def test_few_draws_fail_to_converge():
    """A solver that gives up on every draw (with a message) passes the property above: bound how often."""
    draws = DRAWS["sense"]
    if not draws:
        pytest.skip("the property test did not run in this process (it runs first in this file)")
    failed = draws.count(False) / len(draws)
    assert len(draws) >= 50 and failed <= MAX_FAILED_FRACTION, (len(draws), failed)


@SETTINGS
@given(cases())
def test_numba_and_numpy_backends_agree(case):
    pytest.importorskip("numba")
    design, opts, labels, disp = case
    model = _model(design, opts)
    a = sense(model, labels, disp, controls=PathControls.of(n_inc=2, tol=TOL, backend="numba"))
    b = sense(model, labels, disp, controls=PathControls.of(n_inc=2, tol=TOL, backend="numpy"))
    assert a.converged == b.converged and a.message == b.message
    if not a.converged:
        return
    assert _finite(a) and _finite(b)
    # the same Newton iterations; they differ by the round-off of the linear solves, amplified by the
    # condition of the tangent (tests/test_fast_backend.py: 1e-10 relative plus the force noise floor)
    np.testing.assert_allclose(a.forces_N, b.forces_N, rtol=1e-10, atol=_noise_floor(model))
    np.testing.assert_allclose(a.solve.u, b.solve.u, rtol=0, atol=1e-10 * float(np.abs(b.solve.u).max()))
