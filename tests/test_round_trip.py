"""sense -> push -> sense returns what it started from, on the packaged default model.

Force control (push) is an independent solve of the same equations: it
knows nothing of the displacement-control path that produced the forces.
With answers converged to round-off, the displacements come back to 1e-9 m
and the forces to 1e-9 relative, on every contact point and both contact
modes (sliding: only ux prescribed; sticking: uy held too, the tangential
force pushed back with the normal one).
"""

import warnings

import numpy as np
import pytest

from corot import ToleranceWarning, from_design, push, sense
from corot.path import noise_floor as _noise_floor
from corot import PathControls
from geometry import FinRayDesign

D = 6e-3  # below every contact point's force limit (the tip's is at 9.07 mm), so force control returns D


@pytest.fixture(scope="module")
def default_model():
    return from_design(FinRayDesign())


@pytest.fixture(scope="module")
def centre_model():
    return from_design(FinRayDesign(), contact_point="centre")


def _round_trip(model, label, contact):
    s = sense(model, [label], [D], contact=contact)
    assert s.converged, s.message
    p = push(model, [label], s.forces_N, tangential=s.tangential_N if contact == "sticking" else None)
    assert p.converged, p.message
    ux, uy = p.displacements_m[0]
    assert abs(ux - D) < 1e-9  # m: the displacement comes back
    if contact == "sticking":
        assert abs(uy) < 1e-9  # m: uy was held at its start value, 0
    back = sense(model, [label], [ux], contact=contact)
    assert back.converged, back.message
    assert abs(back.forces_N[0] - s.forces_N[0]) <= 1e-9 * abs(s.forces_N[0])  # relative force
    if contact == "sticking":
        assert abs(back.tangential_N[0] - s.tangential_N[0]) <= 1e-9 * abs(s.forces_N[0])


@pytest.mark.parametrize("contact", ["sliding", "sticking"])
@pytest.mark.parametrize("label", range(1, 10))
def test_sense_push_sense_round_trip_on_the_default_model(default_model, label, contact):
    _round_trip(default_model, label, contact)


@pytest.mark.parametrize("contact", ["sliding", "sticking"])
@pytest.mark.parametrize("label", [1, 5, 9])
def test_round_trip_with_centre_line_contact(centre_model, label, contact):
    _round_trip(centre_model, label, contact)


def test_an_atol_below_the_round_off_floor_is_clamped_with_a_warning(default_model):
    floor = _noise_floor(default_model)
    with pytest.warns(ToleranceWarning, match="round-off floor"):
        s = sense(default_model, [3, 4], [D, D], controls=PathControls.of(n_inc=2, atol=1e-3 * floor))
    ref = sense(default_model, [3, 4], [D, D])
    # clamped: the same increments as the default (no cut-backs paid for an unreachable residual)
    assert s.solve.n_inc == ref.solve.n_inc and np.array_equal(s.solve.n_iter, ref.solve.n_iter)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sense(default_model, [3, 4], [D, D], controls=PathControls.of(n_inc=2, atol=2 * floor))  # above the floor: no warning
