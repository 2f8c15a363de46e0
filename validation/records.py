"""Typed results of the validation pipeline, and their one serialisation to JSON and CSV.

``ReferenceOutcome``
    What a cached reference job gives back (forces and pad displacements per
    waypoint, whether and why it stopped); the same type on the cache's disk,
    in a worker's return value and in the pipeline.
``BeamRow``
    The co-rotational model's forces for every column of one case row.
``ErrorRecord``
    One table cell: a loaded node of one case column, one beam model, one
    control method, with the paper's metric and the reason when it is not
    available. The writers, the figures and the gates read these only.

Every type is frozen and its arrays are read-only: a record is never changed
after it is built. The metric is defined in ``docs/metric.md``.
"""

from __future__ import annotations

import csv
import json
import logging
import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from geometry.critical import Snap
from geometry.outputs import dumps_strict, open_text, write_text
from reference_fem.validity import STRAIN_LIMIT, strain_message
from validation.paper import paper_error

__all__ = ["ReferenceOutcome", "BeamRow", "ErrorRecord", "write_records_csv", "write_records_json",
           "read_records_json"]

log = logging.getLogger(__name__)

NAN = float("nan")


def _frozen_array(a, ndim: int = 2) -> np.ndarray:
    out = np.array(a, dtype=float, ndmin=ndim)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class ReferenceOutcome:
    """The result of one reference job (``validation.run.jobs.ReferenceJob``).

    Attributes
    ----------
    forces_N : (n_way, n_pad) float
        x-force on each pad at each waypoint [N]; NaN where not reached.
    displacements_m : (n_way, n_pad) float
        Pad x-displacement u0 [m]; NaN where not reached.
    converged : bool
        Every waypoint reached.
    message : str
        Why the path stopped, or a summary when it did not.
    waypoint_messages : tuple of str
        Per waypoint: "" if reached, else why not.
    n_reached : int
        Waypoints reached.
    farthest_abs_load : tuple of float or None
        Largest |load| of any accepted substep per pad (how far a path that
        stopped got), in the unit of the job's path; None if no substep.
    n_dof, n_elem : int
        Size of the reference discretisation.
    wall_time_s : float
        Solve time [s].
    mesh_size_m : float
        Target element size [m].
    field : dict or None
        With ``ReferenceJob(keep_field=True)``: ``points (n_pt, 2)`` [m],
        ``triangles (n_tri, 3)`` and ``vertex_displacements (n_pt, 2)`` [m]
        at the last reached waypoint, for the deformed-shape figures.
    path_force_limit : float or None
        A single-pad displacement path that folds: the largest pad force [N]
        along it up to its first fold (``runner.path_force_limit``); None
        otherwise.
    critical_points : tuple of dict
        A displacement path's critical points passed by arc length
        (``ReferenceResult.to_json()["critical_points"]``, the layout of
        :meth:`geometry.critical.CriticalPoint.to_json`: kind, lam, displacement,
        reactions, n_negative before and after, where; ``from_json`` reads it back).
    snaps : tuple of geometry.critical.Snap
        Its snaps (pad displacements ``displacement_from``, ``displacement_to`` [m], pad forces
        ``reactions_before``, ``reactions_after`` [N], ``force_drop``); given as records or as their JSON
        (``ReferenceResult.to_json()["snaps"]``).
    stable : bool or None
        Displacement path: whether the state at the last reached waypoint is
        stable (free tangent positive definite); None otherwise.
    max_strain : tuple of float
        Largest principal logarithmic strain of each waypoint's state [-]
        (``ReferenceResult.max_strain``; NaN where not reached).
    strain_at_m : tuple of (x, y)
        Where it occurs [m].
    """

    forces_N: np.ndarray
    displacements_m: np.ndarray
    converged: bool
    message: str
    waypoint_messages: tuple = ()
    n_reached: int = 0
    farthest_abs_load: tuple | None = None
    n_dof: int = 0
    n_elem: int = 0
    wall_time_s: float = NAN
    mesh_size_m: float = NAN
    field: dict | None = field(default=None, repr=False)
    path_force_limit: float | None = None
    critical_points: tuple = ()
    snaps: tuple = ()
    stable: bool | None = None
    max_strain: tuple = ()
    strain_at_m: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "max_strain", tuple(float(v) for v in self.max_strain))
        object.__setattr__(self, "strain_at_m", tuple(tuple(float(x) for x in p) for p in self.strain_at_m))
        object.__setattr__(self, "critical_points", tuple(dict(c) for c in self.critical_points))
        object.__setattr__(self, "snaps", tuple(s if isinstance(s, Snap) else Snap.from_json(s) for s in self.snaps))
        object.__setattr__(self, "forces_N", _frozen_array(self.forces_N))
        object.__setattr__(self, "displacements_m", _frozen_array(self.displacements_m))
        object.__setattr__(self, "waypoint_messages", tuple(self.waypoint_messages))
        if self.farthest_abs_load is not None:
            object.__setattr__(self, "farthest_abs_load", tuple(float(v) for v in self.farthest_abs_load))

    def beyond_validity(self, j: int) -> str:
        """Why waypoint ``j``'s state lies beyond the material law's validity (``reference_fem.validity``), or ""."""
        if j >= len(self.max_strain) or not self.max_strain[j] > STRAIN_LIMIT:
            return ""
        return strain_message(self.max_strain[j], [1e3 * x for x in self.strain_at_m[j]])

    def waypoint_message(self, j: int) -> str:
        """Why waypoint ``j`` was not reached (the path's message when no per-waypoint reason exists)."""
        if j < len(self.waypoint_messages) and self.waypoint_messages[j]:
            return self.waypoint_messages[j]
        return self.message

    def to_json(self) -> dict:
        """A JSON-ready dict (NaN stays NaN, which Python's json reads back); inverse of ``from_json``."""
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["forces_N"] = self.forces_N.tolist()
        d["displacements_m"] = self.displacements_m.tolist()
        d["waypoint_messages"] = list(self.waypoint_messages)
        d["critical_points"] = [dict(c) for c in self.critical_points]
        d["snaps"] = [s.to_json() for s in self.snaps]
        d["farthest_abs_load"] = None if self.farthest_abs_load is None else list(self.farthest_abs_load)
        d["max_strain"] = list(self.max_strain)
        d["strain_at_m"] = [list(p) for p in self.strain_at_m]
        if self.field is not None:
            d["field"] = {k: np.asarray(v).tolist() for k, v in self.field.items()}
        return d

    @classmethod
    def from_json(cls, d: dict) -> "ReferenceOutcome":
        names = {f.name for f in fields(cls)}
        kw = {k: v for k, v in d.items() if k in names}
        if kw.get("field") is not None:
            kw["field"] = {k: np.asarray(v, int if k == "triangles" else float) for k, v in kw["field"].items()}
        return cls(**kw)


@dataclass(frozen=True, eq=False)
class BeamRow:
    """The co-rotational model's forces for every column of one case row.

    Attributes
    ----------
    forces : (n_col, k) float
        Contact forces [N]; NaN for a column that did not converge.
    achieved : (n_col, k) float
        Displacements the control reached [m].
    converged : (n_col,) bool
    messages : tuple of str
        The solver's message per column.
    beyond_limit : (n_col,) bool
        The state lies beyond a force limit point (``SenseResult.beyond_force_limit``).
    wall_time_s : float
        Time of the row's beam solves [s].
    post_snap : (n_col,) bool
        The column's state was reached through a snap of the beam model's path (docs/snap.md);
        default none.
    """

    forces: np.ndarray
    achieved: np.ndarray
    converged: np.ndarray
    messages: tuple
    beyond_limit: np.ndarray
    wall_time_s: float = 0.0
    post_snap: np.ndarray | None = None

    def __post_init__(self):
        if self.post_snap is None:
            object.__setattr__(self, "post_snap", np.zeros(len(self.converged), dtype=bool))
        for name in ("forces", "achieved", "converged", "beyond_limit", "post_snap"):
            a = np.array(getattr(self, name))
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    def n_leading_converged(self) -> int:
        """Columns that converged before the first that did not (the beam path is followed in order)."""
        bad = np.flatnonzero(~self.converged)
        return int(bad[0]) if len(bad) else len(self.converged)


@dataclass(frozen=True)
class ErrorRecord:
    """One table cell: node ``node`` of case column ``column`` of a row, one beam model and control method.

    Units are in the field names (mm for displacements, as the paper prints
    them; N; %). NaN is "not available" and then ``reason`` says why.

    Attributes
    ----------
    table : str
        The table the cell belongs to ("II", "III", "IV" or a study id).
    group, nodes, case : str
        Row group ("single"), node group ("2+3") and displacement case ("2/2" [mm]).
    column, node : int
        Column index in the row; the contact label of this cell.
    D_mm : float
        Prescribed push of ``node`` [mm].
    model, model_short, model_description : str
        Beam-model name, its short label (file names, legends) and its description.
    method : str
        Displacement control of the beam model: "exact" or "paper".
    F_corot_N, achieved_mm : float
        Beam force at D [N] and the displacement its control reached [mm].
    u_ref_mm : float
        Reference pad displacement under F_corot [mm].
    error_pct : float
        The paper's error ratio e = (u_ref − D)/D × 100 [%].
    F_ref_N, force_error_pct : float
        Reference force under displacement D [N]; (F_corot − F_ref)/F_ref × 100 [%].
    tensile : bool
        The beam model's contact force pulls (F_corot < 0).
    beam_beyond_force_limit : bool
        The beam state lies beyond a force limit point.
    reference_converged_disp : bool
        The reference's displacement path of the row converged.
    reason : str
        Why ``error_pct`` is not available ("" when it is).
    excluded_from_average : bool
        The paper leaves the row out of its averages.
    """

    table: str
    group: str
    nodes: str
    case: str
    column: int
    node: int
    D_mm: float
    model: str
    model_short: str
    model_description: str
    method: str
    F_corot_N: float
    achieved_mm: float
    u_ref_mm: float
    error_pct: float
    F_ref_N: float
    force_error_pct: float
    tensile: bool
    beam_beyond_force_limit: bool
    reference_converged_disp: bool
    reason: str
    excluded_from_average: bool

    @property
    def available(self) -> bool:
        """The error ratio exists (else ``reason`` says why not)."""
        return math.isfinite(self.error_pct)

    @property
    def position(self) -> int:
        """Index of ``node`` in its node group ``nodes``."""
        names = self.nodes.split("+")
        if str(self.node) not in names:
            raise ValueError(f"record node {self.node} is not in its node group {self.nodes!r}")
        return names.index(str(self.node))


def _csv_value(v) -> str:
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return "" if math.isnan(v) else repr(float(v))
    return str(v)


def write_records_csv(records, path, paper_tables: dict | None = None) -> Path:
    """Write ``records`` in long form, one line per record, with the paper's value joined.

    Columns are the fields of :class:`ErrorRecord` in order, then
    ``paper_error_pct`` (:func:`validation.paper.paper_error`). NaN is an
    empty field, booleans ``true``/``false``, floats at full precision.
    ``paper_tables`` maps a study's table id to the paper table whose
    published values to join.
    """
    path = Path(path)
    keys = [f.name for f in fields(ErrorRecord)] + ["paper_error_pct"]
    with open_text(path, newline="") as fh:
        w = csv.writer(fh)
        w.writerow(keys)
        for rec in records:
            row = asdict(rec) | {"paper_error_pct": paper_error(rec, paper_tables)}
            w.writerow([_csv_value(row[k]) for k in keys])
    log.info("wrote %d records to %s", len(records), path)
    return path


def write_records_json(records, path) -> Path:
    """Write ``records`` as a JSON list of objects (NaN as null); inverse of :func:`read_records_json`."""
    def clean(v):
        return None if isinstance(v, float) and math.isnan(v) else v

    path = Path(path)
    write_text(path, dumps_strict([{k: clean(v) for k, v in asdict(r).items()} for r in records], indent=1))
    return path


def read_records_json(path) -> list[ErrorRecord]:
    """The records written by :func:`write_records_json`."""
    names = {f.name: f for f in fields(ErrorRecord)}
    out = []
    for d in json.loads(Path(path).read_text()):
        out.append(ErrorRecord(**{k: (NAN if v is None and names[k].type == "float" else v)
                                  for k, v in d.items() if k in names}))
    return out
