"""The layout of a table in the paper's form, shared by every renderer (Markdown, LaTeX, report).

:func:`table_layout` turns the error records of one table, model and method
into blocks of lines of cells, each cell already formatted (a number, its
paper value, the number of its N.A. note). A renderer only joins the cells
in its own syntax (``validation.report.markdown``, ``validation.report.latex``).
:func:`summary_table` gives the statistics of every table, group, model and
method.

Glossary
--------
- e : error ratio (u_ref − D)/D × 100 [%] (``docs/metric.md``), signed per node.
- |e| : its magnitude. Every mean and SD here is of |e| over the finite
  values, the SD a population SD, as the paper prints them
  (:func:`validation.metric.summarise`). NaN is "not available", never 0.
- row : one node group ("2+3") over its displacement columns ("2/2", "4/4", ...).
- group : a block of rows ("single", "two-adjacent", ...), in case-file order.
- excluded row : a row the paper leaves out of its averages (Table II nodes 1
  and 9, Table III pair 8+9). Its own row mean and SD are printed; it is
  left out of column means, group means and the summary.
- paper value : the paper's published number for the same cell.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from validation.metric import summarise
from validation.paper import paper_error, paper_summary, paper_table_of

__all__ = ["METRICS", "EXCLUDED_NOTE", "Cell", "Line", "Block", "TableLayout", "table_layout", "summary_table",
           "fmt", "PARENTHESIS_NOTE", "STATS_NOTE"]

log = logging.getLogger(__name__)

NAN = float("nan")

METRICS = {
    "error_pct": "error ratio e = (u_ref − D)/D × 100 [%]",
    "force_error_pct": "force error (F_corot − F_ref(D))/F_ref(D) × 100 [%]",
}

EXCLUDED_NOTE = "excluded from averages, as in the paper"

PARENTHESIS_NOTE = (
    "Parentheses: the paper's published error ratio of the same node and case; in the mean |e| and SD "
    "columns and the column-mean line, the same statistic of the paper's published cells (N.A. and "
    "excluded rows left out, as here); beside a group's overall mean, the paper's published average "
    "(the statistic of its cells where the paper publishes none).")

STATS_NOTE = (
    "mean |e| and SD: mean and population SD of |e| over a row's available cells; the column-mean "
    "line: mean |e| of each column over the rows not excluded; its last two cells: mean |e| and SD "
    "over every available cell of the group's rows not excluded.")


def _finite(v) -> bool:
    try:
        return math.isfinite(v)
    except TypeError:
        return False


def fmt(v: float, digits: int) -> str:
    """Fixed-point number; a value that rounds to zero prints without a sign; NaN prints N.A."""
    if not _finite(v):
        return "N.A."
    s = f"{float(v):.{digits}f}"
    return s.lstrip("-") if float(s) == 0.0 else s


def _fmt_paper(v: float) -> str:
    return "N.A." if not _finite(v) else f"{float(v) + 0.0:g}"


@dataclass(frozen=True)
class Cell:
    """One formatted cell: the value, the paper's value beside it (None: none shown), an N.A. note number."""

    value: str
    paper: str | None = None
    note: int | None = None
    bold: bool = False


@dataclass(frozen=True)
class Line:
    """A table line: a row of one node group (``kind="row"``) or a group's column means (``"footer"``).

    ``cells`` are the value cells, column by column and loaded node by
    node, then the mean |e| and the SD.
    """

    kind: str
    nodes: str
    excluded: bool
    cells: tuple


@dataclass(frozen=True)
class Block:
    """One node group: its case labels, nodes per row ``k``, its lines (rows, then the footer)."""

    group: str
    labels: tuple
    k: int
    lines: tuple


@dataclass(frozen=True)
class TableLayout:
    """A table of one (table, model, method, metric), ready for a renderer."""

    table: str
    model: str
    description: str
    method: str
    metric: str
    with_paper: bool
    blocks: tuple
    notes: tuple  # N.A. reasons, note n is notes[n - 1]
    overall_mean: str  # over every block's rows not excluded
    overall_sd: str
    overall_n: int
    paper_overall_mean: str

    @property
    def has_excluded(self) -> bool:
        return any(ln.excluded for b in self.blocks for ln in b.lines)

    @property
    def caption(self) -> str:
        desc = f" ({self.description})" if self.description else ""
        return f"Table {self.table}: {METRICS[self.metric]}; model {self.model}{desc}, method {self.method}."

    def header_labels(self, block: Block) -> list[str]:
        """One label per value column: the case, and for multi-node rows the node's position [i]."""
        if block.k == 1:
            return [f"{lab} mm" for lab in block.labels]
        return [f"{lab} mm [{i + 1}]" for lab in block.labels for i in range(block.k)]


@dataclass(frozen=True)
class _RowData:
    nodes: str
    excluded: bool
    values: np.ndarray  # (n_col, k) [%]
    present: np.ndarray  # (n_col, k) bool
    reasons: tuple  # (n_col, k) nested tuples of str
    paper: np.ndarray  # (n_col, k) [%]


def _stat_cell(v: float, p: float | None, bold: bool = False) -> Cell:
    return Cell(fmt(v, 2), None if p is None else fmt(p, 2), bold=bold)


def _column_means(rows, attr: str, shape) -> np.ndarray:
    """(n_col, k) mean |e| over the rows not excluded (NaN where none is finite)."""
    a = np.abs(np.stack([getattr(r, attr) for r in rows])) if rows else np.full((0, *shape), NAN)
    out = np.full(shape, NAN)
    for idx in np.ndindex(shape):
        col = a[(slice(None),) + idx]
        col = col[np.isfinite(col)]
        if col.size:
            out[idx] = col.mean()
    return out


def _included(rows, attr: str) -> np.ndarray:
    return np.concatenate([getattr(r, attr).ravel() for r in rows if not r.excluded] or [np.empty(0)])


def _row_data(name, recs, n_col, k, metric, with_paper, paper_tables, table) -> _RowData:
    vals = np.full((n_col, k), NAN)
    paper = np.full((n_col, k), NAN)
    present = np.zeros((n_col, k), bool)
    reasons = [["" for _ in range(k)] for _ in range(n_col)]
    excluded = False
    for r in recs:
        j, i = r.column, r.position
        if present[j, i]:
            log.warning("duplicate record for table %s, %s, column %d, node %s; keeping the first",
                        table, name, j, r.node)
            continue
        present[j, i] = True
        excluded = excluded or r.excluded_from_average
        vals[j, i] = float(getattr(r, metric))
        if with_paper:
            paper[j, i] = paper_error(r, paper_tables)
        if not _finite(vals[j, i]):
            reasons[j][i] = r.reason or "not available (no reason recorded)"
    return _RowData(name, excluded, vals, present, tuple(map(tuple, reasons)), paper)


def _block(group, rows_recs, table, metric, with_paper, paper_tables, note) -> tuple[Block, list]:
    """One group's block, and its rows' data (for the table's overall statistics)."""
    n_col = 1 + max(r.column for recs in rows_recs.values() for r in recs)
    k = max(len(name.split("+")) for name in rows_recs)
    labels_per_col: list[list[str]] = [[] for _ in range(n_col)]
    for recs in rows_recs.values():
        for r in recs:
            if r.case not in labels_per_col[r.column]:
                labels_per_col[r.column].append(r.case)
    rows = [_row_data(name, recs, n_col, k, metric, with_paper, paper_tables, table)
            for name, recs in rows_recs.items()]
    lines = []
    for rd in rows:  # N.A. notes numbered in reading order: row by row, left to right
        cells = []
        for j in range(n_col):
            for i in range(k):
                if not rd.present[j, i]:
                    cells.append(Cell("–"))
                    continue
                p = _fmt_paper(rd.paper[j, i]) if with_paper else None
                v = rd.values[j, i]
                cells.append(Cell("N.A.", p, note(rd.reasons[j][i])) if not _finite(v) else Cell(fmt(v, 1), p))
        s = summarise(rd.values.ravel())
        ps = summarise(rd.paper.ravel()) if with_paper else None
        cells += [_stat_cell(s["mean_abs"], ps["mean_abs"] if ps else None),
                  _stat_cell(s["sd"], ps["sd"] if ps else None)]
        lines.append(Line("row", rd.nodes, rd.excluded, tuple(cells)))
    inc = [r for r in rows if not r.excluded]
    cm = _column_means(inc, "values", (n_col, k))
    pm = _column_means(inc, "paper", (n_col, k)) if with_paper else None
    footer = [_stat_cell(cm[j, i], pm[j, i] if pm is not None else None) for j in range(n_col) for i in range(k)]
    ov = summarise(_included(rows, "values"))
    if with_paper:
        published = paper_summary().get((paper_table_of(table, paper_tables), group), NAN)
        pov = summarise(_included(rows, "paper"))
        footer += [_stat_cell(ov["mean_abs"], published if _finite(published) else pov["mean_abs"], bold=True),
                   _stat_cell(ov["sd"], pov["sd"])]
    else:
        footer += [_stat_cell(ov["mean_abs"], None, bold=True), _stat_cell(ov["sd"], None)]
    lines.append(Line("footer", "", False, tuple(footer)))
    labels = tuple(", ".join(ls) if ls else f"column {j + 1}" for j, ls in enumerate(labels_per_col))
    return Block(group, labels, k, tuple(lines)), rows


def table_layout(records, table: str, model: str, method: str = "exact", metric: str = "error_pct",
                 paper_tables: dict | None = None) -> TableLayout:
    """The layout of one table of the paper (II, III, IV or a study) for one model and method.

    One block per node group (``group``, in record order): a line per row,
    a value column per displacement case and loaded node, then mean |e| and
    SD of the row; a footer of column means of |e| over the rows not
    excluded from averages, ending with the group's overall mean |e| and
    SD. Beside every number the paper's published value (metric
    ``"error_pct"`` only). An unavailable cell is ``N.A.`` with a note
    number whose reason is ``notes[n - 1]``; a cell with no record is ``–``.

    Raises
    ------
    ValueError
        If no record matches, or ``metric`` is unknown.
    """
    if metric not in METRICS:
        raise ValueError(f"metric must be one of {sorted(METRICS)}, got {metric!r}")
    sel = [r for r in records if r.table == str(table) and r.model == model and r.method == method]
    if not sel:
        have = sorted({(r.table, r.model, r.method) for r in records})
        raise ValueError(f"no records for table {table!r}, model {model!r}, method {method!r}; "
                         f"records hold (table, model, method) = {have}")
    with_paper = metric == "error_pct"
    groups: dict[str, dict[str, list]] = {}
    for r in sel:
        groups.setdefault(r.group, {}).setdefault(r.nodes, []).append(r)
    notes: list[str] = []

    def note(reason: str) -> int:
        if reason not in notes:
            notes.append(reason)
        return notes.index(reason) + 1

    blocks, all_rows = [], []
    for group, rows_recs in groups.items():
        block, rows = _block(group, rows_recs, str(table), metric, with_paper, paper_tables, note)
        blocks.append(block)
        all_rows += rows
    ov = summarise(_included(all_rows, "values"))
    pov = summarise(_included(all_rows, "paper"))
    return TableLayout(table=str(table), model=model, description=sel[0].model_description, method=method,
                       metric=metric, with_paper=with_paper, blocks=tuple(blocks), notes=tuple(notes),
                       overall_mean=fmt(ov["mean_abs"], 2), overall_sd=fmt(ov["sd"], 2), overall_n=ov["n"],
                       paper_overall_mean=fmt(pov["mean_abs"], 2))


def summary_table(records, paper_tables: dict | None = None) -> list[dict]:
    """Per table, group, model and method: the statistics of |e| with the paper's average beside.

    Returns
    -------
    list of dict
        In order of first appearance, one dict per (table, group, model,
        method) with keys ``table, group, model, model_description, method``,
        ``mean_abs_error_pct``, ``sd_abs_error_pct`` (population SD),
        ``max_abs_error_pct`` and ``n`` over the available error ratios of
        rows not excluded from averages; ``n_na`` the records of all rows
        whose error ratio is not available; ``n_excluded`` the records of
        excluded rows; ``mean_abs_force_error_pct`` over the rows not
        excluded; ``paper_mean_abs_error_pct`` the paper's published average
        (NaN if none); ``paper_cells_mean_abs_error_pct`` the same mean
        computed from the paper's published cells of the rows not excluded.
    """
    groups: dict[tuple, list] = {}
    for r in records:
        groups.setdefault((r.table, r.group, r.model, r.method), []).append(r)
    out = []
    for (table, group, model, method), recs in groups.items():
        inc = [r for r in recs if not r.excluded_from_average]
        e = np.array([r.error_pct for r in inc], float)
        s = summarise(e)
        a = np.abs(e[np.isfinite(e)])
        fs = summarise(np.array([r.force_error_pct for r in inc], float))
        cells = summarise(np.array([paper_error(r, paper_tables) for r in inc], float))
        out.append({
            "table": table, "group": group, "model": model, "model_description": recs[0].model_description,
            "method": method,
            "mean_abs_error_pct": s["mean_abs"], "sd_abs_error_pct": s["sd"],
            "max_abs_error_pct": float(a.max()) if a.size else NAN, "n": s["n"],
            "n_na": int(sum(not r.available for r in recs)),
            "n_excluded": len(recs) - len(inc),
            "mean_abs_force_error_pct": fs["mean_abs"],
            "paper_mean_abs_error_pct": paper_summary().get((paper_table_of(table, paper_tables), group), NAN),
            "paper_cells_mean_abs_error_pct": cells["mean_abs"],
        })
    return out
