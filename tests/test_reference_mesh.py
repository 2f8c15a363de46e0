"""The gmsh mesh of the finger: named groups, pad geometry, export, pickling."""

import pickle

import numpy as np
import pytest

from geometry import FinRayDesign, continuum_outline
from reference_fem import build_mesh, write_mesh


@pytest.fixture(scope="module")
def mesh():
    return build_mesh(FinRayDesign(), quick=True)


def test_named_boundaries_reach_skfem(mesh):
    names = set(mesh.skfem_mesh().boundaries)
    assert names == {"base"} | {f"pad_{k}" for k in range(1, 10)}


def test_each_pad_is_a_straight_face_segment_at_its_node(mesh):
    design = FinRayDesign()
    sm = mesh.skfem_mesh()
    for k, y in zip(range(1, 10), design.front_junctions()[:, 1]):
        facets = sm.boundaries[f"pad_{k}"]
        pts = sm.p[:, sm.facets[:, facets].ravel()]
        assert np.allclose(pts[0], -design.h_front / 2, atol=1e-12)
        assert pts[1].min() == pytest.approx(y - design.R_node, abs=1e-12)
        assert pts[1].max() == pytest.approx(y + design.R_node, abs=1e-12)
        length = np.abs(np.diff(sm.p[1, sm.facets[:, facets]], axis=0)).sum()
        assert length == pytest.approx(2 * design.R_node, rel=1e-12)


def test_base_is_clamped_line_across_front_and_back(mesh):
    sm = mesh.skfem_mesh()
    pts = sm.p[:, sm.facets[:, sm.boundaries["base"]].ravel()]
    assert np.allclose(pts[1], 0.0, atol=1e-12)
    assert pts[0].min() == pytest.approx(-0.5e-3, abs=1e-12)
    assert pts[0].max() > 40e-3  # the back beam's base cut


def test_solid_area_matches_outline(mesh):
    """Area of the meshed solid against a coarse independent estimate: strips minus overlaps."""
    o = continuum_outline(FinRayDesign())
    strips = sum(np.hypot(*np.subtract(m.end, m.start)) * m.h for m in o.members)
    p = mesh.points[mesh.triangles]
    area = 0.5 * np.abs(
        (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1]) - (p[:, 2, 0] - p[:, 0, 0]) * (p[:, 1, 1] - p[:, 0, 1])
    ).sum()
    # joints add discs and subtract overlaps: within a few percent of the strips alone
    assert area == pytest.approx(strips, rel=0.05)


def test_pickle_and_meshio_roundtrip(mesh, tmp_path):
    import meshio

    again = pickle.loads(pickle.dumps(mesh))
    np.testing.assert_array_equal(again.triangles, mesh.triangles)
    assert set(again.skfem_mesh().boundaries) == set(mesh.skfem_mesh().boundaries)
    write_mesh(mesh, tmp_path / "finger.vtu")
    m = meshio.read(tmp_path / "finger.vtu")
    assert len(m.cells_dict["triangle"]) == mesh.n_elem


def _median_edge_and_joint_distance(m, design):
    from geometry import continuum_outline

    p = m.points[m.triangles]
    edge = np.linalg.norm(p - np.roll(p, 1, axis=1), axis=2).mean(axis=1)
    joints = continuum_outline(design).joints
    d = np.linalg.norm(p.mean(axis=1)[:, None, :] - joints[None], axis=2).min(axis=1)
    return edge, d


def test_default_mesh_has_four_elements_through_the_wall_at_the_joints_and_two_along_the_members():
    design = FinRayDesign()
    m = build_mesh(design)
    assert m.mesh_size == pytest.approx(0.25e-3)
    edge, d = _median_edge_and_joint_distance(m, design)
    # gmsh's target size is an edge length: the median edge within a joint disc is the joint size, and
    # beyond the grading band (R_node + h/4 + 1.5 h) the quick size; 20 % covers the mesher's spread
    assert np.median(edge[d < design.R_node]) == pytest.approx(0.25e-3, rel=0.2)
    assert np.median(edge[d > design.R_node + 0.25e-3 + 1.5e-3 + 0.5e-3]) == pytest.approx(0.5e-3, rel=0.2)
    uniform = build_mesh(design, graded=False)
    assert np.median(_median_edge_and_joint_distance(uniform, design)[0]) == pytest.approx(0.25e-3, rel=0.2)
    assert uniform.n_elem > 2.5 * build_mesh(design, quick=True).n_elem
    assert m.n_elem < 0.5 * uniform.n_elem  # the grading's point: most of the finger is member middles
