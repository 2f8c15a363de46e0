"""One specification of a finger's beam model: :class:`BeamSpec`.

A frozen record of every option that turns a :class:`geometry.FinRayDesign`
into a :class:`corot.model.FrameModel` (beam mesh, effective-length model
and μ, shear, axial law, contact point, tangent of Eq. 6 cuts). It builds
the model (:meth:`BeamSpec.build`), describes it in one line
(:meth:`BeamSpec.describe`), and serialises to and from JSON
(:meth:`BeamSpec.to_dict`, :meth:`BeamSpec.from_dict`). ``DEFAULT`` is the
packaged calibrated model (``corot/data/default_model.json``, the best of
``finray calibrate``: validation/data/calibration.json), used by
:func:`corot.from_design` and by ``finray sense``/``push`` for every option
not given.
"""

from __future__ import annotations

import dataclasses
import functools
import json
from dataclasses import dataclass, field
from importlib import resources

import numpy as np

from geometry.depth import DEFAULT_PLANE, PLANES, Idealisation
from geometry.design import FinRayDesign
from geometry.inputs import InputError, loads_json, read_text

from .model import (
    AXIAL_LAWS,
    CONTACT_POINTS,
    JOINT_RULES,
    LENGTH_MODELS,
    PAPER_MU,
    FrameModel,
    ModelError,
    build_model,
)
from geometry.outputs import dumps_strict, write_text

__all__ = ["BeamSpec", "DEFAULT", "PAPER_MU", "Finger", "default_spec", "load_spec", "save_spec", "from_design",
           "joint_rule"]

_MESHES = ("sparse", "dense")

#: the options of the rigid zones' rule: giving mu without one of them selects the "radius" rule
_JOINT_OPTIONS = frozenset({"joints", "zone_factor", "zone_root"})


def joint_rule(changes: dict) -> dict:
    """``changes`` of a :class:`BeamSpec` with the one rule of option changes: a node-radius factor ``mu``
    given without a joint option selects ``joints="radius"`` (mu is that rule's constant)."""
    if changes.get("mu") is not None and not _JOINT_OPTIONS & set(changes):
        return {**changes, "joints": "radius"}
    return changes



@dataclass(frozen=True)
class BeamSpec:
    """The options of a finger's beam model (see :func:`from_design` and :mod:`corot.model` for their meaning).

    Attributes
    ----------
    mesh : "sparse", "dense" or elements per segment (int >= 1)
    length_model : "paper", "joint", "rigid" or "none"
    mu : node-radius modification factor [-], R_m = mu·R_node (paper Eq. 6), or None for the paper's
        :data:`PAPER_MU`
    shear : Timoshenko shear flexibility
    axial : "linear" or "neo-hookean"
    contact_point : "centre" or "face"
    cut_tangent : "exact" or "paper"
    name : a short name for reports ("" for an unnamed variant)
    joints : rule of the rigid zones' length (``length_model="rigid"``):
        "radius" (mu·R_node at every joint end) or "solid" (``zone_factor``
        times where the member leaves the joint's solid region,
        :mod:`corot.joints`)
    zone_factor : rigid-zone factor of the "solid" rule [-]
    zone_root : root flexibility of the "solid" rule [-] (:func:`corot.model.joint_arms`)
    source : where the constants come from (a calibration's description), for reports
    joint_spring : κ of a rotational spring at each crossbeam's root (``length_model="rigid"``),
        compliance κ/(E·b·h²), :func:`corot.model.root_compliance` [-]; 0 (default) for none
    plane : the 2D idealisation of the finger's depth that sets the members' modulus,
        "depth" (the depth law's E_eff, :mod:`geometry.depth`), "stress" (E) or
        "strain" (E/(1 − ν²)); the continuum reference's ``--plane`` of the same name
    E_scale : factor on the design's Young's modulus E [-] (1: the design's own; a calibration
        that fits E sets it, ``finray calibrate --fit-E``)
    """

    mesh: str | int = "dense"
    length_model: str = "rigid"
    mu: float | None = None
    shear: bool = True
    axial: str = "linear"
    contact_point: str = "centre"
    cut_tangent: str = "exact"
    name: str = ""
    joints: str = "radius"
    zone_factor: float = 0.5
    zone_root: float = 0.0
    source: str = ""
    plane: str = DEFAULT_PLANE
    joint_spring: float = 0.0
    E_scale: float = 1.0

    def __post_init__(self) -> None:
        mesh = self.mesh
        if isinstance(mesh, str) and mesh.isdigit():
            mesh = int(mesh)
        if isinstance(mesh, (bool, float)) or not (mesh in _MESHES or (isinstance(mesh, (int, np.integer))
                                                                         and mesh >= 1)):
            raise ModelError(f"mesh must be 'sparse', 'dense' or elements per segment (an integer >= 1), "
                             f"got {self.mesh!r}")
        object.__setattr__(self, "mesh", mesh if isinstance(mesh, str) else int(mesh))
        for field, allowed in (("length_model", LENGTH_MODELS), ("axial", AXIAL_LAWS),
                               ("contact_point", CONTACT_POINTS), ("cut_tangent", ("exact", "paper")),
                               ("joints", JOINT_RULES), ("plane", PLANES)):
            if getattr(self, field) not in allowed:
                raise ModelError(f"{field} must be one of {allowed}, got {getattr(self, field)!r}")
        if self.mu is not None:
            mu = float(self.mu)
            if not (np.isfinite(mu) and mu >= 0):
                raise ModelError(f"mu (node-radius modification factor, -) must be >= 0, got {self.mu!r}")
            object.__setattr__(self, "mu", mu)
        object.__setattr__(self, "shear", bool(self.shear))
        for field in ("zone_factor", "zone_root", "joint_spring"):
            zf = getattr(self, field)
            if isinstance(zf, bool) or not isinstance(zf, (int, float, np.floating)) or not (np.isfinite(zf) and zf >= 0):
                raise ModelError(f"{field} (a constant of the 'solid' joint rule, -) must be a number >= 0, got {zf!r}")
            object.__setattr__(self, field, float(zf))
        es = self.E_scale
        if isinstance(es, bool) or not isinstance(es, (int, float, np.floating)) or not (np.isfinite(es) and es > 0):
            raise ModelError(f"E_scale (factor on the design's Young's modulus, -) must be a number > 0, got {es!r}")
        object.__setattr__(self, "E_scale", float(es))

    def replace(self, **changes) -> "BeamSpec":
        """A copy with ``changes``; a changed spec loses its name unless one is given."""
        changes.setdefault("name", "")
        changes.setdefault("source", "")
        return dataclasses.replace(self, **changes)

    def changed(self, **changes) -> "BeamSpec":
        """A copy with the user's option ``changes`` (:meth:`replace` after :func:`joint_rule`); no changes:
        ``self``."""
        return self.replace(**joint_rule(changes)) if changes else self

    def build(self, design):
        """The :class:`corot.model.FrameModel` of ``design`` (a :class:`geometry.FinRayDesign`)."""
        return build_model(design, self)

    def describe(self) -> str:
        """One line naming every option (μ as given; None: the paper's)."""
        form = {"paper": "per-element Eq. 6", "joint": "joint-only Eq. 6", "rigid": "rigid joint zones",
                "none": "plain elements"}[self.length_model]
        mesh = self.mesh if isinstance(self.mesh, str) else f"{self.mesh} elements per segment"
        mu = f"the paper's mu = {PAPER_MU:g}" if self.mu is None else f"mu = {self.mu:.4g}"
        if self.length_model == "rigid" and self.joints == "solid":
            form, mu = "rigid joint zones to the joint's solid", f"zone factor {self.zone_factor:.4g}"
            mu += f", root {self.zone_root:.4g}"
            if self.joint_spring:
                mu += f", crossbeam root springs kappa = {self.joint_spring:.4g}"
        elif self.length_model == "none":
            mu = "no joint zones"
        s = f"{mesh}, {form}, {mu}, {'Timoshenko' if self.shear else 'Euler-Bernoulli'}"
        s += f", {self.axial} axial law, contact at the {'front face' if self.contact_point == 'face' else 'centre line'}"
        if self.cut_tangent != "exact" and self.length_model in ("paper", "joint"):
            s += ", the paper's Algorithm 2 tangent"
        s += {"depth": ", depth-aware modulus", "stress": ", modulus E (plane stress)",
              "strain": ", modulus E/(1 - nu^2) (plane strain)"}[self.plane]
        if self.E_scale != 1.0:
            s += f", E x {self.E_scale:.4g}"
        return (f"{self.name}: " if self.name else "") + s

    def __repr__(self) -> str:
        return f"BeamSpec({self.describe()})"

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "BeamSpec":
        """From a dict with the fields of :class:`BeamSpec` (unknown keys, such as a calibration's scores, ignored)."""
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in names})

    def to_json(self) -> str:
        return json.dumps(self.to_dict())

    @classmethod
    def from_json(cls, text: str) -> "BeamSpec":
        try:
            d = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ModelError(f"a beam model specification must be a JSON object: {exc}") from None
        if not isinstance(d, dict):
            raise ModelError("a beam model specification must be a JSON object")
        if isinstance(d.get("model"), dict):  # a joint-rule file (finray calibrate --family --write) holds one
            d = d["model"]
        names = {f.name for f in dataclasses.fields(cls)}
        if not names & set(d):
            raise ModelError(f"a beam model specification needs fields of BeamSpec ({', '.join(sorted(names))}); "
                             f"this object has none (keys: {', '.join(sorted(d)) or 'none'})")
        _check_json_types(d)
        return cls.from_dict(d)


#: The JSON types of the fields of a spec file: a number is not a bool (JSON true is not 1), text is text.
_NUMBER_FIELDS = {"mu": "a number (-) or null", "zone_factor": "a number (-)", "zone_root": "a number (-)",
                  "joint_spring": "a number (-)", "E_scale": "a number (-)"}


def _check_json_types(d: dict) -> None:
    """ModelError naming the field whose JSON value has the wrong type (the values are checked in BeamSpec)."""
    for key, value in d.items():
        if key in _NUMBER_FIELDS:
            ok = (value is None and key == "mu") or (isinstance(value, (int, float)) and not isinstance(value, bool))
            what = _NUMBER_FIELDS[key]
        elif key == "mesh":
            ok, what = isinstance(value, (str, int)) and not isinstance(value, bool), "'sparse', 'dense' or an integer"
        elif key == "shear":
            ok, what = isinstance(value, bool), "true or false"
        elif key in ("length_model", "axial", "contact_point", "cut_tangent", "name", "joints", "source", "plane"):
            ok, what = isinstance(value, str), "a string"
        else:
            continue
        if not ok:
            raise ModelError(f"{key} must be {what}, got {json.dumps(value)[:40]}")


def load_spec(path) -> BeamSpec:
    """A beam model specification from a JSON file (``finray calibrate --write`` writes one); ModelError naming
    the file when it cannot be read or is not one."""
    try:
        d = loads_json(read_text(path, "model file"), f"model file {path}")
    except InputError as exc:
        raise ModelError(str(exc)) from None
    try:
        return BeamSpec.from_json(json.dumps(d))
    except (ModelError, TypeError) as exc:
        raise ModelError(f"model file {path}: {exc}") from None


def save_spec(spec: BeamSpec, path, **meta) -> None:
    """Write ``spec`` as a model file, ``{"model": {...the fields of BeamSpec...}, **meta}`` (JSON), the one
    layout every fit writes (``meta``: how it was made); :func:`load_spec` reads it back."""
    from pathlib import Path

    if "model" in meta:
        raise ValueError("meta must not hold a 'model' entry: it is the spec's")
    write_text(Path(path), dumps_strict({"model": spec.to_dict(), **meta}, indent=2) + "\n")


def default_spec() -> BeamSpec:
    """The packaged calibrated beam model (``corot/data/default_model.json``)."""
    text = resources.files("corot").joinpath("data/default_model.json").read_text()
    return BeamSpec.from_json(text)


DEFAULT = default_spec()


def from_design(design, spec: BeamSpec | None = None, **changes) -> FrameModel:
    """Build the beam model of a :class:`geometry.FinRayDesign`.

    Every option not given is taken from ``spec`` (a :class:`corot.spec.BeamSpec`),
    by default the packaged calibrated model ``corot.spec.DEFAULT`` (6
    elements per segment, rigid joint zones by the ``"solid"`` rule, shear,
    the neo-Hookean axial law, face contact): ``from_design(design)`` is the
    finger of ``finray sense``. The model's ``spec`` and ``description`` say
    which it is.

    Parameters
    ----------
    design : geometry.FinRayDesign
    spec : the BeamSpec the changes apply to (default ``DEFAULT``)
    changes : fields of :class:`BeamSpec` to change (None: unchanged), through :meth:`BeamSpec.changed`
        (so ``mu`` alone selects the ``"radius"`` rule); the common ones:
    mesh : "sparse" (30 nodes / 38 elements), "dense" (68 / 76) or elements per segment
    length_model : "paper", "joint", "rigid" or "none" (module docstring)
    mu : node-radius modification factor of the ``"radius"`` rule and of Eq. 6;
        the paper's :data:`PAPER_MU` when the spec's is None. Giving ``mu`` alone selects
        the ``"radius"`` rule.
    shear : Timoshenko shear flexibility
    axial : "linear" (Hooke) or "neo-hookean" axial law (module docstring)
    cut_tangent : "exact" or "paper" (see :class:`FrameModel`)
    contact_point : "centre" (the front beam's node) or "face" (its outer face, module docstring)
    joints : "radius" or "solid", the rigid zones' rule (module docstring)
    zone_factor : rigid-zone factor of the ``"solid"`` rule [-]
    zone_root : root flexibility of the ``"solid"`` rule [-] (:func:`joint_arms`)
    plane : the idealisation of the depth ("depth", "stress" or "strain"), which sets the members'
        modulus (:func:`_rigidities`)

    Raises
    ------
    ModelError
        When a member is not longer than its two rigid zones (the message
        names it, its zones and what to change).
    """
    names = {f.name for f in dataclasses.fields(BeamSpec)}
    unknown = set(changes) - names
    if unknown:
        raise ModelError(f"from_design has no option {', '.join(sorted(unknown))}: the options are the fields of "
                         f"BeamSpec ({', '.join(sorted(names))})")
    changes = {k: v for k, v in changes.items() if v is not None}
    return build_model(design, (DEFAULT if spec is None else spec).changed(**changes))


@dataclass(frozen=True)
class Finger:
    """One finger: a design and the spec of its beam model, with the model built once (``model``).

    Everything that must match travels together: the model knows its design
    (``model.design``), the node numbering is the frame's (``tip_node``), and
    a :class:`corot.ContactControl` of the finger is made from its model.

    Attributes
    ----------
    design : geometry.FinRayDesign (default: the paper's Table I finger)
    spec : BeamSpec of the model (default: the packaged calibrated ``DEFAULT``)
    idealisation : the depth's idealisation (plane, f), :class:`geometry.depth.Idealisation`, the record the
        continuum reference takes too; None: ``Idealisation.of(design, spec.plane)``
    """

    design: FinRayDesign = field(default_factory=FinRayDesign)
    spec: BeamSpec = DEFAULT
    idealisation: Idealisation | None = None

    def __post_init__(self) -> None:
        if self.idealisation is not None and not isinstance(self.idealisation, Idealisation):
            raise ModelError(f"Finger.idealisation must be a geometry.depth.Idealisation or None, got "
                             f"{type(self.idealisation).__name__}")
        if not isinstance(self.design, FinRayDesign):
            raise ModelError(f"Finger.design must be a geometry.FinRayDesign, got {type(self.design).__name__}")
        if not isinstance(self.spec, BeamSpec):
            raise ModelError(f"Finger.spec must be a corot.BeamSpec, got {type(self.spec).__name__}")

    @functools.cached_property
    def model(self) -> FrameModel:
        """The :class:`corot.model.FrameModel` of the design by the spec (built on first use, then kept)."""
        return build_model(self.design, self.spec, self.idealisation)

    @property
    def tip_node(self) -> int:
        """The node of the tip (:attr:`geometry.BeamFrame.tip`)."""
        return self.model.tip_node

    @property
    def n_contacts(self) -> int:
        """Contact labels 1..n."""
        return int(self.design.n_crossbeams)

    def replace(self, **spec_changes) -> "Finger":
        """This design with the spec's options changed (:meth:`BeamSpec.changed`: mu alone selects the
        "radius" rule)."""
        return Finger(self.design, self.spec.changed(**spec_changes), self.idealisation)

    def load_limits(self) -> dict:
        """The largest |contact displacement| [m] and |force| [N] (:meth:`geometry.FinRayDesign.load_limits`)."""
        return self.design.load_limits()

    @classmethod
    def of(cls, model: FrameModel) -> "Finger":
        """The finger of a model built from a design (:func:`from_design`, :meth:`BeamSpec.build`), the model
        kept as its own (not rebuilt); ModelError for a generic frame, which has no design."""
        if not isinstance(model, FrameModel) or model.design is None or model.spec is None:
            raise ModelError("a Finger needs a model built from a design (corot.from_design): this one has none")
        finger = cls(model.design, model.spec, model.idealisation)
        finger.__dict__["model"] = model  # the cached_property's slot: the given model is the finger's
        return finger

    @classmethod
    def from_files(cls, design_path=None, model_path=None, **spec_changes) -> "Finger":
        """The finger of a design file (None: Table I) and a model file (None: ``DEFAULT``, the packaged
        calibrated model), each read once, with the spec's options changed by ``spec_changes``."""
        design = FinRayDesign.load(design_path) if design_path else FinRayDesign()
        spec = load_spec(model_path) if model_path else DEFAULT
        return cls(design, spec.changed(**spec_changes))

    def __repr__(self) -> str:
        return f"Finger({self.design.n_crossbeams} crossbeams, {self.spec.describe()})"
