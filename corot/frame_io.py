"""Generic planar frames from a JSON file (documented in docs/usage.md).

``{"nodes": [[x, y], ...], "elements": [[i, j], ...], "E": ..., "A": ...,
"I": ... (each a number or one per element), "supports": [[node, [fx, fy, fr]], ...]
(1 = fixed), "loads": [[node, [Fx, Fy, Mz]], ...], "prescribed": [[node, dof, value], ...]
(dof 0 = ux, 1 = uy, 2 = θz), "steps": N}``; node indices 0-based, SI units.
Optional: "G" or "nu" with "shear": true for Timoshenko elements.
Loads and prescribed values are reached together over the steps.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from geometry.inputs import InputError, loads_json, read_text, show_path

from .control import solve_path
from .controls import PathControls
from .path import Loading
from .model import KAPPA, FrameModel, ModelError
from .results import SolveResult
from .validity import strain_check

__all__ = ["FrameSpec", "load_frame", "parse_frame", "solve_frame"]


@dataclass(frozen=True)
class FrameSpec:
    model: FrameModel
    loads: np.ndarray  # (n_dof,)
    controlled: np.ndarray  # (m,)
    values: np.ndarray  # (m,)
    steps: int


#: The most load steps a frame file may ask for (``finray sense --steps`` has the same limit).
MAX_FRAME_STEPS = 10_000


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _numbers(value, field: str, unit: str) -> np.ndarray:
    """The JSON numbers of frame field ``field``: a number or a (nested) list of numbers, all finite."""
    flat = [value]
    while any(isinstance(v, list) for v in flat):
        flat = [x for v in flat for x in (v if isinstance(v, list) else [v])]
    bad = next((v for v in flat if not _is_number(v)), None)
    if bad is not None or (isinstance(value, list) and not flat):
        raise ModelError(f"frame field '{field}' must hold numbers ({unit}), got {bad!r}")
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ModelError(f"frame field '{field}' must hold finite numbers ({unit})")
    return arr


def _node(i, n, where):
    if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < n:
        raise ModelError(f"{where}: node index {i!r} is not in 0..{n - 1} (0-based)")
    return i


def _entries(data: dict, field: str, shape: str, size: int) -> list:
    """The entries of list field ``field``, each a list of ``size`` items (``shape`` says which, for the message)."""
    entries = data.get(field, [])
    if not isinstance(entries, list) or not all(isinstance(e, list) and len(e) == size for e in entries):
        raise ModelError(f"frame field '{field}' must be a list of {shape} entries")
    return entries


def _geometry(data: dict) -> tuple[np.ndarray, np.ndarray]:
    """Node coordinates (n, 2) [m] and element connectivity (m, 2), every index checked."""
    X = _numbers(data["nodes"], "nodes", "m")
    if X.ndim != 2 or X.shape[1] != 2 or len(X) < 2:
        raise ModelError(f"frame field 'nodes' must be a list of at least two [x, y] pairs (m), got shape {X.shape}")
    n = len(X)
    elements = _entries(data, "elements", "[i, j]", 2)
    if not elements:
        raise ModelError("frame field 'elements' must list at least one [i, j] node pair")
    conn = np.array([[_node(i, n, f"elements[{k}]") for i in e] for k, e in enumerate(elements)], dtype=np.int64)
    loose = np.setdiff1d(np.arange(n), conn.ravel())
    if len(loose):
        raise ModelError(f"nodes: node {int(loose[0])} belongs to no element (it would be a mechanism)")
    return X, conn


def _material(data: dict, E: np.ndarray, A: np.ndarray):
    """κ·G·A [N] of Timoshenko elements, or None for Euler–Bernoulli ones."""
    shear = data.get("shear", False)
    if not isinstance(shear, bool):
        raise ModelError(f"frame field 'shear' must be true or false, got {shear!r}")
    if not shear:
        return None
    if "G" in data:
        G = _numbers(data["G"], "G", "Pa")
    elif "nu" in data:
        nu = _numbers(data["nu"], "nu", "-")
        if np.any(nu <= -1) or np.any(nu >= 0.5):
            raise ModelError("frame field 'nu' (Poisson's ratio, -) must lie in (-1, 0.5)")
        G = E / (2 * (1 + nu))
    else:
        raise ModelError("'shear': true needs 'G' (Pa) or 'nu' (-)")
    if np.any(G <= 0):
        raise ModelError("frame field 'G' must be positive (Pa)")
    return KAPPA * G * A


def _boundary(data: dict, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Supports (3n,) bool, loads (3n,) [N, N·m], controlled DOFs and their prescribed values [m, rad]."""
    fixed = np.zeros(3 * n, dtype=bool)
    for k, (node, flags) in enumerate(_entries(data, "supports", "[node, [fx, fy, fr]]", 2)):
        _node(node, n, f"supports[{k}]")
        if not (isinstance(flags, list) and len(flags) == 3 and all(f in (0, 1) for f in flags)):
            raise ModelError(f"supports[{k}]: each entry is [node, [fx, fy, fr]] with 1 = fixed, 0 = free")
        fixed[3 * node : 3 * node + 3] |= np.asarray(flags, dtype=bool)
    loads = np.zeros(3 * n)
    for k, (node, vec) in enumerate(_entries(data, "loads", "[node, [Fx, Fy, Mz]]", 2)):
        _node(node, n, f"loads[{k}]")
        if not (isinstance(vec, list) and len(vec) == 3):
            raise ModelError(f"loads[{k}]: each entry is [node, [Fx, Fy, Mz]] in N and N·m")
        loads[3 * node : 3 * node + 3] += _numbers(vec, f"loads[{k}]", "N, N·m")
    controlled, values = [], []
    for k, (node, dof, value) in enumerate(_entries(data, "prescribed", "[node, dof, value]", 3)):
        _node(node, n, f"prescribed[{k}]")
        if isinstance(dof, bool) or dof not in (0, 1, 2):
            raise ModelError(f"prescribed[{k}]: dof must be 0 (ux), 1 (uy) or 2 (θz), got {dof!r}")
        controlled.append(3 * node + dof)
        values.append(float(_numbers(value, f"prescribed[{k}]", "m or rad")))
    return fixed, loads, np.asarray(controlled, dtype=np.int64), np.asarray(values, dtype=float)


def parse_frame(data: dict) -> FrameSpec:
    """Build a FrameSpec from the JSON structure (module docstring); every field is checked."""
    if not isinstance(data, dict):
        raise ModelError("a frame file must hold a JSON object")
    allowed = {"nodes", "elements", "E", "A", "I", "G", "nu", "shear", "supports", "loads", "prescribed", "steps"}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ModelError(f"unknown frame field(s) {unknown}; allowed: {sorted(allowed)}")
    for key in ("nodes", "elements", "E", "A", "I", "supports"):
        if key not in data:
            raise ModelError(f"frame field '{key}' is missing")
    X, conn = _geometry(data)
    E, A, I = (_numbers(data[k], k, unit) for k, unit in (("E", "Pa"), ("A", "m²"), ("I", "m⁴")))
    for name, arr, unit in (("E", E, "Pa"), ("A", A, "m²"), ("I", I, "m⁴")):
        if np.any(arr <= 0):
            raise ModelError(f"frame field '{name}' must be positive ({unit})")
    kGA = _material(data, E, A)
    fixed, loads, c, values = _boundary(data, len(X))
    steps = data.get("steps", 10)
    if isinstance(steps, bool) or not isinstance(steps, int) or not 1 <= steps <= MAX_FRAME_STEPS:
        raise ModelError(f"'steps' must be a positive integer of at most {MAX_FRAME_STEPS} (the limit), got "
                         f"{steps!r:.40}")
    model = FrameModel(X=X, conn=conn, EA=E * A, EI=E * I, kGA=kGA, arm=None, cut=None, fixed=fixed)
    if np.any(loads[c] != 0):
        raise ModelError("a DOF is both loaded and prescribed")
    return FrameSpec(model=model, loads=loads, controlled=c, values=values, steps=steps)


def load_frame(path: str | Path) -> FrameSpec:
    """Read a frame JSON file."""
    try:
        data = loads_json(read_text(path, "frame file"), f"frame file {path}")
    except InputError as exc:
        raise ModelError(str(exc)) from None
    try:
        return parse_frame(data)
    except (TypeError, ValueError) as exc:  # the file named, whatever the field
        raise ModelError(f"frame file {show_path(path)}: {exc}") from None


def solve_frame(spec: FrameSpec, controls: PathControls | None = None) -> SolveResult:
    """Solve a frame: loads and prescribed values reached together over ``spec.steps`` (the increments of
    ``controls``, :class:`corot.PathControls`, whose other controls apply).

    The result carries the largest member strain of its last equilibrium against the model's
    validity (``strain``, :mod:`corot.validity`).
    """
    loading = Loading.of(spec.model, loads=spec.loads, controlled=spec.controlled, values=spec.values)
    res = solve_path(spec.model, loading, PathControls.of(controls, n_inc=spec.steps))
    return replace(res, strain=strain_check(spec.model, res.u))
