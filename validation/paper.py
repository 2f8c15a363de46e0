"""The paper's published data: its error ratios (Tables II–IV), their averages, and its beam model.

The values ship as data (``validation/data/paper_errors.csv``,
``validation/data/paper_summary.csv``, transcribed from the paper) and are
looked up by the cell of an :class:`validation.records.ErrorRecord`:
(table, node group, case, node). Nothing here renders.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

import numpy as np

from corot import BeamSpec

__all__ = ["PAPER_MODEL", "paper_errors", "paper_summary", "paper_error", "paper_table_of", "Reproduction",
           "paper_reproduction"]

NAN = float("nan")

#: The paper's dense beam model with its μ = 0.7 (Part II). Its per-element Eq. 6 removes whole
#: elements of the dense mesh at that μ, so the joint-only form (``docs/formulas.md``, Eq. 6). Its
#: members have the paper's E (Table I): the paper's model knows no depth law.
PAPER_MODEL = BeamSpec(name="paper mu = 0.7 (joint-only Eq. 6)", mesh="dense", length_model="joint", mu=0.7,
                       shear=False, plane="stress")


def _read_data_csv(name: str) -> list[dict]:
    """Rows of ``validation/data/<name>`` as dicts; '#' lines are comments, the last one the header."""
    text = resources.files("validation").joinpath(f"data/{name}").read_text(encoding="utf-8")
    lines = text.splitlines()
    comments = [ln for ln in lines if ln.startswith("#")]
    header = [h.strip() for h in comments[-1].lstrip("#").split(",")]
    body = [ln for ln in lines if ln.strip() and not ln.startswith("#")]
    return [dict(zip(header, row)) for row in csv.reader(body)]


def _paper_float(s: str) -> float:
    s = s.strip()
    return NAN if s.upper() in ("NA", "N.A.", "") else float(s)


@lru_cache(maxsize=1)
def paper_errors() -> dict:
    """The paper's published error ratios.

    Returns
    -------
    dict
        ``{(table, nodes, case, node): (error_pct, excluded)}`` with
        ``error_pct`` in % (NaN where the paper prints N.A.) and
        ``excluded`` the paper's own exclusion of the row from its averages.
        Keys use the records' spelling: ``("III", "2+3", "2/2", 2)``.
    """
    out = {}
    for r in _read_data_csv("paper_errors.csv"):
        key = (r["table"], r["nodes"], r["case_disp_mm"], int(r["node"]))
        out[key] = (_paper_float(r["error_pct"]), r["excluded_from_average"].strip() == "yes")
    return out


@lru_cache(maxsize=1)
def paper_summary() -> dict:
    """The paper's published overall means of |e| [%]: ``{(table, group): value}``."""
    return {(r["table"], r["group"]): _paper_float(r["value"])
            for r in _read_data_csv("paper_summary.csv") if r["statistic"] == "overall_mean_abs"}


def paper_table_of(table: str, paper_tables: dict | None) -> str:
    """The paper table whose values a record table shows: ``paper_tables`` maps a study to one."""
    return (paper_tables or {}).get(table, table)


def paper_error(record, paper_tables: dict | None = None) -> float:
    """The paper's published error ratio [%] for the cell of ``record`` (NaN if none).

    Parameters
    ----------
    record : ErrorRecord
        Its ``table``, ``nodes``, ``case`` and ``node`` name the cell.
    paper_tables : dict, optional
        ``{table id: paper table id}`` for record tables that reuse a paper
        table's rows, e.g. ``{"mesh": "II"}``. Without it a study's records
        get no paper value.
    """
    key = (paper_table_of(record.table, paper_tables), record.nodes, record.case, int(record.node))
    hit = paper_errors().get(key)
    return NAN if hit is None else hit[0]


@dataclass(frozen=True)
class Reproduction:
    """The paper's own model against our reference, cell by cell beside the paper's published e.

    ``cells``: (table, nodes, case, node, e ours [%], e published [%]) for every cell with both;
    ``mean_abs_diff_pp``: mean |e_ours − e_paper| [percentage points] over the cells of ``table``
    at ``nodes`` (the gate's measure), ``n`` their count.
    """

    cells: tuple
    mean_abs_diff_pp: float
    n: int
    table: str
    nodes: tuple


def paper_reproduction(records, model_short: str = "paper_mu", table: str = "II",
                       nodes=tuple(range(2, 9))) -> Reproduction:
    """:class:`Reproduction` of the exact-method records of ``model_short`` (the paper's μ = 0.7 model)."""
    cells = []
    for r in records:
        if r.model_short != model_short or r.method != "exact" or r.table not in ("II", "III", "IV"):
            continue
        e_paper = paper_error(r)
        if math.isfinite(r.error_pct) and math.isfinite(e_paper):
            cells.append((r.table, r.nodes, r.case, int(r.node), float(r.error_pct), float(e_paper)))
    sel = [abs(c[4] - c[5]) for c in cells if c[0] == table and c[1] == str(c[3]) and c[3] in set(nodes)]
    return Reproduction(tuple(cells), float(np.mean(sel)) if sel else NAN, len(sel), table, tuple(nodes))

