"""The joint-zone constant fitted on a family of designs (or on one design: the per-design fallback).

The beam model's rigid joint zones (``BeamSpec.joints``) have one constant:
``zone_factor`` of the ``"solid"`` rule (``mu`` of the older ``"radius"``
rule). It is fitted by least squares of the relative force error
(F_beam(D) − F_ref(D))/F_ref(D) (the column's largest F_ref on multi-node rows,
:func:`scaled_force_error`) over every cell (single and multi-node
rows, every displacement column) of the training designs, pooled, with
F_ref(D) from displacement loading of the reference: one reference solve
per row, shared by every trial value. :func:`family_references` runs those
solves for many designs at once on the cached, parallel (or Dask) runner.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize, minimize_scalar

from corot import ModelError
from validation.cases import Row
from validation.family import design_cases
from validation.run.beam import beam_row

__all__ = ["DesignTarget", "JointFit", "FamilyRules", "fit_family_rules", "family_references", "force_errors", "fit_joint_constants",
           "ZONE_BOUNDS", "scaled_force_error", "fitting_cells", "before_snap", "FIT_COLUMNS",
           "reference_post_snap"]

log = logging.getLogger(__name__)

#: Search ranges of the constants: zone_factor of "solid" (the zone never reaches past the joint's solid),
#: mu of "radius" (the packaged 0.397 lies well inside).
ZONE_BOUNDS = {"solid": (0.0, 1.0), "radius": (0.0, 1.5)}


@dataclass(frozen=True)
class DesignTarget:
    """The reference forces of one design's cases: per row (n_col, n_node) [N], NaN where the reference has none."""

    id: str
    split: str
    design: object
    rows: tuple
    F_ref: tuple
    outcomes: tuple  # the rows' ReferenceOutcome (messages of the cells without a force)


@dataclass(frozen=True)
class JointFit:
    """A fitted joint rule: the spec, its constant, and its force errors over the fitted cells [%]."""

    spec: object  # corot.BeamSpec
    constants: tuple  # (zone_factor, zone_root) of "solid", (mu,) of "radius"
    rms_force_error_pct: float
    max_force_error_pct: float
    n_cells: int
    designs: tuple  # ids of the fitted designs

    def to_dict(self) -> dict:
        return {"spec": self.spec.to_dict(), "constants": list(self.constants), "rms_force_error_pct": self.rms_force_error_pct,
                "max_force_error_pct": self.max_force_error_pct, "n_cells": self.n_cells,
                "designs": list(self.designs)}


def family_references(config, designs, cases_of, runner=None) -> list[DesignTarget]:
    """F_ref(D) of every row of every design, in one run of the runner (parallel across designs).

    Parameters
    ----------
    config : validation.run.pipeline.RunConfig
        The reference's mesh, material, idealisation (``plane``), contact, workers and cache; its design is
        replaced by each of ``designs``.
    designs : sequence of validation.family.FamilyDesign
    cases_of : callable design -> validation.cases.Table
    """
    jobs, where = [], []
    for fd in designs:
        cfg = dataclasses.replace(config, design=fd.design)
        for row in cases_of(fd.design).rows:
            jobs.append(cfg.job(row.nodes, "disp", row.columns))
            where.append(fd.id)
    out = (runner or config.runner()).run(jobs, desc="reference by displacement")
    targets = []
    for fd in designs:
        rows = cases_of(fd.design).rows
        res = [o for o, w in zip(out, where) if w == fd.id]
        targets.append(DesignTarget(id=fd.id, split=fd.split, design=fd.design, rows=tuple(rows),
                                    F_ref=tuple(np.asarray(o.forces_N, float) for o in res), outcomes=tuple(res)))
    return targets


def reference_post_snap(row, outcome) -> np.ndarray:
    """(n_col,) bool: the columns of ``row`` at or past the first snap of the reference's path (``outcome.snaps``;
    the row's pushes are proportional, so a column is past it when its displacements are at least as long)."""
    snaps = getattr(outcome, "snaps", ()) or ()
    if not snaps:
        return np.zeros(len(row.columns), dtype=bool)
    first = min(float(np.linalg.norm(s.displacement_from)) for s in snaps)
    return np.linalg.norm(np.asarray(row.columns, float), axis=1) >= first * (1.0 - 1e-9)


def scaled_force_error(F, F_ref) -> np.ndarray:
    """(F − F_ref)/max|F_ref| × 100 [%] per cell of (n_col, n_node) forces, the scale being the largest
    reference force of the cell's column.

    On a single node this is the relative force error. Where several nodes are pushed, one may carry almost
    no force (the last of a 1 : 0.6 : 0.2 triple pulls on some designs), and its own relative error says
    nothing about the model; the column's largest force is the scale of the load.
    """
    F, F_ref = np.atleast_2d(np.asarray(F, float)), np.atleast_2d(np.asarray(F_ref, float))
    with np.errstate(invalid="ignore", divide="ignore"):
        return (F - F_ref) / np.abs(F_ref).max(axis=1, keepdims=True) * 100.0


def force_errors(spec, target: DesignTarget) -> np.ndarray:
    """Force errors [%] (:func:`scaled_force_error`) of the model ``spec`` builds for the design of
    ``target``, (n_col, n_node) per row concatenated over rows as (n_cell,); NaN where either model has
    no force."""
    model = spec.build(target.design)
    out = []
    for row, F_ref in zip(target.rows, target.F_ref):
        out.append(scaled_force_error(beam_row(model, row).forces, F_ref).ravel())
    return np.concatenate(out)


def _pooled(spec, targets):
    """Force errors of ``spec`` pooled over ``targets``; a model that cannot be built gives None."""
    try:
        return np.concatenate([force_errors(spec, t) for t in targets])
    except ModelError as exc:
        log.info("%s cannot be built: %s", spec.describe(), exc)
        return None


#: Columns (of validation.family.PUSH_FRACTIONS: 10 % and 25 % of the width) and rows (single nodes) the
#: family fit uses by default: a quarter of the cells, the smallest and the largest pushes' regimes.
FIT_COLUMNS = (1, 4)


def fitting_cells(targets, columns=FIT_COLUMNS, single_only: bool = True) -> list[DesignTarget]:
    """``targets`` reduced to the cells a fit uses: the single-node rows (``single_only``) at ``columns``,
    with F_ref NaN (left out of the fit) at the cells at or past the reference's first snap on that row
    (:func:`before_snap`)."""
    out = []
    for t in targets:
        keep = [(r, f, o) for r, f, o in zip(t.rows, t.F_ref, t.outcomes) if len(r.nodes) == 1 or not single_only]
        rows = tuple(Row(r.table, r.group, r.nodes, tuple(r.columns[j] for j in columns), r.excluded_from_average)
                     for r, _, _ in keep)
        F_ref = tuple(before_snap(r, f, o)[list(columns)] for r, f, o in keep)
        out.append(dataclasses.replace(t, rows=rows, F_ref=F_ref, outcomes=tuple(o for _, _, o in keep)))
    return out


def before_snap(row, F_ref, outcome) -> np.ndarray:
    """A copy of ``F_ref`` (n_col, n_node) [N] with NaN at the columns of ``row`` at or past the first snap of
    the reference's path (``outcome.snaps``; the row's pushes are proportional, so a column is past it when its
    displacements are at least as long as the snap's).

    Such a cell's force says where the fold lies, not how stiff the joints are: a beam model whose fold is a
    little farther along is still on the branch before it and differs by the force drop (t10 of
    validation/data/designs.json, node 8 at 10 mm: folds at 9.947 mm in the reference, 10.03 mm in the
    beam model, 70 %), and one cell of that kind steers a least-squares fit towards whichever constants
    move the fold.
    """
    F = np.array(F_ref, float)
    F[reference_post_snap(row, outcome)] = np.nan
    return F


#: Penalty [%] per cell the beam model drops at a trial value beyond those it drops at the start point.
DROP_PENALTY_PCT = 10.0


def _objective(specs_of, targets, start):
    """The pooled rms force error [%] of the spec ``specs_of(x)`` over ``targets``, as a function of x.

    Cells without a force in either model are left out. A beam model may stop at a critical point where
    the reference has already passed a snap (a tip push to 25 % of the width); each cell dropped beyond
    those dropped at ``start`` adds ``DROP_PENALTY_PCT``, so the search is not drawn to values that drop
    cells. A model that cannot be built gives 1e6.
    """
    ref_ok = np.isfinite(np.concatenate([np.concatenate([f.ravel() for f in t.F_ref]) for t in targets]))
    e0 = _pooled(specs_of(start), targets)
    base = int(np.sum(ref_ok & ~np.isfinite(e0))) if e0 is not None else 0

    def objective(x):
        e = _pooled(specs_of(x), targets)
        if e is None:
            return 1e6
        dropped = int(np.sum(ref_ok & ~np.isfinite(e)))
        return float(np.sqrt(np.nanmean(e[ref_ok] ** 2))) + DROP_PENALTY_PCT * max(0, dropped - base)

    return objective, ref_ok


def _result(spec, constants, targets, ref_ok) -> JointFit:
    e = _pooled(spec, targets)[ref_ok]
    e = e[np.isfinite(e)]
    return JointFit(spec=spec, constants=tuple(float(c) for c in constants),
                    rms_force_error_pct=float(np.sqrt(np.nanmean(e**2))),
                    max_force_error_pct=float(np.nanmax(np.abs(e))), n_cells=int(np.isfinite(e).sum()),
                    designs=tuple(t.id for t in targets))


#: Start of the root spring's constant κ in the "spring" fit (and its initial simplex step) [-].
SPRING_START = 1.0

#: Start of the radius rule's search in the drop count (the former packaged Table II fit, on plane stress).
DEFAULT_MU = 0.39678090447739867


def fit_joint_constants(targets, base_spec, joints: str = "solid", start=(1.2, 1.0), max_evals: int = 40) -> JointFit:
    """The constants of joint rule ``joints`` that minimise the pooled rms force error of ``base_spec``
    over ``targets``.

    ``"solid"``: (zone_factor, zone_root) by Nelder-Mead from ``start`` (at most ``max_evals`` model
    evaluations; the simplex stops when both constants move by less than 1e-3). ``"spring"``: the solid
    rule with a root spring at every crossbeam end (``BeamSpec.joint_spring``): (zone_factor, zone_root,
    joint_spring) from ``start`` (and ``SPRING_START``), at most 2·``max_evals`` evaluations. ``"radius"``: mu by a
    bounded scalar search on ``ZONE_BOUNDS``.
    """
    if joints == "radius":
        def spec_of(x):
            return base_spec.replace(length_model="rigid", joints="radius", mu=float(np.atleast_1d(x)[0]))

        objective, ref_ok = _objective(spec_of, targets, DEFAULT_MU)
        opt = minimize_scalar(objective, bounds=ZONE_BOUNDS["radius"], method="bounded", options={"xatol": 1e-4})
        return _result(spec_of(opt.x), (opt.x,), targets, ref_ok)

    spring = joints == "spring"

    def spec_of(x):
        z, b, *k = np.maximum(np.asarray(x, float), 0.0)
        return base_spec.replace(length_model="rigid", joints="solid", zone_factor=float(z), zone_root=float(b),
                                 joint_spring=float(k[0]) if spring else 0.0)

    start = tuple(start) + ((SPRING_START,) if spring and len(start) == 2 else ())
    steps = [[0, 0], [0.2, 0.2], [0, -0.2]]
    simplex = np.array(start) + (np.array([s + [0] for s in steps] + [[0, 0, SPRING_START]]) if spring
                                 else np.array(steps))
    objective, ref_ok = _objective(spec_of, targets, start)
    opt = minimize(objective, np.asarray(start, float), method="Nelder-Mead",
                   options={"xatol": 1e-3, "fatol": 1e-4, "maxfev": max_evals * (2 if spring else 1),
                            "initial_simplex": simplex})
    x = np.maximum(opt.x, 0.0)
    log.info("%s rule fitted: %s, rms %.3f %% (%d evaluations)", joints, ", ".join(f"{v:.4f}" for v in x),
             opt.fun, opt.nfev)
    return _result(spec_of(x), x, targets, ref_ok)


@dataclass(frozen=True)
class FamilyRules:
    """The joint rules fitted on the training designs of a family (:func:`fit_family_rules`).

    ``spec`` is the "solid" rule's model, named and sourced as the packaged default is;
    ``where`` names the reference (mesh, idealisation, contact) the cells come from.
    """

    solid: JointFit
    radius: JointFit
    spring: JointFit
    spec: object  # corot.BeamSpec
    where: str
    n_training: int


def fit_family_rules(config, family, base_spec) -> FamilyRules:
    """The joint rule's constants ("solid"), the radius rule's μ and the root-spring rule ("spring") fitted
    on the single-node cells (:func:`fitting_cells`) of ``family``'s training designs against the reference
    of ``config``, each rule a change of ``base_spec`` (with the reference's idealisation)."""
    training = family.split("training")
    if not training:
        raise ValueError(f"{family.source} has no training designs (split 'training') to fit on")
    targets = fitting_cells(family_references(config, training, design_cases))
    base = config.inherit(base_spec)
    solid = fit_joint_constants(targets, base, "solid")
    radius = fit_joint_constants(targets, base, "radius")
    spring = fit_joint_constants(targets, base, "spring", start=solid.constants)
    where = f"{config.mesh_label()}, plane {config.plane}, {config.contact} contact"
    spec = solid.spec.replace(name="calibrated default", source=(
        f"validation/data/joint_rule.json (finray calibrate --family on the {len(training)} training designs of "
        f"{family.source}, {where}): rms force error {solid.rms_force_error_pct:.3g} % over {solid.n_cells} cells"))
    return FamilyRules(solid, radius, spring, spec, where, len(training))
