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

from corot import BeamSpec
from corot.spec import save_spec
from geometry import beam_frame
from geometry.depth import DEFAULT_PLANE
from validation.run.beam import beam_row

__all__ = ["CANDIDATES", "Calibration", "calibrate", "mu_bound", "save_calibration",
           "load_calibration", "calibration_spec"]

log = logging.getLogger(__name__)

# The candidates, each a BeamSpec whose μ is fitted: the three effective-length models with and without
# shear on the paper's dense mesh; rigid zones + shear with the neo-Hookean axial law, which differs only
# at large member stretch; and that form pushed at the front face (where the reference's pads are) on the
# dense mesh and on 6 elements per segment, where the beam model is mesh-converged (docs/joints.md)
CANDIDATES = tuple(BeamSpec(length_model=lm, shear=sh) for lm in ("paper", "joint", "rigid") for sh in (False, True)) + (
    BeamSpec(length_model="rigid", shear=True, axial="neo-hookean"),
    BeamSpec(length_model="rigid", shear=True, axial="neo-hookean", contact_point="face"),
    BeamSpec(length_model="rigid", shear=True, axial="neo-hookean", contact_point="face", mesh=6),
)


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

    def spec(self) -> BeamSpec:
        """This calibration as a :class:`corot.BeamSpec`, its fitted μ and E scale included."""
        return BeamSpec(mesh=self.mesh, length_model=self.length_model, mu=self.mu, shear=self.shear,
                        axial=self.axial, contact_point=self.contact_point, name=self.name, plane=self.plane,
                        E_scale=self.E_scale)


def mu_bound(design, length_model: str, mesh="dense") -> float:
    """Largest μ for which every effective length stays positive (a 2 % margin)."""
    frame = beam_frame(design, mesh)
    L0 = np.hypot(*(frame.X[frame.conn[:, 1]] - frame.X[frame.conn[:, 0]]).T)
    n_cut = np.full(len(L0), 2.0) if length_model == "paper" else frame.joint_end.sum(axis=1).astype(float)
    with np.errstate(divide="ignore"):
        limit = np.where(n_cut > 0, L0 / (n_cut * design.R_node), np.inf)
    return float(0.98 * limit.min())


def calibrate(design, rows, disp_results, candidates=CANDIDATES, fit_E: bool = False, mesh=None,
              fit_nodes=range(2, 9), plane: str = DEFAULT_PLANE) -> list:
    """Fit μ (and E) for each candidate on the single-node ``rows`` of ``fit_nodes``; best first.

    A candidate is a :class:`corot.BeamSpec` whose ``mu`` is fitted (its
    ``plane`` is replaced by ``plane``); ``mesh`` given here overrides the
    candidates' own. ``plane`` is the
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
    target = _Target(rows=tuple(rows), F_ref=np.array([disp_results[(r.nodes, r.columns)].forces_N[:, 0]
                                                       for r in rows]))
    out = []
    for candidate in candidates:
        candidate = candidate.replace(plane=plane, **({} if mesh is None else {"mesh": mesh}))
        cal = _fit_candidate(design, target, candidate, fit_E)
        log.info("calibrated %s: mu = %.4f, E x %.4f, rms %.3f %%", cal.name, cal.mu, cal.E_scale,
                 cal.rms_force_error_pct)
        out.append(cal)
    return sorted(out, key=lambda c: c.rms_force_error_pct)


@dataclass(frozen=True)
class _Target:
    """The reference forces a calibration fits: F_ref (n_row, n_col) [N] of single-node ``rows``."""

    rows: tuple
    F_ref: np.ndarray


def _force_errors(design, target: _Target, spec: BeamSpec, fit_E: bool) -> tuple[np.ndarray, float]:
    """Relative force errors [%] of ``spec`` over the finite reference forces, and the E scale
    (the closed-form best with ``fit_E``, else 1)."""
    model = spec.build(design)
    F = np.array([beam_row(model, row).forces[:, 0] for row in target.rows])
    r = (F / target.F_ref)[np.isfinite(target.F_ref)]
    s = float(np.sum(r) / np.sum(r * r)) if fit_E else 1.0
    return (s * r - 1.0) * 100.0, s


def _fit_candidate(design, target: _Target, candidate: BeamSpec, fit_E: bool) -> Calibration:
    """μ (and E) of one candidate by a bounded scalar search of the rms force error."""
    if candidate.length_model == "rigid":
        bound = mu_bound(design, "joint", candidate.mesh)
    else:
        bound = 0.75 * mu_bound(design, candidate.length_model, candidate.mesh)

    def objective(mu):
        e, _ = _force_errors(design, target, candidate.replace(mu=mu), fit_E)
        return float(np.sqrt(np.mean(e**2))) if np.all(np.isfinite(e)) else 1e6

    opt = minimize_scalar(objective, bounds=(0.0, bound), method="bounded", options={"xatol": 1e-4})
    e, s = _force_errors(design, target, candidate.replace(mu=opt.x), fit_E)
    return Calibration(length_model=candidate.length_model, shear=candidate.shear, mu=float(opt.x), E_scale=s,
                       rms_force_error_pct=float(np.sqrt(np.mean(e**2))),
                       max_force_error_pct=float(np.max(np.abs(e))), n_cases=int(np.isfinite(target.F_ref).sum()),
                       mu_bound=bound, axial=candidate.axial, contact_point=candidate.contact_point,
                       mesh=candidate.mesh, plane=candidate.plane)


def save_calibration(cals, path, meta: dict) -> None:
    """Write calibrations (best first) and ``meta`` as a model file (:func:`corot.spec.save_spec`): the best
    one's spec as its model, every calibration's fit beside (``validation/data/calibration.json``)."""
    save_spec(cals[0].spec(), path, best=asdict(cals[0]), all=[asdict(c) for c in cals], **meta)


def load_calibration(path=None) -> dict | None:
    """The calibration JSON of ``path`` (default the committed one), or None if there is none."""
    try:
        text = Path(path).read_text() if path else \
            resources.files("validation").joinpath("data/calibration.json").read_text()
    except (FileNotFoundError, OSError):
        return None
    return json.loads(text)


def calibration_spec() -> BeamSpec:
    """The committed calibration's best model (``validation/data/calibration.json``, its "model")."""
    return BeamSpec.from_json(resources.files("validation").joinpath("data/calibration.json").read_text())
