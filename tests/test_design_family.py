"""The design family: its file, the packaged model fitted on it, and the CI gate on held-out designs.

The gate runs the continuum reference cold (no cache) on the quick mesh for two held-out designs and
checks the packaged beam model's force errors against it; ``finray designs --out DIR`` runs the whole
family on the default mesh (docs/accuracy.md, "Accuracy on a new design").
"""

import json
import math
from importlib import resources

import numpy as np
import pytest

from corot.spec import DEFAULT, load_spec
from validation.cases import CaseError, Row
from validation.cli import main
from validation.family import design_cases, load_family
from validation.fit.joint_fit import DesignTarget, fitting_cells
from validation.records import ReferenceOutcome

#: Held-out designs of the CI gate: a joint geometry unlike the default's (crossbeams 1.5 mm) and another
#: crossbeam count and node radius, each a few seconds per reference path on the quick mesh.
GATE_DESIGNS = "h03-cross-1.5,h05-n7-radius-0.6"


def test_the_family_spans_the_design_space_and_is_split_before_the_fit():
    fam = load_family()
    assert len(fam.designs) >= 16
    train, held = fam.split("training"), fam.split("held-out")
    assert len(train) >= 8 and len(held) >= 6
    d = [f.design for f in fam.designs]
    for field in ("h_front", "h_back", "h_cross"):
        values = [getattr(x, field) for x in d]
        assert min(values) == pytest.approx(0.5e-3) and max(values) == pytest.approx(2e-3), field
    assert min(x.R_node for x in d) == pytest.approx(0.5e-3) and max(x.R_node for x in d) == pytest.approx(1.25e-3)
    assert {x.n_crossbeams for x in d} >= {5, 12}
    assert len({x.alpha for x in d}) >= 3 and len({x.height for x in d}) >= 3 and len({x.width for x in d}) >= 3


def test_the_packaged_model_is_the_family_fit():
    data = json.loads(resources.files("validation").joinpath("data/joint_rule.json").read_text())
    fitted = data["model"]
    assert {k: getattr(DEFAULT, k) for k in fitted} == fitted
    assert DEFAULT.joints == "solid" and data["plane"] == "depth" == DEFAULT.plane
    # fitted on the training designs only
    assert set(data["solid"]["designs"]) == {f.id for f in load_family().split("training")}


def test_cases_cover_interior_nodes_pairs_and_triples():
    fam = load_family()
    t = design_cases(fam.get("t06-n12").design)
    names = [r.name for r in t.rows]
    assert names == ["2", "4", "6", "9", "11", "6+7", "2+6+11"]
    assert t.rows[0].columns[-1] == (pytest.approx(10e-3),)  # 25 % of the 40 mm width


def test_the_fit_leaves_out_the_cells_past_the_references_snap():
    # a single node whose reference path snaps at 9.9 mm and a pair that snaps with its first pad at 7 mm:
    # the fit keeps the columns before each snap and drops the ones at or past it
    columns = [(2e-3 * k,) for k in range(1, 6)]
    single = Row("II", "single", (8,), tuple(columns), False)
    pair = Row("III", "pair", (5, 6), tuple((d, d) for (d,) in columns), False)
    F1, F2 = np.arange(1.0, 6.0)[:, None], np.arange(1.0, 11.0).reshape(5, 2)

    def outcome(F, snap_at):
        return ReferenceOutcome(forces_N=F, displacements_m=np.zeros_like(F), converged=True, message="",
                                snaps=({"from_disp_m": snap_at, "to_disp_m": snap_at, "force_before_N": [0.0],
                                        "force_after_N": [0.0], "drop_N": [0.0]},))

    target = DesignTarget(id="x", split="training", design=None, rows=(single, pair), F_ref=(F1, F2),
                          outcomes=(outcome(F1, [9.9e-3]), outcome(F2, [7e-3, 7e-3])))
    (fit,) = fitting_cells([target], columns=(1, 4), single_only=False)
    assert fit.F_ref[0][:, 0].tolist()[0] == 2.0 and np.isnan(fit.F_ref[0][1, 0])  # 4 mm kept, 10 mm dropped
    assert fit.F_ref[1][0].tolist() == [3.0, 4.0] and np.isnan(fit.F_ref[1][1]).all()  # 4 mm kept, 10 mm dropped
    (one,) = fitting_cells([target], columns=(0, 3))
    assert one.F_ref[0][:, 0].tolist() == [1.0, 4.0]  # 2 and 8 mm lie before the single node's snap
    assert target.F_ref[0][4, 0] == 5.0  # the target itself is unchanged


@pytest.mark.parametrize("text, word", [
    ('{"designs": [{"id": "a", "split": "test", "changes": {}}]}', "split"),
    ('{"designs": [{"id": "a", "changes": {"h_cros": 1e-3}}]}', "h_cros"),
    ('{"designs": [{"id": "a", "changes": {"R_node": 5e-3}}]}', "R_node"),
    ('{"designs": [{"id": "a"}, {"id": "a"}]}', "distinct"),
    ('{"designs": []}', "designs"),
])
def test_a_bad_design_file_is_named(tmp_path, text, word):
    path = tmp_path / "mine.json"
    path.write_text(text)
    with pytest.raises(CaseError) as info:
        load_family(path)
    assert word in str(info.value) and "mine.json" in str(info.value)
    assert len(str(info.value).splitlines()) == 1


def test_a_model_file_drives_the_cli(tmp_path, capsys):
    path = tmp_path / "model.json"
    path.write_text(json.dumps({**DEFAULT.replace(zone_factor=DEFAULT.zone_factor * 0.9).to_dict(),
                                "calibration": {"note": "scores and metadata are ignored"}}))
    assert load_spec(path).zone_factor == pytest.approx(DEFAULT.zone_factor * 0.9)
    assert main(["sense", "--node", "5", "--disp", "6mm", "--json"]) == 0
    f_default = json.loads(capsys.readouterr().out)["forces_N"][0]
    assert main(["sense", "--node", "5", "--disp", "6mm", "--json", "--model", str(path)]) == 0
    f_model = json.loads(capsys.readouterr().out)["forces_N"][0]
    assert f_model < f_default  # shorter rigid zones: a softer finger
    assert main(["sense", "--node", "5", "--disp", "6mm", "--model", str(tmp_path / "none.json")]) == 2


def test_held_out_gate_on_the_quick_mesh(tmp_path, capsys):
    # cold: a fresh cache, the reference solved here (about 20 s). Two held-out designs, force errors of
    # the packaged model (no refit), held to the targets set on the default mesh (mean 1 %, max 2 % per
    # design): the quick mesh's single-node forces lie 0.4-0.8 % above the default mesh's on these two
    # designs, and their errors against it were 0.44/0.86 % and 0.15/0.43 % when this gate was set
    assert main(["designs", "--out", str(tmp_path / "out"), "--quick", "--only", GATE_DESIGNS, "--no-e",
                 "--cache", str(tmp_path / "cache"), "--no-progress", "--jobs", "2"]) == 0
    data = json.loads((tmp_path / "out" / "summary.json").read_text())
    for s in data["designs"]:
        assert s["split"] == "held-out"
        assert s["n_available"] == s["n_cells"], s["design"]
        assert s["mean_force_new"] <= 1.0, s
        assert s["max_force_new"] <= 2.0, s


def test_a_cell_between_the_two_models_snaps_is_na_in_the_report_not_a_force_error():
    # the reference's path snaps at 9.9 mm and the new beam model's does not before 10 mm (its fold lies a
    # little farther): at 10 mm the two forces lie on different branches, 70 % apart, and compare nothing;
    # the old model has snapped there too, so its cell stays
    from validation.report.family import cells_of

    columns = tuple((2e-3 * k,) for k in range(1, 6))
    row = Row("II", "single", (8,), columns, False)
    F_ref = np.array([[1.0], [2.0], [3.0], [4.0], [1.5]])
    outcome = ReferenceOutcome(forces_N=F_ref, displacements_m=np.zeros_like(F_ref), converged=True, message="",
                               snaps=({"from_disp_m": [9.9e-3], "to_disp_m": [9.9e-3], "force_before_N": [4.2],
                                       "force_after_N": [1.4], "drop_N": [2.8]},))
    target = DesignTarget(id="x", split="held-out", design=None, rows=(row,), F_ref=(F_ref,), outcomes=(outcome,))
    F_new = np.array([[1.01], [2.02], [3.03], [4.04], [4.6]])
    F_old = np.array([[1.1], [2.2], [3.3], [4.4], [1.6]])
    u_ref = np.array(columns) * 1.001
    snapped = ([np.array([False] * 5)], [np.array([False] * 4 + [True])])
    cells = cells_of(target, [F_new], [F_old], [u_ref], [[""] * 5], snapped=snapped)
    assert [c.force_error_new_pct for c in cells[:4]] == pytest.approx([1.0] * 4)
    last = cells[4]
    assert math.isnan(last.force_error_new_pct) and math.isnan(last.e_new_pct)
    assert "reference's path has snapped before this push and the new model's has not" in last.reason
    assert last.force_error_old_pct == pytest.approx((1.6 - 1.5) / 1.5 * 100)
    # the other way round: a beam model that snapped where the reference has not
    snapped = ([np.array([False] * 3 + [True] * 2)], [np.array([False] * 4 + [True])])
    cells = cells_of(target, [F_new], [F_old], [u_ref], [[""] * 5], snapped=snapped)
    assert math.isnan(cells[3].force_error_new_pct) and "the new model's path has snapped" in cells[3].reason
    assert np.isfinite(cells[4].force_error_new_pct)  # both past their snaps at 10 mm
