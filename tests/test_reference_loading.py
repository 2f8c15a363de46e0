"""Pad loading of the finger: force and displacement are inverses, equilibrium, errors."""

import json
import math

import numpy as np
import pytest

from geometry import DesignError, FinRayDesign
from reference_fem import build_mesh, plot_deformed, solve_reference, solve_strip, write_vtu


@pytest.fixture(scope="module")
def quick_mesh():
    return build_mesh(FinRayDesign(), quick=True)


@pytest.fixture(scope="module")
def node5_path(quick_mesh):
    return solve_reference(quick_mesh, [5], disp=[[4e-3], [10e-3]])


def test_displacement_path_converges_and_reports(node5_path):
    res = node5_path
    assert res.converged, res.message
    assert res.n_reached == 2
    assert np.allclose(res.displacements_m[:, 0], [4e-3, 10e-3], rtol=0, atol=1e-15)
    # pushing into the finger takes a force into the finger, growing with the push
    assert 0 < res.forces_N[0, 0] < res.forces_N[1, 0]
    # the default idealisation: the depth law, with the design's own plane-strain weight
    from geometry import FinRayDesign
    from geometry.depth import strain_weight

    assert res.plane == "depth" and res.material == "neo-hookean" and res.contact == "pad"
    assert res.strain_weight == strain_weight("depth", FinRayDesign())
    assert all(1 <= i <= 25 for i in res.iterations)


def test_force_loading_inverts_displacement_loading(quick_mesh, node5_path):
    back = solve_reference(quick_mesh, [5], force=node5_path.forces_N)
    assert back.converged, back.message
    # both solve the same equations; Newton tolerance 1e-9 of the force scale
    np.testing.assert_allclose(back.displacements_m, node5_path.displacements_m, rtol=1e-6)
    np.testing.assert_allclose(back.tilts_rad, node5_path.tilts_rad, rtol=1e-5)


def test_multi_pad_force_and_displacement_are_inverses(quick_mesh):
    d = np.array([[2e-3, 3e-3], [4e-3, 4e-3]])
    res = solve_reference(quick_mesh, [7, 8], disp=d)
    assert res.converged, res.message
    back = solve_reference(quick_mesh, [7, 8], force=res.forces_N)
    assert back.converged, back.message
    np.testing.assert_allclose(back.displacements_m, d, rtol=1e-6)


def test_base_reaction_balances_pad_forces(node5_path):
    res = node5_path
    # the pads push in x only (frictionless): the clamp takes minus their sum
    np.testing.assert_allclose(res.base_reaction_N[:, 0], -res.forces_N.sum(axis=1), rtol=1e-8)
    assert np.all(np.abs(res.base_reaction_N[:, 1]) <= 1e-8 * np.abs(res.forces_N).max())


def test_point_contact_is_softer_than_a_pad_at_the_base(quick_mesh):
    # docs/formulas.md (choices in the reference): a flat pad that cannot tilt clamps the front beam's rotation;
    # a tilting pad and a point contact are both rotation-free, so they agree far
    # better with each other than either does with a clamped pad
    point = solve_reference(quick_mesh, [5], disp=[2e-3], contact="point")
    pad = solve_reference(quick_mesh, [5], disp=[2e-3])
    assert point.converged and pad.converged
    assert math.isnan(point.tilts_rad[0, 0])
    # softer, as the name says, and by the pad's width alone: a tilting 1.5 mm pad stiffens the face by a
    # fraction of a per cent (measured 0.3 % at node 5, 2 mm)
    softening = 1 - point.forces_N[0, 0] / pad.forces_N[0, 0]
    assert 0 < softening < 0.01, softening


def test_unknown_node_label_raises_design_error(quick_mesh):
    with pytest.raises(DesignError, match="12"):
        solve_reference(quick_mesh, [12], disp=[1e-3])
    with pytest.raises(DesignError, match="0"):
        solve_reference(quick_mesh, [0], disp=[1e-3])


@pytest.mark.parametrize("size", [0.0, -1e-3, float("nan"), 1.0, 1.5e-3, 1e-6])
def test_bad_mesh_size_raises_value_error_naming_field_and_unit(size):
    # 1 m and 1.5 mm leave less than one element through the 1 mm walls; 1 µm would mesh ~10⁹ unknowns
    with pytest.raises(ValueError, match=r"mesh_size.*\bm\b"):
        build_mesh(FinRayDesign(), mesh_size=size)


def test_bad_loading_arguments(quick_mesh):
    with pytest.raises(ValueError, match="exactly one"):
        solve_reference(quick_mesh, [5], force=[1.0], disp=[1e-3])
    with pytest.raises(ValueError, match="exactly one"):
        solve_reference(quick_mesh, [5])
    with pytest.raises(ValueError, match="shape"):
        solve_reference(quick_mesh, [5, 6], disp=[1e-3])


def test_excessive_force_returns_unconverged_result():
    # a strip (cheap) pulled far beyond what it can carry: the path stops, the
    # result says where and why, unreached values are NaN (not zero); 390 N is just inside the
    # plausibility limit E·b·h = 400 N of this strip (a larger force is refused, see below)
    res, _ = solve_strip(10e-3, 1e-3, 2e7, 0.4, 20e-3, force=[[0.01], [390]], mesh_size=0.5e-3, max_substeps=60)
    assert not res.converged
    assert res.n_reached == 1
    assert "waypoint 2 of 2" in res.message and "390 N" in res.message
    assert np.isfinite(res.displacements_m[0, 0])
    assert np.isnan(res.displacements_m[1, 0]) and np.isnan(res.forces_N[1, 0])
    json.dumps(res.to_json())  # NaN → null, still valid JSON
    with pytest.raises(ValueError, match=r"at most 400 N \(1·E·b·h"):
        solve_strip(10e-3, 1e-3, 2e7, 0.4, 20e-3, force=[[0.01], [1e4]], mesh_size=0.5e-3)


def test_json_vtu_and_plot(node5_path, tmp_path):
    import meshio

    data = node5_path.to_json()
    for key in ("nodes", "forces_N", "displacements_m", "converged", "message", "dofs", "elements"):
        assert key in data
    assert data["idealisation"] == "depth" and data["plane"].startswith("depth-aware 2D (f = 0.")
    assert data["strain_weight"] == pytest.approx(node5_path.strain_weight)
    json.dumps(data)
    write_vtu(node5_path, tmp_path / "r.vtu")
    m = meshio.read(tmp_path / "r.vtu")
    np.testing.assert_allclose(m.point_data["displacement"][:, :2], node5_path.vertex_displacements)
    assert np.all(m.cell_data["von_mises_cauchy"][0] >= 0)
    plot_deformed(node5_path, tmp_path / "r.png")
    assert (tmp_path / "r.png").stat().st_size > 1000
