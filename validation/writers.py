"""Writers: error records to CSV, tables in the paper's layout, summaries and the report.

Input everywhere is a list of error records, one dict per loaded node,
displacement column, beam model and force method, as made by
:func:`validation.pipeline.evaluate_rows`. The paper's published error
ratios (its Tables II–IV) and averages ship as data in
``validation/data/paper_errors.csv`` and ``validation/data/paper_summary.csv``
and are joined onto the records by (table, nodes, case, node).

Glossary
--------
e : error ratio (u_ref − D)/D × 100 [%] (DESIGN.md §3), signed per node.
|e| : its magnitude. Every mean and SD here is of |e| over the finite
    values, the SD a population SD, as the paper prints them
    (:func:`validation.metric.summarise`). NaN is "not available", never 0.
row : one node group ("2+3") over its displacement columns ("2/2", "4/4", ...).
group : a block of rows ("single", "two-adjacent", ...), in case-file order.
excluded row : a row the paper leaves out of its averages (Table II nodes 1
    and 9, Table III pair 8+9). Its own row mean and SD are printed; it is
    left out of column means, group means and the summary.
paper value : the paper's published number for the same cell.
"""

from __future__ import annotations

import csv
import logging
import math
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path
from urllib.parse import quote

import numpy as np

from .metric import summarise

__all__ = [
    "paper_errors",
    "paper_summary",
    "paper_error",
    "write_csv",
    "table_markdown",
    "table_latex",
    "summary_table",
    "summary_markdown",
    "write_report",
]

log = logging.getLogger(__name__)

NAN = float("nan")

METRICS = {
    "error_pct": "error ratio e = (u_ref − D)/D × 100 [%]",
    "force_error_pct": "force error (F_corot − F_ref(D))/F_ref(D) × 100 [%]",
}

EXCLUDED_NOTE = "excluded from averages, as in the paper"


# --------------------------------------------------------------------------- paper data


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


def _paper_table(table: str, paper_tables) -> str:
    return (paper_tables or {}).get(table, table)


def paper_error(record: dict, paper_tables: dict | None = None) -> float:
    """The paper's published error ratio [%] for the cell of ``record`` (NaN if none).

    Parameters
    ----------
    record : dict
        An error record (keys ``table``, ``nodes``, ``case``, ``node``).
    paper_tables : dict, optional
        ``{table id: paper table id}`` for record tables that reuse a paper
        table's rows, e.g. ``{"mesh": "II", "radius": "II"}`` for the two
        studies. Without it a study's records get no paper value.
    """
    key = (_paper_table(str(record["table"]), paper_tables), str(record["nodes"]), str(record["case"]),
           int(record["node"]))
    hit = paper_errors().get(key)
    return NAN if hit is None else hit[0]


# --------------------------------------------------------------------------- small helpers


def _finite(v) -> bool:
    try:
        return math.isfinite(v)
    except TypeError:
        return False


def _fmt(v: float, digits: int) -> str:
    """Fixed-point number; a value that rounds to zero prints without a sign."""
    s = f"{float(v):.{digits}f}"
    return s.lstrip("-") if float(s) == 0.0 else s


def _fmt_paper(v: float) -> str:
    return "N.A." if not _finite(v) else f"{float(v) + 0.0:g}"


def _csv_value(v) -> str:
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return "" if math.isnan(v) else repr(float(v))
    return str(v)


# --------------------------------------------------------------------------- CSV


def write_csv(records, path, paper_tables: dict | None = None) -> Path:
    """Write the records in long form, one line per record, with the paper's value joined.

    Columns are every key of the records (in order of first appearance)
    and ``paper_error_pct``, the paper's published error ratio for the same
    table, node group, case and node (:func:`paper_error`).

    Encoding: NaN (and None) is written as an **empty field**; booleans as
    ``true``/``false``; floats at full precision (``repr``).

    Parameters
    ----------
    records : list of dict
        Error records.
    path : str or Path
        Output file.
    paper_tables : dict, optional
        Study table → paper table whose published values to join
        (see :func:`paper_error`).

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    keys: list[str] = []
    for rec in records:
        for k in rec:
            if k not in keys:
                keys.append(k)
    keys = [k for k in keys if k != "paper_error_pct"] + ["paper_error_pct"]
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(keys)
        for rec in records:
            row = dict(rec, paper_error_pct=paper_error(rec, paper_tables))
            w.writerow([_csv_value(row.get(k)) for k in keys])
    log.info("wrote %d records to %s", len(records), path)
    return path


# --------------------------------------------------------------------------- table layout


@dataclass
class _Line:
    """One row of a group: values and paper values per (column, node position)."""

    nodes: str
    excluded: bool
    values: np.ndarray  # (n_col, k) [%], NaN = not available
    present: np.ndarray  # (n_col, k) bool: a record exists
    reasons: list  # (n_col, k) nested lists of str
    paper: np.ndarray  # (n_col, k) [%]

    def stats(self) -> dict:
        return summarise(self.values.ravel())

    def paper_stats(self) -> dict:
        return summarise(self.paper.ravel())


@dataclass
class _Block:
    """One node group: its rows, column labels and averages over the non-excluded rows."""

    group: str
    labels: list  # (n_col,) case labels
    k: int  # loaded nodes per row
    lines: list = field(default_factory=list)
    paper_published: float = NAN

    def _included(self, attr: str) -> np.ndarray:
        arrs = [getattr(ln, attr) for ln in self.lines if not ln.excluded]
        if not arrs:
            return np.full((0, len(self.labels), self.k), NAN)
        return np.stack(arrs)

    def column_means(self, attr: str = "values") -> np.ndarray:
        """(n_col, k) mean |e| over the non-excluded rows (NaN where none is finite)."""
        a = np.abs(self._included(attr))
        out = np.full(a.shape[1:], NAN)
        for idx in np.ndindex(out.shape):
            col = a[(slice(None),) + idx]
            col = col[np.isfinite(col)]
            if col.size:
                out[idx] = col.mean()
        return out

    def overall(self, attr: str = "values") -> dict:
        return summarise(self._included(attr).ravel())


@dataclass
class _Layout:
    table: str
    model: str
    description: str
    method: str
    metric: str
    blocks: list
    with_paper: bool
    notes: list  # numbered N.A. reasons

    @property
    def has_excluded(self) -> bool:
        return any(ln.excluded for b in self.blocks for ln in b.lines)

    def overall(self, attr: str = "values") -> dict:
        return summarise(np.concatenate([b._included(attr).ravel() for b in self.blocks]))


def _node_position(rec: dict) -> int:
    names = str(rec["nodes"]).split("+")
    try:
        return names.index(str(int(rec["node"])))
    except ValueError:
        raise ValueError(f"record node {rec['node']} is not in its node group {rec['nodes']!r}") from None


def _layout(records, table, model, method, metric, paper_tables) -> _Layout:
    if metric not in METRICS:
        raise ValueError(f"metric must be one of {sorted(METRICS)}, got {metric!r}")
    sel = [r for r in records if str(r["table"]) == str(table) and r["model"] == model and r["method"] == method]
    if not sel:
        have = sorted({(str(r["table"]), r["model"], r["method"]) for r in records})
        raise ValueError(f"no records for table {table!r}, model {model!r}, method {method!r}; "
                         f"records hold (table, model, method) = {have}")
    with_paper = metric == "error_pct"
    groups: dict[str, dict[str, list]] = {}
    for r in sel:
        groups.setdefault(str(r["group"]), {}).setdefault(str(r["nodes"]), []).append(r)

    notes: list[str] = []

    def note(reason: str) -> int:
        if reason not in notes:
            notes.append(reason)
        return notes.index(reason) + 1

    blocks = []
    for group, rows in groups.items():
        n_col = 1 + max(int(r["column"]) for recs in rows.values() for r in recs)
        k = max(len(name.split("+")) for name in rows)
        labels_per_col: list[list[str]] = [[] for _ in range(n_col)]
        block = _Block(group=group, labels=[], k=k,
                       paper_published=paper_summary().get((_paper_table(str(table), paper_tables), group), NAN)
                       if with_paper else NAN)
        for name, recs in rows.items():
            vals = np.full((n_col, k), NAN)
            paper = np.full((n_col, k), NAN)
            present = np.zeros((n_col, k), bool)
            reasons = [["" for _ in range(k)] for _ in range(n_col)]
            excluded = False
            for r in recs:
                j, i = int(r["column"]), _node_position(r)
                if present[j, i]:
                    log.warning("duplicate record for table %s, %s, column %d, node %s; keeping the first",
                                table, name, j, r["node"])
                    continue
                present[j, i] = True
                excluded = excluded or bool(r.get("excluded_from_average", False))
                v = r.get(metric, NAN)
                vals[j, i] = float(v) if v is not None else NAN
                if with_paper:
                    paper[j, i] = paper_error(r, paper_tables)
                if str(r["case"]) not in labels_per_col[j]:
                    labels_per_col[j].append(str(r["case"]))
                if not _finite(vals[j, i]):
                    reasons[j][i] = r.get("reason") or "not available (no reason recorded)"
            block.lines.append(_Line(name, excluded, vals, present, reasons, paper))
        block.labels = [", ".join(ls) if ls else f"column {j + 1}" for j, ls in enumerate(labels_per_col)]
        blocks.append(block)
    # number the N.A. notes in reading order: block by block, row by row, left to right
    for b in blocks:
        for ln in b.lines:
            for j in range(len(b.labels)):
                for i in range(b.k):
                    if ln.present[j, i] and ln.reasons[j][i]:
                        note(ln.reasons[j][i])
    return _Layout(table=str(table), model=model, description=str(sel[0].get("model_description", "")),
                   method=method, metric=metric, blocks=blocks, with_paper=with_paper, notes=notes)


def _caption(lay: _Layout) -> str:
    desc = f" ({lay.description})" if lay.description else ""
    return f"Table {lay.table}: {METRICS[lay.metric]}; model {lay.model}{desc}, method {lay.method}."


def _parenthesis_note(lay: _Layout) -> str:
    return ("Parentheses: the paper's published error ratio of the same node and case; in the mean |e| and SD "
            "columns and the column-mean line, the same statistic of the paper's published cells (N.A. and "
            "excluded rows left out, as here); beside a group's overall mean, the paper's published average "
            "(the statistic of its cells where the paper publishes none).")


def _stats_note(lay: _Layout) -> str:
    return ("mean |e| and SD: mean and population SD of |e| over a row's available cells; the column-mean "
            "line: mean |e| of each column over the rows not excluded; its last two cells: mean |e| and SD "
            "over every available cell of the group's rows not excluded.")


def _cell_parts(lay: _Layout, ln: _Line, j: int, i: int) -> tuple[str, str | None, int | None]:
    """(value text, paper text or None, N.A. note number or None) of one cell."""
    if j >= ln.values.shape[0] or i >= ln.values.shape[1] or not ln.present[j, i]:
        return "–", None, None
    v = ln.values[j, i]
    paper = _fmt_paper(ln.paper[j, i]) if lay.with_paper else None
    if not _finite(v):
        return "N.A.", paper, lay.notes.index(ln.reasons[j][i]) + 1
    return _fmt(v, 1), paper, None


def _stat_pair(v: float, p: float | None, digits: int = 2) -> tuple[str, str | None]:
    vs = "N.A." if not _finite(v) else _fmt(v, digits)
    ps = None if p is None else ("N.A." if not _finite(p) else _fmt(p, digits))
    return vs, ps


def _header_labels(block: _Block) -> list[str]:
    if block.k == 1:
        return [f"{lab} mm" for lab in block.labels]
    return [f"{lab} mm [{i + 1}]" for lab in block.labels for i in range(block.k)]


# --------------------------------------------------------------------------- Markdown


def _md_escape(s: str) -> str:
    return str(s).replace("|", "\\|")


def _footer_cells(b, lay, title: str, join, bold) -> list:
    """The footer line of a block: column means of |e|, then the overall mean (bold) and SD,
    each beside the paper's value; ``join`` renders a (value, paper) pair for Markdown or LaTeX."""
    cm = b.column_means()
    pm = b.column_means("paper") if lay.with_paper else None
    cells = [title]
    for j in range(len(b.labels)):
        for i in range(b.k):
            cells.append(join(*_stat_pair(cm[j, i], pm[j, i] if pm is not None else None)))
    ov = b.overall()
    if lay.with_paper:
        pov = b.paper_published if _finite(b.paper_published) else b.overall("paper")["mean_abs"]
        psd = b.overall("paper")["sd"]
    else:
        pov = psd = None
    cells.append(bold(join(*_stat_pair(ov["mean_abs"], pov))))
    cells.append(join(*_stat_pair(ov["sd"], psd)))
    return cells


def _md_join(v: str, p: str | None) -> str:
    return v if p is None else f"{v} ({p})"


def table_markdown(records, table: str, model: str, method: str = "exact", metric: str = "error_pct",
                   paper_tables: dict | None = None) -> str:
    """One table of the paper (II, III, IV or a study) in Markdown, in the paper's layout.

    One Markdown table per node group (``group``, in case-file order): a
    line per row (node group), a column per displacement case and loaded
    node, then mean |e| and SD of the row; a last line of column means of
    |e| over the rows not excluded from averages, ending with the group's
    overall mean |e| and SD. Beside every number, in parentheses, the
    paper's published value (metric ``"error_pct"`` only). Unavailable cells
    print ``N.A.[n]`` with the reason as note n under the table; a cell with
    no record prints ``–``. Excluded rows carry a †.

    Parameters
    ----------
    records : list of dict
        Error records (any tables, models, methods: filtered here).
    table : str
        Table id of the records: "II", "III", "IV" or a study id.
    model : str
        Beam-model variant name (``record["model"]``).
    method : str
        "exact" or "paper".
    metric : str
        "error_pct" (the paper's error ratio) or "force_error_pct".
    paper_tables : dict, optional
        Study table → paper table whose published values to show
        (see :func:`paper_error`).

    Returns
    -------
    str
        Markdown text.

    Raises
    ------
    ValueError
        If no record matches, or ``metric`` is unknown.
    """
    lay = _layout(records, table, model, method, metric, paper_tables)
    out = [f"**{_md_escape(_caption(lay))}**", ""]
    if lay.with_paper:
        out += [_md_escape(_parenthesis_note(lay)), ""]
    dagger = " †"
    for b in lay.blocks:
        heads = ["Nodes"] + _header_labels(b) + ["mean \\|e\\|", "SD"]
        out += [f"*{_md_escape(b.group)}*", "",
                "| " + " | ".join(heads) + " |",
                "|" + "|".join([":---"] + ["---:"] * (len(heads) - 1)) + "|"]
        for ln in b.lines:
            cells = [_md_escape(ln.nodes) + (dagger if ln.excluded else "")]
            for j in range(len(b.labels)):
                for i in range(b.k):
                    v, p, n = _cell_parts(lay, ln, j, i)
                    cells.append(_md_join(v + (f"[{n}]" if n else ""), p))
            s, ps = ln.stats(), ln.paper_stats() if lay.with_paper else None
            cells.append(_md_join(*_stat_pair(s["mean_abs"], ps["mean_abs"] if ps else None)))
            cells.append(_md_join(*_stat_pair(s["sd"], ps["sd"] if ps else None)))
            out.append("| " + " | ".join(cells) + " |")
        cells = _footer_cells(b, lay, "column mean \\|e\\|", _md_join, lambda t: "**" + t + "**")
        out += ["| " + " | ".join(cells) + " |", ""]
    if len(lay.blocks) > 1:
        ov = lay.overall()
        line = (f"All groups, rows not excluded: mean \\|e\\| = {_stat_pair(ov['mean_abs'], None)[0]}, "
                f"SD = {_stat_pair(ov['sd'], None)[0]}, n = {ov['n']}")
        if lay.with_paper:
            line += f" (paper's cells: mean \\|e\\| = {_stat_pair(lay.overall('paper')['mean_abs'], None)[0]})"
        out += [line + ".", ""]
    out += [_md_escape(_stats_note(lay))]
    if any(b.k > 1 for b in lay.blocks):
        out += ["", "[i] after a case: the i-th node of the row's node group."]
    if lay.has_excluded:
        out += ["", f"† {EXCLUDED_NOTE}."]
    if lay.notes:
        out += ["", "N.A. notes:", ""] + [f"{n}. {_md_escape(r)}" for n, r in enumerate(lay.notes, start=1)]
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------- LaTeX

_TEX_SPECIAL = {
    "\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
    "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}",
    "|": r"\textbar{}", "<": r"\textless{}", ">": r"\textgreater{}",
    "−": "-", "×": r"$\times$", "–": "--", "†": r"$^\dagger$",
}


def _tex_escape(s: str) -> str:
    """Text for LaTeX: special characters escaped."""
    return "".join(_TEX_SPECIAL.get(c, c) for c in str(s))


def _tex_num(s: str) -> str:
    """A formatted number in math mode (a true minus sign); words such as N.A. stay text."""
    try:
        float(s)
    except ValueError:
        return _tex_escape(s)
    return f"${s}$"


def _tex_join(v: str, p: str | None, sup: int | None = None) -> str:
    t = _tex_num(v) + (f"$^{{{sup}}}$" if sup else "")
    return t if p is None else f"{t} ({_tex_num(p)})"


def table_latex(records, table: str, model: str, method: str = "exact", metric: str = "error_pct",
                paper_tables: dict | None = None) -> str:
    """The same table as :func:`table_markdown`, as a LaTeX ``table`` with booktabs rules.

    One ``tabular`` holds every node group, each with its own header of
    displacement cases (``\\multicolumn`` over the loaded nodes, as the
    paper prints Tables III and IV), its rows and its column-mean line.
    Every line has the same number of columns (shorter groups are padded).
    The caption, the note on parentheses, † and the numbered N.A. reasons
    follow the tabular. Needs ``\\usepackage{booktabs}``.

    Parameters
    ----------
    records, table, model, method, metric, paper_tables
        As for :func:`table_markdown`.

    Returns
    -------
    str
        LaTeX source of a ``table`` environment.
    """
    lay = _layout(records, table, model, method, metric, paper_tables)
    n_cells = max(len(b.labels) * b.k for b in lay.blocks)
    n_cols = 1 + n_cells + 2
    abs_e = "mean $|e|$"

    def line(cells: list[str], used: int) -> str:
        # pad the value columns so that every line spans n_cols
        pad = [""] * (n_cols - used)
        body = cells[:-2] + pad + cells[-2:] if len(cells) >= 3 else cells + pad
        return " & ".join(body) + r" \\"

    label = "".join(c if c.isalnum() else "-" for c in f"{lay.table}-{lay.model}-{lay.method}-{lay.metric}")
    out = [r"\begin{table}[htbp]", r"\centering", r"\small",
           rf"\caption{{{_tex_escape(_caption(lay))}}}", rf"\label{{tab:{label}}}",
           rf"\begin{{tabular}}{{l{'r' * n_cells}rr}}", r"\toprule"]
    for bi, b in enumerate(lay.blocks):
        if bi:
            out.append(r"\midrule")
        out.append(rf"\multicolumn{{{n_cols}}}{{l}}{{\textit{{{_tex_escape(b.group)}}}}} \\")
        used = 1 + len(b.labels) * b.k + 2
        if b.k == 1:
            heads = ["Nodes"] + [_tex_escape(f"{lab} mm") for lab in b.labels] + [abs_e, "SD"]
            out.append(line(heads, used))
        else:
            heads = ["Nodes"] + [rf"\multicolumn{{{b.k}}}{{c}}{{{_tex_escape(lab + ' mm')}}}" for lab in b.labels]
            # a multicolumn cell spans k columns: count it as one cell here, pad by columns
            pad = [""] * (n_cells - len(b.labels) * b.k)
            out.append(" & ".join(heads + pad + [abs_e, "SD"]) + r" \\")
            rules = " ".join(rf"\cmidrule(lr){{{2 + j * b.k}-{1 + (j + 1) * b.k}}}" for j in range(len(b.labels)))
            out.append(rules)
            subs = [""] + [f"[{i + 1}]" for _ in b.labels for i in range(b.k)] + ["", ""]
            out.append(line(subs, used))
        out.append(r"\midrule")
        for ln in b.lines:
            cells = [_tex_escape(ln.nodes) + (r"$^\dagger$" if ln.excluded else "")]
            for j in range(len(b.labels)):
                for i in range(b.k):
                    v, p, n = _cell_parts(lay, ln, j, i)
                    cells.append(_tex_join(v, p, n))
            s, ps = ln.stats(), ln.paper_stats() if lay.with_paper else None
            cells.append(_tex_join(*_stat_pair(s["mean_abs"], ps["mean_abs"] if ps else None)))
            cells.append(_tex_join(*_stat_pair(s["sd"], ps["sd"] if ps else None)))
            out.append(line(cells, used))
        out.append(r"\midrule")
        cells = _footer_cells(b, lay, r"column mean $|e|$", _tex_join, lambda t: r"\textbf{" + t + "}")
        out.append(line(cells, used))
    out += [r"\bottomrule", r"\end{tabular}", "", r"\par\smallskip\footnotesize"]
    notes = []
    if len(lay.blocks) > 1:
        ov = lay.overall()
        s = (f"All groups, rows not excluded: {abs_e} = {_tex_num(_stat_pair(ov['mean_abs'], None)[0])}, "
             f"SD = {_tex_num(_stat_pair(ov['sd'], None)[0])}, $n = {ov['n']}$")
        if lay.with_paper:
            s += f" (paper's cells: {abs_e} = {_tex_num(_stat_pair(lay.overall('paper')['mean_abs'], None)[0])})"
        notes.append(s + ".")
    if lay.with_paper:
        notes.append(_tex_escape(_parenthesis_note(lay)))
    notes.append(_tex_escape(_stats_note(lay)))
    if any(b.k > 1 for b in lay.blocks):
        notes.append(_tex_escape("[i] under a case: the i-th node of the row's node group."))
    if lay.has_excluded:
        notes.append(rf"$^\dagger$ {_tex_escape(EXCLUDED_NOTE)}.")
    notes += [rf"N.A.$^{{{n}}}$ {_tex_escape(r)}" for n, r in enumerate(lay.notes, start=1)]
    out.append(" \\\\\n".join(notes))
    out.append(r"\end{table}")
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------- summary


def summary_table(records, paper_tables: dict | None = None) -> list[dict]:
    """Per table, group, model and method: the statistics of |e| with the paper's average beside.

    Parameters
    ----------
    records : list of dict
        Error records.
    paper_tables : dict, optional
        Study table → paper table whose published values to use
        (see :func:`paper_error`).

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
        groups.setdefault((str(r["table"]), str(r["group"]), r["model"], r["method"]), []).append(r)
    out = []
    for (table, group, model, method), recs in groups.items():
        inc = [r for r in recs if not r.get("excluded_from_average", False)]
        e = np.array([r.get("error_pct", NAN) for r in inc], float)
        s = summarise(e)
        a = np.abs(e[np.isfinite(e)])
        fs = summarise(np.array([r.get("force_error_pct", NAN) for r in inc], float))
        cells = summarise(np.array([paper_error(r, paper_tables) for r in inc], float))
        out.append({
            "table": table, "group": group, "model": model,
            "model_description": str(recs[0].get("model_description", "")), "method": method,
            "mean_abs_error_pct": s["mean_abs"], "sd_abs_error_pct": s["sd"],
            "max_abs_error_pct": float(a.max()) if a.size else NAN, "n": s["n"],
            "n_na": int(sum(not _finite(r.get("error_pct", NAN)) for r in recs)),
            "n_excluded": len(recs) - len(inc),
            "mean_abs_force_error_pct": fs["mean_abs"],
            "paper_mean_abs_error_pct": paper_summary().get((_paper_table(table, paper_tables), group), NAN),
            "paper_cells_mean_abs_error_pct": cells["mean_abs"],
        })
    return out


def summary_markdown(summary: list[dict]) -> str:
    """Render :func:`summary_table` as a Markdown table (numbers in %)."""
    heads = ["Table", "Group", "Model", "Method", "mean \\|e\\|", "SD", "max \\|e\\|", "n", "N.A.", "excluded",
             "mean \\|force error\\|", "paper mean \\|e\\| (published)", "paper mean \\|e\\| (its cells)"]
    out = ["| " + " | ".join(heads) + " |", "|" + "|".join([":---"] * 4 + ["---:"] * (len(heads) - 4)) + "|"]

    def num(v):
        return "N.A." if not _finite(v) else _fmt(v, 2)

    for s in summary:
        cells = [s["table"], s["group"], s["model"], s["method"], num(s["mean_abs_error_pct"]),
                 num(s["sd_abs_error_pct"]), num(s["max_abs_error_pct"]), str(s["n"]), str(s["n_na"]),
                 str(s["n_excluded"]), num(s["mean_abs_force_error_pct"]), num(s["paper_mean_abs_error_pct"]),
                 num(s["paper_cells_mean_abs_error_pct"])]
        out.append("| " + " | ".join(_md_escape(c) for c in cells) + " |")
    out += ["", "Means and SDs (population) of |e| [%] over the available cells of rows not excluded from "
            "averages; N.A. counts unavailable cells of all rows; excluded counts the cells of excluded rows."]
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------- report

_KINDS = (
    ("Tables", (".md", ".tex")),
    ("Figures", (".png", ".svg", ".pdf")),
    ("Data", (".csv", ".json")),
)


def write_report(out_dir, sections, title: str = "Fin-Ray finger: validation report", files=None) -> Path:
    """Write ``out_dir/report.md``: the given sections in order, then links to every table, figure and data file.

    Parameters
    ----------
    out_dir : str or Path
        Directory of the report; links are relative to it.
    sections : list of (str, str)
        ``(heading, markdown text)`` rendered in order as level-2 sections.
        The caller supplies the content, e.g. the design, the beam and
        reference meshes, the material model, plane stress or strain, the
        calibration results and the tables themselves.
    title : str
        Level-1 heading.
    files : list of str or Path, optional
        Files to link; default every ``.md, .tex, .png, .svg, .pdf, .csv,
        .json`` file under ``out_dir`` (recursively) except the report.
        PNG and SVG figures are embedded, the others linked.

    Returns
    -------
    Path
        The report's path.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    report = out_dir / "report.md"
    if files is None:
        suffixes = {s for _, ss in _KINDS for s in ss}
        files = sorted(p for p in out_dir.rglob("*") if p.is_file() and p.suffix.lower() in suffixes
                       and p.resolve() != report.resolve())
    rel = []
    for f in files:
        f = Path(f)
        f = f if f.is_absolute() else out_dir / f
        try:
            rel.append(f.resolve().relative_to(out_dir.resolve()))
        except ValueError:
            raise ValueError(f"{f} is not under the report directory {out_dir}") from None
    lines = [f"# {title}", ""]
    for heading, text in sections:
        lines += [f"## {heading}", "", str(text).rstrip(), ""]
    if rel:
        lines += ["## Files", ""]
        for kind, suffixes in _KINDS:
            mine = [p for p in rel if p.suffix.lower() in suffixes]
            if not mine:
                continue
            lines += [f"### {kind}", ""]
            for p in mine:
                link = quote(p.as_posix())
                if p.suffix.lower() in (".png", ".svg"):
                    lines += [f"![{p.as_posix()}]({link})", "", f"[{p.as_posix()}]({link})", ""]
                else:
                    lines.append(f"- [{p.as_posix()}]({link})")
            lines.append("")
    report.write_text("\n".join(lines).rstrip() + "\n", encoding="utf-8")
    log.info("wrote %s (%d sections, %d files)", report, len(sections), len(rel))
    return report
