"""LaTeX renderer of the shared table layout (``validation.report.layout``): a booktabs ``table``."""

from __future__ import annotations

from validation.report.layout import (
    EXCLUDED_NOTE,
    PARENTHESIS_NOTE,
    STATS_NOTE,
    Cell,
    TableLayout,
    table_layout,
)

__all__ = ["render_table", "table_latex"]

_TEX_SPECIAL = {
    "\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
    "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}",
    "|": r"\textbar{}", "<": r"\textless{}", ">": r"\textgreater{}",
    "−": "-", "×": r"$\times$", "–": "--", "†": r"$^\dagger$",
}

ABS_E = "mean $|e|$"


def _esc(s: str) -> str:
    """Text for LaTeX: special characters escaped."""
    return "".join(_TEX_SPECIAL.get(c, c) for c in str(s))


def _num(s: str) -> str:
    """A formatted number in math mode (a true minus sign); words such as N.A. stay text."""
    try:
        float(s)
    except ValueError:
        return _esc(s)
    return f"${s}$"


def _cell(c: Cell) -> str:
    t = _num(c.value) + (f"$^{{{c.note}}}$" if c.note else "")
    t = t if c.paper is None else f"{t} ({_num(c.paper)})"
    return r"\textbf{" + t + "}" if c.bold else t


def _header(lay: TableLayout, b, n_cells: int, line) -> list[str]:
    used = 1 + len(b.labels) * b.k + 2
    if b.k == 1:
        return [line(["Nodes"] + [_esc(f"{lab} mm") for lab in b.labels] + [ABS_E, "SD"], used)]
    heads = ["Nodes"] + [rf"\multicolumn{{{b.k}}}{{c}}{{{_esc(lab + ' mm')}}}" for lab in b.labels]
    # a multicolumn cell spans k columns: count it as one cell here, pad by columns
    pad = [""] * (n_cells - len(b.labels) * b.k)
    rules = " ".join(rf"\cmidrule(lr){{{2 + j * b.k}-{1 + (j + 1) * b.k}}}" for j in range(len(b.labels)))
    subs = [""] + [f"[{i + 1}]" for _ in b.labels for i in range(b.k)] + ["", ""]
    return [" & ".join(heads + pad + [ABS_E, "SD"]) + r" \\", rules, line(subs, used)]


def _notes(lay: TableLayout) -> list[str]:
    notes = []
    if len(lay.blocks) > 1:
        s = (f"All groups, rows not excluded: {ABS_E} = {_num(lay.overall_mean)}, SD = {_num(lay.overall_sd)}, "
             f"$n = {lay.overall_n}$")
        if lay.with_paper:
            s += f" (paper's cells: {ABS_E} = {_num(lay.paper_overall_mean)})"
        notes.append(s + ".")
    if lay.with_paper:
        notes.append(_esc(PARENTHESIS_NOTE))
    notes.append(_esc(STATS_NOTE))
    if any(b.k > 1 for b in lay.blocks):
        notes.append(_esc("[i] under a case: the i-th node of the row's node group."))
    if lay.has_excluded:
        notes.append(rf"$^\dagger$ {_esc(EXCLUDED_NOTE)}.")
    return notes + [rf"N.A.$^{{{n}}}$ {_esc(r)}" for n, r in enumerate(lay.notes, start=1)]


def render_table(lay: TableLayout) -> str:
    """The LaTeX source of a ``table`` environment for a table layout.

    One ``tabular`` holds every node group, each with its own header of
    displacement cases (``\\multicolumn`` over the loaded nodes, as the
    paper prints Tables III and IV), its rows and its column-mean line.
    Every line spans the same number of columns (shorter groups are
    padded). The caption, notes, † and the numbered N.A. reasons follow the
    tabular. Needs ``\\usepackage{booktabs}``.
    """
    n_cells = max(len(b.labels) * b.k for b in lay.blocks)
    n_cols = 1 + n_cells + 2

    def line(cells: list[str], used: int) -> str:
        pad = [""] * (n_cols - used)  # pad the value columns so that every line spans n_cols
        body = cells[:-2] + pad + cells[-2:] if len(cells) >= 3 else cells + pad
        return " & ".join(body) + r" \\"

    label = "".join(c if c.isalnum() else "-" for c in f"{lay.table}-{lay.model}-{lay.method}-{lay.metric}")
    out = [r"\begin{table}[htbp]", r"\centering", r"\small", rf"\caption{{{_esc(lay.caption)}}}",
           rf"\label{{tab:{label}}}", rf"\begin{{tabular}}{{l{'r' * n_cells}rr}}", r"\toprule"]
    for bi, b in enumerate(lay.blocks):
        if bi:
            out.append(r"\midrule")
        out.append(rf"\multicolumn{{{n_cols}}}{{l}}{{\textit{{{_esc(b.group)}}}}} \\")
        out += _header(lay, b, n_cells, line)
        out.append(r"\midrule")
        used = 1 + len(b.labels) * b.k + 2
        for ln in b.lines:
            if ln.kind == "footer":
                out.append(r"\midrule")
                first = r"column mean $|e|$"
            else:
                first = _esc(ln.nodes) + (r"$^\dagger$" if ln.excluded else "")
            out.append(line([first] + [_cell(c) for c in ln.cells], used))
    out += [r"\bottomrule", r"\end{tabular}", "", r"\par\smallskip\footnotesize", " \\\\\n".join(_notes(lay)),
            r"\end{table}"]
    return "\n".join(out) + "\n"


def table_latex(records, table: str, model: str, method: str = "exact", metric: str = "error_pct",
                paper_tables: dict | None = None) -> str:
    """The table of :func:`validation.report.markdown.table_markdown` as LaTeX (:func:`render_table`)."""
    return render_table(table_layout(records, table, model, method, metric, paper_tables))
