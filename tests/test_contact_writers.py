"""A grasp's result goes to JSON, VTU and a figure, and what is read back is what was computed."""

import json

import meshio
import numpy as np

from reference_fem.contact import (Cylinder, contact_boundary, place_against, plot_grasp, solve_grasp,
                                   spatial_gap, write_grasp_vtu)
from reference_fem.contact.blocks import build_block_mesh


def test_grasp_result_round_trips_through_json_and_vtu(tmp_path):
    mesh = build_block_mesh(width=4e-3, depth=2e-3, E=20e6, nu=0.4, b=0.02, size_near=0.4e-3)
    bd = contact_boundary(mesh)
    ob = Cylinder(5e-3)
    res = solve_grasp(mesh, ob, place_against(bd, ob, 2e-3, x_face=0.0), [[20e-6, 0.0], [40e-6, 2e-6]], mu_f=0.3,
                      plane="strain", boundary=bd)
    assert res.converged, res.message
    d = json.loads(json.dumps(res.to_json()))
    assert d["object"] == "cylinder" and d["mu_f"] == 0.3
    assert np.allclose(d["force_N"], res.force_N) and np.allclose(d["pressure_Pa"], res.pressure_Pa)
    # the resultant is the integral of the tractions written out: Σ w (p n + t_T τ) over the face, n and τ
    # the obstacle's at the written contact positions
    pose = res.pose0.moved(res.waypoints[-1, :2])
    _, n, _ = spatial_gap(ob, pose, res.x_m[-1])
    tau = np.column_stack([-n[:, 1], n[:, 0]])
    t = res.pressure_Pa[-1][:, None] * n + res.shear_Pa[-1][:, None] * tau
    assert np.allclose((bd.w.ravel()[:, None] * t).sum(axis=0), res.force_N[-1], rtol=1e-9, atol=1e-12)
    assert np.count_nonzero(res.shear_Pa[-1]) > 0  # friction carried part of it
    write_grasp_vtu(res, tmp_path / "g.vtu")
    m = meshio.read(tmp_path / "g.vtu")
    assert np.allclose(m.point_data["displacement"][:, :2], res.vertex_displacements(-1))
    c = meshio.read(tmp_path / "g_contact.vtu")
    assert np.allclose(c.point_data["pressure_Pa"], res.pressure_Pa[-1])
    assert np.allclose(c.point_data["shear_Pa"], res.shear_Pa[-1])
    plot_grasp(res, tmp_path / "g.png")
    assert (tmp_path / "g.png").stat().st_size > 10_000
