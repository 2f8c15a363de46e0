"""Rigid objects pressed into the reference solid: contact with Coulomb friction along a path.

An obstacle (cylinder of radius r, flat plate, box corner with a rounded
edge: ``obstacles``) is placed against the front face and moved by
displacement along waypoints of its pose (``grasp.solve_grasp``), or by force along a direction
(``force.solve_grasp_force``). Contact is
with any facet of the front face (``boundary``), evaluated at Gauss points
of the P2 facets: penalty with Uzawa augmentations normal to the obstacle,
Coulomb friction by return mapping along it, with the consistent tangent
(``forms``). The outcome (``results.GraspResult``) carries the pressure and
shear along the face, the patch, the resultant and its point of action.

    >>> from reference_fem.contact import Cylinder, place_against, solve_grasp, contact_boundary
    >>> pose0 = place_against(contact_boundary(mesh), Cylinder(15e-3), y0=0.032)
    >>> res = solve_grasp(mesh, Cylinder(15e-3), pose0, [[4e-3, 0.0]], mu_f=0.3)
    >>> res.force_N                        # (n_way, 2) [N]

Glossary (SI units)
-------------------
g       signed distance of a boundary point to the obstacle [m] (< 0: penetration)
n, τ    the obstacle's outward normal and tangent τ = (−n_y, n_x) at the closest point [-]
H       ∂n/∂x, the obstacle surface's curvature tensor [1/m]
p       contact pressure [Pa]; t_T tangential traction along τ [Pa]
λ_N     Uzawa multiplier [Pa]; ε_N, ε_T penalties [Pa/m]; κ = ε_N h_c / E* [-]
μ_f     Coulomb friction coefficient [-]
s       arc length along the contact boundary (the reference height on the straight face) [m]
"""

from .boundary import ContactBoundary, boundary_edges, contact_boundary, front_face_edges
from .force import solve_grasp_force
from .forms import ContactLaw, ContactState, contact_force, initial_state, point_traction
from .grasp import DEFAULT_KAPPA, GraspOptions, GraspProblem, place_against, solve_grasp
from .obstacles import (OBJECTS, SHAPES, BoxCorner, Cylinder, Ellipse, Mirrored, Plate, Pose, RoundedBox, make_obstacle,
                        plate_between, spatial_gap)
from .results import GraspResult, plot_grasp, write_grasp_vtu

__all__ = ["ContactBoundary", "boundary_edges", "contact_boundary", "front_face_edges", "ContactLaw", "ContactState",
           "contact_force", "initial_state", "point_traction", "DEFAULT_KAPPA", "GraspOptions", "GraspProblem",
           "place_against", "solve_grasp", "solve_grasp_force", "SHAPES", "OBJECTS", "BoxCorner", "Cylinder", "Plate", "Pose",
           "RoundedBox", "Ellipse", "Mirrored", "plate_between", "make_obstacle", "spatial_gap", "GraspResult", "plot_grasp", "write_grasp_vtu"]
