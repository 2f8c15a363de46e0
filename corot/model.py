"""A planar frame model for the co-rotational solver, and its construction from a finger design (:func:`build_model`).

Effective-length models (``length_model``), with R_m = mu·R_node:

``"paper"``
    Paper Eq. (6) on every element: L0 <- L0 - 2R_m, L <- L - 2R_m.
``"joint"``
    The same substitution, but only R_m per element end that sits at a
    physical joint (mesh independent: an interior split adds no shortening).
``"rigid"``
    Rigid end zones at physical joint ends only, carried consistently into
    the co-rotated frame (see :mod:`corot.element`). Their length follows
    the joint rule ``joints``: ``"radius"``, R_m = mu·R_node at every joint
    end (the paper's joint size, whatever meets there), or ``"solid"``,
    ``zone_factor`` times the distance at which the member leaves the
    joint's solid region (the strips of the other members and the joint
    disc, :mod:`corot.joints`), the classical rigid end offset of frames.
    Where a zone is longer than half an element of the uniform mesh, the
    member's interior nodes are spread evenly over its flexible part
    (between its rigid zones), so a zone may be longer than an element of
    the uniform mesh: any beam mesh builds as long as the member itself is
    longer than its two zones.
``"none"``
    Plain elements.

``shear=True`` adds Timoshenko shear flexibility (κ = 5/6, G = E/(2(1+ν))).

Contact points (``contact_point``): ``"centre"`` (the paper's: an object
pushes the front beam's centre-line node) or ``"face"``: it pushes the
material point of the front beam's outer face at the node's height, joined
to the node by a rigid link of length h_front/2 (:func:`add_contact_links`:
the contact node moves to the face and the elements meeting there reach
the centre line through exact rigid offsets, no stiff link element).
Where the front beam turns by θ, a push at the face moves the centre line by
(h/2)(1 − cos θ) less and adds a moment (h/2)·sin θ·F about the node: small
at the soft nodes, but it carries the base segment's large rotation at
node 1 correctly (README, "Beam models"). It is where a real object (and
the continuum reference's pad) touches the finger.

Axial laws (``axial``): ``"linear"`` (Hooke, N = EA·ε, the paper's) or
``"neo-hookean"`` (the uniaxial-stress response of the continuum
reference's compressible neo-Hookean solid with the design's ν; see
:func:`corot.element.neo_hookean_uniaxial`). They differ only where a member
stretches by more than a few percent: the base segment when node 1 is
pushed past about 8 mm.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np

from geometry.depth import Idealisation
from geometry.frame import CROSS, beam_frame

from .element import ElementConstants, element_constants
from .joints import solid_lengths

__all__ = ["ModelError", "FrameModel", "build_model", "PAPER_MU", "add_contact_links", "LENGTH_MODELS", "AXIAL_LAWS",
           "CONTACT_POINTS", "KAPPA", "JOINT_RULES", "joint_arms", "root_compliance"]

LENGTH_MODELS = ("paper", "joint", "rigid", "none")

#: The paper's node-radius modification factor μ (Part II) [-], that of a spec whose ``mu`` is None.
PAPER_MU = 0.7
JOINT_RULES = ("radius", "solid")
AXIAL_LAWS = ("linear", "neo-hookean")
CONTACT_POINTS = ("centre", "face")
KAPPA = 5.0 / 6.0  # shear coefficient of a rectangular section


class ModelError(ValueError):
    """An invalid model; the message names the element or field and the unit."""


def dof_label(g: int) -> str:
    """Global DOF ``g`` (3·node + dof) as messages spell it: "frame node 3 (uy)"."""
    return f"frame node {g // 3} ({('ux', 'uy', 'θz')[g % 3]})"


def _per_element(name: str, value, n_elem: int, unit: str, allow_none: bool = False) -> np.ndarray | None:
    if value is None:
        if allow_none:
            return None
        raise ModelError(f"{name} is required ({unit})")
    raw = np.asarray(value)
    if raw.dtype.kind not in "iuf":  # a bool or a string is not a stiffness, even where numpy would convert it
        raise ModelError(f"{name} must be a number or one number per element ({unit}), got {value!r:.60}")
    arr = raw.astype(float)
    if arr.ndim == 0:
        arr = np.full(n_elem, float(arr))
    if arr.shape != (n_elem,):
        raise ModelError(f"{name} must be a number or one value per element ({n_elem}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        bad = int(np.flatnonzero(~(np.isfinite(arr) & (arr > 0)))[0])
        raise ModelError(f"{name} of element {bad} must be positive ({unit}), got {arr[bad]!r}")
    return arr


def _short_element_message(e: int, nodes, L0: float, cut, arm, member: str) -> str:
    """Why element ``e`` has no flexible length left, naming what shortens it and what to change."""
    where = f"element {e} ({member}, nodes {nodes[0]}-{nodes[1]})" if member else f"element {e} (nodes {nodes[0]}-{nodes[1]})"
    parts = []
    if np.any(cut > 0):
        ends = int(np.count_nonzero(cut > 0))
        parts.append(f"its Eq. 6 end cuts ({ends} end(s), {cut.sum() * 1e3:.4g} mm; length_model 'paper' cuts "
                     "every element end, 'joint' only ends at a joint)")
    if np.any(arm > 0):
        parts.append(f"its rigid end zones ({arm.sum() * 1e3:.4g} mm)")
    return (f"{where} has a non-positive effective length: it is {L0 * 1e3:.4g} mm long, no longer than "
            f"{' and '.join(parts)}: use fewer elements per "
            "segment, a smaller mu (or zone_factor), or length_model 'rigid', whose zones may span elements")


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
    offset : (n_elem, 2, 2) rigid offset from each element end's node to
        the beam's end point at the start [m] (it turns with the node), or
        None: an exact rigid link (:func:`add_contact_links`)
    spec : the :class:`corot.spec.BeamSpec` the model was built from, or None
    root : (n_elem, 2) rotational compliance [1/(N·m)] of a spring at each element end between its
        rigid zone and its flexible part (0 or None: none), :func:`corot.element.bending_matrix`
    design : the :class:`geometry.FinRayDesign` the model was built from (before the spec's ``E_scale``),
        or None for a generic frame
    idealisation : the :class:`geometry.depth.Idealisation` (plane, f) its members' modulus was made with,
        or None for a generic frame
    tip_node, back_top_node : the finger's tip node and the back beam's top junction
        (:class:`geometry.BeamFrame` ``tip``, ``back_top``), or None for a generic frame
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
    offset: np.ndarray | None = None
    spec: object = None
    root: np.ndarray | None = None
    design: object = None
    idealisation: object = None
    tip_node: int | None = None
    back_top_node: int | None = None

    def __repr__(self) -> str:
        n_c = len(self.contact_nodes)
        return (f"FrameModel({self.n_node} nodes, {self.n_elem} elements, {self.n_dof} DOFs"
                + (f", {n_c} contact points" if n_c else "") + (f": {self.description}" if self.description else "")
                + ")")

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
        if self.offset is not None:
            off = np.asarray(self.offset, dtype=float)
            if off.shape != (n, 2, 2) or not np.all(np.isfinite(off)):
                raise ModelError(f"offset must be finite [dx, dy] pairs in m of shape ({n}, 2, 2), got {off.shape}")
            object.__setattr__(self, "offset", off if np.any(off != 0) else None)
        ends = X[conn]  # (n_elem, 2, 2) the beams' end points
        if self.offset is not None:
            ends = ends + self.offset
        L0 = np.hypot(*(ends[:, 1] - ends[:, 0]).T)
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
        if self.root is not None:
            root = np.asarray(self.root, float)
            if root.shape != (n, 2) or not np.all(np.isfinite(root)) or np.any(root < 0):
                raise ModelError(f"root must be non-negative finite rotational compliances (1/(N·m)) of shape ({n}, 2)")
            object.__setattr__(self, "root", root if np.any(root > 0) else None)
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
            raise ModelError(_short_element_message(e, conn[e], L0[e], self.cut[e], self.arm[e],
                                                    self.member[e] if self.member else ""))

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
    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop("path_problems", None)  # solver state (compiled arrays, factors): rebuilt where it is needed
        return state

    @cached_property
    def path_problems(self) -> dict:
        """The model's path problems (:meth:`corot.path.PathProblem.of`): {free-DOF key: PathProblem}. They live in
        the model, so they go with it (a problem refers to its model: in a weak-keyed table outside it, that
        reference kept every model ever solved alive, 0.85 MB each, through an optimiser's thousands)."""
        return {}

    @cached_property
    def fd_tangent(self) -> bool:
        """True when the element tangent comes from differences of the internal force (``cut_tangent``)."""
        return self.cut_tangent == "exact" and bool(np.any(self.cut != 0))

    @cached_property
    def constants(self) -> ElementConstants:
        return element_constants(self.X, self.conn, self.EA, self.EI, self.kGA, self.arm, self.cut, self.axial_nu,
                                 self.offset, self.root)

    @cached_property
    def dofs(self) -> np.ndarray:
        """(n_elem, 6) global DOF indices 3·node + dof of each element."""
        return (3 * self.conn[:, :, None] + np.arange(3)).reshape(-1, 6)

    @cached_property
    def section_factors(self) -> tuple[np.ndarray, np.ndarray]:
        """(1/EA [1/N], c/EI [1/(N·m)]) per element, c = √(3·EI/EA) the half-depth of the rectangle with the
        element's EA and EI [m] (the strain measure of :mod:`corot.validity`)."""
        EA = np.broadcast_to(np.asarray(self.EA, dtype=float), (self.n_elem,))
        EI = np.broadcast_to(np.asarray(self.EI, dtype=float), (self.n_elem,))
        return 1.0 / EA, np.sqrt(3.0 * EI / EA) / EI

    @cached_property
    def dof_order(self) -> np.ndarray:
        """A bandwidth-reducing DOF ordering (reverse Cuthill–McKee on the nodes, :func:`node_order`)."""
        return (3 * node_order(self.n_node, self.conn)[:, None] + np.arange(3)).ravel()


def node_order(n_node: int, conn: np.ndarray) -> np.ndarray:
    """Reverse Cuthill–McKee order of the nodes of a frame (n_node,) from its elements ``conn`` (n_elem, 2).

    Breadth-first from a node of lowest degree in each connected part,
    neighbours visited by increasing degree, the order reversed (Cuthill and
    McKee 1969, George 1971). Written out rather than taken from
    ``scipy.sparse.csgraph``, whose import alone (about 0.4 s) outweighed a
    one-shot ``finray sense``; on the calibrated finger both give bandwidth 17.
    """
    nbrs = [[] for _ in range(n_node)]
    for i, j in np.asarray(conn).tolist():
        if i != j:
            nbrs[i].append(j)
            nbrs[j].append(i)
    degree = [len(set(x)) for x in nbrs]
    nbrs = [sorted(set(x), key=lambda k: (degree[k], k)) for x in nbrs]
    seen = [False] * n_node
    order = []
    for start in sorted(range(n_node), key=lambda k: (degree[k], k)):
        if seen[start]:
            continue
        seen[start] = True
        queue = [start]
        head = 0
        while head < len(queue):
            node = queue[head]
            head += 1
            for k in nbrs[node]:
                if not seen[k]:
                    seen[k] = True
                    queue.append(k)
        order.extend(queue)
    return np.asarray(order[::-1], dtype=np.int64)


def build_model(design, spec, idealisation: Idealisation | None = None) -> FrameModel:
    """The :class:`FrameModel` of ``design`` (a :class:`geometry.FinRayDesign`) by every option of ``spec``
    (a :class:`corot.spec.BeamSpec`; the module docstring says what they mean). The front door, with the
    packaged default and option changes, is :func:`corot.spec.from_design`. ``idealisation``: the
    depth's idealisation (:class:`geometry.depth.Idealisation`, the continuum reference's own record, so
    that the beam can take the same f); None: ``Idealisation.of(design, spec.plane)``.

    Raises
    ------
    ModelError
        When a member is not longer than its two rigid zones (the message
        names it, its zones and what to change).
    """
    given = design
    ideal = Idealisation.of(design, spec.plane) if idealisation is None else idealisation
    if spec.E_scale != 1.0:  # a calibration that fitted the modulus
        design = design.replace(E=design.E * spec.E_scale)
    mu = PAPER_MU if spec.mu is None else spec.mu
    frame = beam_frame(design, spec.mesh)
    R_m = mu * design.R_node
    EA, EI, kGA, E_eff = _rigidities(design, frame, spec, ideal)
    zeros = np.zeros((frame.n_elem, 2))
    arm, cut, X = zeros, zeros, frame.X
    if spec.length_model == "paper":
        cut = np.full((frame.n_elem, 2), R_m)
    elif spec.length_model == "joint":
        cut = R_m * frame.joint_end
    elif spec.length_model == "rigid":
        arm = joint_arms(design, frame, spec.mesh, spec.joints, mu, spec.zone_factor, spec.zone_root)
        X = _spread_over_flexible(frame, arm, spec)
    fixed = np.zeros(frame.n_dof, dtype=bool)
    for node in frame.clamped:
        fixed[3 * node : 3 * node + 3] = True
    neo = spec.axial == "neo-hookean"
    model = FrameModel(
        X=X,
        conn=frame.conn,
        EA=EA,
        EI=EI,
        kGA=kGA,
        arm=arm,
        cut=cut,
        fixed=fixed,
        contact_nodes=frame.contact_nodes,
        description=spec.replace(mu=mu, name=spec.name).describe() + (f" (nu = {design.nu:g})" if neo else ""),
        axial_nu=design.nu if neo else None,
        member=frame.member,
        cut_tangent=spec.cut_tangent,
        spec=spec,
        root=root_compliance(design, frame, spec.joint_spring, E_eff) if spec.length_model == "rigid" else None,
        design=given,
        idealisation=ideal,
        tip_node=frame.tip,
        back_top_node=frame.back_top,
    )
    if spec.contact_point == "face":
        # the outer face of the front beam is at x = -h_front/2 (the finger lies at x > 0)
        model = add_contact_links(model, np.tile([-design.h_front / 2, 0.0], (len(frame.contact_nodes), 1)))
    return model


def _rigidities(design, frame, spec, ideal: Idealisation):
    """(EA, EI, κGA or None, E_eff) of ``frame``'s members [N, N·m², N, Pa]: E_eff = E·modulus_factor(f, ν)
    with the plane-strain weight f of the idealisation ``ideal`` (:mod:`geometry.depth`, the continuum
    reference's law), and the shear modulus E/(2(1 + ν)), which both plane laws share."""
    A = design.b * frame.h
    E_eff = design.E * ideal.modulus_factor(design.nu)
    G = design.E / (2.0 * (1.0 + design.nu))
    return E_eff * A, E_eff * design.b * frame.h**3 / 12.0, (KAPPA * G * A if spec.shear else None), E_eff


def root_compliance(design, frame, kappa: float, E_eff: float) -> np.ndarray | None:
    """Rotational compliance (n_elem, 2) [1/(N·m)] of a spring at the root of each crossbeam, where it
    leaves its joint's rigid zone: c = κ / (E_eff·b·h²) with h the crossbeam's thickness (None if κ = 0).

    The form is that of a strip of thickness h built into an elastic body, whose root rotates by
    κ·M/(E·b·h²) under a moment M (the body's local deformation, which a rigid zone cannot give); κ
    is the rule's one constant, fitted on the training designs (``BeamSpec.joint_spring``). The front
    and back beams run through their joints and have no root there.
    """
    if not kappa:
        return None
    ends = frame.joint_end & (frame.family == CROSS)[:, None]
    return np.where(ends, kappa / (E_eff * design.b * frame.h[:, None] ** 2), 0.0)


def joint_arms(design, frame, mesh, joints: str, mu: float, zone_factor: float, zone_root: float = 0.0) -> np.ndarray:
    """Rigid zone length (n_elem, 2) [m] at every element end of ``frame`` (``design`` on ``mesh``) by the
    joint rule (0 off joints).

    ``"radius"``: mu·R_node at every joint end. ``"solid"``:

        a = zone_factor · d² / (d + zone_root · h)

    with d (``d_solid``, :func:`corot.joints.solid_lengths`) the distance
    from the joint centre at which the member's last face leaves the
    joint's solid (the other members' strips and the joint disc) and h the
    member's own thickness. A member thin against its joint (d ≫ h) is
    clamped where it leaves it, the classical rigid end offset (a →
    zone_factor·d); a member as thick as its joint bends inside it over a
    length that grows with its own depth (a ≈ zone_factor·d·d/(d +
    zone_root·h)), as a strip built into an elastic body rotates at its root.
    """
    if joints == "radius":
        return mu * design.R_node * frame.joint_end
    if joints == "solid":
        d = _solid_lengths(design, mesh)
        with np.errstate(invalid="ignore", divide="ignore"):
            arm = np.where(d > 0, zone_factor * d * d / (d + zone_root * frame.h[:, None]), 0.0)
        return arm * frame.joint_end
    raise ModelError(f"joints must be one of {JOINT_RULES}, got {joints!r}")


@lru_cache(maxsize=32)  # a fit builds the models of a few designs many times over
def _solid_lengths(design, mesh) -> np.ndarray:
    """:func:`corot.joints.solid_lengths` of ``design`` on its beam frame of ``mesh`` (read-only)."""
    out = solid_lengths(design, beam_frame(design, mesh))
    out.setflags(write=False)
    return out


def _spread_over_flexible(frame, arm: np.ndarray, spec) -> np.ndarray:
    """Node coordinates (n_node, 2) [m] with the interior nodes of each member whose zones need it spread
    evenly between its rigid zones.

    A member (segment between two physical nodes) of length L with m
    elements and zones a and b at its ends keeps the uniform mesh while
    both zones are at most half an element (L/(2m)); otherwise its m
    elements are laid over L − a − b, each end element holding its zone and
    a flexible part (L − a − b)/m. ModelError naming the member when
    a + b >= L.
    """
    X = frame.X.copy()
    members = {}
    for e, name in enumerate(frame.member):
        members.setdefault(name, []).append(e)
    for name, elems in members.items():
        chain = [frame.conn[elems[0], 0]] + [frame.conn[e, 1] for e in elems]
        start, end = frame.X[chain[0]], frame.X[chain[-1]]
        L = float(np.hypot(*(end - start)))
        a, b = arm[elems[0], 0], arm[elems[-1], 1]
        if a + b >= L:
            raise ModelError(
                f"{name} is {L * 1e3:.4g} mm long, no longer than its rigid joint zones ({a * 1e3:.4g} + "
                f"{b * 1e3:.4g} mm, joints rule {spec.joints!r}): the joints at its ends overlap. Give the design "
                "more room there (fewer crossbeams, a smaller R_node or thinner members), or use a smaller "
                "zone_factor (mu for the 'radius' rule)")
        m = len(elems)
        if max(a, b) <= L / (2 * m):
            continue  # the uniform mesh leaves each end element at least half of it flexible: kept
        t = (end - start) / L
        for i, node in enumerate(chain[1:-1], start=1):
            X[node] = start + t * (a + i / m * (L - a - b))
    return X


def add_contact_links(model: FrameModel, offsets) -> FrameModel:
    """``model`` with its contact points moved by ``offsets`` (n_contact, 2) [m] on rigid links.

    Each contact node moves to X + offset, and every element end at that
    node reaches the old position through the rigid offset −offset, which
    turns with the node (:mod:`corot.element`): the exact kinematics of a
    rigid link, without a stiff element or an extra node. A push at the
    contact point then acts on the beams through a rigid arm.
    """
    offsets = np.asarray(offsets, dtype=float)
    n = len(model.contact_nodes)
    if offsets.shape != (n, 2) or not np.all(np.isfinite(offsets)):
        raise ModelError(f"contact offsets must be finite [dx, dy] pairs in m, one per contact node ({n})")
    if np.any(np.hypot(*offsets.T) <= 0):
        raise ModelError("a contact offset has zero length (m): leave that contact point on its node")
    base = model.contact_nodes
    X = model.X.copy()
    X[base] += offsets
    shift = np.zeros((model.n_node, 2))
    shift[base] = offsets
    offset = (np.zeros((model.n_elem, 2, 2)) if model.offset is None else model.offset) - shift[model.conn]
    return dataclasses.replace(
        model,
        X=X,
        offset=offset,
        description=model.description + f" on rigid links of {np.hypot(*offsets.T).max() * 1e3:.3g} mm",
    )
