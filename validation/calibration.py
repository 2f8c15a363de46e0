"""Calibration of the node-radius factor μ (and optionally E) against the reference.

For each effective-length model the beam solver offers (paper per-element
Eq. 6, joint-only Eq. 6, rigid joint zones; each with and without shear
flexibility; and rigid zones + shear with the neo-Hookean axial law), μ is fitted by least squares of the relative force error
(F_corot(D; μ) − F_ref(D))/F_ref(D) over single-node cases (Table II,
nodes 2–8 by default, 2–10 mm), with F_ref(D) from displacement loading of the
reference. The multi-node tables are held out. Fitting on forces needs the
reference only once; the paper's displacement metric is then evaluated
with the fitted models.

With ``fit_E`` the modulus is fitted too: the beam forces scale exactly
with E, so for each μ the best scale s has the closed form Σr/Σr² with
r = F_corot/F_ref.
"""

from __future__ import annotations

import json
import logging
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path

import numpy as np
from scipy.optimize import minimize_scalar

from geometry.depth import DEFAULT_PLANE

from .pipeline import ModelVariant

__all__ = ["CANDIDATES", "Calibration", "calibrate", "default_beam_options", "single_node_forces", "mu_bound"]

log = logging.getLogger(__name__)

# (length model, shear, axial law, contact point, beam mesh): the three effective-length models with and
# without shear on the paper's dense mesh; rigid zones + shear with the neo-Hookean axial law, which
# differs only at large member stretch; and that form pushed at the front face (where the reference's
# pads are) on the dense mesh and on 6 elements per segment, where the beam model is mesh-converged
# (README, "Beam models")
CANDIDATES = tuple((lm, sh, "linear", "centre", "dense") for lm in ("paper", "joint", "rigid") for sh in (False, True)) + (
    ("rigid", True, "neo-hookean", "centre", "dense"),
    ("rigid", True, "neo-hookean", "face", "dense"),
    ("rigid", True, "neo-hookean", "face", 6),
)
FALLBACK = {"length_model": "rigid", "mu": 0.3, "shear": True, "axial": "linear", "contact_point": "centre",
            "mesh": "dense"}


@dataclass(frozen=True)
class Calibration:
    """One fitted beam model: its options, μ and E scale, and its force errors over the fitted cases [%]."""

    length_model: str
    shear: bool
    mu: float
    E_scale: float
    rms_force_error_pct: float
    max_force_error_pct: float
    n_cases: int
    mu_bound: float
    axial: str = "linear"
    contact_point: str = "centre"
    mesh: str | int = "dense"
    plane: str = DEFAULT_PLANE

    @property
    def name(self) -> str:
        lm = {"paper": "per-element", "joint": "joint-only", "rigid": "rigid-zones"}[self.length_model]
        ax = " + neo-Hookean axial" if self.axial == "neo-hookean" else ""
        face = " + face contact" if self.contact_point == "face" else ""
        mesh = "" if self.mesh == "dense" else f", {self.mesh}" + ("" if isinstance(self.mesh, str) else " per segment")
        return f"{lm}{' + shear' if self.shear else ''}{ax}{face}{mesh} (calibrated)"

    def spec(self):
        """This calibration as a :class:`corot.BeamSpec` (E_scale, if not 1, stays with the design)."""
        from corot import BeamSpec

        return BeamSpec(mesh=self.mesh, length_model=self.length_model, mu=self.mu, shear=self.shear,
                        axial=self.axial, contact_point=self.contact_point, name=self.name, plane=self.plane)

    def variant(self, mesh=None) -> ModelVariant:
        return ModelVariant(name=self.name, mesh=self.mesh if mesh is None else mesh, length_model=self.length_model,
                            mu=self.mu, shear=self.shear, E_scale=self.E_scale, axial=self.axial,
                            contact_point=self.contact_point, plane=self.plane)


def mu_bound(design, length_model: str, mesh="dense") -> float:
    """Largest μ for which every effective length stays positive (a 2 % margin)."""
    from geometry import beam_frame

    frame = beam_frame(design, mesh)
    L0 = np.hypot(*(frame.X[frame.conn[:, 1]] - frame.X[frame.conn[:, 0]]).T)
    n_cut = np.full(len(L0), 2.0) if length_model == "paper" else frame.joint_end.sum(axis=1).astype(float)
    with np.errstate(divide="ignore"):
        limit = np.where(n_cut > 0, L0 / (n_cut * design.R_node), np.inf)
    return float(0.98 * limit.min())


def single_node_forces(model, nodes, D_levels, n_inc_per_mm: float = 1.0) -> np.ndarray:
    """Beam forces (len(nodes), len(D_levels)) [N] at the displacement levels, one path per node."""
    from corot import sense

    D_levels = np.asarray(D_levels, float)
    D_max = D_levels.max()
    n_inc = max(int(round(D_max * 1e3 * n_inc_per_mm)), 1)
    steps = D_levels / D_max * n_inc
    if not np.allclose(steps, np.round(steps)):
        raise ValueError("displacement levels must fall on the increments of one path")
    out = np.full((len(nodes), len(D_levels)), np.nan)
    for i, k in enumerate(nodes):
        r = sense(model, [k], [D_max], n_inc=n_inc, tol=1e-9)
        if r.converged and r.solve.n_inc == n_inc:
            dof = 3 * model.contact_nodes[k - 1]
            out[i] = r.solve.path_F[np.round(steps).astype(int), dof]
        elif r.converged:  # cut-back changed the increments: solve each level on its own
            out[i] = [sense(model, [k], [d], tol=1e-9).forces_N[0] for d in D_levels]
    return out


def calibrate(design, rows, disp_results, candidates=CANDIDATES, fit_E: bool = False, mesh=None,
              fit_nodes=range(2, 9), plane: str = DEFAULT_PLANE) -> list:
    """Fit μ (and E) for each candidate on the single-node ``rows`` of ``fit_nodes``; best first.

    A candidate is (length model, shear[, axial law[, contact point[, mesh]]]);
    ``mesh`` given here overrides the candidates' own. ``plane`` is the
    idealisation of the reference the results come from, which the beam
    models inherit (their modulus, ``corot.from_design``).

    The default fits on nodes 2–8, the nodes the paper averages: node 1 is
    dominated by stretching of the 8 mm base segment (a 10 mm push stretches
    it by a quarter) and node 9 by the buckling of the lowest crossbeam.
    With Eq. 6 cuts μ is searched up to 3/4 of the value at which the
    shortest effective length vanishes (beyond, elements stiffen without
    bound); rigid zones leave each member the flexible length L − 2R_m on
    any mesh, so there μ may go up to where a joint element's own flexible
    part vanishes (2 % margin, ``mu_bound``).
    """
    rows = [r for r in rows if len(r.nodes) == 1 and r.nodes[0] in set(fit_nodes)]
    target = _Target(nodes=[r.nodes[0] for r in rows], D_levels=np.array([c[0] for c in rows[0].columns]),
                     F_ref=np.array([disp_results[(r.nodes, r.columns)].forces_N[:, 0] for r in rows]))
    out = []
    for length_model, shear, *more in candidates:
        axial, contact_point, c_mesh = (*more, *("linear", "centre", "dense")[len(more):])
        c_mesh = c_mesh if mesh is None else mesh
        cal = _fit_candidate(design, target, length_model, shear, axial, contact_point, c_mesh, fit_E, plane)
        log.info("calibrated %s: mu = %.4f, E x %.4f, rms %.3f %%", cal.name, cal.mu, cal.E_scale,
                 cal.rms_force_error_pct)
        out.append(cal)
    return sorted(out, key=lambda c: c.rms_force_error_pct)


@dataclass(frozen=True)
class _Target:
    """The reference forces a calibration fits: F_ref (n_node, n_level) [N] at nodes × D_levels [m]."""

    nodes: list
    D_levels: np.ndarray
    F_ref: np.ndarray


def _force_errors(design, target: _Target, variant: ModelVariant, fit_E: bool) -> tuple[np.ndarray, float]:
    """Relative force errors [%] of ``variant`` over the finite reference forces, and the E scale
    (the closed-form best with ``fit_E``, else 1)."""
    F = single_node_forces(variant.build(design), target.nodes, target.D_levels)
    r = (F / target.F_ref)[np.isfinite(target.F_ref)]
    s = float(np.sum(r) / np.sum(r * r)) if fit_E else 1.0
    return (s * r - 1.0) * 100.0, s


def _fit_candidate(design, target: _Target, length_model, shear, axial, contact_point, mesh,
                   fit_E: bool, plane: str = DEFAULT_PLANE) -> Calibration:
    """μ (and E) of one candidate by a bounded scalar search of the rms force error."""
    if length_model == "rigid":
        bound = mu_bound(design, "joint", mesh)
    else:
        bound = 0.75 * mu_bound(design, length_model, mesh)

    def variant(mu):
        return ModelVariant("fit", mesh, length_model, mu, shear, axial=axial, contact_point=contact_point,
                            plane=plane)

    def objective(mu):
        e, _ = _force_errors(design, target, variant(mu), fit_E)
        return float(np.sqrt(np.mean(e**2))) if np.all(np.isfinite(e)) else 1e6

    opt = minimize_scalar(objective, bounds=(0.0, bound), method="bounded", options={"xatol": 1e-4})
    e, s = _force_errors(design, target, variant(opt.x), fit_E)
    return Calibration(length_model=length_model, shear=shear, mu=float(opt.x), E_scale=s,
                       rms_force_error_pct=float(np.sqrt(np.mean(e**2))),
                       max_force_error_pct=float(np.max(np.abs(e))), n_cases=int(np.isfinite(target.F_ref).sum()),
                       mu_bound=bound, axial=axial, contact_point=contact_point, mesh=mesh, plane=plane)


def save_calibration(cals, path, meta: dict) -> None:
    """Write calibrations (best first) and ``meta`` as JSON (the format of ``validation/data/calibration.json``)."""
    data = {"best": asdict(cals[0]), "all": [asdict(c) for c in cals], **meta}
    Path(path).write_text(json.dumps(data, indent=2) + "\n")


def load_calibration(path=None) -> dict | None:
    """The calibration JSON of ``path`` (default the committed one), or None if there is none."""
    try:
        text = Path(path).read_text() if path else \
            resources.files("validation").joinpath("data/calibration.json").read_text()
    except (FileNotFoundError, OSError):
        return None
    return json.loads(text)


def default_beam_options() -> dict:
    """The beam model the CLI uses by default: the committed calibration's best, else a documented fallback."""
    data = load_calibration()
    if not data:
        return dict(FALLBACK)
    b = data["best"]
    return {"length_model": b["length_model"], "mu": b["mu"], "shear": b["shear"], "axial": b.get("axial", "linear"),
            "contact_point": b.get("contact_point", "centre"), "mesh": b.get("mesh", "dense")}
