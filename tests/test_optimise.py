"""``finray optimise`` makes claims that are checked here against independent solutions:

* the NSGA-II wrapper (integer repair, constraints, archive front) finds a front known in closed form;
* the object's surface pushes are those of the shapes' closed forms;
* the grip's contact set satisfies the contact conditions (no pulling node, no free node behind the surface);
* the paper's way's sensing bound equals σ·|K·1| with K from finite differences of the grip forces;
* the evaluation cache resumes (nothing computed twice, a damaged line computed again);
* the quick path of the command writes the front, the design files and the report.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from corot import PathControls, sense
from corot.spec import DEFAULT
from geometry import FinRayDesign
from validation.optimise.engine import Evaluator
from validation.optimise.grip import BeamGraspGrip, NodeContactGrip, surface_push
from validation.optimise.nsga import non_dominated, run_nsga
from validation.optimise.objectives import evaluate_point
from validation.optimise.problem import DesignBox, GraspTask, OptimiseError, Question

pytest.importorskip("pymoo")


def _zdt1_with_integer(X):
    """ZDT1 (two variables) with an integer k added to g and the constraint f1 >= 0.1: the front is
    k = 0, x1 = 0, f2 = 1 - sqrt(f1) for f1 in [0.1, 1] (Zitzler, Deb & Thiele 2000)."""
    x0, x1, k = X[:, 0], X[:, 1], X[:, 2]
    g = 1 + 9 * x1 + k
    F = np.column_stack([x0, g * (1 - np.sqrt(x0 / g))])
    return F, (0.1 - x0)[:, None]


def test_nsga_finds_a_front_known_in_closed_form():
    res = run_nsga(_zdt1_with_integer, [0, 0, 0], [1, 1, 3], [False, False, True], 2, 1, pop_size=40,
                   n_eval=1600, seed=3)
    F, X = res.F[res.front], res.X[res.front]
    assert np.all(X[:, 2] == np.round(X[:, 2]))  # the integer stays an integer through the variation
    assert np.all(F[:, 0] >= 0.1 - 1e-12)  # no infeasible point on the front
    # within 2 % of the front's height (1 - sqrt(0.1) = 0.68) of the closed form: NSGA-II converges to
    # the front at a rate, not exactly, after 40 generations
    assert np.max(np.abs(F[:, 1] - (1 - np.sqrt(F[:, 0])))) < 0.02
    assert F[:, 0].min() < 0.13 and F[:, 0].max() > 0.95  # it spans the front, not one end of it


def test_non_dominated_by_brute_force():
    rng = np.random.default_rng(0)
    F = rng.random((60, 2))
    brute = [i for i in range(60) if not any(np.all(F[j] <= F[i]) and np.any(F[j] < F[i]) for j in range(60))]
    assert sorted(non_dominated(F).tolist()) == brute


def test_surface_pushes_are_the_shapes_closed_forms():
    y = np.linspace(0.0, 0.08, 33)
    pts = np.column_stack([np.full_like(y, -0.5e-3), y])
    R, h, s = 20e-3, 32e-3, 6e-3
    got = surface_push(GraspTask("cylinder", R, h, s), pts)
    inside = np.abs(y - h) < R
    expect = s - R + np.sqrt(np.maximum(R**2 - (y - h) ** 2, 0.0))
    assert np.allclose(got[inside], expect[inside], atol=1e-12)  # bisection to round-off
    assert np.all(np.isneginf(got[~inside]))
    plate = surface_push(GraspTask("plate", None, h, s), pts)
    assert np.allclose(plate, s, atol=1e-12)  # a plate pushes every point by the stroke
    box = surface_push(GraspTask("box", 5e-3, h, s), pts)
    # a 90° corner rounded by rho: its flat faces at 45° meet (virtually) rho(sqrt 2 - 1) beyond the rounded apex,
    # so beyond the arc (|y - h| > rho/sqrt 2) the surface is x = s + rho(sqrt 2 - 1) - |y - h|; on the arc a
    # circle of radius rho: x = s - rho + sqrt(rho² - (y - h)²)
    rho = 5e-3
    far = np.abs(y - h) > rho / np.sqrt(2)
    assert np.allclose(box[far], s + rho * (np.sqrt(2) - 1) - np.abs(y[far] - h), atol=1e-12)
    assert np.allclose(box[~far], s - rho + np.sqrt(rho**2 - (y[~far] - h) ** 2), atol=1e-12)


def test_grip_contact_set_satisfies_the_contact_conditions():
    design = FinRayDesign(h_back=1.5e-3, n_crossbeams=11)
    model = DEFAULT.build(design)
    task = GraspTask("cylinder", 15e-3, 40e-3, 6e-3)
    grip = NodeContactGrip().solve(model, design, task)
    assert grip.converged, grip.message
    d = surface_push(task, model.X[model.contact_nodes])
    ux = grip.result.solve.u[3 * model.contact_nodes]
    free = np.setdiff1d(np.arange(1, len(d) + 1), grip.nodes) - 1
    assert np.all(np.asarray(grip.forces_N) >= 0)  # no pushed node pulls the object
    assert np.all(ux[free] >= d[free] - 1e-9)  # no free node lies behind the surface (the loop's tolerance)
    assert np.allclose(ux[np.asarray(grip.nodes) - 1], d[np.asarray(grip.nodes) - 1], atol=1e-12)
    assert grip.force_N == pytest.approx(sum(grip.forces_N))


def test_the_two_grip_models_agree_on_the_table_I_finger():
    # the beam model's face contact (corot.grasp) and the paper's way at the contact nodes are two methods on the
    # one beam model; the node contact's approximations (module docstring of validation/optimise/grip.py) stay
    # within 2 % of the face contact on a 20 mm cylinder at 6 mm
    design = FinRayDesign()
    model = DEFAULT.build(design)
    task = GraspTask("cylinder", 20e-3, 32e-3, 6e-3)
    face, node = BeamGraspGrip().solve(model, design, task), NodeContactGrip().solve(model, design, task)
    assert face.converged and node.converged, (face.message, node.message)
    assert face.force_N == pytest.approx(node.force_N, rel=0.02)
    assert face.height_m == pytest.approx(task.height_m, abs=0.5e-3)  # a symmetric patch about the first touch


def test_paper_sensing_bound_equals_finite_differences_of_the_grip():
    design = FinRayDesign()
    box = DesignBox.of(["h_cross"], base=design)
    q = Question(GraspTask("plate", None, 32e-3, 3e-3), objectives=("grip", "sensing-paper"), grip="node")
    ev = evaluate_point(q, box, DEFAULT, [design.h_cross])
    assert ev.ok, ev.reason
    model = DEFAULT.build(design)
    nodes, D = np.array(ev.nodes), np.array(ev.disp_m)
    step = 1e-7  # central differences: O(step^2) truncation against a stiffness that changes over millimetres
    K = np.zeros((len(nodes), len(nodes)))
    for k in range(len(nodes)):
        e = np.zeros(len(nodes))
        e[k] = step
        Fp = sense(model, nodes, D + e, controls=PathControls(n_inc=4)).forces_N
        Fm = sense(model, nodes, D - e, controls=PathControls(n_inc=4)).forces_N
        K[:, k] = (Fp - Fm) / (2 * step)
    expect = q.sigma_m * np.linalg.norm(K.sum(axis=0))  # var(ΣF) = σ² |1ᵀK|² for independent node errors
    assert ev.sensing_paper_N == pytest.approx(expect, rel=1e-4)  # finite differences to ~1e-6


def test_evaluator_resumes_from_its_cache(tmp_path):
    box = DesignBox.of(["h_front", "n_crossbeams"])
    q = Question(objectives=("grip", "volume"))
    X = np.array([[1e-3, 9], [1.5e-3, 7.4], [0.6e-3, 12]])
    first = Evaluator(q, box, DEFAULT, cache_dir=tmp_path)
    a = first(X)
    first.close()
    assert first.n_computed == 3 and a[1].x[1] == 7.0  # the integer rounded before the evaluation
    path = next((tmp_path / "optimise").glob("*.jsonl"))
    lines = path.read_text().splitlines()
    path.write_text("\n".join([lines[0], lines[1][:40], lines[2]]) + "\n")  # a damaged line
    again = Evaluator(q, box, DEFAULT, cache_dir=tmp_path)
    b = again(X)
    again.close()
    assert again.n_computed == 1 and again.n_cached == 2
    assert [e.grip_N for e in a] == [e.grip_N for e in b]


def test_bad_questions_name_the_option():
    with pytest.raises(OptimiseError, match="--objectives"):
        Question(objectives=("grip", "beauty"))
    with pytest.raises(OptimiseError, match="h_front"):
        DesignBox((type(DesignBox.of().variables[0])("h_front", 0.1e-3, 2e-3),))
    with pytest.raises(OptimiseError, match="--stroke"):
        GraspTask(stroke_m=-1e-3)


def test_optimise_cli_quick_writes_the_front(tmp_path, capsys):
    from validation.cli.app import main

    out = tmp_path / "opt"
    code = main(["optimise", "--out", str(out), "--quick", "--no-progress", "--jobs", "1", "--cache",
                 str(tmp_path / "cache"), "--objectives", "grip,sensing"])
    assert code == 0
    summary = json.loads((out / "front.json").read_text())
    for name in ("pareto_front.png", "shapes.png", "report.md", "front.csv", "front.md", "designs/table_I.json"):
        assert (out / name).exists(), name
    assert summary["reported"] and summary["checks"]
    for row, chk in zip(summary["reported"], summary["checks"]):
        FinRayDesign.load(out / "designs" / f"{row['id']}.json")  # each design is a design file
        # every reported design beside its check: flagged exactly when it errs by more than 2 % (or is unchecked)
        over = chk["max_abs_pct"] is None or chk["max_abs_pct"] > 2.0 or bool(chk["reasons"])
        assert chk["flagged"] == over
    assert "table_I" in (out / "report.md").read_text()


def test_evaluations_on_a_dask_scheduler_equal_the_local_ones():
    distributed = pytest.importorskip("distributed")
    box = DesignBox.of(["h_front"])
    q = Question(objectives=("grip", "volume"), grip="node")
    X = np.array([[1e-3], [1.5e-3], [0.7e-3]])
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        remote = Evaluator(q, box, DEFAULT, scheduler=cluster.scheduler_address)
        a = remote(X)
        remote.close()
    local = Evaluator(q, box, DEFAULT)
    b = local(X)
    local.close()
    assert [e.grip_N for e in a] == [e.grip_N for e in b]  # the same calls, the same arithmetic
