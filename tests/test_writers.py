"""The renderers compute the paper's averages of |e| correctly, leave excluded rows and N.A. out, and render
well-formed Markdown, LaTeX, CSV, JSON, figures and the report.

Every expected statistic is computed here with numpy from the synthetic error ratios, independently of
validation.metric and validation.report.layout.
"""

import csv
import dataclasses
import json
import re

import numpy as np
import pytest

from validation import paper
from validation import records as rec_io
from validation.records import ErrorRecord
from validation.report import figures as figures
from validation.report import latex as latex
from validation.report import layout as layout
from validation.report import markdown as markdown
from validation.report import outputs as report

NAN = float("nan")
MODEL = "dense_mu&0.7"  # LaTeX specials on purpose
REASON = "reference (force) did not converge: limit point"

# Table II, columns 2, 4, 6, 8, 10 mm. Node 1 is excluded and carries large errors, so that an
# average which wrongly included it would be far off. Node 2 has one N.A. cell.
E_II = {
    1: [50.0, -60.0, 70.0, -80.0, 90.0],
    2: [-1.0, -2.0, -3.0, -4.0, NAN],
    3: [2.0, -4.0, 6.0, -8.0, 10.0],
}
EXCLUDED_II = {1}
# Table III, one two-adjacent row over two columns.
E_III = {(2, 3): [[-1.5, -2.5], [3.5, -4.5]]}


def _record(table, group, nodes, j, case, node, D_mm, e, excluded, reason=""):
    return ErrorRecord(
        table=table, group=group, nodes="+".join(map(str, nodes)), case=case, column=j,
        node=node, D_mm=D_mm, model=MODEL, model_short="m", model_description="dense, rigid joint zones, mu = 0.7",
        method="exact", F_corot_N=0.1 * (j + 1), achieved_mm=D_mm,
        u_ref_mm=D_mm * (1 + e / 100), error_pct=e, F_ref_N=0.11 * (j + 1),
        force_error_pct=(0.1 - 0.11) / 0.11 * 100, tensile=False, beam_beyond_force_limit=False,
        reference_converged_disp=True, reason=reason, excluded_from_average=excluded,
    )


@pytest.fixture
def records():
    recs = []
    for node, es in E_II.items():
        for j, e in enumerate(es):
            D = 2.0 * (j + 1)
            recs.append(_record("II", "single", (node,), j, f"{D:g}", node, D, e, node in EXCLUDED_II,
                                REASON if np.isnan(e) else ""))
    for nodes, cols in E_III.items():
        for j, es in enumerate(cols):
            D = 2.0 * (j + 1)
            for node, e in zip(nodes, es):
                recs.append(_record("III", "two-adjacent", nodes, j, f"{D:g}/{D:g}", node, D, e, False))
    return recs


def _md_rows(md: str) -> dict:
    """Markdown table lines by their first cell (split on unescaped pipes)."""
    out = {}
    for line in md.splitlines():
        if line.startswith("| "):
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
            out[cells[0]] = cells
    return out


def _value(cell: str) -> float:
    """The model's number of a cell 'v (paper)', without bold."""
    return float(cell.strip("*").split(" ")[0])


def test_row_mean_and_population_sd_of_abs_error_match_numpy(records):
    rows = _md_rows(markdown.table_markdown(records, "II", MODEL))
    for node in (2, 3):
        a = np.abs(np.array(E_II[node]))
        a = a[np.isfinite(a)]  # the N.A. cell of node 2 is left out, not counted as 0
        cells = rows[str(node)]
        # printed with 2 decimals: agreement to half a unit of the last digit
        assert _value(cells[-2]) == pytest.approx(a.mean(), abs=0.005)
        assert _value(cells[-1]) == pytest.approx(a.std(ddof=0), abs=0.005)


def test_excluded_rows_are_left_out_of_column_means_overall_and_summary(records):
    rows = _md_rows(markdown.table_markdown(records, "II", MODEL))
    footer = rows["column mean \\|e\\|"]
    included = np.array([E_II[n] for n in E_II if n not in EXCLUDED_II])  # (rows, columns)
    for j in range(5):
        col = np.abs(included[:, j])
        assert _value(footer[1 + j]) == pytest.approx(col[np.isfinite(col)].mean(), abs=0.005)
    a = np.abs(included.ravel())
    a = a[np.isfinite(a)]
    assert _value(footer[-2]) == pytest.approx(a.mean(), abs=0.005)
    assert _value(footer[-1]) == pytest.approx(a.std(), abs=0.005)
    # the excluded row itself is still printed with its own mean, and marked
    assert "1 †" in rows
    assert _value(rows["1 †"][-2]) == pytest.approx(np.mean(np.abs(E_II[1])), abs=0.005)

    (s,) = [s for s in layout.summary_table(records) if s["table"] == "II"]
    assert s["mean_abs_error_pct"] == pytest.approx(a.mean(), rel=1e-12)
    assert s["sd_abs_error_pct"] == pytest.approx(a.std(), rel=1e-12)
    assert s["max_abs_error_pct"] == pytest.approx(a.max(), rel=1e-12)
    assert (s["n"], s["n_na"], s["n_excluded"]) == (a.size, 1, 5)
    assert s["paper_mean_abs_error_pct"] == 3.66  # the paper's Table II average, as published
    assert "3.66" in markdown.summary_markdown(layout.summary_table(records))


def test_na_cell_prints_na_with_its_numbered_reason(records):
    md = markdown.table_markdown(records, "II", MODEL)
    assert "N.A.[1]" in _md_rows(md)["2"][5]
    assert f"1. {REASON}" in md
    assert "† excluded from averages, as in the paper." in md
    tex = latex.table_latex(records, "II", MODEL)
    assert r"N.A.$^{1}$" in tex and REASON in tex


def test_paper_value_is_joined_for_a_known_case(records, tmp_path):
    (rec,) = [r for r in records if r.table == "II" and r.node == 2 and r.case == "2"]
    assert paper.paper_error(rec) == -2.0  # paper Table II, 2nd node, 2 mm
    assert "-1.0 (-2)" in _md_rows(markdown.table_markdown(records, "II", MODEL))["2"][1]
    # a study reuses Table II's cases: no paper value unless mapped to Table II
    assert np.isnan(paper.paper_error(dataclasses.replace(rec, table="mesh")))
    assert paper.paper_error(dataclasses.replace(rec, table="mesh"), {"mesh": "II"}) == -2.0

    path = rec_io.write_records_csv(records, tmp_path / "errors.csv")
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(records)
    assert {f.name for f in dataclasses.fields(ErrorRecord)} | {"paper_error_pct"} == set(rows[0])
    hit = [r for r in rows if (r["table"], r["node"], r["case"]) == ("II", "2", "2")]
    assert float(hit[0]["paper_error_pct"]) == -2.0
    na = [r for r in rows if (r["table"], r["node"], r["case"]) == ("II", "2", "10")]
    assert na[0]["error_pct"] == "" and na[0]["reason"] == REASON  # NaN is an empty field


def _unescaped(tex: str, ch: str) -> int:
    return len(re.findall(r"(?<!\\)" + re.escape(ch), tex))


def _span(line: str) -> int:
    """Columns spanned by one tabular line: cells plus the extra width of \\multicolumn cells."""
    cells = re.split(r"(?<!\\)&", line)
    return len(cells) + sum(int(n) - 1 for n in re.findall(r"\\multicolumn\{(\d+)\}", line))


@pytest.mark.parametrize("table", ["II", "III"])
def test_latex_is_structurally_sound(records, table):
    tex = latex.table_latex(records, table, MODEL)
    assert _unescaped(tex, "{") == _unescaped(tex, "}")
    assert _unescaped(tex, "$") % 2 == 0
    for env in ("table", "tabular"):
        assert tex.count(rf"\begin{{{env}}}") == tex.count(rf"\end{{{env}}}") == 1
    i_top, i_mid, i_bot = tex.index(r"\toprule"), tex.index(r"\midrule"), tex.index(r"\bottomrule")
    assert i_top < i_mid < i_bot
    assert r"dense\_mu\&0.7" in tex  # the model name escaped

    spec = re.search(r"\\begin\{tabular\}\{([lcr]+)\}", tex).group(1)
    body = tex[tex.index(r"\toprule"):tex.index(r"\bottomrule")]
    lines = [ln for ln in body.splitlines() if ln.rstrip().endswith(r"\\")]
    n_rows = {"II": 3, "III": 1}[table]
    assert len(lines) >= n_rows + 2  # group title, header, rows, column means
    for ln in lines:
        assert _span(ln) == len(spec), ln


def test_markdown_lines_have_equal_cell_counts(records):
    md = markdown.table_markdown(records, "III", MODEL)
    lines = [ln for ln in md.splitlines() if ln.startswith("|")]
    counts = {len(re.split(r"(?<!\\)\|", ln)) for ln in lines}
    assert len(counts) == 1
    # one sub-column per loaded node: 2 columns x 2 nodes + Nodes + mean + SD
    assert counts.pop() - 2 == 1 + 2 * 2 + 2


def test_unknown_selection_is_a_clear_error(records):
    with pytest.raises(ValueError, match="no records"):
        markdown.table_markdown(records, "II", "no-such-model")


def _is_png(path) -> bool:
    data = path.read_bytes()
    return len(data) > 1000 and data[:8] == b"\x89PNG\r\n\x1a\n"


def test_figures_are_written(records, tmp_path):
    figures.plot_error_lines(records, tmp_path / "lines.png", table="II")
    two = records + [dataclasses.replace(r, model="other", model_short="o") for r in records]
    figures.plot_error_lines(two, tmp_path / "panels.png", table="II")

    from corot import from_design
    from geometry import FinRayDesign

    model = from_design(FinRayDesign(), mesh="sparse")
    u = np.zeros(3 * len(model.X))
    u[0::3] = 1e-3 * model.X[:, 1] / model.X[:, 1].max()  # a bending-like sway, 1 mm at the tip
    # a reference "mesh": a triangulated strip around the front beam
    xs, ys = np.meshgrid(np.linspace(-1e-3, 1e-3, 3), np.linspace(model.X[:, 1].min(), model.X[:, 1].max(), 8))
    pts = np.column_stack([xs.ravel(), ys.ravel()])
    idx = np.arange(pts.shape[0]).reshape(xs.shape)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    tris = np.concatenate([np.column_stack([a, b, d]), np.column_stack([a, d, c])])
    disp = np.column_stack([1e-3 * pts[:, 1] / pts[:, 1].max(), np.zeros(len(pts))])
    figures.plot_deformed_overlay(model, u, pts, tris, disp, tmp_path / "overlay.png", labels=[5], forces=[0.4])
    for name in ("lines.png", "panels.png", "overlay.png"):
        assert _is_png(tmp_path / name), name


def test_report_links_every_table_and_figure(records, tmp_path):
    (tmp_path / "tables").mkdir()
    (tmp_path / "tables" / "table_II.md").write_text(markdown.table_markdown(records, "II", MODEL))
    (tmp_path / "tables" / "table_II.tex").write_text(latex.table_latex(records, "II", MODEL))
    figures.plot_error_lines(records, tmp_path / "error lines.png", table="II")
    sections = [("Design", "Paper Table I."), ("Reference", "P2 triangles, neo-Hookean, plane stress.")]
    text = report.write_report(tmp_path, sections).read_text()
    assert text.index("## Design") < text.index("## Reference")
    assert "(tables/table_II.md)" in text and "(tables/table_II.tex)" in text
    assert "![error lines.png](error%20lines.png)" in text
    assert str(tmp_path) not in text  # links are relative


def test_records_round_trip_through_json_and_are_frozen(records, tmp_path):
    path = rec_io.write_records_json(records, tmp_path / "errors.json")
    back = rec_io.read_records_json(path)
    assert len(back) == len(records)
    for a, b in zip(records, back):
        for f in dataclasses.fields(ErrorRecord):
            va, vb = getattr(a, f.name), getattr(b, f.name)
            assert (np.isnan(va) and np.isnan(vb)) if isinstance(va, float) and np.isnan(va) else va == vb, f.name
    with pytest.raises(dataclasses.FrozenInstanceError):
        records[0].error_pct = 0.0


def test_output_names_are_short_and_stable():
    assert report.output_name("II", report.MAIN, "exact") == "table_II"
    assert report.output_name("III", report.MAIN, "paper") == "table_III_paper_method"
    assert report.output_name("II", "paper_mu", "exact") == "table_II_paper_mu"


def test_outputs_are_written_and_listed_in_the_report(records, tmp_path):
    main = [dataclasses.replace(r, model_short=report.MAIN) for r in records]
    run = report.RunSummary(setup="- design: test", calibration="")
    text = report.write_outputs(tmp_path, main, run).read_text()
    for name in ("table_II.md", "table_II.tex", "table_III.md", "errors.csv", "errors.json", "summary.json"):
        assert (tmp_path / name).exists(), name
        assert f"`{name}`" in text or f"({name})" in text, name


def test_gates_read_the_records(records):
    from validation.gates import check_gates

    th = {"table_mean_abs_error_max_pct": {"II": 5.0}, "require_all_converged": True, "exact_reach_max_m": 1e-9}
    gates = {g.name: g for g in check_gates(records, MODEL, thresholds=th, tables=("II",))}
    # node 2 at 10 mm is N.A. with a reason: one case that did not converge, named in the detail
    conv = gates["cases that did not converge"]
    assert conv.value == 1 and not conv.passed and "II 2 @ 10 mm" in conv.detail
    included = np.abs(np.array([E_II[n] for n in E_II if n not in EXCLUDED_II]).ravel())
    mean = gates["Table II mean |e| [%]"]
    assert mean.value == pytest.approx(np.nanmean(included), rel=1e-12)
    assert not mean.passed  # 9 of 10 entries: the gate asks for all of them


def test_summary_of_a_user_table_is_strict_json(records, tmp_path):
    # a table of a user's case file has no published average: N.A. in the report, null in summary.json
    # (RFC 8259 has no NaN; Python's json would write one and other readers reject the file)
    user = [dataclasses.replace(r, table="user", model_short=report.MAIN) for r in records]
    report.write_outputs(tmp_path, user, report.RunSummary(setup="- design: test", calibration=""))
    for name in ("errors.json", "summary.json"):
        data = json.loads((tmp_path / name).read_text(), parse_constant=lambda c: pytest.fail(f"{c} in {name}"))
    assert data and all(row["paper_mean_abs_error_pct"] is None for row in data)
