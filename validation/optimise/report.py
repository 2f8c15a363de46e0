"""``report.md`` of an optimisation: the question, the run, the front beside its continuum checks, the gains."""

from __future__ import annotations

from validation.optimise.checks import FLAG_PCT, GRIP_FRACTIONS, SINGLE_FRACTIONS
from validation.optimise.figures import UNITS
from validation.optimise.grip import GRIP_MODELS
from validation.optimise.problem import OBJECTIVES

__all__ = ["report_text"]


def _f(v, d=4, f=1.0) -> str:
    return "—" if v is None else f"{v * f:.{d}g}"


def _gain_lines(summary) -> list:
    lines = []
    for key, v in summary["gains"].items():
        if key == "reason" or "index" not in v:
            lines.append(f"- {key}: {v.get('reason', v) if isinstance(v, dict) else v}")
            continue
        a, b = key.split("_at_equal_")
        fa = UNITS[a][1]
        agrees = v.get("reference_agrees")
        ref = "" if v.get("grip_reference_N") is None else (
            f"; the reference's grip force {v['grip_reference_N']:.4g} N against the Table I finger's "
            f"{v['grip_reference_table_I_N']:.4g} N: " + ("the reference agrees" if agrees else
                                                         "**the reference disagrees**"))
        lines.append(f"- {a} at equal (or better) {b}: {v['id']} {_f(v['design'], f=fa)} against the Table I "
                     f"finger's {_f(v['table_I'], f=fa)} {UNITS[a][0].split('[')[-1].rstrip(']')} "
                     f"(ratio {_f(v['ratio'], 3)}), {b} {_f(v['other'], f=UNITS[b][1])} against "
                     f"{_f(v['other_table_I'], f=UNITS[b][1])}{ref}")
    return lines


def _check_lines(summary) -> list:
    lines = ["| design | row | nodes | pushes [mm] | ΣF error [%] | largest node error [%] |", "|---|---|---|---|---|---|"]
    for c in summary["checks"]:
        for r in c["rows"]:
            pushes = "; ".join("/".join(f"{d * 1e3:.3g}" for d in col) for col in r["columns_m"])
            te = ", ".join(_f(v, 3) for v in r["total_error_pct"])
            ne = ", ".join(_f(v, 3) for v in r["node_error_pct"])
            lines.append(f"| {c['label']} | {r['group']} | {'+'.join(map(str, r['nodes']))} | {pushes} | {te} | {ne} |")
    return lines


def report_text(run, summary, table: str) -> str:
    q = run.question
    flagged = summary["flagged"]
    s_per = summary["s_per_evaluation"]
    load = summary["load_average"]
    mesh = "quick" if summary["quick_reference_mesh"] else "default"
    parts = [
        "# Design optimisation on the beam model", "",
        f"Question: {q.task.label()}; objectives " + ", ".join(f"**{o}** ({OBJECTIVES[o]})" for o in q.objectives)
        + f"; constraints: peak strain ≤ {q.strain_limit:g}" + (", no snap within the stroke" if q.no_snap else "")
        + ", a valid finger. Sensing budget: "
        f"{q.n_markers} markers of σ = {q.sigma_m * 1e3:g} mm (candidates every {q.marker_spacing_m * 1e3:g} mm).",
        "",
        "Box (the validated design family's ranges; SI): " + ", ".join(
            f"{v.name} {v.lower:g}–{v.upper:g}" for v in run.box.variables) + ".",
        "",
        f"Grip model: {GRIP_MODELS[q.grip]().name} (`validation/optimise/grip.py`).",
        "",
        "## Run", "",
        f"NSGA-II (pymoo), population {summary['population']}, seed {summary['seed']}, {summary['generations']} "
        f"generations, {summary['evaluations']} evaluations ({summary['computed']} computed, {summary['cached']} "
        f"from the cache) in {summary['wall_s']:.1f} s wall; "
        + (f"{s_per * 1e3:.1f} ms wall and {summary['cpu_s_per_evaluation'] * 1e3:.1f} ms CPU per computed "
           "evaluation (in its worker)" if s_per else "all cached")
        + (f"; load average {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f} (1, 5, 15 min) at the end" if load else "")
        + f". Front: {summary['front_size']} non-dominated feasible designs; {len(run.reported)} reported.",
        "",
        "![Pareto front](pareto_front.png)", "",
        "## The reported designs, each beside its continuum check", "",
        f"Each design is re-solved by the continuum reference ({mesh} mesh, pads) at its grip's contact nodes "
        f"pushed to {', '.join(f'{f:g}' for f in GRIP_FRACTIONS)} of their pushes at the stroke and at its middle "
        f"node alone at {', '.join(f'{f:g}' for f in SINGLE_FRACTIONS)} of its width; "
        f"'max err' is the beam model's largest |error| over these cells; above {FLAG_PCT:g} % the design is "
        "flagged. Lengths in mm, α in rad. Design files: `designs/`.", "",
        table, "",
        "Flagged: " + (", ".join(flagged) if flagged else "none") + ".", "",
        "### The check cells", "",
        *_check_lines(summary), "",
        "## Gain over the Table I finger", "",
        *_gain_lines(summary), "",
        "The sensing bounds are the beam model's (its sensitivity at the grip); the reference checks the forces "
        "that the bounds are computed at, not the bounds themselves.", "",
        "## Three designs at the stroke", "",
        f"{', '.join(summary['shapes'])} (the best in the first objective, in the last, and the knee):", "",
        "![deformed shapes](shapes.png)", "",
    ]
    return "\n".join(parts)
