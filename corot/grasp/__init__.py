"""Grasping in the beam model: the finger's face meets a rigid object, with Coulomb friction.

The room's steps, in the order of the data flow:

``face``      the contact face on the frame: Gauss points of the front beam's outer face (and the
              rounded tip), material points of the elements' interpolated shape (the marker kinematics,
              :mod:`corot.markers`) with the second derivative of their position
``law``       the contact law: penalty with Uzawa augmentations normal to the object, Coulomb friction
              by return mapping, in the object's body frame
``system``    the gripper as one system: two frames and the free object's pose (x, y, θ), residual,
              consistent tangent, the bordered Newton correction
``loadpath``  the steps of a path: Newton with Uzawa augmentations, marching, the first touch; one finger
              against an object on a prescribed path (:func:`solve_beam_push`, the continuum
              reference's ``solve_grasp``)
``gripper``   the two-finger grasp of a :class:`geometry.gripper.GraspSetup`: close on the object (held
              until both fingers touch, then free), pull until slip or hang the weight
              (:func:`solve_beam_grasp`)
``results``   :class:`BeamGraspResult` (frozen, strict JSON), :class:`FingerContact`, :class:`PullPath`

Glossary (SI units): ξ body-frame position of a face point [m]; g gap [m] (< 0 penetration); n, τ
the object's normal and tangent [-]; p normal traction and t_T tangential traction per face length
[N/m]; ε_N, ε_T penalties [N/m²], ε = κ E b / h_front; λ_N Uzawa multiplier [N/m]; μ_f Coulomb
coefficient [-]; w the face length a point stands for [m]; s arc length along the face [m];
q = (c_x, c_y, θ) the object's pose [m, m, rad]; stroke each base's travel towards the centre [m].
"""

from .face import Face, contact_face, hessian_contracted
from .law import BeamContactLaw, ContactHistory, Traction, traction
from .gripper import mirror_symmetric, solve_beam_grasp
from .loadpath import BeamGraspControls, BeamPushResult, build_system, solve_beam_push
from .results import BeamGraspResult, FingerContact, PullPath
from .system import GraspSystem

__all__ = ["Face", "contact_face", "hessian_contracted", "BeamContactLaw", "ContactHistory", "Traction", "traction",
           "mirror_symmetric", "BeamGraspControls", "BeamPushResult", "build_system", "solve_beam_grasp",
           "solve_beam_push", "BeamGraspResult", "FingerContact", "PullPath", "GraspSystem"]
