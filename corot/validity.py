"""Whether a solution lies within what the beam model represents: the largest strain of its members.

A co-rotational beam takes rotations of any size but keeps a small-strain
local law: plane sections, a linear moment–curvature relation and the
element's axial law (linear or neo-Hookean). A converged state whose strains
lie far beyond that is a solution of the equations, not of a material, so it
is flagged instead of returned as plain numbers.

The strain measure of an element is the surface strain of a rectangular
section with the element's EA and EI (I/A = h²/12, so the half-depth is
c = √(3·EI/EA)): ε = |N|/EA + max(|M1|, |M2|)·c/EI, from its local forces
q_l = [N, M1, M2]. For the finger's walls, which are rectangles b × h, this
is the largest axial strain at a wall's surface at an element end.

``STRAIN_LIMIT``: this linear measure reaches about 1.0 in the validated
cases of the default finger (node 1 pushed 10 mm in Table II, a 1 mm wall
bent over the few millimetres above the base, a cell where the beam model is
checked against the neo-Hookean continuum reference; docs/conventions.md), so
the limit is set half as high again, at 1.5. Beyond it the measure says that
a wall's surface would be stretched more than 2.5 times or squashed to
nothing: no state of a real finger. Frames of stiff materials reach it only
under loads far beyond any structure's strength, which is what it is for.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .assembly import evaluate
from .model import FrameModel

__all__ = ["STRAIN_LIMIT", "StrainCheck", "strain_check", "element_strains", "section_factors", "check_at"]

#: [-] surface strain beyond which a state is outside the model's validity (module docstring)
STRAIN_LIMIT = 1.5


@dataclass(frozen=True)
class StrainCheck:
    """The largest member strain of a state.

    Attributes
    ----------
    max_strain : largest surface strain ε over all elements [-]
    element : index of the element where it occurs
    limit : the validity limit it is compared with [-]
    member : the physical member that element belongs to ("" in a generic frame)
    nodes : the element's two frame nodes
    """

    max_strain: float
    element: int
    limit: float = STRAIN_LIMIT
    member: str = ""
    nodes: tuple = ()

    @property
    def ok(self) -> bool:
        """True if the state lies within the model's validity (and its strains are finite numbers)."""
        return bool(np.isfinite(self.max_strain) and self.max_strain <= self.limit)

    @property
    def message(self) -> str:
        parts = [p for p in (self.member, f"nodes {self.nodes[0]}-{self.nodes[1]}" if self.nodes else "") if p]
        where = f"element {self.element}" + (f" ({', '.join(parts)})" if parts else "")
        if self.ok:
            return f"largest strain {self.max_strain:.3%} at {where}, within the model's {self.limit:.0%}"
        return (f"largest strain {self.max_strain:.3g} ({self.max_strain:.0%}) at {where} lies beyond the "
                f"beam model's validity ({self.limit:.0%} surface strain): the loads are more than the "
                f"structure can carry as a small-strain beam")

    def to_json(self) -> dict:
        return {"max_strain": float(self.max_strain) if np.isfinite(self.max_strain) else None,
                "element": self.element, "member": self.member, "nodes": list(self.nodes), "limit": self.limit,
                "within_validity": self.ok}


def element_strains(model: FrameModel, u: np.ndarray, q_l: np.ndarray | None = None) -> np.ndarray:
    """(n_elem,) surface strain ε of every element at displacements ``u`` (n_dof,) [m, rad] (module docstring).

    ``q_l`` (n_elem, 3): the local forces [N, M1, M2] at ``u`` where the caller
    has them (:func:`corot.fast.path_kernel` returns them with its last
    equilibrium); else they are evaluated here.
    """
    if q_l is None:
        q_l = evaluate(model, np.asarray(u, dtype=float), tangent=False).q_l
    inv_EA, c_EI = section_factors(model)
    a = np.abs(q_l)
    return a[:, 0] * inv_EA + np.maximum(a[:, 1], a[:, 2]) * c_EI


def section_factors(model: FrameModel):
    """(1/EA [1/N], c/EI [1/(N·m)]) per element, c = √(3·EI/EA) the equivalent rectangle's half-depth [m];
    kept on the (immutable) model (:attr:`corot.model.FrameModel.section_factors`): a streaming sensor
    checks every sample."""
    return model.section_factors


def strain_check(model: FrameModel, u: np.ndarray, limit: float = STRAIN_LIMIT,
                 q_l: np.ndarray | None = None) -> StrainCheck:
    """The largest element strain at ``u`` (n_dof,) against ``limit`` [-] (``q_l`` as in :func:`element_strains`)."""
    eps = element_strains(model, u, q_l)
    e = int(np.argmax(eps))  # NaN is the largest for argmax: the first NaN element is named
    return check_at(model, float(eps[e]), e, limit)


def check_at(model: FrameModel, max_strain: float, element: int, limit: float = STRAIN_LIMIT) -> StrainCheck:
    """The :class:`StrainCheck` of a state whose largest strain ``max_strain`` [-] is at ``element`` of ``model``
    (a non-finite strain counts as infinite)."""
    return StrainCheck(max_strain=max_strain if np.isfinite(max_strain) else np.inf, element=int(element),
                       limit=float(limit), member=model.member[element] if model.member else "",
                       nodes=(int(model.conn[element, 0]), int(model.conn[element, 1])))
