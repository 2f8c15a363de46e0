"""finray estimate: one frame (table, JSON), --stream (one JSON line per frame, warm), one-line errors."""

import io
import json
from pathlib import Path

import numpy as np
import pytest

from validation.cli import main

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "markers_36mm.csv"


def run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_one_frame_json_and_table(capsys):
    code, out, _ = run(capsys, ["estimate", "--markers", str(EXAMPLE), "--json"])
    assert code == 0
    d = json.loads(out)
    assert d["status"] == "ok" and d["n_contacts"] == 1 and d["markers"] == 12
    for key in ("forces_N", "force_sigma_N", "heights_m", "height_sigma_m", "covariance", "chi2", "dof",
                "p_value", "consistent", "candidates"):
        assert key in d
    assert np.shape(d["covariance"]) == (2, 2)
    code, out, _ = run(capsys, ["estimate", "--markers", str(EXAMPLE)])
    assert code == 0 and "height [mm]" in out and "consistent with the stated noise" in out


def test_stream_one_line_per_frame_and_bad_lines(capsys, monkeypatch):
    from corot.markers import read_markers

    ms = read_markers(EXAMPLE)
    good = json.dumps({"disp_mm": (ms.disp_m * 1e3).tolist()})
    scaled = json.dumps({"disp_mm": (0.5 * ms.disp_m * 1e3).tolist(), "sigma_mm": 0.05})
    lines = "\n".join([good, scaled, '{"disp_mm": [[1, 2]]}', "not json", good]) + "\n"
    monkeypatch.setattr("sys.stdin", io.StringIO(lines))
    code, out, _ = run(capsys, ["estimate", "--markers", str(EXAMPLE), "--stream"])
    rows = [json.loads(x) for x in out.splitlines()]
    assert code == 2 and len(rows) == 5  # a bad line is reported in its place, the others go on
    assert [r["frame"] for r in rows] == [1, 2, 3, 4, 5]
    assert rows[0]["status"] == "ok" and rows[2]["status"] == "bad input" and "12" in rows[2]["error"]
    assert rows[3]["status"] == "bad input"
    # half the displacements: a smaller force; the fifth frame repeats the first one
    assert rows[1]["forces_N"][0] < rows[0]["forces_N"][0]
    assert rows[4]["forces_N"][0] == pytest.approx(rows[0]["forces_N"][0], rel=1e-6)  # the same minimum, warm


def test_undetermined_frame_exits_1(capsys, tmp_path):
    import corot
    from corot.markers import MarkerSet, locate, marker_kinematics, write_markers
    from geometry import FinRayDesign

    design = FinRayDesign()
    model = corot.from_design(design)
    ms = MarkerSet(member=("back",) * 3, s_m=np.array([2e-3, 3e-3, 4e-3]), offset_m=np.zeros(3),
                   disp_m=np.zeros((3, 2)), sigma_m=np.full((3, 2), 5e-5))
    x, _ = marker_kinematics(model, locate(model, ms, design), corot.push(model, [5], [0.6]).solve.u, False)
    write_markers(ms.with_observations(x - ms.material_points(design)), tmp_path / "few.csv")
    code, out, _ = run(capsys, ["estimate", "--markers", str(tmp_path / "few.csv")])
    # three markers next to the base see that there is a load but cannot place it
    assert code == 1 and out.startswith("UNDETERMINED:") and "not significant" in out


@pytest.mark.parametrize("argv_tail, words", [
    (["--markers", "no-such-file.csv"], "no-such-file.csv"),
    (["--markers", "BAD"], "line 2"),
])
def test_bad_input_is_one_line_exit_2(capsys, tmp_path, argv_tail, words):
    bad = tmp_path / "bad.csv"
    bad.write_text("member,s_mm,ux_mm,uy_mm,sigma_mm\nfront,200,0,0,0.05\n")
    argv = ["estimate"] + [str(bad) if a == "BAD" else a for a in argv_tail]
    code, out, err = run(capsys, argv)
    assert code == 2 and words in err and len(err.strip().splitlines()) == 1


def test_estimate_validate_refuses_no_trials(capsys, tmp_path):
    code, _, err = run(capsys, ["estimate-validate", "--out", str(tmp_path), "--trials", "0"])
    assert code == 2 and "--trials" in err


@pytest.mark.slow
def test_estimate_validate_quick_writes_the_report(capsys, tmp_path):
    code, out, _ = run(capsys, ["estimate-validate", "--out", str(tmp_path), "--quick", "--trials", "2"])
    assert code == 0 and "estimate.md" in out
    md = (tmp_path / "estimate.md").read_text()
    assert "## One contact" in md and "## Two contacts" in md and "| front | 12 | 0.05 |" in md
    assert "| side | 12 | 0.05 |" in md and "## The targets" in md
    for name in ("estimate_finger.png", "estimate_noise.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_place_writes_a_side_face_layout_the_estimator_reads(capsys, tmp_path):
    from corot.markers import read_markers

    out = tmp_path / "layout.csv"
    code, text, _ = run(capsys, ["estimate", "--place", "6", "--layout", str(out), "--sigma", "0.1mm"])
    assert code == 0 and "wrote" in text and "6 markers" in text
    ms = read_markers(out)
    assert ms.n == 6 and len(set(ms.member)) > 1 and np.allclose(ms.sigma_m, 1e-4) and not ms.disp_m.any()
    code, text, _ = run(capsys, ["estimate", "--markers", str(out), "--json"])  # the unloaded frame: no contact
    assert code == 0 and json.loads(text)["n_contacts"] == 0


@pytest.mark.parametrize("argv, words", [
    (["--place", "6"], "--layout"),
    (["--place", "6", "--layout", "x.txt"], ".csv"),
    (["--place", "70", "--layout", "x.csv"], "--place"),
    (["--place", "6", "--layout", "x.csv", "--sigma", "0mm"], "--sigma"),
    (["--place", "6", "--layout", "x.csv", "--markers", str(EXAMPLE)], "--markers"),
    ([], "--markers"),
])
def test_place_bad_input_is_one_line_exit_2(capsys, tmp_path, monkeypatch, argv, words):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, ["estimate"] + argv)
    assert code == 2 and words in err and len(err.strip().splitlines()) == 1
