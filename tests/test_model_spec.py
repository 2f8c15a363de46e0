"""One beam-model specification: the API, the CLI and the calibration give the same finger."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from corot import BeamSpec, ModelError, from_design, sense
from corot.spec import DEFAULT
from geometry import FinRayDesign
from validation.cli import main
from validation.fit.calibration import load_calibration

ROOT = Path(__file__).resolve().parents[1]


def test_the_packaged_default_is_the_calibrations_best_with_the_family_joint_rule():
    # the form (mesh, rigid zones, shear, axial law, contact) is the Table II calibration's best; the
    # length of its joint zones is the rule fitted on the design family (validation/data/joint_rule.json)
    best = load_calibration()["best"]
    fields = ("mesh", "length_model", "shear", "axial", "contact_point")
    assert {k: getattr(DEFAULT, k) for k in fields} == {k: best[k] for k in fields}
    rule = json.loads((ROOT / "validation" / "data" / "joint_rule.json").read_text())["model"]
    assert {k: getattr(DEFAULT, k) for k in rule} == rule


def test_from_design_and_the_cli_give_the_same_finger(capsys):
    # the example of docs/models.md, in Python and on the command line
    model = from_design(FinRayDesign())
    assert model.spec == DEFAULT
    f_py = sense(model, [5], [6e-3]).forces_N[0]
    assert main(["sense", "--node", "5", "--disp", "6mm", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["model_spec"] == DEFAULT.to_dict() and d["model"] == model.description
    # one-shot CLI (numpy backend) against the API's default backend: both converged to round-off
    assert d["forces_N"][0] == pytest.approx(f_py, rel=1e-10)


def test_a_spec_round_trips_through_json_and_builds_what_the_keywords_build():
    spec = BeamSpec(mesh="dense", length_model="joint", mu=0.3, shear=False, axial="linear", contact_point="centre")
    assert BeamSpec.from_json(spec.to_json()) == spec
    a = spec.build(FinRayDesign())
    b = from_design(FinRayDesign(), mesh="dense", length_model="joint", mu=0.3, shear=False, axial="linear",
                    contact_point="centre")
    assert np.array_equal(a.X, b.X) and np.array_equal(a.cut, b.cut) and b.kGA is None
    assert a.description == b.description


@pytest.mark.parametrize("field, value", [("mesh", "fine"), ("mesh", 0), ("length_model", "cut"), ("mu", -1.0),
                                          ("axial", "mooney"), ("contact_point", "edge")])
def test_bad_spec_fields_are_named(field, value):
    with pytest.raises(ModelError, match=field):
        BeamSpec(**{field: value})


def test_models_and_results_print_short_summaries():
    model = from_design(FinRayDesign())
    r = sense(model, [5], [6e-3])
    for text in (repr(model), repr(r), repr(r.solve), repr(DEFAULT)):
        assert len(text) < 400, text  # not the arrays
    assert "calibrated default" in repr(model) and "660 DOFs" in repr(model)


def test_sense_imports_neither_the_reference_nor_the_optimisers():
    code = ("import sys, io, contextlib; from validation.cli.app import main\n"
            "with contextlib.redirect_stdout(io.StringIO()): main(['sense', '--node', '5', '--disp', '10mm', '--json'])\n"
            "print([m for m in ('reference_fem', 'scipy.optimize', 'numba', 'scipy.sparse', 'validation.run.pipeline',"
            " 'matplotlib') if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_a_calibration_is_a_spec():
    from validation.fit.calibration import Calibration

    best = load_calibration()["best"]
    spec = Calibration(**best).spec()
    # a Table II calibration is the radius rule (mu·R_node at every joint end): the packaged form with it
    assert spec.joints == "radius"
    assert spec.replace(name="") == DEFAULT.replace(name="", joints="radius", mu=best["mu"],
                                                    zone_factor=spec.zone_factor, zone_root=spec.zone_root)


def test_a_joint_rule_file_is_read_as_its_model_and_an_object_of_no_spec_fields_is_refused(tmp_path):
    from corot.spec import load_spec

    # the file `finray calibrate --family --write` writes holds the model under "model": it builds the
    # packaged finger (the same constants, so the same forces), not BeamSpec's bare defaults
    rule = load_spec(Path(__file__).parents[1] / "validation" / "data" / "joint_rule.json")
    assert (rule.joints, rule.zone_factor, rule.zone_root) == (DEFAULT.joints, DEFAULT.zone_factor, DEFAULT.zone_root)
    d = FinRayDesign()
    assert sense(rule.build(d), [5], [4e-3]).forces_N == pytest.approx(
        sense(from_design(d), [5], [4e-3]).forces_N, rel=1e-12)
    # an object with no field of a spec (a results file, a typo'd key) would silently be BeamSpec(): refused
    for text in ("{}", '{"zone_factr": 1.2}', '{"model": 3}'):
        p = tmp_path / "m.json"
        p.write_text(text)
        with pytest.raises(ModelError, match="m.json: a beam model specification needs fields of BeamSpec"):
            load_spec(p)
