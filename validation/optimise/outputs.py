"""What ``finray optimise --out DIR`` writes, and the run that makes it.

:func:`run_and_report` optimises (:func:`validation.optimise.study.optimise`), adds the designs of the
gains over the Table I finger to the reported ones, checks every reported design and the Table I finger
against the continuum reference (:func:`validation.optimise.checks.check_designs`), and writes:

* ``pareto_front.png``: the front with the Table I finger marked, the flagged designs crossed;
* ``front.md`` / ``front.csv``: the table of reported designs (variables, objectives, the beam model's largest
  error at its check cells, the reference's grip force, the flag);
* ``designs/Dnn.json`` (and ``designs/table_I.json``): each design as a design file (``FinRayDesign.load``);
* ``shapes.png``: the deformed shapes of three designs (the best in each objective and the knee);
* ``report.md`` (everything with the run's figures) and ``front.json`` (strict JSON, null with a reason).
"""

from __future__ import annotations

import csv
import logging
import os
from pathlib import Path

import numpy as np

from geometry import FinRayDesign
from validation.optimise.checks import FLAG_PCT, check_designs
from validation.optimise.figures import UNITS, plot_front, plot_shapes
from validation.optimise.objectives import objective_vector
from validation.optimise.report import report_text
from validation.optimise.study import gains, optimise
from geometry.outputs import open_text, write_json, write_text

__all__ = ["run_and_report", "chosen_three", "design_label"]

log = logging.getLogger(__name__)


def design_label(n: int) -> str:
    return f"D{n:02d}"


def chosen_three(run) -> list:
    """Positions in ``run.reported`` of the best in the first objective, the best in the second and the knee
    (the nearest to the ideal point in objectives scaled to the front's range), distinct."""
    F = np.array([objective_vector(run.evaluations[i], run.question.objectives) for i in run.reported])
    if len(F) == 0:
        return []
    span = np.ptp(F, axis=0)
    Z = (F - F.min(axis=0)) / np.where(span > 0, span, 1.0)
    picks = [int(np.argmin(F[:, 0])), int(np.argmin(F[:, -1])), int(np.argmin(np.linalg.norm(Z, axis=1)))]
    out = []
    for p in picks + list(range(len(F))):
        if p not in out:
            out.append(p)
    return out[:3]


def _fmt(v, f=1.0, d=4) -> str:
    return "—" if v is None else f"{v * f:.{d}g}"


def _row(label, ev, chk, question, names) -> dict:
    d = {"id": label, **{k: v for k, v in zip(names, ev.x)}}
    for name in question.objectives:
        d[name] = ev.value(name)
    d.update({"strain": ev.strain, "contact_nodes": "+".join(map(str, ev.nodes)),
              "check_max_error_pct": chk.max_abs_pct if chk else None,
              "grip_beam_N": chk.grip_beam_N if chk else None, "grip_reference_N": chk.grip_ref_N if chk else None,
              "flagged": chk.flagged if chk else True,
              "flag_reason": ("; ".join(chk.reasons) or (f"error > {FLAG_PCT:g} %" if chk.flagged else ""))
              if chk else "not checked"})
    return d


def _table_md(rows, question) -> str:
    head = ["id", "h_f", "h_b", "h_c", "n", "α", "R", "W", "H", "b"] + [UNITS[o][0] for o in question.objectives] + \
        ["strain", "nodes", "max err %", "F_ref grip [N]", "flag"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    mm = {"h_front", "h_back", "h_cross", "R_node", "width", "height", "b"}
    for r in rows:
        vals = []
        for k in ("h_front", "h_back", "h_cross", "n_crossbeams", "alpha", "R_node", "width", "height", "b"):
            v = r.get(k)
            vals.append("—" if v is None else f"{v * 1e3:.3g}" if k in mm else f"{v:.3g}")
        obj = [_fmt(r[o], UNITS[o][1]) for o in question.objectives]
        flag = "**FLAG** " + r["flag_reason"] if r["flagged"] else ""
        lines.append("| " + " | ".join([r["id"]] + vals + obj + [_fmt(r["strain"], 1, 3), r["contact_nodes"],
                                                                 _fmt(r["check_max_error_pct"], 1, 3),
                                                                 _fmt(r["grip_reference_N"]), flag]) + " |")
    return "\n".join(lines)


def run_and_report(question, box, spec, out: Path, quick: bool, pop_size: int, n_eval: int, seed: int,
                   n_jobs: int, scheduler, cache_dir, progress: bool, n_report: int, grip_only: bool = False) -> dict:
    """Optimise, check, write ``out`` (module docstring); the summary (as written to ``front.json``). ``quick``:
    the quick reference mesh; ``grip_only``: the grip row alone at each check."""
    run = optimise(question, box, spec, pop_size, n_eval, seed, n_jobs, scheduler, cache_dir, progress, n_report)
    g = gains(run)
    reported = list(run.reported)
    for v in g.values():
        if isinstance(v, dict) and "index" in v and v["index"] not in reported:
            reported.append(v["index"])
    reported.sort(key=lambda i: objective_vector(run.evaluations[i], question.objectives)[0])
    run = type(run)(**{**run.__dict__, "reported": tuple(reported)})
    full = [box.design(box.snap_to_grid(run.evaluations[i].x)) for i in reported]
    items = [(design_label(n), d, run.evaluations[i]) for n, (i, d) in enumerate(zip(reported, full), start=1)]
    items.append(("table_I", FinRayDesign(), run.base))
    checks = check_designs(items, spec, quick, n_jobs, scheduler, cache_dir, progress, grip_only)
    return _write(run, items, checks, g, spec, out, quick)


def _write(run, items, checks, g, spec, out: Path, quick: bool) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    (out / "designs").mkdir(exist_ok=True)
    rows = []
    for (label, design, ev), chk in zip(items, checks):
        design.save(out / "designs" / f"{label}.json")
        rows.append(_row(label, ev, chk, run.question, run.box.names))
    with open_text(out / "front.csv", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    table = _table_md(rows, run.question)
    write_text(out / "front.md", table + "\n")
    plot_front(run, checks, out / "pareto_front.png")
    three = [items[p] for p in chosen_three(run)]
    plot_shapes([(lab, d) for lab, d, _ in three], run.question, spec, out / "shapes.png")
    by_label = {c.label: c for c in checks}
    summary = _summary(run, rows, checks, g, by_label, [lab for lab, _, _ in three], quick)
    write_json(out / "front.json", summary, indent=1)
    write_text(out / "report.md", report_text(run, summary, table))
    return summary


def _verified(g, by_label, labels_of) -> dict:
    """Each gain with the reference's grip force of the claimed design beside the Table I finger's."""
    base = by_label.get("table_I")
    out = {}
    for key, v in g.items():
        if not isinstance(v, dict) or "index" not in v:
            out[key] = v
            continue
        chk = by_label.get(labels_of.get(v["index"]))
        ref_d, ref_b = (chk.grip_ref_N if chk else None), (base.grip_ref_N if base else None)
        out[key] = {**v, "id": labels_of.get(v["index"]), "grip_reference_N": ref_d,
                    "grip_reference_table_I_N": ref_b, "reference_agrees": None}
        if ref_d is not None and ref_b is not None and v.get("grip_N") is not None:
            # the claim in the reference: the reference orders the two grip forces as the beam model does
            model_says = v["grip_N"] >= v["grip_table_I_N"]
            out[key]["reference_agrees"] = bool((ref_d >= ref_b) == model_says)
        elif v.get("grip_N") is None:
            out[key]["reference_agrees_reason"] = "grip is not an objective: the reference checks the forces only"
    return out


def _summary(run, rows, checks, g, by_label, three, quick) -> dict:
    labels_of = {i: design_label(n) for n, i in enumerate(run.reported, start=1)}
    n_eval = len(run.evaluations)
    return {
        "question": run.question.to_json(), "box": run.box.to_json(), "quick_reference_mesh": quick,
        "population": run.pop_size, "seed": run.seed, "generations": run.n_gen, "evaluations": n_eval,
        "computed": run.n_computed, "cached": run.n_cached, "wall_s": run.wall_s,
        "evaluation_wall_s": run.compute_s, "evaluation_cpu_s": run.cpu_s,
        "s_per_evaluation": run.compute_s / run.n_computed if run.n_computed else None,
        "cpu_s_per_evaluation": run.cpu_s / run.n_computed if run.n_computed else None, "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "front_size": len(run.front), "reported": rows, "checks": [c.to_json() for c in checks],
        "flagged": [c.label for c in checks if c.flagged], "gains": _verified(g, by_label, labels_of),
        "shapes": three, "table_I": run.base.to_json(),
    }
