"""Accuracy gates: thresholds live in ``validation/data/gates.json``.

* every case of Tables II–IV converges in both models (beam and reference),
  apart from the cases listed under ``documented_instabilities`` with the
  physical reason (a member buckles before the prescribed displacement is
  reached); those are still printed, never silently dropped;
* with the best calibrated model, the mean |e| of each table (rows the paper
  averages) stays under its threshold;
* the exact multi-node control reaches its prescribed displacements.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources

import numpy as np

from .metric import summarise

__all__ = ["Gate", "load_thresholds", "check_gates"]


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
        documented = {(d["table"], d["nodes"], d["case"]): d["why"] for d in th.get("documented_instabilities", [])}
        failed = [r for r in recs if r.reason]
        bad = [r for r in failed if (r.table, r.nodes, r.case) not in documented]
        known = sorted({(r.table, r.nodes, r.case) for r in failed} - {(r.table, r.nodes, r.case) for r in bad})
        detail = "; ".join(sorted({f"{r.table} {r.nodes} @ {r.case} mm: {r.reason}" for r in bad})[:3])
        if known:
            detail += f" [{len(known)} documented instabilities not counted: " + ", ".join(
                f"{t} {n} @ {c} mm" for t, n, c in known) + "]"
        gates.append(Gate("cases that did not converge", len(bad), 0, len(bad) == 0, detail.strip()))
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
