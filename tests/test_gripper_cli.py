"""``finray grasp --fingers 2``: bad input exits 2 with one line naming the option; JSON is strict (a NaN of the
single-finger record becomes null); and, with --runslow, the quickest real two-finger run on the quick mesh and
the plate converging at every stroke 1–8 mm against one finger and between two (issue #30's target)."""

import io
import json
import math
from contextlib import redirect_stdout

import pytest

from validation.cli import main


def _strict_loads(text):
    def bad(c):
        raise ValueError(f"not strict JSON: {c}")
    return json.loads(text, parse_constant=bad)


@pytest.mark.parametrize("argv,word", [(["--stroke", "40mm"], "--stroke"), (["--size", "12mm"], "--size"),
                                       (["--pull", "-1mm"], "--pull"), (["--object", "ellipse", "--size", "0,1mm"],
                                                                         "")])
def test_bad_gripper_input_exits_2_with_one_line(capsys, argv, word):
    assert main(["grasp", "--fingers", "2"] + argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and word in err[0]


def test_single_finger_json_has_no_nan(monkeypatch, capsys):
    """An unreached waypoint's NaN (the record as the study returns it) is written as null."""
    import validation.studies.grasp as study

    rec = {"label": "x", "converged": False, "message": "waypoint 2 of 2 not reached",
           "waypoints": [{"F_ref_N": [0.3, 0.01]}, {"F_ref_N": [math.nan, math.nan]}], "rows": []}
    monkeypatch.setattr(study, "evaluate_case", lambda *a, **k: rec)
    code = main(["grasp", "--quick", "--indent", "2mm", "--indent", "4mm", "--json"])
    out = _strict_loads(capsys.readouterr().out)
    assert code == 1 and out["waypoints"][1]["F_ref_N"] == [None, None]


@pytest.mark.slow
def test_two_finger_grasp_runs_and_its_json_is_strict(tmp_path, monkeypatch):
    monkeypatch.setenv("FINRAY_CACHE", str(tmp_path / "cache"))
    buf = io.StringIO()
    with redirect_stdout(buf):
        code = main(["grasp", "--fingers", "2", "--object", "cylinder", "--radius", "20mm", "--stroke", "2mm",
                     "--json"])
    rec = _strict_loads(buf.getvalue())
    ref = rec["reference"]
    assert code == 0 and ref["converged"], ref["message"]
    r, l = ref["waypoints"][-1]["fingers"]
    assert r["normal_N"] > 0 and abs(r["normal_N"] - l["normal_N"]) <= 1e-9 * r["normal_N"]  # mirror images
    assert rec["beam"]["available"] and rec["errors"]["grip_err_pct"] is not None
    assert rec["sensor"]["available"] is False and rec["sensor"]["reason"]


@pytest.mark.slow
@pytest.mark.parametrize("fingers", [("right",), ("right", "left")])
def test_plate_converges_at_every_stroke_1_to_8_mm(fingers):
    from geometry import FinRayDesign
    from geometry.gripper import GraspSetup
    from reference_fem.contact.gripper import solve_gripper
    from reference_fem.mesh import build_mesh
    from validation.studies.gripper import make_object

    setup = GraspSetup(make_object("plate"), 0.04, tuple(k * 1e-3 for k in range(1, 9)), fingers=fingers)
    res = solve_gripper(setup, build_mesh(FinRayDesign(), quick=True))
    assert res.converged, res.message
    N = [w["grip_N"] for w in res.ways]
    assert len(N) == 8 and all(b > a > 0 for a, b in zip(N, N[1:]))  # the grip grows with the stroke
