"""The marker way on a grasp (issue #24, deliverable 3, second way): a rigid cylinder r = 15 mm pressed 4 mm into
the reference finger at node 4, frictionless, quick mesh; 24 side-face markers placed by the estimator's
covariance see the reference displacement with σ = 0.05 mm noise for 10 frames.

Tolerance: the issue's target itself, "total normal force within 3 % RMS over 10 noisy frames, resultant height
within 1 mm", applied to the one waypoint (RMS over its 10 frames <= 3 %; every frame's height within 1 mm). The
truth is the continuum reference's resultant (an independent solution: penalty + Uzawa contact on the P2 solid),
not the beam model's."""

from types import SimpleNamespace

import numpy as np
import pytest

from corot.markers import MarkerSet
from corot.spec import DEFAULT
from geometry import FinRayDesign
from validation.studies.grasp import GraspCase, evaluate_markers, write_table
from validation.studies.grasp_markers import _score, marker_rows, wants_markers


@pytest.fixture(scope="module")
def marker_record(tmp_path_factory):
    design = FinRayDesign()
    case = GraspCase("cylinder", 15e-3, 4 * design.crossbeam_spacing, (4e-3,), 0.0, quick=True)
    return design, evaluate_markers(design, case, cache_dir=tmp_path_factory.mktemp("grasp-markers-cache"))


def test_markers_total_normal_force_within_3_percent_rms(marker_record):
    _, rec = marker_record
    assert rec["converged"], rec["message"]
    m = rec["markers"][0]
    assert m["frames_ok"] == m["frames"] == 10, m.get("failed")
    assert m["normal_rms"] <= 0.03  # issue #24: total normal force within 3 % RMS over 10 noisy frames
    assert m["height_mm_max"] <= 1.0  # issue #24: resultant height within 1 mm
    assert m["n_contacts"] == [1]  # one cylinder, a patch narrower than the pitch: one contact


def test_marker_columns_in_the_table(marker_record, tmp_path):
    design, rec = marker_record
    md = write_table([rec], tmp_path, 0.0, design.crossbeam_spacing).read_text()
    table = [ln for ln in md.splitlines() if ln.startswith("|")]
    assert len({ln.count("|") for ln in table}) == 1  # every row has the header's columns
    assert "markers (24, σ = 0.05 mm)" in table[0]
    assert "Markers (24, σ = 0.05 mm, 10 frames)" in md


def test_record_sampled_elsewhere_is_refused(marker_record):
    design, rec = marker_record
    other = MarkerSet(member=("front",) * 3, s_m=np.array([0.02, 0.04, 0.06]), offset_m=np.zeros(3),
                      disp_m=np.zeros((3, 2)), sigma_m=np.full((3, 2), 0.05e-3))
    with pytest.raises(ValueError, match="other points"):
        marker_rows(DEFAULT.build(design), design, other, rec)


def test_scores_by_hand():
    """Two estimated contacts 0.3 N at 40 mm and 0.2 N at 60 mm, T = 0.02 and 0.01 N, against a resultant of
    (0.5, 0.05) N acting at 48 mm: normal error 0, height error 0, tangential error (0.03 − 0.05) / 0.5."""
    e = SimpleNamespace(forces_N=np.array([0.3, 0.2]), heights_m=np.array([0.04, 0.06]),
                        tangential_N=np.array([0.02, 0.01]), n_contacts=2)
    s = _score(e, np.array([0.5, 0.05]), 0.048)
    assert s["normal"] == pytest.approx(0.0, abs=1e-12)
    assert s["height_mm"] == pytest.approx(0.0, abs=1e-9)
    assert s["tangential"] == pytest.approx(-0.04)


def test_marker_cases_are_the_targets_cases():
    p = FinRayDesign().crossbeam_spacing
    cyl = {"shape": "cylinder", "radius_m": 15e-3}
    assert wants_markers({**cyl, "mu_f": 0.0, "height_m": 3.5 * p}, p)
    assert not wants_markers({**cyl, "mu_f": 0.0, "height_m": 8 * p}, p)
    assert wants_markers({**cyl, "mu_f": 0.5, "height_m": 8 * p}, p)
    assert not wants_markers({**cyl, "mu_f": 0.3, "height_m": 4 * p}, p)
    assert not wants_markers({"shape": "cylinder", "radius_m": 5e-3, "mu_f": 0.0, "height_m": 4 * p}, p)
