"""Both models report their critical points in one record, geometry.critical.CriticalPoint, with one
sentence and one JSON layout; the reference's older pad layouts of critical points and snaps stay readable
(issue 29, item 5)."""

import json

import numpy as np
import pytest

import corot
import reference_fem.arclength
import reference_fem.continuation
from geometry.critical import CriticalPoint, Snap


def test_both_models_use_the_one_record():
    assert reference_fem.arclength.CriticalPoint is CriticalPoint
    assert reference_fem.continuation.PadCritical is CriticalPoint  # the old name, kept one release
    import corot.continuation

    assert corot.continuation.CriticalPoint is CriticalPoint


def test_the_beam_models_critical_points_round_trip_through_the_one_layout():
    # node 9 pushed 10 mm passes the tip's limit point (docs/snap.md): at least one critical point
    r = corot.sense(corot.Finger(), [9], [10e-3], controls=corot.PathControls(n_inc=2, backend="numpy"))
    assert r.converged and r.critical_points
    for cp in r.critical_points:
        d = json.loads(json.dumps(cp.to_json()))  # strict JSON
        back = CriticalPoint.from_json(d)
        assert back.kind == cp.kind and back.lam == cp.lam and back.n_negative == cp.n_negative
        assert np.array_equal(back.values, cp.values) and np.array_equal(back.reactions, cp.reactions)
        assert back.members == cp.members and back.where == cp.where
        # the reactions are the forces at the controlled DOF on the path there: F_int at the pushed node
        assert cp.reactions.shape == cp.values.shape == (1,)
        assert "limit point" in cp.describe() or "bifurcation" in cp.describe()


def test_the_older_pad_layouts_are_still_read():
    old_cp = {"kind": "limit", "disp_m": [0.009, 0.004], "force_N": [3.1, 1.2], "n_negative_before": 0,
              "n_negative_after": 1, "where": "crossbeam 1"}
    cp = CriticalPoint.from_json(old_cp)
    assert cp.disp_m == (0.009, 0.004) and cp.force_N == (3.1, 1.2) and cp.n_negative == (0, 1)
    assert cp.where == "crossbeam 1" and np.isnan(cp.lam)
    old_snap = {"from_disp_m": [0.009], "to_disp_m": [0.0095], "force_before_N": [3.2], "force_after_N": [1.1],
                "drop_N": [2.1]}
    sn = Snap.from_json(old_snap)
    assert sn.force_drop == pytest.approx([2.1]) and sn.displacement_to == pytest.approx([0.0095])
    again = Snap.from_json(json.loads(json.dumps(sn.to_json())))  # the one layout written now
    assert set(sn.to_json()) == {"displacement_from", "displacement_to", "reactions_before", "reactions_after",
                                 "force_drop"}
    assert np.array_equal(again.reactions_after, sn.reactions_after)


def test_a_bad_kind_is_refused():
    with pytest.raises(ValueError, match="kind"):
        CriticalPoint("cusp", 0.5, [1e-3], [1.0], (0, 1))
