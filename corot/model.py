"""A planar frame model for the co-rotational solver, and its construction from a finger design.

Effective-length models (``length_model``), with R_m = mu·R_node:

``"paper"``
    Paper Eq. (6) on every element: L0 <- L0 - 2R_m, L <- L - 2R_m.
``"joint"``
    The same substitution, but only R_m per element end that sits at a
    physical joint (mesh independent: an interior split adds no shortening).
``"rigid"``
    Rigid end zones of length R_m at physical joint ends only, carried
    consistently into the co-rotated frame (see :mod:`corot.element`).
``"none"``
    Plain elements.

``shear=True`` adds Timoshenko shear flexibility (κ = 5/6, G = E/(2(1+ν))).

Axial laws (``axial``): ``"linear"`` (Hooke, N = EA·ε, the paper's) or
``"neo-hookean"`` (the uniaxial-stress response of the continuum
reference's compressible neo-Hookean solid with the design's ν; see
:func:`corot.element.neo_hookean_uniaxial`). They differ only where a member
stretches by more than a few percent: the base segment when node 1 is
pushed past about 8 mm.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .element import ElementConstants, element_constants

__all__ = ["ModelError", "FrameModel", "from_design", "LENGTH_MODELS", "AXIAL_LAWS", "KAPPA"]

LENGTH_MODELS = ("paper", "joint", "rigid", "none")
AXIAL_LAWS = ("linear", "neo-hookean")
KAPPA = 5.0 / 6.0  # shear coefficient of a rectangular section


class ModelError(ValueError):
    """An invalid model; the message names the element or field and the unit."""


def _per_element(name: str, value, n_elem: int, unit: str, allow_none: bool = False) -> np.ndarray | None:
    if value is None:
        if allow_none:
            return None
        raise ModelError(f"{name} is required ({unit})")
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n_elem, float(arr))
    if arr.shape != (n_elem,):
        raise ModelError(f"{name} must be a number or one value per element ({n_elem}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        bad = int(np.flatnonzero(~(np.isfinite(arr) & (arr > 0)))[0])
        raise ModelError(f"{name} of element {bad} must be positive ({unit}), got {arr[bad]!r}")
    return arr


@dataclass(frozen=True, eq=False)
class FrameModel:
    """A planar frame of co-rotational beams. SI units; three DOFs per node (ux, uy, θz).

    Attributes
    ----------
    X : (n_node, 2) nodal coordinates [m]
    conn : (n_elem, 2) element node indices
    EA : (n_elem,) axial rigidity [N]
    EI : (n_elem,) flexural rigidity [N·m²]
    kGA : (n_elem,) shear rigidity κGA [N], or None (Euler–Bernoulli)
    arm : (n_elem, 2) rigid end-zone length at each element end [m]
    cut : (n_elem, 2) literal effective-length shortening at each end [m]
    fixed : (n_dof,) bool, supported DOFs
    contact_nodes : (n,) node of contact label k at position k-1 (empty for a generic frame)
    description : text naming the options, for reports
    axial_nu : Poisson's ratio of the neo-Hookean axial law [-], or None for Hooke's law
    member : (n_elem,) name of the physical member of each element, for
        messages (empty for a generic frame)
    cut_tangent : "exact" or "paper". With a literal Eq. 6 ``cut`` the
        paper's closed-form tangent (Algorithm 2) is not the derivative of its
        own internal force (that derivative is not even symmetric: the
        substitution has no strain energy), so Newton converges only
        linearly (about 80 iterations an increment on the dense mesh at
        mu = 0.5). "exact" (default) takes the element tangent from central
        differences of the internal force instead (the equilibria are the
        same; Newton converges in a few iterations); "paper" keeps
        Algorithm 2 literally. Without ``cut`` both are the closed form.
    """

    X: np.ndarray
    conn: np.ndarray
    EA: np.ndarray
    EI: np.ndarray
    kGA: np.ndarray | None
    arm: np.ndarray
    cut: np.ndarray
    fixed: np.ndarray
    contact_nodes: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    description: str = ""
    axial_nu: float | None = None
    member: tuple = ()
    cut_tangent: str = "exact"

    def __post_init__(self) -> None:
        X = np.asarray(self.X, dtype=float)
        if X.ndim != 2 or X.shape[1] != 2 or len(X) < 2:
            raise ModelError(f"nodes must be a list of [x, y] pairs in m, got shape {X.shape}")
        conn = np.asarray(self.conn, dtype=np.int64)
        if conn.ndim != 2 or conn.shape[1] != 2 or len(conn) < 1:
            raise ModelError(f"elements must be a list of [i, j] node pairs, got shape {conn.shape}")
        if conn.min() < 0 or conn.max() >= len(X):
            raise ModelError(f"element node indices must lie in 0..{len(X) - 1} (0-based)")
        n = len(conn)
        L0 = np.hypot(*(X[conn[:, 1]] - X[conn[:, 0]]).T)
        if np.any(L0 <= 0):
            e = int(np.flatnonzero(L0 <= 0)[0])
            raise ModelError(f"element {e} joins node {conn[e, 0]} to itself or to a coincident node (zero length, m)")
        object.__setattr__(self, "X", X)
        object.__setattr__(self, "conn", conn)
        object.__setattr__(self, "EA", _per_element("A·E (EA)", self.EA, n, "N"))
        object.__setattr__(self, "EI", _per_element("E·I (EI)", self.EI, n, "N·m²"))
        object.__setattr__(self, "kGA", _per_element("κ·G·A", self.kGA, n, "N", allow_none=True))
        for name in ("arm", "cut"):
            arr = np.zeros((n, 2)) if getattr(self, name) is None else np.asarray(getattr(self, name), float)
            if arr.shape != (n, 2) or np.any(arr < 0):
                raise ModelError(f"{name} must be non-negative lengths (m) of shape ({n}, 2)")
            object.__setattr__(self, name, arr)
        fixed = np.asarray(self.fixed, dtype=bool)
        if fixed.shape != (3 * len(X),):
            raise ModelError(f"fixed must be a bool mask over the {3 * len(X)} DOFs")
        if not fixed.any():
            raise ModelError("the frame has no supports: fix at least one node (a free frame is a mechanism)")
        object.__setattr__(self, "fixed", fixed)
        object.__setattr__(self, "contact_nodes", np.asarray(self.contact_nodes, dtype=np.int64))
        if self.axial_nu is not None:
            nu = float(self.axial_nu)
            if not 0.0 <= nu < 0.5:
                raise ModelError(f"axial_nu (Poisson's ratio of the neo-Hookean axial law, -) must lie in [0, 0.5), "
                                 f"got {self.axial_nu!r}")
            object.__setattr__(self, "axial_nu", nu)
        object.__setattr__(self, "member", tuple(str(x) for x in self.member))
        if self.cut_tangent not in ("exact", "paper"):
            raise ModelError(f"cut_tangent must be 'exact' or 'paper', got {self.cut_tangent!r}")
        if self.member and len(self.member) != n:
            raise ModelError(f"member must name every element ({n}), got {len(self.member)} names")
        l_eff = L0 - self.cut.sum(1) - self.arm.sum(1)
        if np.any(l_eff <= 0):
            e = int(np.flatnonzero(l_eff <= 0)[0])
            raise ModelError(
                f"element {e} (nodes {conn[e, 0]}-{conn[e, 1]}) has a non-positive effective length: "
                f"L0 = {L0[e] * 1e3:.4g} mm minus end shortening "
                f"{(self.cut[e].sum() + self.arm[e].sum()) * 1e3:.4g} mm = {l_eff[e] * 1e3:.4g} mm. "
                "The per-element rule (paper Eq. 6) shortens every element end; use a coarser mesh, "
                "a smaller mu, or length_model 'joint' or 'rigid'"
            )

    # ------------------------------------------------------------------ sizes
    @property
    def n_node(self) -> int:
        return len(self.X)

    @property
    def n_elem(self) -> int:
        return len(self.conn)

    @property
    def n_dof(self) -> int:
        return 3 * len(self.X)

    # ------------------------------------------------------------------ derived, cached
    @cached_property
    def fd_tangent(self) -> bool:
        """True when the element tangent comes from differences of the internal force (``cut_tangent``)."""
        return self.cut_tangent == "exact" and bool(np.any(self.cut != 0))

    @cached_property
    def constants(self) -> ElementConstants:
        return element_constants(self.X, self.conn, self.EA, self.EI, self.kGA, self.arm, self.cut, self.axial_nu)

    @cached_property
    def dofs(self) -> np.ndarray:
        """(n_elem, 6) global DOF indices 3·node + dof of each element."""
        return (3 * self.conn[:, :, None] + np.arange(3)).reshape(-1, 6)

    @cached_property
    def dof_order(self) -> np.ndarray:
        """A bandwidth-reducing DOF ordering (reverse Cuthill–McKee on the nodes)."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import reverse_cuthill_mckee

        n = self.n_node
        A = coo_matrix((np.ones(2 * self.n_elem), (self.conn.ravel(), self.conn[:, ::-1].ravel())), shape=(n, n))
        perm = reverse_cuthill_mckee(A.tocsr(), symmetric_mode=True)
        return (3 * perm[:, None] + np.arange(3)).ravel()

    def with_options(self, **changes) -> "FrameModel":
        import dataclasses

        return dataclasses.replace(self, **changes)


def from_design(
    design,
    mesh: str | int = "dense",
    length_model: str = "rigid",
    mu: float | None = None,
    shear: bool = True,
    axial: str = "linear",
    cut_tangent: str = "exact",
) -> FrameModel:
    """Build the beam model of a :class:`geometry.FinRayDesign`.

    Parameters
    ----------
    design : geometry.FinRayDesign
    mesh : "sparse" (30 nodes / 38 elements), "dense" (68 / 76) or elements per segment
    length_model : "paper", "joint", "rigid" or "none" (module docstring)
    mu : node-radius modification factor; ``design.mu`` when None
    shear : Timoshenko shear flexibility
    axial : "linear" (Hooke) or "neo-hookean" axial law (module docstring)
    """
    from geometry import beam_frame

    if length_model not in LENGTH_MODELS:
        raise ModelError(f"length_model must be one of {LENGTH_MODELS}, got {length_model!r}")
    if axial not in AXIAL_LAWS:
        raise ModelError(f"axial must be one of {AXIAL_LAWS}, got {axial!r}")
    mu = design.mu if mu is None else float(mu)
    if not np.isfinite(mu) or mu < 0:
        raise ModelError(f"mu (node-radius modification factor, -) must be >= 0, got {mu!r}")
    frame = beam_frame(design, mesh)
    R_m = mu * design.R_node
    A = design.b * frame.h
    I = design.b * frame.h**3 / 12.0
    G = design.E / (2.0 * (1.0 + design.nu))
    zeros = np.zeros((frame.n_elem, 2))
    arm, cut = zeros, zeros
    if length_model == "paper":
        cut = np.full((frame.n_elem, 2), R_m)
    elif length_model == "joint":
        cut = R_m * frame.joint_end
    elif length_model == "rigid":
        arm = R_m * frame.joint_end
    fixed = np.zeros(frame.n_dof, dtype=bool)
    for node in frame.clamped:
        fixed[3 * node : 3 * node + 3] = True
    return FrameModel(
        X=frame.X,
        conn=frame.conn,
        EA=design.E * A,
        EI=design.E * I,
        kGA=KAPPA * G * A if shear else None,
        arm=arm,
        cut=cut,
        fixed=fixed,
        contact_nodes=frame.contact_nodes,
        description=(
            f"{mesh} mesh ({frame.n_node} nodes, {frame.n_elem} elements), length model '{length_model}', "
            f"mu = {mu:g} (R_m = {R_m * 1e3:.4g} mm), {'Timoshenko' if shear else 'Euler-Bernoulli'}"
            + (f", neo-Hookean axial law (nu = {design.nu:g})" if axial == "neo-hookean" else "")
        ),
        axial_nu=design.nu if axial == "neo-hookean" else None,
        member=frame.member,
        cut_tangent=cut_tangent,
    )
