"""Result of a reference solve, JSON export, VTU export and a deformed-shape plot."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from geometry.depth import plane_label

from . import validity
from geometry.outputs import replacing, save_figure

__all__ = ["ReferenceResult", "write_vtu", "plot_deformed"]


def _nan_list(a: np.ndarray):
    """Nested lists with NaN and infinities as None (valid JSON)."""
    a = np.asarray(a, dtype=float)
    if a.ndim == 0:
        v = float(a)
        return None if not math.isfinite(v) else v
    return [_nan_list(x) for x in a]


def _finite_or_none(x):
    return float(x) if x is not None and math.isfinite(x) else None


def _node_json(k):
    """A pad's name in JSON: its contact label, or {"y_m": height} for a pad centred at a height."""
    y = getattr(k, "y", None)
    return int(k) if y is None else {"y_m": float(y)}


@dataclass(frozen=True, eq=False)
class ReferenceResult:
    """Outcome of ``solve_reference``: one row per waypoint of the load path.

    Values at waypoints that were not reached are NaN, never zero.

    Attributes
    ----------
    nodes : tuple of int
        Loaded contact labels, in the order of the pad columns.
    forces_N : (n_way, n_pad) float
        x-force the object exerts on each pad [N], +x (into the finger) positive.
    displacements_m : (n_way, n_pad) float
        Pad x-displacement u0 at the pad centre [m] (+x into the finger).
    tilts_rad : (n_way, n_pad) float
        Pad tilt φ = ∂u_x/∂y along the pad [-] (≈ rad); NaN for point contact.
    base_reaction_N : (n_way, 2) float
        Force the clamp exerts on the finger (x, y) [N]; balances the pads.
    converged : bool
        Every waypoint reached.
    message : str
        Why the solve stopped (which waypoint, what load, why, if it failed).
    n_reached : int
        Waypoints reached.
    loading : {"force", "disp"}
        What was prescribed.
    targets : (n_way, n_pad) float
        The prescribed path ([N] for force, [m] for disp).
    iterations : tuple of int
        Newton iterations per accepted substep.
    residual_norms : tuple of float
        Final residual norm per accepted substep [N].
    substep_loads : (n_sub, n_pad)
        Load at the end of each accepted substep (same unit as targets).
    n_cutbacks : int
        Rejected substeps (inversion or stalled Newton) that were cut back.
    n_dof, n_elem : int
        Unknown count of the P2 field (2 per scalar DOF, before constraints)
        and number of triangles.
    material, plane, contact : str
        ``"neo-hookean"``/``"svk"``, ``"depth"``/``"stress"``/``"strain"`` (``"3d"`` from
        ``reference_fem.solid3d``), ``"pad"``/``"point"``.
    mesh_size : float
        Target element size [m].
    points : (n_vertex, 2), triangles : (n_elem, 3)
        Reference mesh for drawing and export [m].
    vertex_displacements : (n_vertex, 2)
        Displacement at the vertices at the last reached waypoint [m].
    u : (n_dof,)
        Full P2 displacement field at the last reached waypoint [m].
    von_mises_Pa : (n_elem,)
        Element mean of the von Mises equivalent Cauchy stress there [Pa].
    wall_time_s : float
        Solve time [s].
    states : (n_way, n_red) float
        The reduced unknowns q (pad system order) at each waypoint, NaN rows
        for unreached ones; only with ``return_states=True`` (else empty).
        They are starting states for ``solve_reference(start_states=...)``.
    waypoint_messages : tuple of str
        Per waypoint: "" if reached, else why not.
    substep_forces_N : (n_sub, n_pad) float
        Pad forces at the end of each accepted substep [N] (the force along
        the path, also between waypoints).
    fold_m : tuple of float
        Pad displacements [m] near which the displacement-controlled path
        was found to fold back, ending the solve (empty if it did not).
    passed_folds_m : tuple of tuples of float
        Pad displacements [m] of the limit points (folds) the path was
        followed through by arc length: the states beyond them are reached by
        a snap under displacement control.
    critical_points : tuple of geometry.critical.CriticalPoint
        Every critical point the displacement-controlled path passed, in
        order: kind ("limit" or "bifurcation"), pad displacements [m] and
        forces [N] there, negative pivots of the free tangent before and
        after, and where the critical mode is largest.
    snaps : tuple of geometry.critical.Snap
        The snaps of the path: from which pad displacements and forces the
        finger leaves the stable branch, to which stable forces [N], and the
        force drop (one per fold where the stable path was lost).
    stable : bool or None
        Displacement control: whether the free tangent at the last reached
        waypoint is positive definite (no negative pivots); None for force
        control or when unknown.
    max_strain : (n_way,) float
        Largest principal logarithmic strain |ln λ| of each reached waypoint's
        state [-] (``reference_fem.validity``); NaN where not reached.
    strain_at_m : (n_way, 2) float
        Centroid of the element where it occurs [m].
    """

    nodes: tuple
    forces_N: np.ndarray
    displacements_m: np.ndarray
    tilts_rad: np.ndarray
    base_reaction_N: np.ndarray
    converged: bool
    message: str
    n_reached: int
    loading: str
    targets: np.ndarray
    iterations: tuple
    residual_norms: tuple
    substep_loads: np.ndarray
    n_cutbacks: int
    n_dof: int
    n_elem: int
    material: str
    plane: str
    contact: str
    mesh_size: float
    points: np.ndarray = field(repr=False)
    triangles: np.ndarray = field(repr=False)
    vertex_displacements: np.ndarray = field(repr=False)
    u: np.ndarray = field(repr=False)
    von_mises_Pa: np.ndarray = field(repr=False)
    wall_time_s: float = float("nan")
    states: np.ndarray = field(default_factory=lambda: np.empty((0, 0)), repr=False)
    waypoint_messages: tuple = ()
    substep_forces_N: np.ndarray = field(default_factory=lambda: np.empty((0, 0)), repr=False)
    fold_m: tuple = ()
    passed_folds_m: tuple = ()
    critical_points: tuple = ()
    snaps: tuple = ()
    stable: bool | None = None
    max_strain: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    strain_at_m: np.ndarray = field(default_factory=lambda: np.empty((0, 2)), repr=False)
    strain_weight: float = float("nan")  # the idealisation's plane-strain weight f (NaN for the 3D solid)

    @property
    def n_way(self) -> int:
        return int(self.targets.shape[0])

    @property
    def within_validity(self) -> bool:
        """Every reached waypoint's state lies within the material law's validity (``reference_fem.validity``)."""
        reached = np.isfinite(self.forces_N).all(axis=1)
        s = np.asarray(self.max_strain, dtype=float)
        return bool(len(s) == self.n_way and np.all(s[reached] <= validity.STRAIN_LIMIT))

    def strain_message(self) -> str:
        """One line on the most strained reached waypoint (where, how much, against the limit); "" if none."""
        reached = np.flatnonzero(np.isfinite(self.forces_N).all(axis=1))
        s = np.asarray(self.max_strain, dtype=float)
        if len(s) != self.n_way or not len(reached):
            return ""
        j = int(reached[np.argmax(s[reached])])
        return f"waypoint {j + 1}: " + validity.strain_message(float(s[j]), 1e3 * np.asarray(self.strain_at_m[j]))

    @property
    def plane_label(self) -> str:
        return plane_label(self.plane, self.strain_weight)

    def to_json(self) -> dict:
        """A JSON-ready dict (NaN → null). Keys: nodes, forces_N, displacements_m,
        converged, message, dofs, elements, and the solve details."""
        return {
            "nodes": [_node_json(k) for k in self.nodes],
            "forces_N": _nan_list(self.forces_N),
            "displacements_m": _nan_list(self.displacements_m),
            "tilts_rad": _nan_list(self.tilts_rad),
            "base_reaction_N": _nan_list(self.base_reaction_N),
            "converged": bool(self.converged),
            "message": self.message,
            "n_reached": int(self.n_reached),
            "loading": self.loading,
            "dofs": int(self.n_dof),
            "elements": int(self.n_elem),
            "material": self.material,
            "plane": self.plane_label,
            "idealisation": self.plane,
            "strain_weight": _finite_or_none(self.strain_weight),
            "contact": self.contact,
            "mesh_size_m": float(self.mesh_size),
            "iterations": [int(i) for i in self.iterations],
            "residual_norms": [float(r) for r in self.residual_norms],
            "n_cutbacks": int(self.n_cutbacks),
            "fold_m": [float(v) for v in self.fold_m],
            "passed_folds_m": [[float(v) for v in p] for p in self.passed_folds_m],
            # geometry.critical.CriticalPoint.from_json reads them back (and the older pad layout)
            "critical_points": [c.to_json() for c in self.critical_points],
            "snaps": [s.to_json() for s in self.snaps],  # geometry.critical.Snap.from_json reads them back
            "stable": self.stable,
            "max_log_strain": _nan_list(np.asarray(self.max_strain, dtype=float)),
            "strain_at_m": _nan_list(np.asarray(self.strain_at_m, dtype=float)),
            "within_validity": self.within_validity,
            "wall_time_s": float(self.wall_time_s),
        }


def write_vtu(res: ReferenceResult, path) -> None:
    """Write the reference mesh with the displacement [m] (point data) and the
    von Mises Cauchy stress [Pa] (cell data) with meshio; open in ParaView and
    warp by ``displacement``."""
    import meshio

    pts = np.column_stack([res.points, np.zeros(len(res.points))])
    disp = np.column_stack([res.vertex_displacements, np.zeros(len(res.points))])
    with replacing(path) as tmp:  # a transaction: a failed write leaves the target as it was
        meshio.write(str(tmp), meshio.Mesh(pts, [("triangle", res.triangles)], point_data={"displacement": disp},
                                           cell_data={"von_mises_cauchy": [res.von_mises_Pa]}))


def plot_deformed(res: ReferenceResult, path, scale: float = 1.0) -> None:
    """Draw the undeformed outline and the deformed mesh coloured by von Mises stress.

    Parameters
    ----------
    res : ReferenceResult
    path : str or Path
        Image file (format from the suffix).
    scale : float
        Displacement magnification (1 = true scale).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.tri import Triangulation

    x, y = res.points.T * 1e3
    d = np.nan_to_num(res.vertex_displacements) * 1e3 * scale
    fig, ax = plt.subplots(figsize=(5, 7))
    ax.triplot(Triangulation(x, y, res.triangles), color="0.85", lw=0.2)
    tri = Triangulation(x + d[:, 0], y + d[:, 1], res.triangles)
    pc = ax.tripcolor(tri, facecolors=res.von_mises_Pa * 1e-3, cmap="viridis", shading="flat")
    fig.colorbar(pc, ax=ax, label="von Mises Cauchy stress [kPa]")
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    last = res.n_reached - 1
    if last >= 0:
        loads = ", ".join(
            f"{k}: {u * 1e3:.2f} mm / {f:.3f} N"
            for k, u, f in zip(res.nodes, res.displacements_m[last], res.forces_N[last])
        )
    else:
        loads = "no waypoint reached"
    ax.set_title(f"{res.material}, {res.plane_label}, {res.contact}\n{loads}", fontsize=8)
    fig.tight_layout()
    save_figure(fig, str(path), dpi=150)
    plt.close(fig)
