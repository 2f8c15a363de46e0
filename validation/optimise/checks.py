"""Every reported design checked against the continuum reference, through the one runner.

For each design (the reported front and the Table I finger) the reference (``validation.run.executor.Runner``,
``ReferenceJob`` by displacement on pads at the labelled contact nodes, the run's mesh) re-solves two
rows of two cells each:

* ``grip``: the grip's contact nodes pushed to half and to all of their pushes at the stroke, the
  state whose summed force is the grip objective;
* ``single``: the middle contact node alone at 10 % and 20 % of the finger's width (a cell of the
  design family's kind, away from the object).

The beam side of each cell is :func:`validation.run.beam.beam_row`, the one beam function. A cell's
errors: the summed force's (ΣF − ΣF_ref)/ΣF_ref and the largest node's (F − F_ref)/max|F_ref| of the
column, in %. A design whose largest |error| over its cells exceeds :data:`FLAG_PCT` is flagged; the
grip force the reference gives at the stroke (ΣF_ref) is kept beside the beam model's.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from validation.cases import Row
from validation.run.beam import beam_row
from validation.run.pipeline import RunConfig

__all__ = ["FLAG_PCT", "DesignCheck", "check_rows", "check_designs"]

log = logging.getLogger(__name__)

#: A design whose beam model errs by more than this at a check cell is flagged [%] (issue #32's target).
FLAG_PCT = 2.0
#: The grip row's columns as fractions of the pushes at the stroke.
GRIP_FRACTIONS = (0.5, 1.0)
#: The single-node row's pushes as fractions of the width.
SINGLE_FRACTIONS = (0.10, 0.20)


@dataclass(frozen=True)
class DesignCheck:
    """The check of one design: per row and column the errors [%] (None where a side has no value, ``reasons``
    says why), the largest |error|, the flag, and the grip force of both models at the stroke [N]."""

    label: str
    rows: tuple  # ((group, nodes, columns, total_err (n_col,), node_err (n_col,)), ...)
    max_abs_pct: float | None
    flagged: bool
    grip_beam_N: float | None
    grip_ref_N: float | None
    reasons: tuple

    def to_json(self) -> dict:
        return {"label": self.label, "max_abs_pct": self.max_abs_pct, "flagged": self.flagged,
                "grip_beam_N": self.grip_beam_N, "grip_ref_N": self.grip_ref_N, "reasons": list(self.reasons),
                "rows": [{"group": g, "nodes": list(n), "columns_m": [list(c) for c in cols],
                          "total_error_pct": list(te), "node_error_pct": list(ne)} for g, n, cols, te, ne in self.rows]}


def check_rows(design, evaluation, grip_only: bool = False) -> list:
    """The check rows of ``design`` (module docstring), its grip's pushes from ``evaluation``; ``grip_only``: the
    grip row alone (``finray optimise --quick``)."""
    rows = []
    if evaluation.ok and evaluation.nodes:
        d = np.asarray(evaluation.disp_m, float)
        rows.append(Row("optimise", "grip", tuple(evaluation.nodes),
                        tuple(tuple(round(float(f * v), 9) for v in d) for f in GRIP_FRACTIONS), False))
    if grip_only and rows:
        return rows
    mid = (design.n_crossbeams + 1) // 2
    rows.append(Row("optimise", "single", (mid,), tuple((round(f * design.width, 9),) for f in SINGLE_FRACTIONS),
                    False))
    return rows


def _num(v) -> float | None:
    return float(v) if v is not None and np.isfinite(v) else None


def _errors(F, F_ref):
    """Per column the summed force's and the largest node's error [%] (None where either side is missing)."""
    tot, node = [], []
    for f, r in zip(F, F_ref):
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(r))) or np.max(np.abs(r)) == 0:
            tot.append(None)
            node.append(None)
            continue
        tot.append(float((f.sum() - r.sum()) / abs(r.sum()) * 100))
        node.append(float(np.max(np.abs(f - r)) / np.max(np.abs(r)) * 100))
    return tot, node


def check_designs(items, spec, quick: bool, n_jobs: int = 1, scheduler=None, cache_dir=None,
                  progress: bool = True, grip_only: bool = False) -> list:
    """The :class:`DesignCheck` of each (label, design, evaluation) in ``items``, all reference jobs in one run
    (on the quick reference mesh with ``quick``; the grip row alone with ``grip_only``)."""
    plans, jobs = [], []
    for label, design, ev in items:
        config = RunConfig(design=design, quick=quick, n_jobs=n_jobs, scheduler=scheduler, cache_dir=cache_dir,
                           progress=progress)
        rows = check_rows(design, ev, grip_only)
        plans.append((label, design, ev, rows, config))
        jobs += [config.job(row.nodes, "disp", row.columns) for row in rows]
    runner = plans[0][4].runner() if plans else None
    outcomes = runner.run(jobs, desc="reference checks") if jobs else []
    out, k = [], 0
    for label, design, ev, rows, config in plans:
        model = config.inherit(spec).build(design)
        done, reasons, worst, grip = [], [], [], (None, None)
        for row in rows:
            ref = outcomes[k]
            k += 1
            beam = beam_row(model, row)
            tot, node = _errors(beam.forces, ref.forces_N)
            done.append((row.group, row.nodes, row.columns, tuple(tot), tuple(node)))
            worst += [abs(v) for v in tot + node if v is not None]
            if not ref.converged:
                reasons.append(f"{row.group} row: reference: {ref.message}")
            if not np.all(beam.converged):
                reasons.append(f"{row.group} row: beam model: " + "; ".join(m for m, c in zip(beam.messages,
                                                                                               beam.converged) if not c))
            if row.group == "grip":
                grip = (_num(np.sum(beam.forces[-1])), _num(np.sum(ref.forces_N[-1])))
        max_abs = max(worst) if worst else None
        flagged = max_abs is None or max_abs > FLAG_PCT or bool(reasons)
        out.append(DesignCheck(label, tuple(done), max_abs, flagged, grip[0], grip[1], tuple(reasons)))
    return out
