"""Claims on the joint zones: where a member leaves its joint (closed forms), and models at any beam mesh.

The distances ``d_solid`` of ``corot.joints`` are found numerically (a scan
and bisection on the convex strips of the continuum outline); here they are
checked against the closed forms of the module docstring, computed in the
test from the design's numbers alone.
"""

import math

import numpy as np
import pytest

from corot import ModelError, from_design, sense
from corot.joints import solid_lengths
from corot.spec import DEFAULT
from geometry import FinRayDesign, beam_frame

# the exits are bisected to round-off, each face probed 1e-12 m outside itself: 1e-11 m (1e-8 mm) is far
# below any length the model uses
TOL = 1e-11


def _ends(design, mesh=2):
    """{(member, end): d_solid [m]} over the joint ends of the design's frame."""
    frame = beam_frame(design, mesh)
    d = solid_lengths(design, frame)
    out = {}
    for e, end in zip(*np.nonzero(frame.joint_end)):
        out.setdefault((frame.member[e], int(end)), d[e, end])
    return out


def _back_angle(design):
    """Angle between a horizontal crossbeam and the back beam [rad]."""
    return math.atan2(design.height, design.width)


def test_default_joints_match_the_closed_forms():
    d = FinRayDesign()
    a = 0.5e-3  # every wall is 1 mm
    disc = math.sqrt(d.R_node**2 - a**2)
    phi = _back_angle(d)
    back = (a + a * math.cos(phi)) / math.sin(phi)  # a strip crossing at phi, both faces out
    tip_phi = math.atan2(d.width, d.height)  # front and back beams at the tip
    tip = (a + a * math.cos(tip_phi)) / math.sin(tip_phi)
    ends = _ends(d)
    assert ends[("crossbeam 4", 0)] == pytest.approx(disc, abs=TOL)  # the disc (the front strip gives 0.5 mm)
    assert ends[("front beam, node 3 to node 4", 1)] == pytest.approx(disc, abs=TOL)
    assert ends[("crossbeam 4", 1)] == pytest.approx(back, abs=TOL)
    assert ends[("front beam, node 9 to the tip", 1)] == pytest.approx(tip, abs=TOL)
    assert ends[("back beam, node 9 to the tip", 1)] == pytest.approx(tip, abs=TOL)


@pytest.mark.parametrize("h_front, h_back", [(0.5e-3, 1e-3), (1.5e-3, 1e-3), (2e-3, 1e-3), (1e-3, 2e-3)])
def test_front_and_back_beams_leave_each_other_at_the_tip_whatever_their_thickness(h_front, h_back):
    # where the clipped front face cuts the tip's joint, a face of the thicker beam starts outside the
    # solid and meets the other beam's strip further along: its exit is still the strips' closed form,
    # (a_other + a_own·cos φ)/sin φ with φ the angle between the beams
    d = FinRayDesign(h_front=h_front, h_back=h_back)
    phi = math.atan2(d.width, d.height)
    ends = _ends(d)
    front = (h_back / 2 + h_front / 2 * math.cos(phi)) / math.sin(phi)
    back = (h_front / 2 + h_back / 2 * math.cos(phi)) / math.sin(phi)
    assert ends[("front beam, node 9 to the tip", 1)] == pytest.approx(max(front, _disc(d, h_front)), abs=TOL)
    assert ends[("back beam, node 9 to the tip", 1)] == pytest.approx(max(back, _disc(d, h_back)), abs=TOL)


def _disc(design, h):
    return math.sqrt(max(design.R_node**2 - (h / 2) ** 2, 0.0))


def test_a_buried_disc_leaves_the_other_members_strip():
    # crossbeams 2 mm thick bury the 0.75 mm disc: the crossbeam leaves at the front beam's face (0.5 mm),
    # the front beam at the crossbeam's faces (1 mm)
    d = FinRayDesign(h_cross=2e-3)
    ends = _ends(d)
    assert ends[("crossbeam 5", 0)] == pytest.approx(0.5e-3, abs=TOL)
    assert ends[("front beam, node 4 to node 5", 1)] == pytest.approx(1e-3, abs=TOL)
    assert ends[("front beam, node 5 to node 6", 0)] == pytest.approx(1e-3, abs=TOL)


def test_an_inclined_crossbeam_leaves_the_front_beam_later_on_its_upper_side():
    # a crossbeam rising at alpha leaves the vertical front strip (half-thickness a_f) when its far face
    # clears it: s = (a_f + a_c sin(alpha))/cos(alpha). The front beam leaves the crossbeam where the
    # crossbeam's faces y = x tan(alpha) +- a_c/cos(alpha) cross the front beam's back face x = a_f (the
    # crossbeam ends at the joint, so only its own side counts): a_c/cos(alpha) + a_f tan(alpha) above,
    # a_c/cos(alpha) - a_f tan(alpha) below; the disc gives sqrt(R^2 - a^2) = 0.332 mm, less than each
    alpha, a = 0.3, 0.5e-3
    d = FinRayDesign(alpha=alpha, R_node=0.6e-3)
    ends = _ends(d)
    assert ends[("crossbeam 5", 0)] == pytest.approx((a + a * math.sin(alpha)) / math.cos(alpha), abs=TOL)
    assert ends[("front beam, node 5 to node 6", 0)] == pytest.approx(a / math.cos(alpha) + a * math.tan(alpha),
                                                                       abs=TOL)
    below = a / math.cos(alpha) - a * math.tan(alpha)
    assert below > math.sqrt(0.6e-3**2 - a**2)
    assert ends[("front beam, node 4 to node 5", 1)] == pytest.approx(below, abs=TOL)


def test_the_zones_are_a_property_of_the_design_not_of_the_beam_mesh():
    d = FinRayDesign(n_crossbeams=7, h_back=1.5e-3)
    assert _ends(d, 1) == pytest.approx(_ends(d, 5), abs=TOL)


@pytest.mark.parametrize("design", [FinRayDesign(), FinRayDesign(R_node=1e-3), FinRayDesign(n_crossbeams=12)],
                         ids=["default", "R_node 1 mm", "12 crossbeams"])
def test_any_beam_mesh_builds_and_the_forces_converge(design):
    # the old model could not be built at 6 elements per segment on the last two (a rigid zone longer than
    # an element of the top crossbeam), nor the default at 8. With the zones spanning elements every mesh
    # builds; forces at 6, 8 and 12 elements per segment agree to 0.1 % (nodes 2-8 are mesh-converged to
    # that from 3 elements per segment, docs/models.md)
    forces = []
    for mesh in (1, 6, 8, 12):
        model = from_design(design, mesh=mesh)
        forces.append(sense(model, [5], [8e-3]).forces_N[0])
    assert forces[1] == pytest.approx(forces[3], rel=1e-3)
    assert forces[2] == pytest.approx(forces[3], rel=1e-3)


def test_interior_nodes_lie_evenly_on_the_flexible_part():
    design = FinRayDesign()
    model = from_design(design, mesh=4, contact_point="centre")
    frame = beam_frame(design, 4)
    elems = [e for e, m in enumerate(frame.member) if m == "crossbeam 9"]
    L = np.hypot(*(model.X[model.conn[elems, 1]] - model.X[model.conn[elems, 0]]).T)
    flexible = L - model.arm[elems].sum(axis=1)
    assert np.allclose(flexible, flexible[0], rtol=1e-12, atol=0)  # every element's flexible part equal
    assert model.arm[elems[0], 0] > 0 and model.arm[elems[-1], 1] > 0


def test_overlapping_zones_name_the_member_and_the_constant_to_change():
    with pytest.raises(ModelError) as info:
        from_design(FinRayDesign(), spec=DEFAULT.replace(joints="solid", zone_factor=5.0, zone_root=0.0))
    msg = str(info.value)
    assert "crossbeam 9" in msg or "tip" in msg
    assert "zone_factor" in msg and "overlap" in msg
    assert "Eq. 6" not in msg


def test_the_per_element_rule_is_named_only_where_it_is_used():
    with pytest.raises(ModelError) as info:
        from_design(FinRayDesign(), mesh=12, length_model="paper", mu=0.7)
    assert "Eq. 6" in str(info.value) and "'paper' cuts every element end" in str(info.value)
