"""Mesh convergence of the pad force, with Richardson extrapolation.

The pad force at a prescribed displacement is computed on a sequence of
meshes of decreasing element size h. With the three finest sizes
h₁ > h₂ > h₃ and forces f₁, f₂, f₃, the observed order p solves

    (f₁ − f₂) / (f₂ − f₃) = (h₁ᵖ − h₂ᵖ) / (h₂ᵖ − h₃ᵖ)

(any size ratios), and the extrapolated force is
f∞ = f₃ + (f₃ − f₂)·h₃ᵖ / (h₂ᵖ − h₃ᵖ). Relative errors (f − f∞)/f∞ are
reported per size.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from geometry import FinRayDesign
from geometry.depth import DEFAULT_PLANE, plane_label

from .mesh import build_mesh, default_mesh_size
from .solver import solve_reference

__all__ = ["ConvergenceStudy", "mesh_convergence", "richardson"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ConvergenceStudy:
    """Pad force against element size.

    Attributes
    ----------
    node : int
        Contact label loaded.
    disp : float
        Prescribed pad displacement [m].
    sizes : (n,) float
        Element sizes [m], coarse to fine.
    dofs, elements : (n,) int
    forces_N : (n,) float
        Pad force at ``disp`` [N] (NaN where the solve failed).
    order : float
        Observed convergence order p of the force in h (NaN if not monotone).
    extrapolated_N : float
        Richardson-extrapolated force f∞ [N].
    rel_errors : (n,) float
        (f − f∞)/f∞ [-].
    default_rel_error, quick_rel_error : float
        Relative error of the default and the quick mesh size (interpolated
        in h with the fitted power law if they are not in ``sizes``).
    material, plane, contact : str
    """

    node: int
    disp: float
    sizes: np.ndarray
    dofs: np.ndarray
    elements: np.ndarray
    forces_N: np.ndarray
    order: float
    extrapolated_N: float
    rel_errors: np.ndarray
    default_rel_error: float
    quick_rel_error: float
    material: str
    plane: str
    contact: str

    def table(self) -> str:
        """A readable table."""
        lines = [
            f"node {self.node}, {self.disp * 1e3:.3g} mm, {self.material}, "
            f"{plane_label(self.plane)}, {self.contact} contact",
            f"{'size [mm]':>10} {'DOFs':>8} {'elements':>9} {'force [N]':>12} {'rel. error':>11}",
        ]
        for h, n, e, f, r in zip(self.sizes, self.dofs, self.elements, self.forces_N, self.rel_errors):
            lines.append(f"{h * 1e3:10.4f} {n:8d} {e:9d} {f:12.6f} {r * 100:10.3f}%")
        lines.append(
            f"observed order p = {self.order:.2f}, extrapolated force = {self.extrapolated_N:.6f} N; "
            f"default mesh {self.default_rel_error * 100:+.3f} %, quick mesh {self.quick_rel_error * 100:+.3f} %"
        )
        return "\n".join(lines)

    def to_json(self) -> dict:
        def clean(v):
            v = float(v)
            return None if math.isnan(v) else v

        return {
            "node": self.node,
            "disp_m": self.disp,
            "sizes_m": [float(h) for h in self.sizes],
            "dofs": [int(n) for n in self.dofs],
            "elements": [int(n) for n in self.elements],
            "forces_N": [clean(f) for f in self.forces_N],
            "order": clean(self.order),
            "extrapolated_N": clean(self.extrapolated_N),
            "rel_errors": [clean(r) for r in self.rel_errors],
            "default_rel_error": clean(self.default_rel_error),
            "quick_rel_error": clean(self.quick_rel_error),
            "material": self.material,
            "plane": self.plane,
            "contact": self.contact,
        }


def richardson(h: np.ndarray, f: np.ndarray) -> tuple[float, float]:
    """Observed order p and extrapolated value from the three finest (h, f) pairs.

    Returns (nan, nan) if the differences change sign (not in the asymptotic range).
    """
    order = np.argsort(h)[::-1]
    h1, h2, h3 = np.asarray(h, float)[order][-3:]
    f1, f2, f3 = np.asarray(f, float)[order][-3:]
    d12, d23 = f1 - f2, f2 - f3
    if not (np.isfinite([d12, d23]).all()) or d12 * d23 <= 0:
        return float("nan"), float("nan")
    ratio = d12 / d23

    def g(p):
        return (h1**p - h2**p) / (h2**p - h3**p) - ratio

    try:
        p = brentq(g, 0.05, 12.0)
    except ValueError:
        return float("nan"), float("nan")
    f_inf = f3 - d23 * h3**p / (h2**p - h3**p)
    return float(p), float(f_inf)


def mesh_convergence(
    design: FinRayDesign | None = None,
    node: int = 5,
    disp: float = 10e-3,
    sizes=None,
    material: str = "neo-hookean",
    plane: str = DEFAULT_PLANE,
    contact: str = "pad",
    **solve_kwargs,
) -> ConvergenceStudy:
    """Pad force at displacement ``disp`` of ``node`` on a sequence of meshes.

    Parameters
    ----------
    design : FinRayDesign, optional
    node : int
        Contact label.
    disp : float
        Pad displacement [m].
    sizes : sequence of float, optional
        Element sizes [m]; default h_min/2, /3, /4, /6, /8.
    material, plane, contact : str
        As in ``solve_reference``.

    Returns
    -------
    ConvergenceStudy
    """
    design = FinRayDesign() if design is None else design
    design.check_label(node)
    h_min = min(design.h_front, design.h_back, design.h_cross)
    sizes = np.array([h_min / n for n in (2, 3, 4, 6, 8)] if sizes is None else sizes, dtype=float)
    if sizes.size < 3:
        raise ValueError("sizes must hold at least three element sizes (m) for Richardson extrapolation")
    sizes = np.sort(sizes)[::-1]
    forces, dofs, elems = [], [], []
    for h in sizes:
        mesh = build_mesh(design, mesh_size=float(h), contact=contact, graded=False)
        res = solve_reference(mesh, [node], disp=[disp], material=material, plane=plane, keep_field=False, **solve_kwargs)
        if not res.converged:
            log.warning("size %.3g m: %s", h, res.message)
        forces.append(res.forces_N[-1, 0])
        dofs.append(res.n_dof)
        elems.append(res.n_elem)
        log.info("size %.4g m: %d DOFs, force %.6f N (%s)", h, res.n_dof, forces[-1], res.message)
    forces = np.array(forces)
    p, f_inf = richardson(sizes, forces)
    rel = (forces - f_inf) / f_inf

    def err_at(h):
        hit = np.isclose(sizes, h, rtol=1e-9)
        if hit.any():
            return float(rel[hit][0])
        # power law through the finest point: f − f∞ = c hᵖ
        c = (forces[-1] - f_inf) / sizes[-1] ** p
        return float(c * h**p / f_inf)

    return ConvergenceStudy(
        node=int(node),
        disp=float(disp),
        sizes=sizes,
        dofs=np.array(dofs),
        elements=np.array(elems),
        forces_N=forces,
        order=p,
        extrapolated_N=f_inf,
        rel_errors=rel,
        default_rel_error=err_at(default_mesh_size(design)),
        quick_rel_error=err_at(default_mesh_size(design, quick=True)),
        material=material,
        plane=plane,
        contact=contact,
    )
