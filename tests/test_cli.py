"""The finray CLI: JSON of each command, tables for people, one-line errors with exit code 2."""

import json

import numpy as np
import pytest

from validation.cli import main

ARGS = ["--length-model", "rigid", "--mu", "0.4"]


def run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_sense_json_keys_and_values(capsys):
    code, out, _ = run(capsys, ["sense", "--node", "5", "--disp", "6mm", "--node", "7", "--disp", "0.004", "--json", *ARGS])
    assert code == 0
    d = json.loads(out)
    for key in ("nodes", "prescribed_m", "achieved_m", "forces_N", "converged", "message", "increments",
                "iterations", "tensile_nodes"):
        assert key in d
    assert d["nodes"] == [5, 7] and d["prescribed_m"] == [0.006, 0.004]
    assert np.allclose(d["achieved_m"], [0.006, 0.004], atol=1e-12)
    assert d["converged"] and len(d["forces_N"]) == 2


def test_push_inverts_sense_through_the_cli(capsys):
    _, out, _ = run(capsys, ["sense", "--node", "4", "--disp", "5mm", "--json", *ARGS])
    F = json.loads(out)["forces_N"][0]
    code, out, _ = run(capsys, ["push", "--node", "4", "--force", repr(F), "--json", *ARGS])
    d = json.loads(out)
    assert code == 0
    for key in ("nodes", "forces_N", "displacements_m", "tip_displacement_m", "converged", "message"):
        assert key in d
    # converged to round-off on both sides; the force printed by repr() carries 17 digits
    assert abs(d["displacements_m"][0][0] - 5e-3) < 1e-9


def test_readable_table_and_plot(capsys, tmp_path):
    png = tmp_path / "f.png"
    code, out, _ = run(capsys, ["sense", "--node", "5", "--disp", "3mm", "--plot", str(png), *ARGS])
    assert code == 0 and "force [N]" in out and "converged" in out
    assert png.stat().st_size > 1000


def test_solve_frame_json_cantilever(capsys, tmp_path):
    # a small-load cantilever: tip deflection P L³ / 3EI, reaction -P at the clamp
    E, A, I, L, P = 2e11, 1e-4, 1e-8, 1.0, 1.0
    frame = {"nodes": [[0, 0], [0.5, 0], [1, 0]], "elements": [[0, 1], [1, 2]], "E": E, "A": A, "I": I,
             "supports": [[0, [1, 1, 1]]], "loads": [[2, [0, -P, 0]]], "steps": 2}
    f = tmp_path / "frame.json"
    f.write_text(json.dumps(frame))
    code, out, _ = run(capsys, ["solve", str(f), "--json"])
    d = json.loads(out)
    assert code == 0 and d["converged"]
    assert d["displacements"][2][1] == pytest.approx(-P * L**3 / (3 * E * I), rel=1e-4)
    assert d["reactions"][0][1] == pytest.approx(P, rel=1e-6)
    assert d["reactions"][0][2] == pytest.approx(P * L, rel=1e-4)


def test_solve_frame_with_a_prescribed_rotation(capsys, tmp_path):
    # a cantilever whose tip rotation is prescribed small: moment M = EI θ / L
    E, A, I, L, th = 1e9, 1e-4, 1e-8, 1.0, 1e-5
    frame = {"nodes": [[0, 0], [1, 0]], "elements": [[0, 1]], "E": E, "A": A, "I": I,
             "supports": [[0, [1, 1, 1]], [1, [0, 1, 0]]], "prescribed": [[1, 2, th]], "steps": 1}
    f = tmp_path / "frame.json"
    f.write_text(json.dumps(frame))
    code, out, _ = run(capsys, ["solve", str(f), "--json"])
    d = json.loads(out)
    # propped at the tip (uy = 0), the beam needs 4EI/L per unit rotation
    assert d["reactions"][1][2] == pytest.approx(4 * E * I / L * th, rel=1e-4)


@pytest.mark.parametrize("argv, fragment", [
    (["sense", "--node", "12", "--disp", "2mm"], "node label 12 does not exist"),
    (["sense", "--node", "3", "--disp", "2N"], "--disp: unit 'N' is not a unit of m"),
    (["sense", "--node", "3", "--disp", "2mm", "--node", "4"], "one disp per --node"),
    (["sense", "--node", "3", "--disp", "2mm", "--mesh", "fine"], "mesh must be 'sparse', 'dense'"),
    (["sense", "--node", "3", "--disp", "2mm", "--length-model", "paper", "--mu", "0.7"], "non-positive effective length"),
    (["push", "--node", "3", "--force", "abc"], "is not a number"),
    (["solve", "/nonexistent.json"], "does not exist"),
    (["sense", "--node", "3", "--disp", "2mm", "--axial", "hooke"], "argument --axial: invalid choice: 'hooke'"),
    (["tables", "--out", "x", "--contact", "glue"], "argument --contact: invalid choice: 'glue'"),
    (["sense", "--disp", "2mm"], "the following arguments are required: --node"),
    (["tables", "--out", "x", "--only", "II,XI"], "unknown ['XI']"),
    (["tables", "--out", "x", "--cases", "/nonexistent.json"], "case file /nonexistent.json does not exist"),
])
def test_bad_input_is_one_line_on_stderr_and_exit_code_2(capsys, argv, fragment):
    code, out, err = run(capsys, argv)
    assert code == 2
    assert fragment in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_non_convergence_exits_1_with_the_reason(capsys, tmp_path):
    # a bar on a pin under a transverse load is a mechanism: no equilibrium, a singular tangent
    frame = {"nodes": [[0, 0], [1, 0]], "elements": [[0, 1]], "E": 1e9, "A": 1e-4, "I": 1e-8,
             "supports": [[0, [1, 1, 0]]], "loads": [[1, [0, -1.0, 0]]], "steps": 2}
    f = tmp_path / "mechanism.json"
    f.write_text(json.dumps(frame))
    code, out, _ = run(capsys, ["solve", str(f)])
    assert code == 1
    assert "NOT CONVERGED" in out and "singular" in out and "load level" in out


def test_design_file_is_used(capsys, tmp_path):
    from geometry import FinRayDesign

    FinRayDesign(E=4e7).save(tmp_path / "d.json")
    _, out1, _ = run(capsys, ["sense", "--node", "5", "--disp", "2mm", "--json", *ARGS])
    _, out2, _ = run(capsys, ["sense", "--node", "5", "--disp", "2mm", "--json", "--design", str(tmp_path / "d.json"), *ARGS])
    f1, f2 = json.loads(out1)["forces_N"][0], json.loads(out2)["forces_N"][0]
    assert f2 == pytest.approx(2 * f1, rel=1e-6)  # forces scale with E at a given displacement


def test_stream_writes_one_line_per_sample_with_the_sensors_forces(capsys, monkeypatch):
    import io

    from corot import Sensor, from_design
    from geometry import FinRayDesign

    samples = [[1e-3, 2e-3], [2e-3, 3e-3], [3e-3, 3e-3]]
    lines = "\n".join(json.dumps(x) for x in samples[:2]) + "\n" + json.dumps({"disp_m": samples[2]}) + "\n"
    monkeypatch.setattr("sys.stdin", io.StringIO(lines))
    code, out, _ = run(capsys, ["sense", "--node", "3", "--node", "6", "--stream"])
    assert code == 0
    rows = [json.loads(x) for x in out.splitlines()]
    assert [r["sample"] for r in rows] == [1, 2, 3] and all(r["converged"] and not r["snapped"] for r in rows)
    sensor = Sensor(from_design(FinRayDesign()), [3, 6])
    for r, d in zip(rows, samples):
        assert np.allclose(r["forces_N"], sensor.update(d).forces_N, rtol=1e-12, atol=0)


def test_stream_reports_a_bad_line_and_goes_on_exit_2(capsys, monkeypatch):
    import io

    monkeypatch.setattr("sys.stdin", io.StringIO("[0.001]\nnot json\n[0.002]\n"))
    code, out, _ = run(capsys, ["sense", "--node", "5", "--stream"])
    rows = [json.loads(x) for x in out.splitlines()]
    assert code == 2 and len(rows) == 3
    assert rows[0]["converged"] and rows[2]["converged"]
    assert "error" in rows[1] and "displacements in m" in rows[1]["error"]


def test_stream_flags_a_sample_beyond_the_models_validity_exit_1(capsys, monkeypatch):
    import io

    from corot import from_design
    from corot.validity import STRAIN_LIMIT
    from geometry import FinRayDesign

    # node 1 pushed on from 8 mm to 16 mm: the last sample strains a wall beyond the model's validity
    samples = [[k * 1e-3] for k in range(8, 17, 2)]
    monkeypatch.setattr("sys.stdin", io.StringIO("".join(json.dumps(x) + "\n" for x in samples)))
    code, out, _ = run(capsys, ["sense", "--node", "1", "--stream"])
    rows = [json.loads(x) for x in out.splitlines()]
    assert code == 1 and all(r["converged"] for r in rows)
    assert rows[0]["strain"]["within_validity"] is True and rows[-1]["strain"]["within_validity"] is False
    # the flag is the state's: the pushed finger solved afresh has that strain
    from corot import sense

    fresh = sense(from_design(FinRayDesign()), [1], samples[-1])
    assert fresh.strain.max_strain > STRAIN_LIMIT
    assert rows[-1]["strain"]["max_strain"] == pytest.approx(fresh.strain.max_strain, rel=1e-6)


def test_stream_and_disp_together_is_a_usage_error(capsys):
    code, _, err = run(capsys, ["sense", "--node", "5", "--disp", "1mm", "--stream"])
    assert code == 2 and "--stream" in err and len(err.strip().splitlines()) == 1
