"""Independent nonlinear continuum reference of the Fin-Ray finger (gmsh + scikit-fem).

The finger outline (geometry.continuum_outline) is meshed with gmsh's
OpenCASCADE kernel into linear triangles and solved with quadratic P2
displacements: total-Lagrangian large deformation, compressible
Neo-Hookean (or St Venant–Kirchhoff), true plane stress with out-of-plane
thickness b (or plane strain). Contact pads on the straight front face
translate and tilt without friction and are loaded by force or by
displacement along a path of waypoints.

    >>> from reference_fem import build_mesh, solve_reference
    >>> mesh = build_mesh(design, quick=True)
    >>> res = solve_reference(mesh, nodes=[5], disp=[[2e-3], [10e-3]])
    >>> res.forces_N          # (n_way, n_pad) [N]

Glossary (SI units)
-------------------
X, Y        reference coordinates [m]; x right, y up
u           displacement field [m]; u0 pad x-displacement at its centre [m]
φ           pad tilt, ∂u_x/∂Y along the pad [-]
y0          pad centre height (node height) [m]; R_node pad half length [m]
F           deformation gradient [-]; J = det F₃ volume ratio [-]
C, E        right Cauchy–Green and Green–Lagrange strain [-]
P, S        first and second Piola–Kirchhoff stress [Pa]
A = ∂P/∂F   material tangent [Pa]
λ, μ        Lamé constants [Pa]; λ* = 2λμ/(λ+2μ) plane-stress λ [Pa]
λ₃          out-of-plane stretch (plane stress) [-]
E, ν        Young's modulus [Pa], Poisson's ratio [-]
b           out-of-plane thickness [m]; h member thickness [m]
f_int, K    internal force [N] and tangent stiffness [N/m]
T           pad transformation u = T q
"""

from .convergence import ConvergenceStudy, mesh_convergence
from .material import cauchy_von_mises, lame, stress_and_tangent
from .mesh import (
    PadAt,
    ReferenceMesh,
    build_mesh,
    build_strip_mesh,
    default_mesh_size,
    write_mesh,
)
from .results import ReferenceResult, plot_deformed, write_vtu
from .solver import solve_reference, solve_strip

__all__ = [
    "build_mesh",
    "build_strip_mesh",
    "default_mesh_size",
    "write_mesh",
    "ReferenceMesh",
    "PadAt",
    "solve_reference",
    "solve_strip",
    "ReferenceResult",
    "write_vtu",
    "plot_deformed",
    "mesh_convergence",
    "ConvergenceStudy",
    "stress_and_tangent",
    "cauchy_von_mises",
    "lame",
]
