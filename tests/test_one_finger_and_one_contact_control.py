"""One finger (design, spec and model together), one contact control (what a measured displacement
prescribes), one load-limit rule and one set of control records (issue 29, items 2 and 4)."""

import json
import types
import warnings

import numpy as np
import pytest

import corot
from corot import (ContactControl, Finger, Loading, ModelError, NewtonControls, PaperControls, PathControls,
                   WarmStart, from_design, push, sense, solve_displacement_control, solve_path)
from corot.estimate import MarkerEstimator
from corot.markers import MarkerSet
from geometry import FinRayDesign, beam_frame

OTHER = FinRayDesign(width=0.045, height=0.09, n_crossbeams=7, h_cross=1.2e-3)


@pytest.fixture(scope="module")
def finger():
    return Finger(FinRayDesign(), corot.DEFAULT_SPEC.replace(mesh="sparse"))


def test_the_finger_builds_its_model_once_and_the_model_knows_its_design_and_numbering():
    f = Finger(OTHER)
    assert f.model is f.model  # cached
    assert f.model.design == OTHER and f.model.spec == corot.DEFAULT_SPEC
    n = OTHER.n_crossbeams
    # the tip and the back beam's top junction, located by their coordinates (not by a numbering rule)
    X = f.model.X
    frame = beam_frame(OTHER, "sparse")
    assert np.allclose(frame.X[frame.tip], OTHER.tip) and np.allclose(frame.X[frame.back_top], OTHER.back_junctions()[-1])
    assert f.tip_node == frame.tip == n + 1 and f.model.back_top_node == frame.back_top
    assert np.allclose(X[f.tip_node], OTHER.tip)
    assert Finger.of(f.model).model is f.model
    with pytest.raises(ModelError, match="design"):
        Finger(design="table I")


def test_mu_alone_selects_the_radius_rule_in_one_place():
    base = corot.DEFAULT_SPEC
    assert base.joints == "solid"  # the packaged model: otherwise this test would not see the rule
    assert Finger().replace(mu=0.4).spec.joints == "radius"
    assert Finger().replace(mu=0.4, joints="solid").spec.joints == "solid"
    assert from_design(FinRayDesign(), mu=0.4).spec == base.changed(mu=0.4)
    from validation.cli.app import build_parser
    from validation.cli.beam import beam_spec

    args = build_parser().parse_args(["sense", "--node", "5", "--disp", "1mm", "--mu", "0.4"])
    assert beam_spec(args) == base.changed(mu=0.4)


def test_the_load_limits_are_one_rule_of_the_design():
    from reference_fem.solver import load_limits

    d = OTHER
    want = {"m": d.width, "N": d.E * d.b * min(d.h_front, d.h_back, d.h_cross)}  # W and E·b·h_min
    assert d.load_limits() == pytest.approx(want, rel=1e-15)
    assert load_limits(types.SimpleNamespace(design=d)) == d.load_limits()  # the reference reads the same rule


def test_xy_contact_forces_push_the_finger_back_to_the_measured_ux_and_uy(finger):
    # prescribe u_x and u_y of node 5; the forces found, applied by force control (another solver), must
    # put node 5 back at those displacements
    ux, uy = 6e-3, 0.8e-3
    s = sense(finger, [5], [[ux, uy]], contact="xy", controls=PathControls(n_inc=4))
    assert s.converged, s.message
    assert s.prescribed_m == pytest.approx([ux]) and s.prescribed_uy_m == pytest.approx([uy])
    p = push(finger, [5], s.forces_N, tangential=s.tangential_N, controls=PathControls(n_inc=20))
    assert p.converged, p.message
    # 1e-9 m: both paths converge to round-off (tol 1e-12); the difference is Newton noise on mm
    assert p.displacements_m[0] == pytest.approx([ux, uy], abs=1e-9)
    out = s.to_json()
    assert out["contact"] == "xy" and out["prescribed_uy_m"] == pytest.approx([uy])


def test_xy_contact_with_uy_zero_is_sticking_contact(finger):
    a = sense(finger, [3, 7], [[4e-3, 0.0], [6e-3, 0.0]], contact="xy")
    b = sense(finger, [3, 7], [4e-3, 6e-3], contact="sticking")
    assert np.array_equal(a.forces_N, b.forces_N) and np.array_equal(a.tangential_N, b.tangential_N)


def test_the_contact_control_interleaves_once_and_refuses_a_bad_sample(finger):
    c = ContactControl(finger.model, [2, 5], "sticking")
    u0 = np.zeros(finger.model.n_dof)
    u0[c.dofs[:, 1]] = [1e-4, 2e-4]
    loading = c.loading([1e-3, 2e-3], u0)
    assert np.array_equal(loading.c, c.dofs.ravel()) and np.array_equal(loading.v, [1e-3, 1e-4, 2e-3, 2e-4])
    assert np.array_equal(c.unpack(loading.v), [1e-3, 2e-3])
    with pytest.raises(ModelError, match="finite"):
        c.loading([np.nan, 1e-3])
    with pytest.raises(ModelError, match=r"2 node labels but \(2,\) \[ux, uy\] pairs"):
        ContactControl(finger.model, [2, 5], "xy").loading([1e-3, 2e-3])
    with pytest.raises(ModelError, match="contact must be one of"):
        ContactControl(finger.model, [2], "glued")


def test_a_sensor_of_xy_contact_reads_as_sense_does(finger):
    sensor = corot.Sensor(finger, [4], contact="xy")
    r = sensor.update([[5e-3, 0.5e-3]])
    s = sense(finger, [4], [[5e-3, 0.5e-3]], contact="xy", controls=PathControls(n_inc=1))
    assert r.converged and s.converged
    # same path (one increment from the unloaded finger): the same forces to round-off
    np.testing.assert_allclose(r.forces_N, s.forces_N, rtol=1e-10)
    np.testing.assert_allclose(r.tangential_N, s.tangential_N, rtol=1e-8, atol=1e-12)


def test_the_marker_estimator_cannot_mismatch_its_finger():
    f = Finger(OTHER, corot.DEFAULT_SPEC.replace(mesh="sparse"))
    y = 0.5 * OTHER.height
    ms = MarkerSet(member=("front", "front"), s_m=np.array([0.3 * y, y]), offset_m=np.zeros(2),
                   disp_m=np.zeros((2, 2)), sigma_m=5e-5)
    assert MarkerEstimator(f, ms).design == OTHER
    with pytest.warns(DeprecationWarning, match="Finger"):
        old = MarkerEstimator(f.model, ms)  # the old form without design: the model's own, not Table I
    assert old.design == OTHER
    with pytest.warns(DeprecationWarning), pytest.raises(ModelError, match="not the design"):
        MarkerEstimator(f.model, ms, design=FinRayDesign())
    with pytest.raises(ModelError, match="differs"):
        MarkerEstimator(f, ms, design=FinRayDesign())


def test_the_control_records_are_validated_and_name_the_field():
    with pytest.raises(ModelError, match=r"NewtonControls.tol \(relative residual tolerance"):
        NewtonControls(tol=0.1)
    with pytest.raises(ModelError, match="max_cutbacks"):
        NewtonControls(max_cutbacks=-1)
    with pytest.raises(ModelError, match="n_inc"):
        PathControls(n_inc=0)
    with pytest.raises(ModelError, match="backend"):
        PathControls(backend="fortran")
    with pytest.raises(ModelError, match="eps"):
        PathControls.of(eps=-1.0)
    assert PathControls.of(continuation=False).arc is None
    assert PathControls.of(PathControls(arc=None), eps=1e-3).arc.eps == 1e-3
    with pytest.raises(ModelError, match="unknown path control"):
        PathControls.of(n_increments=3)


def test_the_old_keyword_forms_warn_and_give_the_same_path(finger):
    model = finger.model
    c = corot.contact_dofs(model, [5])[:, 0]
    new = solve_path(model, Loading.of(model, controlled=c, values=[5e-3]), PathControls(n_inc=3))
    with pytest.warns(DeprecationWarning, match="solve_path"):
        old = solve_path(model, controlled=c, values=[5e-3], n_inc=3)
    assert np.array_equal(new.path_u, old.path_u)
    with pytest.warns(DeprecationWarning, match="sense"):
        s_old = sense(finger, [5], [5e-3], n_inc=3)
    assert np.array_equal(sense(finger, [5], [5e-3], controls=PathControls(n_inc=3)).forces_N, s_old.forces_N)
    with pytest.warns(DeprecationWarning, match="Sensor"):
        corot.Sensor(finger, [5], n_inc=2)
    warm = WarmStart(new.u, new.factor)
    again = solve_path(model, Loading.of(model, controlled=c, values=[5e-3]), PathControls(n_inc=1), warm)
    assert again.converged and again.n_iter.sum() <= 1  # already there: at most one corrector


def test_the_papers_method_refuses_what_it_does_not_have(finger):
    model = finger.model
    c = corot.contact_dofs(model, [5])[:, 0]
    with pytest.raises(ModelError, match="max_cutbacks"), warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        solve_displacement_control(model, c, [5e-3], method="paper", max_cutbacks=2)
    with pytest.raises(ModelError, match="PaperControls"):
        solve_displacement_control(model, c, [5e-3], PathControls(), method="paper")
    r = sense(finger, [5], [5e-3], method="paper", controls=PaperControls(n_inc=4))
    assert r.converged and r.method == "paper"


def test_finray_sense_takes_the_measured_uy_per_node(capsys):
    from validation.cli import main

    assert main(["sense", "--node", "5", "--disp", "6mm", "--uy", "0.8mm", "--mesh", "sparse", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["contact"] == "xy" and out["prescribed_uy_m"] == pytest.approx([0.8e-3], rel=1e-12)
    lib = sense(Finger(FinRayDesign(), corot.DEFAULT_SPEC.replace(mesh="sparse")), [5], [[6e-3, 0.8e-3]],
                contact="xy", controls=PathControls(backend="numpy", n_inc=2))
    assert out["forces_N"] == pytest.approx(lib.forces_N.tolist(), rel=1e-12)
    assert out["tangential_forces_N"] == pytest.approx(lib.tangential_N.tolist(), rel=1e-12)
    for argv, fragment in ((["--uy", "0.8mm", "--contact", "sticking"], "leave out --contact sticking"),
                           (["--contact", "xy"], "give one --uy per --node"),
                           (["--uy", "1m"], "--uy 1m is beyond")):
        assert main(["sense", "--node", "5", "--disp", "6mm", *argv]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and fragment in err, err


def test_finray_sense_stream_takes_ux_uy_pairs(monkeypatch, capsys):
    import io

    from validation.cli import main

    monkeypatch.setattr("sys.stdin", io.StringIO("[[0.004, 0.0005]]\n[0.004]\n"))
    assert main(["sense", "--node", "5", "--contact", "xy", "--stream", "--mesh", "sparse"]) == 2
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert lines[0]["converged"] and "error" not in lines[0]
    assert "[ux, uy] pairs" in lines[1]["error"]


def test_the_beam_takes_the_idealisation_record_the_reference_takes():
    from geometry.depth import Idealisation

    d = FinRayDesign()
    assert Idealisation.of(d, "depth").f == corot.Finger(d).model.idealisation.f
    f = 0.3  # a weight a depth-law fit might try: the beam takes it as the reference does (strain_weight=)
    m = Finger(d, corot.DEFAULT_SPEC.replace(mesh="sparse"), Idealisation.fixed(f)).model
    nu = d.nu
    # E_eff of the mixed energy written out (geometry/depth.py): C11 − C12²/C11 in units of E
    ps, pe = 1 / (1 - nu**2), 1 / ((1 + nu) * (1 - 2 * nu))
    c11, c12 = (1 - f) * ps + f * pe * (1 - nu), (1 - f) * ps * nu + f * pe * nu
    E_eff = d.E * (c11 - c12**2 / c11)
    frame = beam_frame(d, "sparse")
    np.testing.assert_allclose(m.EA, E_eff * d.b * frame.h, rtol=1e-13)  # round-off of the same formula
    with pytest.raises(ValueError, match="plane 'stress' has f = 0"):
        Idealisation("stress", 0.5)
