"""Markers: their kinematics are exact derivatives and rigid under rigid motion; point loads are nodal at nodes;
marker files are read and bad ones refused with the line and field named."""

import json

import numpy as np
import pytest

import corot
from corot.markers import (MarkerSet, front_face_point, locate, marker_kinematics, point_load, read_markers,
                           write_markers)
from corot import Loading, PathControls
from geometry import FinRayDesign

DESIGN = FinRayDesign()


@pytest.fixture(scope="module")
def model():
    return corot.from_design(DESIGN)


def some_markers():
    members = ("front",) * 5 + ("back", "back", "cross 2", "cross 7")
    s = np.array([2e-3, 16e-3, 36.5e-3, 40e-3, 77e-3, 10e-3, 60e-3, 5e-3, 8e-3])
    off = np.array([0.5e-3, 0.0, -0.3e-3, 0.5e-3, 0.1e-3, 0.2e-3, -0.4e-3, 0.3e-3, 0.0])
    return MarkerSet(member=members, s_m=s, offset_m=off, disp_m=np.zeros((9, 2)), sigma_m=np.full((9, 2), 1e-4))


def test_jacobian_matches_central_differences(model):
    mm = locate(model, some_markers(), DESIGN)
    u = corot.push(model, [3, 6], [0.5, 0.4]).solve.u  # a large deformation (pushes of several mm)
    _, J = marker_kinematics(model, mm, u)
    h = 1e-7  # m or rad: truncation (h² x''') ~1e-14 and round-off (ε·0.08 m/h) ~1e-10 are below the tolerance
    Jfd = np.zeros_like(J)
    for j in range(6):
        for i in range(len(mm.xi)):
            up, um = u.copy(), u.copy()
            up[mm.dofs[i, j]] += h
            um[mm.dofs[i, j]] -= h
            Jfd[i, :, j] = (marker_kinematics(model, mm, up, False)[0][i]
                            - marker_kinematics(model, mm, um, False)[0][i]) / (2 * h)
    assert np.abs(J - Jfd).max() < 1e-7 * np.abs(J).max()


def test_markers_move_rigidly_with_a_rigid_motion(model):
    ms = some_markers()
    mm = locate(model, ms, DESIGN)
    X = ms.material_points(DESIGN)
    a, t = 0.3, np.array([1e-3, -2e-3])  # rotation [rad] about the origin, then a translation [m]
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    u = np.zeros(model.n_dof).reshape(-1, 3)
    u[:, :2] = model.X @ R.T - model.X + t
    u[:, 2] = a
    x, _ = marker_kinematics(model, mm, u.ravel(), False)
    # the co-rotational interpolation has no deformation under a rigid motion: exact to round-off
    assert np.abs(x - (X @ R.T + t)).max() < 1e-15 * 1e3


def test_point_load_at_a_node_is_the_push_at_that_node(model):
    y5 = DESIGN.front_junctions()[4, 1]
    fm = front_face_point(model, DESIGN, [y5])
    B, _ = point_load(model, fm)
    F = np.zeros(model.n_dof)
    np.add.at(F, fm.dofs[0], B[0].T @ np.array([0.7, 0.0]))
    res = corot.solve_path(model, Loading.of(model, loads=F), PathControls.of(n_inc=10))
    pushed = corot.push(model, [5], [0.7])
    # the same load vector: the same equilibrium to the solvers' round-off
    assert np.abs(res.u - pushed.solve.u).max() < 1e-12


@pytest.mark.parametrize("y", [20e-3, 36.5e-3, 50.3e-3])
def test_point_load_between_nodes_has_the_force_and_moment_of_the_force(model, y):
    fm = front_face_point(model, DESIGN, [y])
    B, dB = point_load(model, fm)
    f = np.array([0.7, -0.2])  # N: normal and tangential
    F = np.zeros(model.n_dof)
    np.add.at(F, fm.dofs[0], B[0].T @ f)
    Fn = F.reshape(-1, 3)
    X = model.X
    # statics: the nodal loads' resultant and moment about the origin are those of f at the face point
    # (-h/2, y), in the undeformed finger; the Hermite shape functions reproduce rigid motions exactly
    assert Fn[:, :2].sum(axis=0) == pytest.approx(f, abs=1e-14)
    moment = float((X[:, 0] * Fn[:, 1] - X[:, 1] * Fn[:, 0]).sum() + Fn[:, 2].sum())
    assert moment == pytest.approx(-DESIGN.h_front / 2 * f[1] - y * f[0], abs=1e-15)
    e = 1e-6  # ξ step: B is cubic in ξ, so central differences are exact but for round-off (1e-10)
    import dataclasses

    Bp = point_load(model, dataclasses.replace(fm, xi=fm.xi + e))[0]
    Bm = point_load(model, dataclasses.replace(fm, xi=fm.xi - e))[0]
    assert np.abs((Bp - Bm) / (2 * e) - dB).max() < 1e-8


def test_read_csv_and_json_positions_displacements_and_nearest_points(tmp_path):
    ms = some_markers().with_observations(np.arange(18).reshape(9, 2) * 1e-4)
    write_markers(ms, tmp_path / "m.csv")
    back = read_markers(tmp_path / "m.csv", DESIGN)
    assert back.member == ms.member
    assert np.allclose(back.disp_m, ms.disp_m, atol=1e-12) and np.allclose(back.s_m, ms.s_m, rtol=1e-5)
    X = ms.material_points(DESIGN)
    pos = (X + ms.disp_m) * 1e3
    recs = [{"near_x_mm": x * 1e3, "near_y_mm": y * 1e3, "x_mm": p[0], "y_mm": p[1], "sigma_mm": 0.1}
            for (x, y), p in zip(X, pos)]
    (tmp_path / "m.json").write_text(json.dumps({"markers": recs}))
    near = read_markers(tmp_path / "m.json", DESIGN)
    # the nearest material point of each marker's own coordinates is the marker itself
    assert np.allclose(near.material_points(DESIGN), X, atol=1e-12)
    assert np.allclose(near.disp_m, ms.disp_m, atol=1e-12) and np.allclose(near.sigma_m, 1e-4)


@pytest.mark.parametrize("text, words", [
    ("member,s_mm,ux_mm,uy_mm,sigma_mm\nfront,90,0,0,0.05\n", ["line 2", "off the front member"]),
    ("member,s_mm,ux_mm,uy_mm,sigma_mm\nside,10,0,0,0.05\n", ["line 2", "member 'side'"]),
    ("member,s_mm,ux_mm,uy_mm,sigma_mm\nfront,10,0,0,0\n", ["line 2", "standard deviation"]),
    ("member,s_mm,ux_mm,sigma_mm\nfront,10,0,0.05\n", ["line 2", "ux_mm, uy_mm"]),
    ("member,s_mm,ux_mm,uy_mm,sigma_mm\nfront,ten,0,0,0.05\n", ["line 2", "s_mm must be a number"]),
    ("near_x_mm,near_y_mm,ux_mm,uy_mm,sigma_mm\n-20,10,0,0,0.05\n", ["line 2", "not a point of the finger"]),
    ("member,s_mm,offset_mm,ux_mm,uy_mm,sigma_mm\nfront,10,0.8,0,0,0.05\n", ["line 2", "outside the front"]),
])
def test_bad_marker_files_are_refused_naming_line_and_field(tmp_path, text, words):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(corot.ModelError) as exc:
        read_markers(p, DESIGN)
    for w in words:
        assert w in str(exc.value)
    assert "bad.csv" in str(exc.value)
