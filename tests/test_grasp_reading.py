"""The grip force from markers (issue #30, item 3b/c), checked against truths computed here.

- A distributed load recovered: an elliptic pressure applied to the beam model as a fine midpoint sum of
  x-forces (400 points, built here from ``corot.markers.point_load``, not by ``corot.patch``) by
  ``corot.solve_force_control``, read from noise-free markers by the frictional patch fit: resultant,
  centroid and half-width come back. Tolerances: the fit's load follows the deformed face while the applied
  one is a dead x load; the fit's frictional resultant reproduces it up to the face's turn φ (|φ| < 0.02 rad
  here), i.e. F to φ²/2 < 2e-4 (asserted 1e-3), and the midpoint sum differs from the 8-point Gauss–Chebyshev
  rule by < 1e-4 of the load's moments.
- The friction test's false-flag rate on the model's own frictionless data with simulated noise, against its
  stated level α = 0.05, and the reported 1σ of the grip force against the Monte Carlo spread (the Cramér–Rao
  bound of ``PatchEstimator.bound`` at the truth).
- The two-finger composition and the bracketing node rule, by hand.
"""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from corot.control import solve_force_control
from corot.controls import PathControls
from corot.grasp_reading import ALPHA, GraspReader, read_two_fingers
from corot.markers import MarkerSet, front_face_point, locate, marker_kinematics, point_load
from corot.patch import PatchEstimator, PatchLoad, patch_points
from corot.placement import candidate_points
from corot.spec import DEFAULT
from geometry import FinRayDesign
from validation.studies.grasp import chosen_nodes

SIGMA = 0.05e-3


@pytest.fixture(scope="module")
def finger():
    design = FinRayDesign()
    model = DEFAULT.build(design)
    c = candidate_points(design, spacing=4e-3)
    pick = np.linspace(0, c.n - 1, 24).round().astype(int)  # 24 markers spread over every member
    markers = MarkerSet(member=tuple(c.member[i] for i in pick), s_m=c.s_m[pick], offset_m=c.offset_m[pick],
                        disp_m=np.zeros((24, 2)), sigma_m=np.full((24, 2), SIGMA))
    return design, model, markers


def _elliptic_x_load(model, design, F, yc, a, n=400):
    """F_ext of an elliptic pressure of resultant F [N] at yc with half-width a [m], as n midpoint x-forces."""
    t = -1 + (np.arange(n) + 0.5) * 2 / n
    w = np.sqrt(1 - t**2)
    w /= w.sum()
    mm = front_face_point(model, design, yc + a * t)
    B, _ = point_load(model, mm)
    out = np.zeros(model.n_dof)
    np.add.at(out, mm.dofs, np.einsum("kij,ki->kj", B, np.column_stack([F * w, np.zeros(n)])))
    return out


def test_distributed_load_recovered_from_noise_free_markers(finger):
    design, model, markers = finger
    F, yc, a = 0.6, 0.036, 3e-3
    res = solve_force_control(model, _elliptic_x_load(model, design, F, yc, a), PathControls(n_inc=4))
    assert res.converged, res.message
    x, _ = marker_kinematics(model, locate(model, markers, design), res.u, jacobian=False)
    disp = x - markers.material_points(design)
    fit = PatchEstimator(model, markers, design, patch=True, friction=True).fit(disp, SIGMA, PatchLoad(0.5, 0.034))
    assert fit.ok, fit.message
    assert fit.load.force_N == pytest.approx(F, rel=1e-3)  # phi^2/2 of the follower direction (docstring)
    assert fit.load.centroid_m == pytest.approx(yc, abs=20e-6)  # 2 % of a
    assert fit.load.half_width_m == pytest.approx(a, abs=0.15e-3)  # 5 % of a: the extent is the weakest unknown
    assert fit.chi2 < 0.05  # noise-free: the model explains the markers far below one noise unit


def test_patch_rule_integrates_its_moments():
    y, w = patch_points(0.0, 1.0, 8)
    assert w.sum() == pytest.approx(1.0)
    assert np.sum(w * y) == pytest.approx(0.0, abs=1e-14)
    assert np.sum(w * y**2) == pytest.approx(0.25)  # second moment of the elliptic profile: a^2/4
    assert np.sum(w * y**4) == pytest.approx(0.125)  # fourth: a^4/8


def test_friction_false_flags_and_bound_against_monte_carlo(finger):
    """24 frames of the frictionless point model's own markers under 0.6 N at 36 mm with σ = 0.05 mm.
    False flags: at α = 0.05, P(6 or more of 24) = 1e-3 (binomial), so more than 5 is a defect. Spread: the sample
    deviation over 24 frames of an unbiased Gaussian estimate lies in 0.61..1.42 σ with probability 0.995
    (the 0.25 % and 99.75 % quantiles of χ² with 23 dof)."""
    design, model, markers = finger
    truth = PatchLoad(0.6, 0.036)
    e0 = PatchEstimator(model, markers, design, patch=False, friction=False)
    e1 = PatchEstimator(model, markers, design, patch=False, friction=True)
    clean = e0.displacements(truth)
    sd_F = math.sqrt(e0.bound(truth, SIGMA)[0, 0])
    rng = np.random.default_rng(12)
    flags, F = 0, []
    for _ in range(24):
        d = clean + rng.normal(0.0, SIGMA, clean.shape)
        f0, f1 = e0.fit(d, SIGMA, truth), e1.fit(d, SIGMA, truth)
        assert f0.ok and f1.ok, (f0.message, f1.message)
        flags += f0.chi2 - f1.chi2 > 3.841  # the friction test's threshold at α = 0.05
        F.append(f0.load.force_N)
        assert f0.force_sigma_N == pytest.approx(sd_F, rel=0.02)  # the reported 1σ is the bound (at the estimate)
    assert ALPHA == 0.05
    assert flags <= 5
    assert 0.61 <= np.std(F, ddof=1) / sd_F <= 1.42
    assert abs(np.mean(F) - truth.force_N) <= 3 * sd_F / math.sqrt(24)  # unbiased within 3 standard errors


def test_reader_on_its_own_model(finger):
    """A frictional point load (T = 0.3 F) of the model itself, noise-free: the reader detects friction and
    reads the normal and tangential forces back (to 1e-4 of F: the fit converges to round-off)."""
    design, model, markers = finger
    truth = PatchLoad(0.8, 0.044, 0.0, 0.24)
    clean = PatchEstimator(model, markers, design, patch=False, friction=True).displacements(truth)
    r = GraspReader(model, markers, design).update(clean, np.full((24, 2), SIGMA))
    assert r.ok, r.message
    assert r.frictional
    assert r.normal_N == pytest.approx(0.8, rel=1e-4)
    assert r.along_N == pytest.approx(0.24, abs=1e-4)
    # the grip force is the resultant in the undeformed axes: a point's F and T turned by the face, |R| kept
    assert math.hypot(r.grip_force_N, r.tangential_N) == pytest.approx(math.hypot(0.8, 0.24), rel=1e-4)
    assert r.grip_force_N != pytest.approx(0.8, rel=1e-3)  # the face turns under this load (by 0.7°: R_x is 0.4 % below F)
    assert r.to_json()["grip_force_N"] == pytest.approx(r.grip_force_N)


def _reading(F, sF, T, sT, flags=()):
    return SimpleNamespace(ok=True, grip_force_N=F, grip_sigma_N=sF, tangential_N=T, tangential_sigma_N=sT,
                           flags=flags, message="", to_json=lambda: {})


def test_two_fingers_by_hand():
    """Weights 1/0.01² and 1/0.02²: grip (0.5·4 + 0.53·1)/5 = 0.506 N, σ = 0.02/√5; imbalance −0.03 N over
    √(0.01² + 0.02²) = 0.02236 N: z = 1.342, p = 0.180; held load −(0.1 + 0.12) N, σ = √(0.03² + 0.04²)."""
    g = read_two_fingers(_reading(0.5, 0.01, 0.1, 0.03), _reading(0.53, 0.02, 0.12, 0.04, ("friction detected",)))
    assert g.ok
    assert g.grip_force_N == pytest.approx(0.506)
    assert g.grip_sigma_N == pytest.approx(0.02 / math.sqrt(5))
    assert g.imbalance_N == pytest.approx(-0.03)
    assert g.imbalance_p == pytest.approx(0.1797, abs=1e-3)
    assert g.held_load_N == pytest.approx(-0.22)
    assert g.held_sigma_N == pytest.approx(0.05)
    assert g.flags == ("left: friction detected",)


def test_bracketing_nodes_by_hand():
    d = FinRayDesign()  # nodes every 8 mm from 8 mm
    assert chosen_nodes(d, (0.0355, 0.0359), 0.0357).tolist() == [4, 5]  # between 32 and 40 mm
    assert chosen_nodes(d, (0.0318, 0.0322), 0.032).tolist() == [4]  # on node 4
    assert chosen_nodes(d, (0.0355, 0.0359), 0.0357, rule="nearest").tolist() == [4]  # the old rule
    assert chosen_nodes(d, (0.0036, 0.0040), 0.0038).tolist() == [1]  # below node 1: the root is no node
    with pytest.raises(ValueError, match="node rule"):
        chosen_nodes(d, (0.03, 0.031), 0.0305, rule="middle")


@pytest.mark.slow
def test_grasp_sense_cli_writes_the_study(tmp_path):
    """``finray grasp --sense --out DIR`` on the held-out grasps (reference solves of several minutes): the table
    has a row per waypoint, every row with frames read."""
    from validation.cli import main

    assert main(["grasp", "--sense", "--out", str(tmp_path), "--frames", "2"]) == 0
    rows = [ln for ln in (tmp_path / "grasp_sense.md").read_text().splitlines() if ln.startswith("| ")]
    assert len(rows) == 1 + 9  # the header and the nine waypoints of held_out_cases
    assert all("no frame ok" not in ln for ln in rows)


@pytest.mark.parametrize("argv, word", [(["grasp", "--sense"], "--out"),
                                        (["grasp", "--sense", "--out", "{tmp}", "--frames", "0"], "--frames")])
def test_grasp_sense_bad_input_exits_2(argv, word, tmp_path, capsys):
    from validation.cli import main

    assert main([a.replace("{tmp}", str(tmp_path)) for a in argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and word in err[0]
