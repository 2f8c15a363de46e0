"""Accuracy gates: thresholds live in ``validation/data/gates.json``.

* every case of Tables II–IV converges in both models (beam and reference),
  with no list of exceptions: past a critical point both models give the
  state after the snap (docs/snap.md);
* with the best calibrated model, the mean |e| of each table (rows the paper
  averages) stays under its threshold;
* the exact multi-node control reaches its prescribed displacements;
* the paper's own beam model (dense, joint-only Eq. 6, μ = 0.7) against our
  reference reproduces the paper's published errors against Ansys: the mean
  |e_ours − e_paper| over Table II nodes 2–8 (``paper_reproduction_gate``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources

import numpy as np

from validation.metric import summarise
from validation.paper import paper_reproduction

__all__ = ["Gate", "load_thresholds", "check_gates", "paper_reproduction_gate"]


@dataclass(frozen=True)
class Gate:
    """One gate: the measured value, its threshold and whether it passed."""

    name: str
    value: float
    threshold: float
    passed: bool
    detail: str = ""

    def line(self) -> str:
        return f"[{'PASS' if self.passed else 'FAIL'}] {self.name}: {self.value:.4g} (limit {self.threshold:.4g}) {self.detail}"


def load_thresholds(path=None) -> dict:
    """The thresholds of ``path`` (default ``validation/data/gates.json``)."""
    text = open(path).read() if path else resources.files("validation").joinpath("data/gates.json").read_text()
    return json.loads(text)


def check_gates(records, model: str, thresholds: dict | None = None, tables=("II", "III", "IV")) -> list:
    """The gates on the :class:`~validation.records.ErrorRecord` s of ``model`` (exact method), in order:
    convergence (if required), each table's mean |e|, the exact control's reach."""
    th = thresholds or load_thresholds()
    recs = [r for r in records if r.model == model and r.method == "exact" and r.table in tables]
    gates = []
    if th.get("require_all_converged", True):
        failed = [r for r in recs if r.reason]
        detail = "; ".join(sorted({f"{r.table} {r.nodes} @ {r.case} mm: {r.reason}" for r in failed})[:3])
        gates.append(Gate("cases that did not converge", len(failed), 0, len(failed) == 0, detail))
    for t, limit in th["table_mean_abs_error_max_pct"].items():
        if t not in tables:
            continue
        vals = [r.error_pct for r in recs if r.table == t and not r.excluded_from_average]
        s = summarise(vals)
        ok = bool(np.isfinite(s["mean_abs"]) and s["mean_abs"] <= limit and s["n"] == len(vals))
        gates.append(Gate(f"Table {t} mean |e| [%]", s["mean_abs"], limit, ok, f"over {s['n']} of {len(vals)} entries"))
    reach = [abs(r.achieved_mm - r.D_mm) * 1e-3 for r in recs if np.isfinite(r.achieved_mm)]
    if reach:
        worst = max(reach)
        gates.append(Gate("exact control: largest miss of a prescribed displacement [m]", worst,
                          th["exact_reach_max_m"], worst <= th["exact_reach_max_m"]))
    return gates


def paper_reproduction_gate(records, thresholds: dict | None = None, model_short: str = "paper_mu") -> Gate:
    """The paper-reproduction gate on the records of the paper's model (``validation.paper.PAPER_MODEL``):
    mean |e_ours − e_paper| [percentage points] over Table II nodes 2–8, every one of those 35 cells needed."""
    th = thresholds or load_thresholds()
    rep = paper_reproduction(records, model_short)
    limit = th["paper_reproduction_max_pp"]
    n_cells = 7 * 5
    ok = bool(np.isfinite(rep.mean_abs_diff_pp) and rep.mean_abs_diff_pp <= limit and rep.n == n_cells)
    return Gate("paper's model: mean |e_ours - e_paper|, Table II nodes 2-8 [pp]", rep.mean_abs_diff_pp, limit, ok,
                f"over {rep.n} of {n_cells} cells")
