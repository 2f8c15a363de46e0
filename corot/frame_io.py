"""Generic planar frames from a JSON file (documented in the README).

``{"nodes": [[x, y], ...], "elements": [[i, j], ...], "E": ..., "A": ...,
"I": ... (each a number or one per element), "supports": [[node, [fx, fy, fr]], ...]
(1 = fixed), "loads": [[node, [Fx, Fy, Mz]], ...], "prescribed": [[node, dof, value], ...]
(dof 0 = ux, 1 = uy, 2 = θz), "steps": N}``; node indices 0-based, SI units.
Optional: "G" or "nu" with "shear": true for Timoshenko elements.
Loads and prescribed values are reached together over the steps.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .control import solve_path
from .model import KAPPA, FrameModel, ModelError
from .results import SolveResult

__all__ = ["FrameSpec", "load_frame", "parse_frame", "solve_frame"]


@dataclass(frozen=True)
class FrameSpec:
    model: FrameModel
    loads: np.ndarray  # (n_dof,)
    controlled: np.ndarray  # (m,)
    values: np.ndarray  # (m,)
    steps: int


def _node(i, n, where):
    if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < n:
        raise ModelError(f"{where}: node index {i!r} is not in 0..{n - 1} (0-based)")
    return i


def parse_frame(data: dict) -> FrameSpec:
    """Build a FrameSpec from the JSON structure (module docstring)."""
    if not isinstance(data, dict):
        raise ModelError("a frame file must hold a JSON object")
    allowed = {"nodes", "elements", "E", "A", "I", "G", "nu", "shear", "supports", "loads", "prescribed", "steps"}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ModelError(f"unknown frame field(s) {unknown}; allowed: {sorted(allowed)}")
    for key in ("nodes", "elements", "E", "A", "I", "supports"):
        if key not in data:
            raise ModelError(f"frame field '{key}' is missing")
    X = np.asarray(data["nodes"], dtype=float)
    n = len(X)
    conn = np.asarray(data["elements"], dtype=np.int64)
    E = np.asarray(data["E"], dtype=float)
    A = np.asarray(data["A"], dtype=float)
    I = np.asarray(data["I"], dtype=float)
    for name, arr, unit in (("E", E, "Pa"), ("A", A, "m²"), ("I", I, "m⁴")):
        if np.any(~np.isfinite(arr)) or np.any(arr <= 0):
            raise ModelError(f"frame field '{name}' must be positive ({unit})")
    kGA = None
    if data.get("shear", False):
        if "G" in data:
            G = np.asarray(data["G"], float)
        elif "nu" in data:
            G = E / (2 * (1 + float(data["nu"])))
        else:
            raise ModelError("'shear': true needs 'G' (Pa) or 'nu' (-)")
        kGA = KAPPA * G * A
    fixed = np.zeros(3 * n, dtype=bool)
    for entry in data["supports"]:
        node, flags = entry
        _node(node, n, "supports")
        if len(flags) != 3:
            raise ModelError("supports: each entry is [node, [fx, fy, fr]] with 1 = fixed")
        fixed[3 * node : 3 * node + 3] |= np.asarray(flags, dtype=bool)
    loads = np.zeros(3 * n)
    for entry in data.get("loads", []):
        node, vec = entry
        _node(node, n, "loads")
        if len(vec) != 3:
            raise ModelError("loads: each entry is [node, [Fx, Fy, Mz]] in N and N·m")
        loads[3 * node : 3 * node + 3] += np.asarray(vec, dtype=float)
    controlled, values = [], []
    for entry in data.get("prescribed", []):
        node, dof, value = entry
        _node(node, n, "prescribed")
        if dof not in (0, 1, 2):
            raise ModelError(f"prescribed: dof must be 0 (ux), 1 (uy) or 2 (θz), got {dof!r}")
        controlled.append(3 * node + dof)
        values.append(float(value))
    steps = data.get("steps", 10)
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise ModelError(f"'steps' must be a positive integer, got {steps!r}")
    model = FrameModel(X=X, conn=conn, EA=E * A, EI=E * I, kGA=kGA, arm=None, cut=None, fixed=fixed)
    c = np.asarray(controlled, dtype=np.int64)
    if np.any(loads[c] != 0):
        raise ModelError("a DOF is both loaded and prescribed")
    return FrameSpec(model=model, loads=loads, controlled=c, values=np.asarray(values), steps=steps)


def load_frame(path: str | Path) -> FrameSpec:
    """Read a frame JSON file."""
    try:
        data = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise ModelError(f"frame file {path} does not exist") from None
    except json.JSONDecodeError as exc:
        raise ModelError(f"frame file {path} is not valid JSON: {exc}") from None
    try:
        return parse_frame(data)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ModelError):
            raise
        raise ModelError(f"frame file {path}: {exc}") from None


def solve_frame(spec: FrameSpec, **kw) -> SolveResult:
    """Solve a frame: loads and prescribed values reached together over ``spec.steps``."""
    return solve_path(spec.model, loads=spec.loads, controlled=spec.controlled, values=spec.values,
                      n_inc=spec.steps, **kw)
