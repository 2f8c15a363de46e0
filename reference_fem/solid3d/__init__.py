"""A 3D continuum reference of the finger for spot checks of the 2D idealisation.

The 2D reference mesh (gmsh triangles of the outline) is extruded over half
the finger's depth b into 18-node quadratic wedges (P2 triangle × quadratic
segment), the depth's mid-plane a symmetry plane; the solid is the same
compressible neo-Hookean law as the 2D reference, in 3D (no plane
assumption); the base is clamped over the whole depth and the frictionless
pads span the whole depth, translating and tilting about the depth axis.
Loading by displacement or force, results as ``ReferenceResult``.

    >>> from reference_fem import build_mesh
    >>> from reference_fem.solid3d import extrude, solve_solid3d
    >>> mesh3 = extrude(build_mesh(design, quick=True), n_layer=4)
    >>> res = solve_solid3d(mesh3, nodes=[5], disp=[[2e-3], [6e-3]])
    >>> res.forces_N          # the whole finger's pad forces (2 × the half model's) [N]

Glossary (SI units)
-------------------
X, Y, Z     reference coordinates [m]; Z across the depth, 0 on the mid-plane, b/2 on the free face
u           displacement [m]; u0, φ, ψ = φ·R_node pad translation, tilt, scaled tilt
F, J        deformation gradient, det F [-]; P first Piola–Kirchhoff stress [Pa]; A = ∂P/∂F [Pa]
λ, μ        Lamé constants [Pa]; E, ν Young's modulus [Pa], Poisson's ratio [-]
n_layer     element layers over b/2; grading: first over last layer thickness
T           u = T q, the supports, symmetry and pads; q the reduced unknowns
"""

from .material import neo_hookean_3d, von_mises_3d
from .mesh import ExtrudedMesh, extrude, layer_planes
from .solver import PadProblem, pad_problem, solve_solid3d

__all__ = ["extrude", "ExtrudedMesh", "layer_planes", "solve_solid3d", "pad_problem", "PadProblem",
           "neo_hookean_3d", "von_mises_3d"]
