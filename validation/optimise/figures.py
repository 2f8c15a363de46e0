"""The optimisation's figures: the Pareto front with the Table I finger, and deformed shapes at the stroke.

matplotlib is imported inside each function (``validation.report.figures.pyplot``, Agg backend).
"""

from __future__ import annotations

import numpy as np

from validation.optimise.grip import GRIP_MODELS, object_pose
from validation.report.figures import draw_frame, pyplot
from geometry.outputs import save_figure

__all__ = ["plot_front", "plot_shapes", "UNITS"]

#: How each objective is shown: (label, factor from SI).
UNITS = {"grip": ("grip force [N]", 1.0), "sensing": ("sensing bound σ_F [mN]", 1e3),
         "sensing-paper": ("paper's way σ_F [mN]", 1e3), "strain": ("peak strain [-]", 1.0),
         "volume": ("volume [cm³]", 1e6)}


def plot_front(run, checks, path) -> None:
    """Every feasible design evaluated (grey), the front, the reported designs (red where flagged) and the
    Table I finger (star), in the first two objectives."""
    names = run.question.objectives
    a, b = names[0], names[1] if len(names) > 1 else names[0]
    (la, fa), (lb, fb) = UNITS[a], UNITS[b]
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.8))

    def xy(evs):
        pts = [(e.value(a), e.value(b)) for e in evs if e.ok and e.value(a) is not None and e.value(b) is not None]
        return np.array(pts, float).reshape(-1, 2) * [fa, fb]

    feasible = [e for e in run.evaluations if e.ok and e.strain is not None
                and e.strain <= run.question.strain_limit and not e.snapped]
    p = xy(feasible)
    ax.scatter(p[:, 0], p[:, 1], s=4, c="0.8", label=f"feasible designs evaluated ({len(p)})", rasterized=True)
    f = xy([run.evaluations[i] for i in run.front])
    order = np.argsort(f[:, 0])
    ax.plot(f[order, 0], f[order, 1], "-", c="C0", lw=1, label=f"front ({len(f)} designs)")
    flagged = {c.label for c in checks if c.flagged}
    for n, i in enumerate(run.reported, start=1):
        q = xy([run.evaluations[i]])[0]
        bad = f"D{n:02d}" in flagged
        ax.plot(*q, "x" if bad else "o", c="C3" if bad else "C0", ms=7, mfc="none")
        ax.annotate(f"D{n:02d}", q, textcoords="offset points", xytext=(4, 4), fontsize=7)
    if run.base.ok:
        q = xy([run.base])[0]
        ax.plot(*q, "*", c="C1", ms=14, label="Table I finger")
    ax.plot([], [], "o", c="C0", mfc="none", label="reported, within 2 % of the reference")
    ax.plot([], [], "x", c="C3", label="reported, flagged (> 2 % or unchecked)")
    ax.set_xlabel(la)
    ax.set_ylabel(lb)
    ax.set_title(f"{run.question.task.label()}", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, dpi=130)
    plt.close(fig)


def plot_shapes(items, question, spec, path) -> None:
    """Deformed shapes of the beam model holding the object at the stroke, one panel per (label, design)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, len(items), figsize=(4 * len(items), 5.5), squeeze=False)
    for ax, (label, design) in zip(axes[0], items):
        model = spec.build(design)
        task = question.task
        grip = GRIP_MODELS[question.grip]().solve(model, design, task)
        draw_frame(ax, model, None, colors="0.75", linewidths=1.0)
        if grip.converged:
            draw_frame(ax, model, grip.u, colors="C0", linewidths=1.6)
            pose, obstacle = object_pose(task, float(model.X[model.contact_nodes][0, 0]))
            out = pose.to_space(obstacle.outline()) * 1e3
            ax.fill(out[:, 0], out[:, 1], color="C1", alpha=0.3, lw=0)
            ax.set_title(f"{label}: {grip.force_N:.3g} N, nodes {list(grip.nodes)}", fontsize=9)
        else:
            ax.set_title(f"{label}: {grip.message[:60]}", fontsize=8)
        ax.set_aspect("equal")
        ax.set_xlim(-35, design.width * 1e3 + 5)
        ax.set_ylim(-5, design.height * 1e3 + 5)
        ax.set_xlabel("x [mm]")
    axes[0][0].set_ylabel("y [mm]")
    fig.tight_layout()
    save_figure(fig, path, dpi=130)
    plt.close(fig)
