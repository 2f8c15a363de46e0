"""Examples are executable and pinned: each is run and checked against an independent fact."""

import importlib.util
import os
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def load(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_sense_two_nodes_example_round_trips(capsys):
    result, back = load("sense_two_nodes").main()
    assert result.converged and back.converged
    # the forces it prints push the finger back to the displacements it started from
    assert np.allclose(back.displacements_m[:, 0], [4e-3, 8e-3], rtol=0, atol=1e-9)  # m: converged to round-off
    assert "node 3" in capsys.readouterr().out


def test_sense_reciprocity_example_gives_a_symmetric_contact_stiffness():
    K = load("sense_reciprocity").main()
    # Maxwell-Betti: the finger is elastic (a strain energy exists), so its contact stiffness is
    # symmetric; the central differences leave an O(δ²) remainder and the force round-off over δ,
    # both far below 1e-5 relative
    assert K[0, 1] == pytest.approx(K[1, 0], rel=1e-5)
    assert K[0, 1] < 0 < min(K[0, 0], K[1, 1])  # pushing one node pulls the other held one


def test_push_example_is_inverted_by_sense():
    pushed, back = load("push_and_sense_back").main()
    assert pushed.solve.converged and back.converged
    # force control and displacement control solve the same equilibrium: sensing the displacement
    # the push produced gives the push's force back (both Newton paths to 1e-10 relative)
    assert back.forces_N[0] == pytest.approx(0.8, rel=1e-7)


def test_push_example_draws_the_finger(tmp_path):
    load("push_and_sense_back").main(tmp_path / "finger.png")
    assert (tmp_path / "finger.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("name", ["stream_sensor", "snap_through"])
def test_sensor_examples_draw_their_forces(name, tmp_path):
    # the figures of the docs' gallery (docs/conf.py runs every example whose main takes a plot file)
    load(name).main(plot=tmp_path / "f.png")
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_frame_file_example_matches_the_cantilever_formula():
    tip = load("solve_frame_file").main()
    P, L, E, I = 1.0, 1.0, 2e11, 1e-8  # examples/cantilever.json
    # Euler-Bernoulli: tip deflection PL³/(3EI) and rotation PL²/(2EI); at a deflection of L/6000 the
    # geometric nonlinearity is of order (δ/L)² and the cubic beam elements are exact for a point load
    assert -tip[1] == pytest.approx(P * L**3 / (3 * E * I), rel=1e-6)
    assert -tip[2] == pytest.approx(P * L**2 / (2 * E * I), rel=1e-6)


def test_design_file_example_forces_scale_with_the_modulus():
    forces = load("design_file").main()
    # the file's design differs from the paper's only by E = 40 MPa instead of 20 MPa, and the beam
    # model's internal forces are proportional to E at a given displacement (linear and neo-Hookean
    # axial laws alike): the forces double, to the Newton tolerance
    np.testing.assert_allclose(forces["stiff"], 2.0 * forces["paper"], rtol=1e-8)


def test_user_case_file_example_gives_consistent_metrics(tmp_path):
    cache = os.environ.get("FINRAY_TEST_CACHE") or tmp_path
    records = load("user_cases").main(cache_dir=cache)
    assert [(r.table, r.node, r.case) for r in records] == [("small", 5, "0.5"), ("small", 5, "1")]
    for r in records:
        assert np.isfinite(r.error_pct), r.reason
        # two independent reference solves agree: at pushes this small the reference is nearly linear,
        # u_ref = F/k and D = F_ref(D)/k, so e equals the force error up to the product of the
        # reference's nonlinearity (a few % at 1 mm) and the error itself (< 1 %): well under 0.05
        # percentage points
        assert r.error_pct == pytest.approx(r.force_error_pct, abs=0.05)


def test_stream_sensor_example_matches_force_control(capsys):
    from corot import from_design, push
    from geometry import FinRayDesign

    samples, readings = load("stream_sensor").main()
    assert len(readings) == len(samples) and all(r.converged for r in readings)
    # the held forces, pushed back by force control (an independent solve), give the held displacements
    held = readings[35]
    back = push(from_design(FinRayDesign()), held.labels, held.forces_N)
    assert np.allclose(back.displacements_m[:, 0], held.displacements_m, rtol=0, atol=1e-9)  # m
    # the release ends at the unloaded finger: zero force to round-off
    assert np.abs(readings[-1].forces_N).max() < 1e-9  # N
    assert "held at" in capsys.readouterr().out


def _header_force(path):
    """The reference pad force [N] written in the marker file's first line by examples/make_marker_file.py."""
    first = path.read_text().splitlines()[0]
    return float(first.split("carries ")[1].split(" N")[0])


def test_marker_example_finds_the_reference_contact(capsys):
    est = load("estimate_from_markers").main()
    path = ROOT / "examples" / "markers_36mm.csv"
    assert est.ok and est.n_contacts == 1
    # the file is a noisy (0.05 mm) frame of the continuum reference pushed 6 mm by a pad centred at 36 mm
    # (examples/make_marker_file.py): the targets, 2 % in force and 1 mm in height
    assert est.forces_N[0] == pytest.approx(_header_force(path), rel=0.02)
    assert est.heights_m[0] == pytest.approx(36e-3, abs=1e-3)
    assert "1 contact(s)" in capsys.readouterr().out


def test_marker_file_is_what_its_generator_makes(tmp_path):
    out, force = load("make_marker_file").main(tmp_path / "m.csv")
    committed = ROOT / "examples" / "markers_36mm.csv"
    a = np.genfromtxt(out, delimiter=",", skip_header=2, usecols=(1, 2, 3, 4, 5, 6))
    b = np.genfromtxt(committed, delimiter=",", skip_header=2, usecols=(1, 2, 3, 4, 5, 6))
    # the same reference solve (converged to 1e-9 relative) and the same noise draw; the file keeps 1e-6 mm
    assert np.allclose(a, b, rtol=0, atol=2e-5)
    assert force == pytest.approx(_header_force(committed), rel=1e-6)


def test_snap_through_example_flags_the_sample_that_crosses_the_fold(capsys):
    from corot import from_design, sense
    from geometry import FinRayDesign

    samples, readings = load("snap_through").main()
    assert all(r.converged and r.stable for r in readings)
    snapped = [k for k, r in enumerate(readings) if r.snapped]
    assert len(snapped) == 1
    k = snapped[0]
    # the update that snaps is the first whose displacement lies beyond the fold it reports
    assert samples[k - 1] < readings[k].snap_disp_m[0] <= samples[k]
    assert all(r.post_snap for r in readings[k:]) and not any(r.post_snap for r in readings[:k])
    # the streamed post-snap forces at 10 mm are those of one cold solve from the unloaded finger
    cold = sense(from_design(FinRayDesign()), [8, 9], [10e-3, 10e-3])
    np.testing.assert_allclose(readings[-1].forces_N, cold.forces_N, rtol=1e-8)  # two paths, round-off apart
    assert "snapped at" in capsys.readouterr().out


@pytest.mark.slow
def test_camera_example_turns_a_rendered_grasp_video_into_forces(tmp_path):
    """examples/camera_grasp.py: the reference grasp's normal force at its six waypoints from the video alone."""
    pytest.importorskip("cv2")
    import cv2

    errors, readings, video = load("camera_grasp").main(tmp_path / "ex", frames=31)
    f = np.array([e[0] for e in errors])
    h = np.array([e[1] for e in errors])
    assert len(f) == 6 and np.all(np.isfinite(f))
    assert np.sqrt(np.mean(f**2)) <= 0.015  # issue #31: one contact within 1.5 % RMS of the reference's force
    assert np.abs(h).max() <= 0.5  # issue #31: height within 0.5 mm of the reference's point of action
    cap = cv2.VideoCapture(str(video))
    assert cap.read()[0] and len(readings) == 31
