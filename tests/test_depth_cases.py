"""One training cell of the depth dataset regenerated on a coarse mesh, against what any depth law must obey:
the 3D finger lies strictly between plane stress and plane strain, and a shallow finger tends to plane stress."""

import numpy as np
import pytest

from validation.studies.depth_cases import (
    DepthCase,
    MeshSpec3D,
    coarse_cell,
    load_dataset,
)


def _cell(b):
    rec = coarse_cell(b=b, node=5, disp=2e-3)  # one element through the 1 mm walls, one layer over b/2
    f = {k: np.asarray(rec[k]["forces_N"])[0, 0] for k in ("3d", "stress", "strain")}
    assert rec["3d"]["converged"] and rec["3d"]["stable"] is True, rec["3d"]["message"]
    return f, rec


@pytest.fixture(scope="module")
def cells():
    return {b: _cell(b) for b in (2e-3, 20e-3)}


def test_3d_force_lies_strictly_between_plane_stress_and_plane_strain(cells):
    for b, (f, rec) in cells.items():
        # the depth's contraction is partly suppressed by the clamp and the pads over the whole depth
        assert f["stress"] < f["3d"] < f["strain"], (b, f)
        assert rec["mesh"]["n_dof_3d"] == 3 * 3 * rec["mesh"]["n_dof_2d"] // 2  # 3 node planes, 3 components


def test_shallow_finger_tends_to_plane_stress(cells):
    share = {b: (f["3d"] - f["stress"]) / (f["strain"] - f["stress"]) for b, (f, _) in cells.items()}
    # the plane-strain share of the answer grows with the depth, and a finger as deep as twice
    # its walls (b = 2 mm, h = 1 mm) is nearer plane stress than plane strain
    assert share[2e-3] < share[20e-3]
    assert share[2e-3] < 0.5


def test_bad_case_input_names_the_field():
    with pytest.raises(ValueError, match="disps_m"):
        DepthCase("x", "training", (), (5,), (2e-3, 1e-3))
    with pytest.raises(ValueError, match="set"):
        DepthCase("x", "fit", (), (5,), (2e-3,))
    with pytest.raises(ValueError, match="n_layer"):
        MeshSpec3D(n_layer=0)
    with pytest.raises(ValueError, match="b must be a positive depth in m"):
        coarse_cell(b=-1.0)


def test_dataset_file_loads_and_every_case_says_why_it_has_no_numbers():
    data = load_dataset()
    assert data["cases"]
    for rec in data["cases"]:
        for kind in ("3d", "stress", "strain"):
            r = rec[kind]
            assert (r["forces_N"] is None) == bool(r["reason"]), (rec["label"], kind)
            if r["forces_N"] is not None:
                assert np.asarray(r["forces_N"]).shape == (len(rec["disps_m"]), len(rec["nodes"]))
