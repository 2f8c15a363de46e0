"""Figures of the marker study: the finger with markers and contacts, errors against noise.

matplotlib is imported inside each function (Agg backend), never at module import.
"""

from __future__ import annotations

import numpy as np

from corot.estimate import MarkerEstimator
from corot.spec import Finger
from geometry.outputs import save_figure
from reference_fem.assembly import discretise
from validation.report.marker_targets import select, summarise
from validation.studies.marker_layouts import front_markers, sample_field

__all__ = ["plot_marker_case", "plot_error_vs_noise"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_marker_case(mesh, model, design, cases, sol, path, n_markers: int = 12, sigma: float = 0.05e-3,
                     seed: int = 1) -> None:
    """The deformed reference at the last waypoint of a single and of a pair case, markers, true and estimated contacts."""
    from matplotlib.tri import Triangulation


    plt = _pyplot()
    picks = [c for c in cases if len(c.heights_m) == 1][len([c for c in cases if len(c.heights_m) == 1]) // 2:][:1]
    picks += [c for c in cases if len(c.heights_m) == 2][:1]
    fig, axes = plt.subplots(1, len(picks), figsize=(4.2 * len(picks), 6.5), squeeze=False)
    rng = np.random.default_rng(seed)
    vd = discretise(mesh).basis.nodal_dofs[0]
    ms = front_markers(design, n_markers, sigma)
    X = ms.material_points(design)
    for ax, c in zip(axes[0], picks):
        s = sol[c.name]
        reached = np.flatnonzero(np.all(np.isfinite(s["forces"]), axis=1))
        if not len(reached):
            ax.set_title(f"{c.name}: not reached")
            continue
        j = int(reached[-1])
        u = s["u"][j]
        vert = np.column_stack([u[2 * vd], u[2 * vd + 1]])
        P = (mesh.points + vert) * 1e3
        ax.triplot(Triangulation(mesh.points[:, 0] * 1e3, mesh.points[:, 1] * 1e3, mesh.triangles), color="0.88",
                   lw=0.15)
        ax.triplot(Triangulation(P[:, 0], P[:, 1], mesh.triangles), color="0.55", lw=0.15)
        obs = sample_field(mesh, u, X) + rng.normal(0, sigma, X.shape)
        est = MarkerEstimator(Finger.of(model), ms).update(obs)
        pos = (X + obs) * 1e3
        ax.plot(pos[:, 0], pos[:, 1], "o", ms=4, mfc="none", color="C0", label=f"{n_markers} markers (σ = "
                f"{sigma * 1e3:g} mm)")
        x_face = mesh.x_face * 1e3
        for k, (y, f) in enumerate(zip(c.heights_m, s["forces"][j])):
            ax.annotate("", xy=(x_face + s["disp"][j][k] * 1e3, y * 1e3), xytext=(x_face - 10, y * 1e3),
                        arrowprops=dict(arrowstyle="->", color="k", lw=1.6))
            ax.text(x_face - 10.5, y * 1e3 + 1.5, f"true {f:.3f} N\n@ {y * 1e3:.1f} mm", fontsize=7, ha="left")
        if est.ok:
            for f, sf, y, sy in zip(est.forces_N, est.force_sigma_N, est.heights_m, est.height_sigma_m):
                ax.errorbar([x_face - 4], [y * 1e3], yerr=[sy * 1e3], fmt="s", color="C3", ms=4, capsize=3)
                ax.text(x_face - 3, y * 1e3 - 4.5, f"est. {f:.3f}±{sf:.3f} N\n@ {y * 1e3:.2f}±{sy * 1e3:.2f} mm",
                        fontsize=7, color="C3")
        ax.set_title(f"{c.name}, push {np.max(s['disp'][j]) * 1e3:.3g} mm\n" +
                     (est.message.split(':')[0] if est.ok else est.status), fontsize=8)
        ax.set_aspect("equal")
        ax.set_xlim(-14, design.width * 1e3 + 2)
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, dpi=130)
    plt.close(fig)


def plot_error_vs_noise(results, sigmas, keys, path) -> None:
    """RMS force error [%] and height error [mm] against σ, one line per layout (layout, n markers) and contact
    count."""

    plt = _pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.8))
    for ci, (layout, n) in enumerate(keys):
        for pairs, style in ((1, "-o"), (2, "--s")):
            m = [summarise(select(results, (layout, n), s, pairs)) for s in sigmas]
            ok = [i for i, x in enumerate(m) if "f_rms" in x]
            if not ok:
                continue
            sx = [sigmas[i] * 1e3 for i in ok]
            lab = f"{layout} {n}, {'one contact' if pairs == 1 else 'two contacts'}"
            a1.plot(sx, [100 * m[i]["f_rms"] for i in ok], style, color=f"C{ci}", label=lab)
            a2.plot(sx, [m[i]["y_rms"] * 1e3 for i in ok], style, color=f"C{ci}", label=lab)
    for a, lab in ((a1, "force error, RMS [%]"), (a2, "height error, RMS [mm]")):
        from matplotlib.ticker import ScalarFormatter

        a.set_xscale("log")
        a.set_yscale("log")
        a.set_xticks([s * 1e3 for s in sigmas])
        a.xaxis.set_major_formatter(ScalarFormatter())
        a.xaxis.set_minor_formatter(plt.NullFormatter())
        a.set_xlabel("marker noise σ [mm]")
        a.set_ylabel(lab)
        a.grid(True, which="both", alpha=0.3)
    a1.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, dpi=130)
    plt.close(fig)
