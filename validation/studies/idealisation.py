"""The 2D idealisation measured against the 3D reference.

Each spot case pushes one pad through displacement waypoints and compares
the pad force of the 3D solid (``reference_fem.solid3d``: the same finger
extruded over its half depth, neo-Hookean, pads spanning the depth) with
the 2D reference in plane stress and in plane strain on the same in-plane
mesh, so that the in-plane discretisation error largely cancels in the
ratio F_3D / F_2D. A 2D model "plane stress with E·s" (or plane strain
with E·s) gives exactly s times the forces (the neo-Hookean law is
homogeneous of degree one in E at fixed ν), so the best single factor s over
the cases, and what error it leaves, is read from the same ratios.

Every solve is a reference job (:func:`spot_job`) run by the runner and cached
under ``OUT/cache`` in the one reference cache (``validation.run.cache``: its key
holds the design, node, waypoints, model, mesh and the code), so an interrupted
study resumes.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from geometry import FinRayDesign
from geometry.outputs import save_figure, write_text
from reference_fem.solid3d.solver import DEFAULT_MAX_ITER as SOLID_MAX_ITER
from reference_fem.solid3d.solver import DEFAULT_RTOL as SOLID_RTOL
from reference_fem.solver import DEFAULT_MAX_ITER, DEFAULT_RTOL
from validation.run.executor import Runner
from validation.run.jobs import ReferenceJob

log = logging.getLogger(__name__)


DESIGNS = {
    "default": FinRayDesign(),
    "thick walls (1.5 mm)": FinRayDesign(h_front=1.5e-3, h_back=1.5e-3, h_cross=1.5e-3),
    "narrow (b = 5 mm)": FinRayDesign(b=5e-3),
}


KINDS = ("stress", "strain", "3d")


@dataclass(frozen=True)
class MeshSpec:
    """In-plane element size [m] (shared by 2D and 3D) and the 3D layers over b/2."""

    size: float = 0.5e-3
    n_layer: int = 2
    grading: float = 3.0


@dataclass(frozen=True)
class Spot:
    """One pad pushed through displacement waypoints [m]."""

    design: str
    node: int
    disps_m: tuple


@dataclass(frozen=True)
class SpotForces:
    """Pad forces [N] per waypoint of one spot case for one model (NaN where not reached)."""

    spot: Spot
    kind: str
    forces_N: np.ndarray
    converged: bool
    message: str
    wall_time_s: float
    n_dof: int


def spot_job(spot: Spot, kind: str, mesh: MeshSpec, design: FinRayDesign | None = None) -> ReferenceJob:
    """The reference job of one spot case and model ("stress", "strain" or "3d"): a displacement path of the
    2D reference or of the 3D solid on the same in-plane mesh, each with its solver's default settings."""
    design = DESIGNS[spot.design] if design is None else design
    common = dict(design=design.to_dict(), quick=False, mesh_size=mesh.size, nodes=(spot.node,), loading="disp",
                  path=tuple((d,) for d in spot.disps_m), contact="pad")
    if kind == "3d":
        return ReferenceJob(**common, layers=mesh.n_layer, grading=mesh.grading, rtol=SOLID_RTOL,
                            max_iter=SOLID_MAX_ITER, max_cutbacks=6)
    return ReferenceJob(**common, plane=kind, rtol=DEFAULT_RTOL, max_iter=DEFAULT_MAX_ITER, max_cutbacks=12,
                        max_substeps=200)


def solve_spots(cases, mesh: MeshSpec, cache_dir: Path | None = None, n_jobs: int = 1) -> dict:
    """``{(spot, kind): SpotForces}`` of ``cases`` [(spot, kind, design or None)], run by the runner (cached
    in ``cache_dir``, the one reference cache, ``validation.run.cache.DiskCache``)."""
    cases = list(cases)
    jobs = [spot_job(spot, kind, mesh, design) for spot, kind, design in cases]
    outcomes = Runner(n_jobs, cache_dir=cache_dir, progress=False).run(jobs, desc="idealisation")
    out = {}
    for (spot, kind, _), o in zip(cases, outcomes):
        out[spot, kind] = SpotForces(spot, kind, np.asarray(o.forces_N, float)[:, 0].copy(), bool(o.converged),
                                     o.message, float(o.wall_time_s), int(o.n_dof))
        log.info("%s node %d %s: %s (%.0f s)", spot.design, spot.node, kind, out[spot, kind].forces_N,
                 o.wall_time_s)
    return out


def solve_spot(spot: Spot, kind: str, mesh: MeshSpec, cache_dir: Path | None = None,
               design: FinRayDesign | None = None) -> SpotForces:
    """One spot case with one model ("stress", "strain" or "3d"), from the cache if there (:func:`solve_spots`)."""
    return solve_spots([(spot, kind, design)], mesh, cache_dir)[spot, kind]


def _ratios(results: dict, spots) -> tuple[np.ndarray, np.ndarray]:
    """F_3D / F_plane-stress and F_3D / F_plane-strain, each (n_spot, n_way) (NaN where a solve failed)."""
    rs = np.array([results[s, "3d"].forces_N / results[s, "stress"].forces_N for s in spots])
    re = np.array([results[s, "3d"].forces_N / results[s, "strain"].forces_N for s in spots])
    return rs, re


def best_factor(ratios: np.ndarray) -> tuple[float, float]:
    """The modulus factor s minimising the rms of log(ratio / s), and the largest 2D force error it leaves.

    ``ratios`` are F_3D / F_2D; the 2D model with E·s then errs by s·F_2D / F_3D − 1 = s / ratio − 1.
    """
    r = ratios[np.isfinite(ratios)]
    s = float(np.exp(np.mean(np.log(r))))
    return s, float(np.max(np.abs(s / r - 1)))


def ratio_table(results: dict, spots, nodes_mean=(2, 3, 4, 5, 6, 7, 8)) -> str:
    """Markdown: per node and waypoint the three forces and the ratios 3D / plane stress, 3D / plane strain."""
    lines = ["| design | node | d [mm] | F 3D [N] | F plane stress [N] | F plane strain [N] | 3D / stress | 3D / strain |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for s in spots:
        f3, fs, fe = (results[s, k].forces_N for k in ("3d", "stress", "strain"))
        for j, d in enumerate(s.disps_m):
            lines.append(f"| {s.design} | {s.node} | {d * 1e3:g} | {f3[j]:.4f} | {fs[j]:.4f} | {fe[j]:.4f} | "
                         f"{f3[j] / fs[j]:.4f} | {f3[j] / fe[j]:.4f} |")
    for s in spots:
        for k in KINDS:
            if not results[s, k].converged:
                lines.append(f"\nNot reached ({s.design}, node {s.node}, {k}): {results[s, k].message}")
    out = ["\n".join(lines), ""]
    for dname in dict.fromkeys(sp.design for sp in spots):
        inner = [sp for sp in spots if sp.design == dname and sp.node in nodes_mean]
        if not inner:
            continue
        for name, r in zip(("plane stress", "plane strain"), _ratios(results, inner)):
            sc, left = best_factor(r)
            out.append(f"- {dname}, 3D / {name} at nodes 2–8: {np.nanmin(r):.3f}–{np.nanmax(r):.3f} (mean |error| "
                       f"of {name} {100 * np.nanmean(np.abs(1 - 1 / r)):.1f} %); {name} with E·{sc:.3f} leaves "
                       f"at most {100 * left:.1f} %")
    return "\n".join(out)


def edge_layer_width(results: dict, spots) -> float:
    """Width δ [m] of the plane-stress edge layer at each free face that best mixes the two 2D answers.

    Model: the depth's interior is held in plane strain and a layer δ at each free face is in plane
    stress, F ≈ (1 − 2δ/b) F_strain + (2δ/b) F_stress; least squares in relative force over ``spots``.
    """
    num = den = 0.0
    for sp in spots:
        design = DESIGNS.get(sp.design)
        f3, fs, fe = (results[sp, k].forces_N for k in ("3d", "stress", "strain"))
        ok = np.isfinite(f3) & np.isfinite(fs) & np.isfinite(fe)
        x, y = ((fe - fs) / f3)[ok], ((fe - f3) / f3)[ok]
        num, den = num + float(x @ y) * design.b / 2, den + float(x @ x)
    return num / den


def edge_layer_table(results: dict, spots, delta: float) -> str:
    """Markdown: the edge-layer mix's force error against 3D per spot and waypoint [%]."""
    lines = ["| design | node | " + " | ".join(f"d{j + 1}" for j in range(3)) + " |", "|---|---:|---:|---:|---:|"]
    worst = 0.0
    for sp in spots:
        b = DESIGNS[sp.design].b
        f3, fs, fe = (results[sp, k].forces_N for k in ("3d", "stress", "strain"))
        phi = min(1.0, 2 * delta / b)  # a finger thinner than two edge layers is all plane stress
        err = 100 * ((1 - phi) * fe + phi * fs - f3) / f3
        worst = max(worst, float(np.nanmax(np.abs(err))))
        lines.append(f"| {sp.design} | {sp.node} | " + " | ".join(f"{e:+.2f} %" for e in err) + " |")
    return "\n".join(lines) + f"\n\nLargest |error|: {worst:.2f} %."


def plot_ratios(results: dict, spots, path) -> None:
    """Figure: F_3D / F_2D against displacement, one line per node, plane stress and plane strain panels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    designs = list(dict.fromkeys(s.design for s in spots))
    fig, axes = plt.subplots(1, len(designs), figsize=(4.6 * len(designs), 4.2), squeeze=False, sharey=True)
    for ax, dname in zip(axes[0], designs):
        ds = [s for s in spots if s.design == dname]
        for s in ds:
            d = np.array(s.disps_m) * 1e3
            f3 = results[s, "3d"].forces_N
            colour = f"C{s.node % 10}"  # one colour per node label in every panel
            ax.plot(d, f3 / results[s, "stress"].forces_N, "o-", color=colour, label=f"node {s.node}")
            ax.plot(d, f3 / results[s, "strain"].forces_N, "s--", color=colour)
        ax.axhline(1.0, color="0.5", lw=0.8)
        ax.set_title(f"{dname}: solid = vs plane stress, dashed = vs plane strain", fontsize=8)
        ax.set_xlabel("pad displacement d [mm]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[0, 0].set_ylabel("F_3D / F_2D")
    fig.tight_layout()
    save_figure(fig, str(path), dpi=130)
    plt.close(fig)


def _default_spots(design: str, nodes=(1, 2, 5, 8, 9)) -> list[Spot]:
    return [Spot(design, k, (2e-3, 6e-3, 8.5e-3) if k == 9 else (2e-3, 6e-3, 10e-3)) for k in nodes]


def mesh_convergence_3d(cache_dir: Path, base: MeshSpec, node: int = 5, disps=(2e-3, 6e-3),
                        layers=(1, 2, 3, 4), sizes=(0.5e-3, 0.4e-3), sizes_2d=(0.25e-3,)) -> str:
    """Markdown: the 3D force against the layers over b/2, F_3D / F_plane-stress against the in-plane
    size, and the 2D force alone on finer in-plane meshes ``sizes_2d``."""
    spot = Spot("default", node, tuple(disps))
    rows = ["| mesh | DOFs | " + " | ".join(f"F 3D @ {d * 1e3:g} mm [N]" for d in disps) + " | time [s] |",
            "|---|---:|" + "---:|" * len(disps) + "---:|"]
    finest = solve_spot(spot, "3d", dataclasses.replace(base, n_layer=max(layers)), cache_dir).forces_N
    for n in layers:
        r = solve_spot(spot, "3d", dataclasses.replace(base, n_layer=n), cache_dir)
        rows.append(f"| {n} layers (grading {base.grading:g}), {base.size * 1e3:g} mm | {r.n_dof} | "
                    + " | ".join(f"{f:.4f} ({100 * (f / g - 1):+.2f} %)" for f, g in zip(r.forces_N, finest))
                    + f" | {r.wall_time_s:.0f} |")
    rows += ["", "| in-plane size | DOFs (3D) | " + " | ".join(f"3D / stress @ {d * 1e3:g} mm" for d in disps)
             + " | " + " | ".join(f"F stress @ {d * 1e3:g} mm [N]" for d in disps) + " |",
             "|---|---:|" + "---:|" * (2 * len(disps))]
    for h in sizes:
        ms = dataclasses.replace(base, size=h)
        r3, r2 = solve_spot(spot, "3d", ms, cache_dir), solve_spot(spot, "stress", ms, cache_dir)
        rows.append(f"| {h * 1e3:g} mm | {r3.n_dof} | " + " | ".join(f"{a / b:.4f}" for a, b in
                    zip(r3.forces_N, r2.forces_N)) + " | " + " | ".join(f"{b:.4f}" for b in r2.forces_N) + " |")
    for h in sizes_2d:  # the 2D in-plane error of the coarse mesh, which the 3D shares
        r2 = solve_spot(spot, "stress", dataclasses.replace(base, size=h), cache_dir)
        rows.append(f"| {h * 1e3:g} mm (2D only) | | " + " | ".join("" for _ in disps) + " | "
                    + " | ".join(f"{b:.4f}" for b in r2.forces_N) + " |")
    return "\n".join(rows)


def depth_scaling(cache_dir: Path, base: MeshSpec, node: int = 5, disps=(2e-3, 6e-3, 10e-3),
                  depths=(2.5e-3, 5e-3, 10e-3, 20e-3), delta: float | None = None) -> str:
    """Markdown: 3D / 2D ratios as the depth b changes (a narrow finger tends to plane stress),
    F_3D / b, and with ``delta`` the edge-layer mix's error [%]."""
    head = " | ".join(f"3D / stress, 3D / strain @ {d * 1e3:g} mm" for d in disps)
    rows = [f"| b [mm] | {head} | F 3D / b @ {disps[-1] * 1e3:g} mm [N/m] |"
            + (" edge-layer mix error |" if delta is not None else ""),
            "|---:|" + "---:|" * (len(disps) + 1) + ("---:|" if delta is not None else "")]
    for b in depths:
        design = FinRayDesign(b=b)
        spot = Spot(f"b = {b * 1e3:g} mm", node, tuple(disps))
        f = {k: solve_spot(spot, k, base, cache_dir, design=design).forces_N for k in KINDS}
        row = f"| {b * 1e3:g} | " + " | ".join(f"{f['3d'][j] / f['stress'][j]:.3f}, {f['3d'][j] / f['strain'][j]:.3f}"
                                              for j in range(len(disps))) + f" | {f['3d'][-1] / b:.2f} |"
        if delta is not None:
            phi = min(1.0, 2 * delta / b)
            mix = (1 - phi) * f["strain"] + phi * f["stress"]
            row += " " + ", ".join(f"{e:+.1f} %" for e in 100 * (mix / f["3d"] - 1)) + " |"
        rows.append(row)
    return "\n".join(rows)


def run_idealisation(out, quick: bool = False, mesh: MeshSpec | None = None, nodes=None) -> dict:
    """The whole study: 3D mesh convergence, the default design's spot table, other designs, depth scaling.

    Writes ``OUT/idealisation.md`` (tables) and ``OUT/idealisation.png`` (ratios) and returns
    ``{"markdown": ..., "figure": path, "converged": bool}``. ``quick``: the default design's
    nodes 2, 5 and 8 only (or ``nodes``), no convergence, other designs or depth scaling.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cache = out / "cache"
    mesh = MeshSpec() if mesh is None else mesh
    t0 = time.perf_counter()
    sections = [f"# 2D idealisation against the 3D reference\n\nIn-plane mesh {mesh.size * 1e3:g} mm for 2D and 3D; "
                f"3D: {mesh.n_layer} quadratic-wedge layers over the half depth (grading {mesh.grading:g}), "
                "displacement-loaded single pads, forces of the whole finger."]
    spots = _default_spots("default", tuple(nodes) if nodes else (2, 5, 8) if quick else (1, 2, 5, 8, 9))
    others = [] if quick else _default_spots("thick walls (1.5 mm)", (2, 5, 8)) + _default_spots("narrow (b = 5 mm)", (2, 5, 8))
    results, fig = {}, out / "idealisation.png"

    def stage(done_spots, extra=()):
        """Solve ``done_spots`` (cached), then rewrite the report so far: an interrupted study keeps its tables."""
        results.update(solve_spots([(sp, k, None) for sp in done_spots for k in KINDS], mesh, cache))
        solved = [sp for sp in spots + others if (sp, "3d") in results]
        plot_ratios(results, solved, fig)
        body = sections + ["## Forces and ratios\n\n" + ratio_table(results, solved)] + list(extra)
        write_text((out / "idealisation.md"), "\n\n".join(body) + "\n")
        return body

    stage(spots)
    inner = [sp for sp in spots if 2 <= sp.node <= 8]
    delta = edge_layer_width(results, inner)
    extra = [f"## Edge-layer mix\n\nδ = {delta * 1e3:.2f} mm fitted on the default design's nodes 2–8: "
             "F ≈ (1 − 2δ/b) F_plane-strain + (2δ/b) F_plane-stress. Error against 3D:\n\n"
             + edge_layer_table(results, spots, delta)]
    if not quick:
        extra.append("## 3D mesh convergence (node 5)\n\n" + mesh_convergence_3d(cache, mesh))
        stage([], extra)
        stage(others, extra)
        extra[0] = extra[0].split("Error against 3D")[0] + "Error against 3D:\n\n" + edge_layer_table(
            results, spots + others, delta)
        extra.append("## Depth scaling (node 5)\n\n" + depth_scaling(cache, mesh, delta=delta))
    body = stage([], extra)
    times = [r.wall_time_s for (s, k), r in results.items() if k == "3d"]
    body.append(f"3D spot cases: {len(times)}, median {np.median(times):.0f} s, longest {max(times):.0f} s "
                f"(as first solved; cached results count their original time). Study wall time "
                f"{time.perf_counter() - t0:.0f} s.")
    md = "\n\n".join(body) + "\n"
    write_text((out / "idealisation.md"), md)
    return {"markdown": md, "figure": fig, "converged": all(r.converged for r in results.values())}
