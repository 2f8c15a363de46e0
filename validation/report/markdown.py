"""Markdown renderer of the shared table layout (``validation.report.layout``) and of the summary."""

from __future__ import annotations

from validation.report.layout import (
    EXCLUDED_NOTE,
    PARENTHESIS_NOTE,
    STATS_NOTE,
    Cell,
    TableLayout,
    fmt,
    table_layout,
)

__all__ = ["render_table", "table_markdown", "summary_markdown", "reproduction_markdown"]


def _esc(s: str) -> str:
    return str(s).replace("|", "\\|")


def _cell(c: Cell) -> str:
    t = c.value + (f"[{c.note}]" if c.note else "")
    t = t if c.paper is None else f"{t} ({c.paper})"
    return f"**{t}**" if c.bold else t


def render_table(lay: TableLayout) -> str:
    """The Markdown text of a table layout: one Markdown table per node group, then the notes."""
    out = [f"**{_esc(lay.caption)}**", ""]
    if lay.with_paper:
        out += [_esc(PARENTHESIS_NOTE), ""]
    for b in lay.blocks:
        heads = ["Nodes"] + lay.header_labels(b) + ["mean \\|e\\|", "SD"]
        out += [f"*{_esc(b.group)}*", "", "| " + " | ".join(heads) + " |",
                "|" + "|".join([":---"] + ["---:"] * (len(heads) - 1)) + "|"]
        for ln in b.lines:
            first = "column mean \\|e\\|" if ln.kind == "footer" else _esc(ln.nodes) + (" †" if ln.excluded else "")
            out.append("| " + " | ".join([first] + [_cell(c) for c in ln.cells]) + " |")
        out.append("")
    if len(lay.blocks) > 1:
        line = f"All groups, rows not excluded: mean \\|e\\| = {lay.overall_mean}, SD = {lay.overall_sd}, " \
               f"n = {lay.overall_n}"
        if lay.with_paper:
            line += f" (paper's cells: mean \\|e\\| = {lay.paper_overall_mean})"
        out += [line + ".", ""]
    out += [_esc(STATS_NOTE)]
    if any(b.k > 1 for b in lay.blocks):
        out += ["", "[i] after a case: the i-th node of the row's node group."]
    if lay.has_excluded:
        out += ["", f"† {EXCLUDED_NOTE}."]
    if lay.notes:
        out += ["", "N.A. notes:", ""] + [f"{n}. {_esc(r)}" for n, r in enumerate(lay.notes, start=1)]
    return "\n".join(out) + "\n"


def table_markdown(records, table: str, model: str, method: str = "exact", metric: str = "error_pct",
                   paper_tables: dict | None = None) -> str:
    """One table in the paper's layout, in Markdown (:func:`validation.report.layout.table_layout`).

    Unavailable cells print ``N.A.[n]`` with the reason as note n under the
    table; excluded rows carry a †; beside each number, in parentheses, the
    paper's value. Raises ValueError if no record matches.
    """
    return render_table(table_layout(records, table, model, method, metric, paper_tables))


def summary_markdown(summary: list[dict]) -> str:
    """Render :func:`validation.report.layout.summary_table` as a Markdown table (numbers in %)."""
    heads = ["Table", "Group", "Model", "Method", "mean \\|e\\|", "SD", "max \\|e\\|", "n", "N.A.", "excluded",
             "mean \\|force error\\|", "paper mean \\|e\\| (published)", "paper mean \\|e\\| (its cells)"]
    out = ["| " + " | ".join(heads) + " |", "|" + "|".join([":---"] * 4 + ["---:"] * (len(heads) - 4)) + "|"]
    for s in summary:
        cells = [s["table"], s["group"], s["model"], s["method"], fmt(s["mean_abs_error_pct"], 2),
                 fmt(s["sd_abs_error_pct"], 2), fmt(s["max_abs_error_pct"], 2), str(s["n"]), str(s["n_na"]),
                 str(s["n_excluded"]), fmt(s["mean_abs_force_error_pct"], 2), fmt(s["paper_mean_abs_error_pct"], 2),
                 fmt(s["paper_cells_mean_abs_error_pct"], 2)]
        out.append("| " + " | ".join(_esc(c) for c in cells) + " |")
    out += ["", "Means and SDs (population) of |e| [%] over the available cells of rows not excluded from "
            "averages; N.A. counts unavailable cells of all rows; excluded counts the cells of excluded rows."]
    return "\n".join(out) + "\n"


def reproduction_markdown(rep) -> str:
    """Markdown: per table the cells of the paper's model, our e beside the published e and their difference."""
    out = [f"Mean \\|e_ours − e_paper\\| over Table {rep.table} nodes {rep.nodes[0]}–{rep.nodes[-1]}: "
           f"{rep.mean_abs_diff_pp:.2f} percentage points over {rep.n} cells.", "",
           "| table | nodes | case [mm] | node | e, paper's model vs our reference [%] | e, paper vs Ansys [%] | "
           "difference [pp] |", "|---|---|---|---:|---:|---:|---:|"]
    for t, nodes, case, node, e, ep in rep.cells:
        out.append(f"| {t} | {nodes} | {case} | {node} | {e:+.2f} | {ep:+.0f} | {e - ep:+.2f} |")
    return "\n".join(out) + "\n"
