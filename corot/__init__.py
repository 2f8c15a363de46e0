"""Co-rotational 2D beam frames: element kernels, assembly, force and displacement control.

Glossary (SI units): X nodal coordinates [m]; u displacements (ux, uy [m],
θz [rad]) with global index 3·node + dof; L0, L initial/current element
length [m]; β0 initial angle [rad]; q_l = [N, M1, M2] local forces [N, N·m];
F_int internal forces [N, N·m]; K_t tangent stiffness; λ load factor;
F_ref reference load [N]; n_inc increments; R_m = μ·R_node effective-length
modification [m] (paper Eq. 6); markers: ξ place along an element's
chord [-], σ marker noise [m], χ² whitened residual sum [-].
"""

from .assembly import BandedSystem, SingularTangent, assemble_sparse, assemble_vector, evaluate
from .control import (
    DEFAULT_TOL,
    ToleranceWarning,
    solve_displacement_control,
    solve_force_control,
    solve_paper_displacement_control,
    solve_path,
)
from .contact_control import ContactControl
from .controls import ArcControls, NewtonControls, PaperControls, PathControls, WarmStart
from .element import ElementState, element_constants, element_state
from .estimate import Estimate, MarkerEstimator, estimate_contacts
from .finger import PushResult, SenseResult, contact_dofs, push, sense
from .frame_io import FrameSpec, load_frame, solve_frame
from .markers import MarkerSet, read_markers, write_markers
from .model import AXIAL_LAWS, CONTACT_POINTS, KAPPA, LENGTH_MODELS, FrameModel, ModelError, add_contact_links
from .path import Loading, PathProblem
from .results import SolveResult
from .sensor import Reading, Sensor
from .spec import DEFAULT as DEFAULT_SPEC
from .spec import BeamSpec, Finger, from_design

__all__ = [
    "BandedSystem",
    "SingularTangent",
    "assemble_sparse",
    "assemble_vector",
    "evaluate",
    "solve_path",
    "DEFAULT_TOL",
    "ToleranceWarning",
    "solve_force_control",
    "solve_displacement_control",
    "solve_paper_displacement_control",
    "ElementState",
    "element_constants",
    "element_state",
    "SenseResult",
    "PushResult",
    "sense",
    "push",
    "contact_dofs",
    "FrameSpec",
    "load_frame",
    "solve_frame",
    "FrameModel",
    "ModelError",
    "from_design",
    "add_contact_links",
    "CONTACT_POINTS",
    "KAPPA",
    "LENGTH_MODELS",
    "SolveResult",
    "PathProblem",
    "Sensor",
    "Reading",
    "MarkerSet",
    "read_markers",
    "write_markers",
    "MarkerEstimator",
    "Estimate",
    "estimate_contacts",
    "BeamSpec",
    "DEFAULT_SPEC",
    "Finger",
    "ContactControl",
    "Loading",
    "NewtonControls",
    "ArcControls",
    "PathControls",
    "PaperControls",
    "WarmStart",
]
