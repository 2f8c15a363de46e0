"""The report renderer: ``report.md`` and the files of a ``finray tables`` run, under short stable names.

Output names (:func:`output_name`): ``table_II.md`` / ``.tex`` for the main
(calibrated) model with the exact method, ``table_II_paper_method`` for the
same model with the paper's method, ``table_II_<model>`` for any other
model (``table_II_paper_mu``, ``table_mesh_sparse_paper_mu1``); beside them
``errors.csv`` and ``errors.json`` (every record), ``summary.json``,
``error_lines_<table>.png`` and ``deformed_<nodes>.png``. The report lists
them all with what each holds.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote

from geometry.outputs import write_text
from geometry.units import dumps_json
from validation.paper import paper_reproduction
from validation.records import write_records_csv, write_records_json
from validation.report import latex as latex
from validation.report import markdown as markdown
from validation.report.layout import summary_table

__all__ = ["MAIN", "output_name", "write_report", "write_outputs", "RunSummary"]

log = logging.getLogger(__name__)

#: ``ErrorRecord.model_short`` of the main model, whose tables carry no model suffix.
MAIN = "calibrated"

_KINDS = (
    ("Tables", (".md", ".tex")),
    ("Figures", (".png", ".svg", ".pdf")),
    ("Data", (".csv", ".json")),
)


def output_name(table: str, model_short: str, method: str) -> str:
    """The stem of a table's files: ``table_II``, ``table_II_paper_mu``, ``table_III_paper_method``."""
    parts = [f"table_{table}"] + ([] if model_short == MAIN else [model_short])
    return "_".join(parts + (["paper_method"] if method == "paper" else []))


@dataclass(frozen=True)
class RunSummary:
    """What the report says about a run besides its records."""

    setup: str  # Markdown bullet lines: design, reference, beam models, timings
    calibration: str  # Markdown table, or "" without a calibration


def write_report(out_dir, sections, title: str = "Fin-Ray finger: validation report", files=None) -> Path:
    """Write ``out_dir/report.md``: the given sections in order, then links to every table, figure and data file.

    Parameters
    ----------
    out_dir : str or Path
        Directory of the report; links are relative to it.
    sections : list of (str, str)
        ``(heading, markdown text)`` rendered in order as level-2 sections.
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
    write_text(report, "\n".join(lines).rstrip() + "\n")
    log.info("wrote %s (%d sections, %d files)", report, len(sections), len(rel))
    return report


def _table_sections(out: Path, records) -> tuple[list, list]:
    """Write every (table, model, method) as Markdown and LaTeX: (report sections, output list lines)."""
    sections, listing = [], []
    for table, model, short, method in dict.fromkeys((r.table, r.model, r.model_short, r.method) for r in records):
        stem = output_name(table, short, method)
        md = markdown.table_markdown(records, table, model, method=method)
        write_text((out / f"{stem}.md"), md)
        write_text((out / f"{stem}.tex"), latex.table_latex(records, table, model, method=method))
        sections.append((f"Table {table}: {model}, {method} method", f"[{stem}.md]({stem}.md), "
                                                                      f"[{stem}.tex]({stem}.tex)\n\n{md}"))
        listing.append(f"| `{stem}.md`, `{stem}.tex` | Table {table} | {model} | {method} |")
    return sections, listing


def write_outputs(out, records, run: RunSummary, figures=()) -> Path:
    """Write every table, the record data, the summary and ``report.md`` into ``out``; the report's path.

    ``figures`` are the names of figure files already written into ``out``,
    embedded in the report in this order.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_records_csv(records, out / "errors.csv")
    write_records_json(records, out / "errors.json")
    summary = summary_table(records)
    write_text((out / "summary.json"), dumps_json(summary, indent=2, default=float))  # NaN (N.A.) as null
    sections = [("Setup", run.setup)]
    if run.calibration:
        sections.append(("Calibration (Table II single-node cases, force error)", run.calibration))
    sections.append(("Summary (mean |e| beside the paper's)", markdown.summary_markdown(summary)))
    tables, listing = _table_sections(out, records)
    sections += tables
    rep = paper_reproduction(records)
    if rep.cells:
        md = markdown.reproduction_markdown(rep)
        write_text((out / "table_paper_reproduction.md"), md)
        sections.append(("The paper's model against our reference, beside the paper's e against Ansys", md))
        listing.append("| `table_paper_reproduction.md` | II-IV | paper mu = 0.7 | exact |")
    sections.append(("Figures", "\n".join(f"![{f}]({f})" for f in figures)))
    outputs = ["| file | table | model | method |", "|---|---|---|---|", *listing,
               "| `errors.csv`, `errors.json` | every record, one per cell | | |",
               "| `summary.json` | the summary above | | |"]
    outputs += [f"| `{f}` | figure | | |" for f in figures]
    sections.append(("Output files", "\n".join(outputs)))
    return write_report(out, sections)
