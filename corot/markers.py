"""Markers: material points of the finger seen by a camera, and their kinematics in the beam model.

A :class:`MarkerSet` is a list of material points, each named by its member
(``"front"``, ``"back"`` or ``"cross k"``), its position ``s`` along the
member's centre line from the member's start (front and back beams: the base;
crossbeam k: its junction on the front beam) and a normal offset from the
centre line (along the member's left normal: on the front beam +h/2 is the
outer face, where the object touches), each observed as a displacement in
the finger's plane with its standard deviation. :func:`read_markers` reads
CSV or JSON (positions or displacements, in mm); a marker may also be given
by coordinates, and is then the finger's material point nearest them.

:func:`locate` finds each marker's element and its place ξ along the beam
chord in a :class:`corot.model.FrameModel`; :func:`marker_kinematics` gives
the markers' positions at displacements u and their exact Jacobian
∂x/∂u_e (n, 2, 6) on the element DOFs. Between the element's beam ends the
point follows the co-rotational element: the chord plus the cubic Hermite
deflection of its local end rotations θ̄,

    x = P_A + ξ·d + g(ξ)·d⊥ + R(φ)·o,   g = H₂(ξ)·θ̄_A + H₄(ξ)·θ̄_B,
    φ = β − β₀ + g'(ξ),   H₂ = ξ − 2ξ² + ξ³,   H₄ = −ξ² + ξ³,

with P_A the beam end (node plus its rigid offset turned with the node),
d = P_B − P_A, β its angle, d⊥ = (−d_y, d_x) and o the marker's normal
offset. The Hermite shape ignores the element's rigid end zones and shear
within an element: on the calibrated finger (1.3 mm front elements) that
changes a point by micrometres, far below a camera's noise. The same
kinematics at u = 0 give the consistent load vector of a force at a material
point (:func:`point_load`): its transpose maps the force to the element's
nodes, and at a node it is the nodal force itself.

Units: SI inside (m, N); the files are in mm.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from geometry.design import FinRayDesign
from geometry.inputs import InputError, loads_json, read_text
from geometry.outputs import open_text

from .model import FrameModel, ModelError

__all__ = ["MarkerSet", "MarkerMap", "read_markers", "write_markers", "member_lines", "locate",
           "marker_kinematics", "point_load", "front_face_point", "beam_ends", "member_elements"]


def _member_name(name: str, n_cross: int) -> str:
    """The canonical member name ("front", "back", "cross k") of a user's name, or ModelError."""
    t = str(name).strip().lower().replace("_", " ")
    if t in ("front", "front beam"):
        return "front"
    if t in ("back", "back beam"):
        return "back"
    for head in ("crossbeam", "cross beam", "cross"):
        if t.startswith(head):
            k = t[len(head):].strip()
            if k.isdigit() and 1 <= int(k) <= n_cross:
                return f"cross {int(k)}"
    raise ModelError(f"member {name!r} does not exist: give 'front', 'back' or 'cross k' with k in 1..{n_cross}")


def member_lines(design) -> dict:
    """Centre line of every member of a :class:`geometry.FinRayDesign`: name -> (start (2,), end (2,), h) [m]."""
    lines = {"front": (np.zeros(2), np.asarray(design.tip, float), float(design.h_front)),
             "back": (np.array([design.width, 0.0]), np.asarray(design.tip, float), float(design.h_back))}
    for k, (a, b) in enumerate(zip(design.front_junctions(), design.back_junctions()), start=1):
        lines[f"cross {k}"] = (np.asarray(a, float), np.asarray(b, float), float(design.h_cross))
    return lines


@dataclass(frozen=True)
class MarkerSet:
    """Material points of a finger and their observed displacements.

    Attributes
    ----------
    member : (n,) member of each marker: "front", "back" or "cross k"
    s_m : (n,) position along the member's centre line from its start [m]
    offset_m : (n,) offset from the centre line along the member's left normal [m]
        (front beam: +h_front/2 is the outer face)
    disp_m : (n, 2) observed displacement (ux, uy) [m]
    sigma_m : (n, 2) standard deviation of each observed component [m], > 0
    name : where the set came from (a file name), for messages
    """

    member: tuple
    s_m: np.ndarray
    offset_m: np.ndarray
    disp_m: np.ndarray
    sigma_m: np.ndarray
    name: str = "markers"

    def __post_init__(self) -> None:
        n = len(self.member)
        object.__setattr__(self, "member", tuple(str(m) for m in self.member))
        for field, shape, unit in (("s_m", (n,), "m"), ("offset_m", (n,), "m"), ("disp_m", (n, 2), "m"),
                                   ("sigma_m", (n, 2), "m")):
            a = np.asarray(getattr(self, field), dtype=float)
            if field == "sigma_m" and a.shape in ((), (n,)):
                a = np.broadcast_to(a.reshape(-1, 1) if a.ndim else a, (n, 2))
            if a.shape != shape:
                raise ModelError(f"{self.name}: {field} must have shape {shape} ({unit}), got {a.shape}")
            if not np.all(np.isfinite(a)):
                i = int(np.flatnonzero(~np.isfinite(a).reshape(n, -1).all(axis=1))[0])
                raise ModelError(f"{self.name}: marker {i + 1} has a non-finite {field} ({unit})")
            object.__setattr__(self, field, np.array(a))
        if n == 0:
            raise ModelError(f"{self.name}: no markers")
        if np.any(self.sigma_m <= 0):
            i = int(np.flatnonzero(np.any(self.sigma_m <= 0, axis=1))[0])
            raise ModelError(f"{self.name}: marker {i + 1} has a standard deviation <= 0 (mm); give sigma_mm > 0")

    @property
    def n(self) -> int:
        return len(self.member)

    def with_observations(self, disp_m, sigma_m=None) -> "MarkerSet":
        """The same markers with new observed displacements (n, 2) [m] (and deviations, else the same)."""
        from dataclasses import replace

        return replace(self, disp_m=disp_m, sigma_m=self.sigma_m if sigma_m is None else sigma_m)

    def material_points(self, design) -> np.ndarray:
        """(n, 2) undeformed positions of the markers on ``design`` [m]."""
        lines = member_lines(design)
        X = np.empty((self.n, 2))
        for i, (m, s, o) in enumerate(zip(self.member, self.s_m, self.offset_m)):
            a, b, h = lines[_member_name(m, design.n_crossbeams)]
            t = (b - a) / np.linalg.norm(b - a)
            X[i] = a + s * t + o * np.array([-t[1], t[0]])
        return X


def _check_point(design, member: str, s: float, o: float, label: str) -> str:
    """The canonical member name, or ModelError (naming ``label``) if the point is off its member."""
    try:
        name = _member_name(member, design.n_crossbeams)
    except ModelError as exc:
        raise ModelError(f"{label}: {exc}") from None
    a, b, h = member_lines(design)[name]
    length = float(np.linalg.norm(b - a))
    if not 0.0 <= s <= length:
        raise ModelError(f"{label}: s = {s * 1e3:.4g} mm is off the {name} member (0 to {length * 1e3:.4g} mm)")
    if abs(o) > h / 2 * (1 + 1e-9):
        raise ModelError(f"{label}: offset {o * 1e3:.4g} mm lies outside the {name} member "
                         f"(|offset| <= {h / 2 * 1e3:.4g} mm)")
    return name


def check_on_design(markers: MarkerSet, design) -> MarkerSet:
    """``markers`` with canonical member names, or ModelError naming the marker off its member."""
    from dataclasses import replace

    names = tuple(_check_point(design, m, s, o, f"{markers.name}: marker {i + 1}")
                  for i, (m, s, o) in enumerate(zip(markers.member, markers.s_m, markers.offset_m)))
    return replace(markers, member=names)


def _nearest(design, xy, label: str):
    """(member, s, offset) of the finger's material point nearest ``xy`` (2,) [m]."""
    best = None
    for name, (a, b, h) in member_lines(design).items():
        d = b - a
        length = float(np.linalg.norm(d))
        t = d / length
        s = float(np.clip((xy - a) @ t, 0.0, length))
        o = float((xy - a) @ np.array([-t[1], t[0]]))
        o = float(np.clip(o, -h / 2, h / 2))
        dist = float(np.linalg.norm(a + s * t + o * np.array([-t[1], t[0]]) - xy))
        if best is None or dist < best[0]:
            best = (dist, name, s, o)
    if best[0] > 2e-3:
        raise ModelError(f"{label}: ({xy[0] * 1e3:.4g}, {xy[1] * 1e3:.4g}) mm is {best[0] * 1e3:.3g} mm from the "
                         "nearest member: not a point of the finger")
    return best[1:]


# ---------------------------------------------------------------------------------------------- reading
_KEYS = ("member", "s_mm", "offset_mm", "near_x_mm", "near_y_mm", "x_mm", "y_mm", "ux_mm", "uy_mm", "sigma_mm",
         "sigma_x_mm", "sigma_y_mm")


#: The largest marker coordinate or displacement accepted [mm] (the finger is about 100 mm tall).
MAX_MARKER_MM = 1000.0
#: The range of a marker's standard deviation [mm]: below it the weights overflow the least squares.
SIGMA_MM_RANGE = (1e-6, 100.0)


def check_mm(x, key: str, label: str, text: bool = False) -> float:
    """``x`` as a float [mm]: the one rule of every marker number, from a file or a ``--stream`` frame.

    ModelError naming ``label`` and ``key`` unless ``x`` is a number (a JSON ``true`` is not, nor a JSON
    string ``"10"``: text only where the format is text, ``text=True``, a CSV field), finite, within
    :data:`MAX_MARKER_MM` and, for a standard deviation (``sigma*``), within :data:`SIGMA_MM_RANGE`.
    """
    if isinstance(x, str) and not text:
        raise ModelError(f"{label}: {key} must be a number (mm), not the string {x!r:.40}")
    if isinstance(x, bool) or not isinstance(x, (int, float, str)):
        raise ModelError(f"{label}: {key} must be a number (mm), got {x!r:.40}")
    try:
        v = float(x)
    except ValueError:
        raise ModelError(f"{label}: {key} must be a number (mm), got {x!r:.40}") from None
    if not math.isfinite(v) or abs(v) > MAX_MARKER_MM:
        raise ModelError(f"{label}: {key} must be finite and at most {MAX_MARKER_MM:g} mm in size, got {x!r:.40}")
    lo, hi = SIGMA_MM_RANGE
    if key.startswith("sigma") and not lo <= v <= hi:
        raise ModelError(f"{label}: {key} (a standard deviation) must lie in {lo:g}..{hi:g} mm, got {x!r:.40}")
    return v


class _CsvRow(dict):
    """A record of a CSV marker file: its fields are text (a JSON record's are numbers)."""


def _num(row: dict, key: str, label: str):
    v = row.get(key)
    if v is None or (isinstance(v, str) and not v.strip() and isinstance(row, _CsvRow)):
        return None
    return check_mm(v, key, label, text=isinstance(row, _CsvRow))


def _marker_row(row: dict, design, label: str):
    """(member, s, offset, disp (2,), sigma (2,)) [m] of one marker record (mm keys, see :func:`read_markers`)."""
    unknown = set(row) - set(_KEYS) - {"name", "id"}
    if unknown:
        raise ModelError(f"{label}: unknown field(s) {sorted(unknown)}; known: {', '.join(_KEYS)}")
    nx, ny = _num(row, "near_x_mm", label), _num(row, "near_y_mm", label)
    if row.get("member") not in (None, ""):
        if nx is not None or ny is not None:
            raise ModelError(f"{label}: give either member and s_mm, or near_x_mm and near_y_mm, not both")
        s = _num(row, "s_mm", label)
        if s is None:
            raise ModelError(f"{label}: a marker on member {row['member']!r} needs s_mm (position along it, mm)")
        member, s, o = row["member"], s * 1e-3, (_num(row, "offset_mm", label) or 0.0) * 1e-3
        member = _check_point(design, member, s, o, label)
    elif nx is not None and ny is not None:
        member, s, o = _nearest(design, np.array([nx, ny]) * 1e-3, label)
    else:
        raise ModelError(f"{label}: give member and s_mm, or near_x_mm and near_y_mm")
    pos = [_num(row, k, label) for k in ("x_mm", "y_mm")]
    disp = [_num(row, k, label) for k in ("ux_mm", "uy_mm")]
    if all(v is not None for v in disp) and all(v is None for v in pos):
        obs = ("disp", np.array(disp) * 1e-3)
    elif all(v is not None for v in pos) and all(v is None for v in disp):
        obs = ("pos", np.array(pos) * 1e-3)
    else:
        raise ModelError(f"{label}: give the observed position (x_mm, y_mm) or displacement (ux_mm, uy_mm)")
    sig = _num(row, "sigma_mm", label)
    sx, sy = _num(row, "sigma_x_mm", label), _num(row, "sigma_y_mm", label)
    if sig is not None and sx is None and sy is None:
        sigma = np.array([sig, sig]) * 1e-3
    elif sig is None and sx is not None and sy is not None:
        sigma = np.array([sx, sy]) * 1e-3
    else:
        raise ModelError(f"{label}: give sigma_mm, or sigma_x_mm and sigma_y_mm (standard deviations, mm)")
    if not np.all(sigma > 0):
        raise ModelError(f"{label}: the standard deviation must be > 0 (mm)")
    return member, s, o, obs, sigma


def read_markers(path, design=None) -> MarkerSet:
    """Read a marker file (CSV or JSON, in mm) for ``design`` (default: the paper's Table I finger).

    CSV: a header line naming the columns, one marker per line. JSON: an
    object ``{"markers": [{...}, ...]}`` or a list of such records. Each
    record has ``member`` and ``s_mm`` (and optionally ``offset_mm``), or
    ``near_x_mm`` and ``near_y_mm`` (the finger's material point nearest
    these undeformed coordinates); the observed position ``x_mm, y_mm``
    (deformed, in the finger's frame) or displacement ``ux_mm, uy_mm``; and
    ``sigma_mm`` (both components) or ``sigma_x_mm, sigma_y_mm``.

    Raises
    ------
    ModelError naming the file, the marker (line or index) and the field;
    FileNotFoundError.
    """
    design = FinRayDesign() if design is None else design
    path = Path(path)
    try:
        text = read_text(path, "marker file")
    except InputError as exc:
        raise ModelError(str(exc)) from None
    rows, where = _parse(text, path)
    if not rows:
        raise ModelError(f"{path.name}: no markers")
    recs = [_marker_row(r, design, f"{path.name}, {w}") for r, w in zip(rows, where)]
    ms = MarkerSet(member=tuple(r[0] for r in recs), s_m=np.array([r[1] for r in recs]),
                   offset_m=np.array([r[2] for r in recs]), disp_m=np.zeros((len(recs), 2)),
                   sigma_m=np.array([r[4] for r in recs]), name=path.name)
    ms = check_on_design(ms, design)
    X = ms.material_points(design)
    disp = np.array([r[3][1] - (X[i] if r[3][0] == "pos" else 0.0) for i, r in enumerate(recs)])
    return ms.with_observations(disp)


def _parse(text: str, path: Path):
    """The marker records of a file and where each is (for messages)."""
    if path.suffix.lower() == ".json":
        try:
            d = loads_json(text, path.name)
        except InputError as exc:
            raise ModelError(str(exc)) from None
        rows = d.get("markers") if isinstance(d, dict) else d
        if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
            raise ModelError(f"{path.name}: expected {{\"markers\": [{{...}}, ...]}} or a list of marker objects")
        return rows, [f"marker {i + 1}" for i in range(len(rows))]
    return _parse_csv(text, path)


def _parse_csv(text: str, path: Path):
    """The records of a CSV marker file and their line numbers in the file (comment and blank lines count);
    ModelError naming the line for a row with more or fewer values than the header, or a CSV error."""
    numbered = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.lstrip().startswith("#")]
    if not numbered:
        raise ModelError(f"{path.name}: empty marker file")
    try:
        parsed = [(i, next(csv.reader([ln]))) for i, ln in numbered]
    except csv.Error as exc:
        bad = next(i for i, ln in numbered if not _csv_ok(ln))
        raise ModelError(f"{path.name}, line {bad}: not a CSV line ({exc})") from None
    (_, header), body = parsed[0], parsed[1:]
    header = [h.strip() for h in header]
    twice = sorted({h for h in header if header.count(h) > 1})
    if twice:
        raise ModelError(f"{path.name}, line {parsed[0][0]}: column(s) {', '.join(map(repr, twice))} given twice in "
                         f"the header")
    rows, where = [], []
    for i, values in body:
        if len(values) != len(header):
            raise ModelError(f"{path.name}, line {i}: {len(values)} values for the header's {len(header)} columns "
                             f"({', '.join(header)})")
        rows.append(_CsvRow({k: v.strip() for k, v in zip(header, values)}))
        where.append(f"line {i}")
    return rows, where


def _csv_ok(line: str) -> bool:
    try:
        next(csv.reader([line]))
        return True
    except csv.Error:
        return False


def write_markers(markers: MarkerSet, path) -> None:
    """Write ``markers`` as CSV (member, s_mm, offset_mm, ux_mm, uy_mm, sigma_x_mm, sigma_y_mm)."""
    with open_text(path, newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["member", "s_mm", "offset_mm", "ux_mm", "uy_mm", "sigma_x_mm", "sigma_y_mm"])
        for m, s, o, d, sg in zip(markers.member, markers.s_m, markers.offset_m, markers.disp_m, markers.sigma_m):
            w.writerow([m, f"{s * 1e3:.6g}", f"{o * 1e3:.6g}", f"{d[0] * 1e3:.6f}", f"{d[1] * 1e3:.6f}",
                        f"{sg[0] * 1e3:.6g}", f"{sg[1] * 1e3:.6g}"])


# ---------------------------------------------------------------------------------------------- kinematics
@dataclass(frozen=True)
class MarkerMap:
    """Where material points sit in a beam model.

    Attributes
    ----------
    elem : (n,) element of each point
    xi : (n,) place along the element's undeformed beam chord, 0..1 [-]
    o : (n, 2) normal offset vector from the centre line, undeformed global axes [m]
    dofs : (n, 6) the element's global DOF indices
    """

    elem: np.ndarray
    xi: np.ndarray
    o: np.ndarray
    dofs: np.ndarray


def beam_ends(model: FrameModel):
    """(n_elem, 2, 2) undeformed beam end points (nodes plus rigid offsets) [m]."""
    ends = model.X[model.conn].copy()
    if model.offset is not None:
        ends += model.offset
    return ends


def member_elements(model: FrameModel, name: str) -> np.ndarray:
    """Indices of the elements of member ``name`` ("front", "back", "cross1", ...) of a finger model."""
    if not model.member:
        raise ModelError("this model names no members (a generic frame): markers need a finger model")
    head = {"front": "front beam", "back": "back beam"}.get(name, name.replace("cross", "crossbeam"))
    names = np.asarray(model.member)
    if name.startswith("cross"):
        return np.flatnonzero(names == head)
    return np.flatnonzero(np.char.startswith(names.astype(str), head + ","))


def locate(model: FrameModel, markers: MarkerSet, design) -> MarkerMap:
    """The element and chord place of every marker of ``markers`` in ``model`` (built from ``design``)."""
    lines = member_lines(design)
    ends = beam_ends(model)
    elem, xi, o = np.empty(markers.n, np.int64), np.empty(markers.n), np.empty((markers.n, 2))
    for i, (m, s, off) in enumerate(zip(markers.member, markers.s_m, markers.offset_m)):
        name = _member_name(m, design.n_crossbeams)
        a, b, _ = lines[name]
        t = (b - a) / np.linalg.norm(b - a)
        es = member_elements(model, name)
        sa, sb = (ends[es, 0] - a) @ t, (ends[es, 1] - a) @ t
        lo, hi = np.minimum(sa, sb), np.maximum(sa, sb)
        tol = 1e-9 * float(np.linalg.norm(b - a))
        inside = np.flatnonzero((lo - tol <= s) & (s <= hi + tol))
        if not len(inside):
            raise ModelError(f"marker {i + 1} at s = {s * 1e3:.4g} mm on {name} lies on no element of the model")
        j = inside[0]
        e = int(es[j])
        elem[i], xi[i] = e, float(np.clip((s - sa[j]) / (sb[j] - sa[j]), 0.0, 1.0))
        d0 = ends[e, 1] - ends[e, 0]
        n0 = np.array([-d0[1], d0[0]]) / np.linalg.norm(d0)
        o[i] = off * n0 if n0 @ np.array([-t[1], t[0]]) > 0 else -off * n0
    return MarkerMap(elem=elem, xi=xi, o=o, dofs=model.dofs[elem])


def front_face_point(model: FrameModel, design, y) -> MarkerMap:
    """The material points of the front beam's outer face at heights ``y`` (k,) [m] (contact points)."""
    y = np.atleast_1d(np.asarray(y, float))
    ms = MarkerSet(member=("front",) * len(y), s_m=y, offset_m=np.full(len(y), design.h_front / 2),
                   disp_m=np.zeros((len(y), 2)), sigma_m=np.ones((len(y), 2)), name="contact points")
    return locate(model, ms, design)


def _perp(v):
    """(−v_y, v_x) along axis 1 of (n, 2, ...) arrays."""
    return np.stack([-v[:, 1], v[:, 0]], axis=1)


def _hermite(xi, order: int = 0):
    """H₂, H₄ (order 0) or their ξ-derivatives (order 1, 2)."""
    if order == 0:
        return xi - 2 * xi**2 + xi**3, -xi**2 + xi**3
    if order == 1:
        return 1 - 4 * xi + 3 * xi**2, -2 * xi + 3 * xi**2
    return -4 + 6 * xi, -2 + 6 * xi


def _end_offsets(model: FrameModel, elem):
    if model.offset is None:
        z = np.zeros((len(elem), 2))
        return z, z
    return model.offset[elem, 0], model.offset[elem, 1]


def _rot(th, v):
    c, s = np.cos(th), np.sin(th)
    return np.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]], axis=1)


def marker_kinematics(model: FrameModel, mm: MarkerMap, u: np.ndarray, jacobian: bool = True):
    """Positions of the points ``mm`` at displacements ``u`` and their Jacobian on the element DOFs.

    Parameters
    ----------
    model : FrameModel
    mm : MarkerMap from :func:`locate`
    u : (n_dof,) displacements [m, rad]

    Returns
    -------
    x : (n, 2) current positions [m]
    J : (n, 2, 6) ∂x/∂u on ``mm.dofs`` [m/m, m/rad], or None without ``jacobian``
    """
    q = u[mm.dofs]
    eA, eB = _end_offsets(model, mm.elem)
    XA, XB = model.X[model.conn[mm.elem, 0]], model.X[model.conn[mm.elem, 1]]
    rA, rB = _rot(q[:, 2], eA), _rot(q[:, 5], eB)
    PA, PB = XA + q[:, 0:2] + rA, XB + q[:, 3:5] + rB
    d = PB - PA
    d0 = (XB + eB) - (XA + eA)
    beta, beta0 = np.arctan2(d[:, 1], d[:, 0]), np.arctan2(d0[:, 1], d0[:, 0])
    tA, tB = q[:, 2] + beta0 - beta, q[:, 5] + beta0 - beta
    tA, tB = np.arctan2(np.sin(tA), np.cos(tA)), np.arctan2(np.sin(tB), np.cos(tB))
    H2, H4 = _hermite(mm.xi)
    H2p, H4p = _hermite(mm.xi, 1)
    g, gp = H2 * tA + H4 * tB, H2p * tA + H4p * tB
    phi = beta - beta0 + gp
    ro = _rot(phi, mm.o)
    x = PA + mm.xi[:, None] * d + g[:, None] * _perp(d) + ro
    if not jacobian:
        return x, None
    n = len(mm.xi)
    dPA, dPB = np.zeros((n, 2, 6)), np.zeros((n, 2, 6))
    dPA[:, 0, 0] = dPA[:, 1, 1] = 1.0
    dPA[:, :, 2] = _perp(rA)
    dPB[:, 0, 3] = dPB[:, 1, 4] = 1.0
    dPB[:, :, 5] = _perp(rB)
    D = dPB - dPA
    l2 = (d * d).sum(axis=1)
    dbeta = np.einsum("ni,nij->nj", _perp(d), D) / l2[:, None]
    dtA, dtB = -dbeta.copy(), -dbeta.copy()
    dtA[:, 2] += 1.0
    dtB[:, 5] += 1.0
    dg = H2[:, None] * dtA + H4[:, None] * dtB
    dphi = dbeta + H2p[:, None] * dtA + H4p[:, None] * dtB
    J = (dPA + mm.xi[:, None, None] * D + _perp(d)[:, :, None] * dg[:, None, :] + g[:, None, None] * _perp(D)
         + _perp(ro)[:, :, None] * dphi[:, None, :])
    return x, J


def point_load(model: FrameModel, mm: MarkerMap):
    """The consistent load of unit forces at the points ``mm`` in the undeformed finger, and its ξ-derivative.

    Returns
    -------
    B : (n, 2, 6) ∂x/∂u_e at u = 0: a force f (2,) [N] at point i loads the
        element DOFs ``mm.dofs[i]`` with Bᵢᵀ·f [N, N·m] (the Hermite load vector;
        at a node, the nodal force)
    dB : (n, 2, 6) ∂B/∂ξ [1/1], for the derivative of the load with respect to the point's place
    """
    n = len(mm.xi)
    eA, eB = _end_offsets(model, mm.elem)
    XA, XB = model.X[model.conn[mm.elem, 0]], model.X[model.conn[mm.elem, 1]]
    d0 = (XB + eB) - (XA + eA)
    dPA, dPB = np.zeros((n, 2, 6)), np.zeros((n, 2, 6))
    dPA[:, 0, 0] = dPA[:, 1, 1] = 1.0
    dPA[:, :, 2] = _perp(eA)
    dPB[:, 0, 3] = dPB[:, 1, 4] = 1.0
    dPB[:, :, 5] = _perp(eB)
    D = dPB - dPA
    dbeta = np.einsum("ni,nij->nj", _perp(d0), D) / (d0 * d0).sum(axis=1)[:, None]
    dtA, dtB = -dbeta.copy(), -dbeta.copy()
    dtA[:, 2] += 1.0
    dtB[:, 5] += 1.0
    pd0, po = _perp(d0)[:, :, None], _perp(mm.o)[:, :, None]
    out = []
    for k in (0, 1):
        H2, H4 = _hermite(mm.xi, k)
        H2p, H4p = _hermite(mm.xi, k + 1)
        dg = H2[:, None] * dtA + H4[:, None] * dtB
        dphi = (dbeta if k == 0 else 0.0) + H2p[:, None] * dtA + H4p[:, None] * dtB
        base = dPA + mm.xi[:, None, None] * D if k == 0 else D
        out.append(base + pd0 * dg[:, None, :] + po * dphi[:, None, :])
    return out[0], out[1]
