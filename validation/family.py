"""A family of finger designs as data, and the load cases run on each (``finray designs``).

A design file (``validation/data/designs.json`` is the packaged family)::

    {"base": {...fields of FinRayDesign...},
     "designs": [{"id": "t01-front-0.5", "split": "training", "changes": {"h_front": 0.5e-3}}, ...]}

Each design is the base (default: the paper's Table I finger) changed by its
``changes`` (SI units); ``split`` is ``"training"`` (the joint-zone constants
are fitted on these) or ``"held-out"`` (evaluated only). A user's own file
may leave ``split`` out (then ``"held-out"``: nothing is fitted on it).

The cases of a design (:func:`design_cases`) are single nodes at up to five
interior labels spread from 2 to n−1 (the labels the paper averages on its
nine-crossbeam finger are 2–8), an adjacent pair at the middle pushed
equally, and the non-adjacent triple (2, middle, n−1) pushed by
1 : 0.6 : 0.2 (as the paper's 2+5+8 row); each over five displacement
columns of 5–25 % of the finger's width (2–10 mm on the 40 mm finger).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from geometry import DesignError, FinRayDesign
from geometry.inputs import InputError, loads_json, read_text
from validation.cases import CaseError, Row, Table

__all__ = ["FamilyDesign", "DesignFamily", "load_family", "design_cases", "SPLITS", "PUSH_FRACTIONS"]

SPLITS = ("training", "held-out")

#: The displacement columns as fractions of the finger's width W [-] (2-10 mm at W = 40 mm, as Table II).
PUSH_FRACTIONS = (0.05, 0.10, 0.15, 0.20, 0.25)

#: Pushes of the non-adjacent triple relative to its first node (the paper's 2+5+8 row: 10, 6, 2 mm).
TRIPLE_RATIOS = (1.0, 0.6, 0.2)


@dataclass(frozen=True)
class FamilyDesign:
    """One design of a family: its id, its split and the design itself."""

    id: str
    split: str
    design: object  # geometry.FinRayDesign
    changes: dict


@dataclass(frozen=True)
class DesignFamily:
    """The designs of a design file, in file order."""

    designs: tuple
    source: str

    def split(self, which: str) -> tuple:
        """The designs of split ``which`` ("training" or "held-out")."""
        return tuple(d for d in self.designs if d.split == which)

    def get(self, id: str) -> FamilyDesign:
        for d in self.designs:
            if d.id == id:
                return d
        raise CaseError(f"{self.source}: no design {id!r}; designs are {[d.id for d in self.designs]}")


def _entry(e, i: int, base: dict, source: str) -> FamilyDesign:

    where = f"{source}: design {i + 1}"
    if not isinstance(e, dict):
        raise CaseError(f"{where} must be an object with 'id' and 'changes', got {e!r:.60}")
    unknown = sorted(set(e) - {"id", "split", "changes", "note"})
    if unknown:
        raise CaseError(f"{where}: unknown field(s) {unknown}; a design has id, split, changes (and note)")
    did = e.get("id")
    if not isinstance(did, str) or not did.strip() or "/" in did:
        raise CaseError(f"{where}: 'id' must be a non-empty string without '/', got {did!r}")
    split = e.get("split", "held-out")
    if split not in SPLITS:
        raise CaseError(f"{where} ({did}): 'split' must be one of {SPLITS}, got {split!r}")
    changes = e.get("changes", {})
    if not isinstance(changes, dict):
        raise CaseError(f"{where} ({did}): 'changes' must be an object of design fields (SI), got {changes!r:.60}")
    try:
        design = FinRayDesign.from_dict({**base, **changes})
    except DesignError as exc:
        raise CaseError(f"{where} ({did}): {exc}") from None
    return FamilyDesign(id=did, split=split, design=design, changes=dict(changes))


def load_family(path: str | Path | None = None) -> DesignFamily:
    """The packaged design family, or a user's design file (CaseError naming the file, design and field)."""
    if path is None:
        text, source = resources.files("validation").joinpath("data/designs.json").read_text(), "designs.json"
    else:
        try:
            text, source = read_text(path, "design file"), str(path)
        except InputError as exc:
            raise CaseError(str(exc)) from None
    try:
        data = loads_json(text, source)
    except InputError as exc:
        raise CaseError(str(exc)) from None
    if not isinstance(data, dict) or not isinstance(data.get("designs"), list) or not data["designs"]:
        raise CaseError(f"{source}: a design file holds an object with a non-empty 'designs' list")
    unknown = sorted(set(data) - {"description", "base", "designs"})
    if unknown:
        raise CaseError(f"{source}: unknown field(s) {unknown}; a design file has description, base, designs")
    base = data.get("base", {})
    if not isinstance(base, dict):
        raise CaseError(f"{source}: 'base' must be an object of design fields (SI)")
    designs = tuple(_entry(e, i, base, source) for i, e in enumerate(data["designs"]))
    ids = [d.id for d in designs]
    if len(set(ids)) != len(ids):
        raise CaseError(f"{source}: design ids must be distinct, got {sorted(k for k in ids if ids.count(k) > 1)}")
    return DesignFamily(designs=designs, source=source)


def single_nodes(n: int) -> tuple:
    """Up to five interior labels spread evenly from 2 to n−1 (all of them when there are fewer)."""
    if n < 3:
        return tuple(range(1, n + 1))
    return tuple(int(k) for k in np.unique(np.round(np.linspace(2, n - 1, 5))))


def design_cases(design, pushes=PUSH_FRACTIONS) -> Table:
    """The cases of one design (module docstring) as one table of rows, id ``"design"``."""
    n, W = design.n_crossbeams, design.width
    D = [round(f * W, 6) for f in pushes]
    rows = [Row("design", "single", (k,), tuple((d,) for d in D), False) for k in single_nodes(n)]
    if n >= 4:
        mid = (n + 1) // 2
        rows.append(Row("design", "pair", (mid, mid + 1), tuple((d, d) for d in D), False))
    if n >= 5:
        mid = (n + 1) // 2
        rows.append(Row("design", "triple", (2, mid, n - 1),
                        tuple(tuple(round(r * d, 6) for r in TRIPLE_RATIOS) for d in D), False))
    return Table(id="design", title="Single and multi-node cases", rows=tuple(rows))
