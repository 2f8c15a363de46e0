"""The critical points and the snap of a displacement-controlled path: one record each for both models.

The beam model (:mod:`corot.continuation`) and the continuum reference
(:mod:`reference_fem.arclength`, :mod:`reference_fem.continuation`) follow a
displacement-controlled path through its critical points (docs/snap.md).
Where the path loses stability at a limit point and lands on a stable state
again, both report the same :class:`Snap`: the controlled displacements
where it snaps and where the stable branch is reached, and the forces at the
controlled DOFs (the beam model's reactions, the reference's pad forces)
before and after. The record lives here, beside the design, so that neither
model imports the other; reports read it by attribute and write it with
:meth:`Snap.to_json` (read back by :meth:`Snap.from_json`, which also reads
the reference's older pad layout). Every critical point passed on the way,
in either model, is one :class:`CriticalPoint` (one sentence, one JSON
layout; :meth:`CriticalPoint.from_json` reads the reference's older pad
layout too).

Units: displacements [m] (a controlled rotation [rad]), forces [N] (a moment [N·m]).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["format_controlled", "CriticalPoint", "Snap"]

KINDS = ("limit", "bifurcation")


def format_controlled(values, dofs) -> str:
    """Controlled values in mm (translations: ``dofs`` None or none of them a rotation) or SI, for messages."""
    values = np.asarray(values, float)
    if dofs is None or (len(dofs) and np.all(np.asarray(dofs) % 3 != 2)):
        return "[" + ", ".join(f"{x * 1e3:.4f}" for x in values) + "] mm"
    return "[" + ", ".join(f"{x:.6g}" for x in values) + "]"


@dataclass(frozen=True, eq=False)
class CriticalPoint:
    """A critical point passed on a displacement-controlled path (the free tangent singular there).

    Attributes
    ----------
    kind : "limit" (dλ/ds changes sign) or "bifurcation" (it keeps its sign)
    lam : path parameter there [-]
    values : (m,) the controlled values there (the beam model's DOFs, the reference's pads) [m or rad]
    reactions : (m,) the forces at the controlled DOFs or pads there [N or N·m]
    n_negative : (before, after) negative eigenvalues (pivots) of the free tangent
    where : where the critical mode is largest (members or elements, a region of the mesh)
    controlled : (m,) the controlled DOF indices of a beam-model path (for units), or None: pads
    detail : what one model adds (the beam model: ``members`` (tuple), ``alignment`` (float), ``mode``
        (n_dof,) the critical mode φ); JSON-ready entries other than ``mode`` are written by :meth:`to_json`
    """

    kind: str
    lam: float
    values: np.ndarray
    reactions: np.ndarray
    n_negative: tuple
    where: str = ""
    controlled: np.ndarray | None = field(default=None, repr=False)
    detail: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {self.kind!r}")
        object.__setattr__(self, "lam", float(self.lam))
        object.__setattr__(self, "values", np.asarray(self.values, dtype=float).ravel())
        object.__setattr__(self, "reactions", np.asarray(self.reactions, dtype=float).ravel())
        a, b = self.n_negative
        object.__setattr__(self, "n_negative", (int(a), int(b)))

    # the names each model used before the record was shared (kept for one release)
    @property
    def displacement(self) -> np.ndarray:
        return self.values

    @property
    def disp_m(self) -> tuple:
        return tuple(float(v) for v in self.values)

    @property
    def force_N(self) -> tuple:
        return tuple(float(v) for v in self.reactions)

    @property
    def reaction(self) -> tuple:
        return self.force_N

    @property
    def n_negative_before(self) -> int:
        return self.n_negative[0]

    @property
    def n_negative_after(self) -> int:
        return self.n_negative[1]

    @property
    def members(self) -> tuple:
        return tuple(self.detail.get("members", ()))

    @property
    def alignment(self) -> float | None:
        return self.detail.get("alignment")

    @property
    def mode(self) -> np.ndarray | None:
        return self.detail.get("mode")

    def describe(self) -> str:
        """One sentence for both models: where, λ, the reactions, the inertia change and where the mode is."""
        at = format_controlled(self.values, self.controlled) if len(self.values) else "(no controlled values)"
        return (f"{'limit point' if self.kind == 'limit' else 'bifurcation'} at {at} (lambda = {self.lam:.6g}, "
                f"reactions {np.round(self.reactions, 4).tolist()}, negative pivots {self.n_negative[0]} -> "
                f"{self.n_negative[1]}), mode in {self.where or 'the frame'}")

    def __repr__(self) -> str:
        return f"CriticalPoint({self.describe()})"

    def to_json(self) -> dict:
        """The one layout: kind, lam, displacement, reactions, n_negative [before, after], where, and the
        JSON-ready entries of ``detail`` (the beam model's members and alignment)."""
        out = {"kind": self.kind, "lam": self.lam, "displacement": self.values.tolist(),
               "reactions": self.reactions.tolist(), "n_negative": list(self.n_negative), "where": self.where}
        for key, value in self.detail.items():
            if key != "mode":
                out[key] = list(value) if isinstance(value, tuple) else value
        return out

    @classmethod
    def from_json(cls, d: dict) -> CriticalPoint:
        """The record of :meth:`to_json`'s layout, or of the reference's older pad layout (``disp_m``,
        ``force_N``, ``n_negative_before``, ``n_negative_after``; no λ: NaN)."""
        if "disp_m" in d:
            return cls(d["kind"], float("nan"), d["disp_m"], d["force_N"],
                       (d["n_negative_before"], d["n_negative_after"]), d.get("where", ""))
        detail = {k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()
                  if k not in ("kind", "lam", "displacement", "reactions", "n_negative", "where")}
        return cls(d["kind"], d["lam"], d["displacement"], d["reactions"], tuple(d["n_negative"]),
                   d.get("where", ""), detail=detail)


@dataclass(frozen=True, eq=False)
class Snap:
    """The snap of a displacement-controlled path: from the limit point where it lost stability to the
    stable state it lands on.

    Attributes
    ----------
    displacement_from : (m,) controlled values at the limit point (where the finger snaps) [m or rad]
    displacement_to : (m,) controlled values of the stable state reported as "after": the same as
        ``displacement_from`` when the stable branch reaches back to it, else its first stable point
    reactions_before, reactions_after : (m,) forces at the controlled DOFs (or pads) [N or N·m]
    lam_from, lam_to : the path parameter λ at the two states [-] (NaN where not known)
    controlled : (m,) the controlled DOF indices (3·node + dof) of a beam-model path, for the units of
        :meth:`describe`; None: translations (pads)
    force_drop : (m,) reactions_before − reactions_after
    """

    displacement_from: np.ndarray | None
    displacement_to: np.ndarray | None
    reactions_before: np.ndarray
    reactions_after: np.ndarray
    lam_from: float = float("nan")
    lam_to: float = float("nan")
    controlled: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self):
        for name in ("displacement_from", "displacement_to", "reactions_before", "reactions_after"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, np.asarray(value, dtype=float))

    @property
    def force_drop(self) -> np.ndarray:
        return self.reactions_before - self.reactions_after

    def describe(self) -> str:
        to = "" if np.allclose(self.displacement_to, self.displacement_from, rtol=0, atol=1e-12) else \
            f" (the stable branch first at {format_controlled(self.displacement_to, self.controlled)})"
        return (f"snapped at {format_controlled(self.displacement_from, self.controlled)}: reactions "
                f"{np.round(self.reactions_before, 4).tolist()} -> {np.round(self.reactions_after, 4).tolist()}"
                f"{to}, drop {np.round(self.force_drop, 4).tolist()}")

    def __repr__(self) -> str:
        return f"Snap({self.describe()})"

    def to_json(self) -> dict:
        return {"displacement_from": self.displacement_from.tolist(), "displacement_to": self.displacement_to.tolist(),
                "reactions_before": self.reactions_before.tolist(), "reactions_after": self.reactions_after.tolist(),
                "force_drop": self.force_drop.tolist()}

    @classmethod
    def from_json(cls, d: dict) -> Snap:
        """The record of :meth:`to_json`'s layout, or of the reference's pad layout (``from_disp_m``,
        ``to_disp_m``, ``force_before_N``, ``force_after_N``: :meth:`reference_fem.ReferenceResult.to_json`);
        ``force_drop`` / ``drop_N`` is derived, not read."""
        if "from_disp_m" in d:
            return cls(displacement_from=d["from_disp_m"], displacement_to=d["to_disp_m"],
                       reactions_before=d["force_before_N"], reactions_after=d["force_after_N"])
        return cls(displacement_from=d["displacement_from"], displacement_to=d["displacement_to"],
                   reactions_before=d["reactions_before"], reactions_after=d["reactions_after"])
