"""The branch guard: large increments land where small ones do, or say that the path ends.

Reference: the same case in 50 increments (0.2 mm steps), where Newton
follows the connected path. Past a bifurcation (the tip's at 9.06 mm, 7+8+9
at 8.28 mm, 8+9 at 8.10 mm) the path ends and the solve must say so
whatever the step; below, every increment count must give the same force.
"""

import numpy as np
import pytest

from corot import from_design, sense
from corot import PathControls
from geometry import FinRayDesign

CASES = [([1], [10e-3]), ([5], [10e-3]), ([9], [9e-3]), ([9], [10e-3]), ([7, 8, 9], [10e-3] * 3),
         ([8, 9], [10e-3] * 2), ([1, 2], [10e-3, 6e-3]), ([1, 2, 3], [10e-3] * 3), ([2, 5, 8], [2e-3, 6e-3, 10e-3])]


@pytest.fixture(scope="module")
def model():
    return from_design(FinRayDesign())


@pytest.mark.filterwarnings("ignore")
@pytest.mark.parametrize("labels, disp", CASES)
def test_large_increments_agree_with_small_ones(model, labels, disp):
    ref = sense(model, labels, disp, controls=PathControls.of(n_inc=50))
    for n_inc in (1, 2, 3, 5, 10):
        r = sense(model, labels, disp, controls=PathControls.of(n_inc=n_inc))
        assert r.converged == ref.converged, (n_inc, r.message)
        if ref.converged:
            # both converged to round-off on the same path: the same force far below its size
            np.testing.assert_allclose(r.forces_N, ref.forces_N, rtol=1e-9, atol=1e-12)
        else:
            assert "singular" in r.message or "bifurcation" in r.message or "limit point" in r.message
