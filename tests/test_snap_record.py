"""One snap record for both models (geometry.critical.Snap): its drop, its two JSON layouts, its users."""

import numpy as np
import pytest

from geometry.critical import Snap


def test_drop_is_before_minus_after():
    s = Snap([9e-3, 8e-3], [9e-3, 8e-3], [3.25, 1.5], [1.25, 0.5])
    np.testing.assert_array_equal(s.force_drop, [2.0, 1.0])  # 3.25 - 1.25, 1.5 - 0.5: exact in binary


def test_json_round_trip_and_the_reference_layout_read_alike():
    s = Snap([9.0124e-3], [9.5e-3], [3.2601], [1.2657], lam_from=0.9, lam_to=0.95, controlled=np.array([27]))
    back = Snap.from_json(s.to_json())
    for name in ("displacement_from", "displacement_to", "reactions_before", "reactions_after"):
        np.testing.assert_array_equal(getattr(back, name), getattr(s, name))
    pad = Snap.from_json({"from_disp_m": [9.0124e-3], "to_disp_m": [9.5e-3], "force_before_N": [3.2601],
                          "force_after_N": [1.2657], "drop_N": [1.9944]})
    assert pad.to_json() == back.to_json()


def test_the_beam_models_snap_is_the_shared_record():
    from corot import from_design, sense
    from geometry import FinRayDesign

    r = sense(from_design(FinRayDesign()), [9], [10e-3])  # the tip case past its snap (docs/snap.md)
    assert isinstance(r.snap, Snap)
    assert 8e-3 < r.snap.displacement_from[0] < 10e-3 and r.snap.force_drop[0] > 0
    assert r.snap.lam_from == pytest.approx(r.snap.displacement_from[0] / 10e-3, rel=1e-9)
