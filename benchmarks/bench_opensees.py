"""Side by side with OpenSeesPy: the same plain frame, the same path, the forces compared, ratios printed.

The frame is the paper's finger with plain Euler-Bernoulli elements and
Hooke's axial law (``length_model="none"``, no shear, centre-line contact),
clamped at its base, on three meshes (204, 888 and 1800 DOFs). OpenSees
models it with corotational ``elasticBeamColumn`` elements, RCM numbering,
the ``BandSPD`` solver, Newton and ``DisplacementControl`` of contact node 5;
corot runs :func:`corot.sense` (displacement control of the same DOF) with
its compiled backend. Both converge to round-off (OpenSees: NormUnbalance
1e-10 N, with the absolute floor of corot's criterion at this scale).

* cold: from the unloaded frame to 10 mm in 10 increments (OpenSees:
  ``analyze(10)`` after an untimed reset and analysis set-up; corot: a whole
  ``sense`` call on a built model, checks and result included)
* warm: one increment of 0.1 mm from the equilibrium at 6 mm (OpenSees:
  ``analyze(1)``; corot: ``sense(..., n_inc=1, start=previous)``)

Times are the minimum of 40 runs in one process, corot and OpenSees
alternately (the machine is shared; the ratio is the figure). Run: python benchmarks/bench_opensees.py
(needs ``pip install -e ".[opensees]"``; skipped with a message otherwise).
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from corot import from_design, sense  # noqa: E402
from corot import PathControls  # noqa: E402
from geometry import FinRayDesign  # noqa: E402

LABEL = 5
D_COLD, N_COLD = 10e-3, 10
D_WARM0, DD_WARM = 6e-3, 1e-4


def best_of(fn, repeat=7, number=5):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return min(times)


def race(setup_a, fn_a, setup_b, fn_b, repeat=40):
    """Minimum times [s] of ``fn_a`` and ``fn_b``, run alternately, each after its untimed setup."""
    best_a = best_b = np.inf
    for _ in range(repeat):
        setup_a()
        t0 = time.perf_counter()
        fn_a()
        best_a = min(best_a, time.perf_counter() - t0)
        setup_b()
        t0 = time.perf_counter()
        fn_b()
        best_b = min(best_b, time.perf_counter() - t0)
    return best_a, best_b


class OpenSeesFrame:
    """The frame of a corot FrameModel in OpenSeesPy, displacement-controlled at one DOF."""

    def __init__(self, ops, model, node, dof=1):
        self.ops, self.model, self.node, self.dof = ops, model, int(node), dof
        ops.wipe()
        ops.model("basic", "-ndm", 2, "-ndf", 3)
        for i, (x, y) in enumerate(model.X):
            ops.node(i, float(x), float(y))
        for i in range(model.n_node):
            if model.fixed[3 * i]:
                ops.fix(i, 1, 1, 1)
        ops.geomTransf("Corotational", 1)
        E = 1.0  # EA and EI carry the modulus
        for e, (i, j) in enumerate(model.conn):
            ops.element("elasticBeamColumn", e, int(i), int(j), float(model.EA[e]) / E, E, float(model.EI[e]) / E, 1)
        ops.timeSeries("Linear", 1)
        ops.pattern("Plain", 1, 1)
        ops.load(self.node, 1.0, 0.0, 0.0)  # the reference load: the load factor is the contact force [N]

    def analysis(self, dU):
        ops = self.ops
        ops.wipeAnalysis()
        ops.constraints("Plain")
        ops.numberer("RCM")
        ops.system("BandSPD")
        # a displacement correction below 1e-12 m (1e-10 of the push): with Newton's quadratic
        # convergence the residual is then at round-off (an unbalance test of 1e-10 N is below
        # round-off at 1800 DOFs and fails)
        ops.test("NormDispIncr", 1e-12, 50)
        ops.algorithm("Newton")
        ops.integrator("DisplacementControl", self.node, self.dof, dU)
        ops.analysis("Static")

    def path(self, D, n_inc):
        """From the unloaded frame to ux = D in n_inc increments; the force at the end [N]."""
        self.start(D / n_inc)
        self.run(n_inc)
        return self.ops.getLoadFactor(1)

    def start(self, dU):
        """Back to the unloaded frame, an analysis of steps dU ready (not timed)."""
        self.ops.reset()
        self.ops.setTime(0.0)
        self.analysis(dU)

    def run(self, n_inc):
        """The timed part: ``analyze``."""
        if self.ops.analyze(n_inc) != 0:
            raise RuntimeError("OpenSees did not converge")


def compare(ops, mesh):
    model = from_design(FinRayDesign(), mesh=mesh, length_model="none", shear=False, axial="linear",
                        contact_point="centre")
    node = model.contact_nodes[LABEL - 1]
    osf = OpenSeesFrame(ops, model, node)
    f_os = osf.path(D_COLD, N_COLD)
    r = sense(model, [LABEL], [D_COLD], controls=PathControls.of(n_inc=N_COLD, backend="numba"))
    f_co = r.forces_N[0]
    # interleaved: each repeat times corot and OpenSees back to back, so a burst of load on the shared
    # machine hits both; the minimum over the repeats is kept for each. Each timed call follows an untimed
    # one of its own kind (corot: the same call; OpenSees: its reset and set-up), so both find their
    # data in the caches
    cold = lambda: sense(model, [LABEL], [D_COLD], controls=PathControls.of(n_inc=N_COLD, backend="numba"))  # noqa: E731
    t_co_cold, t_os_cold = race(cold, cold, lambda: osf.start(D_COLD / N_COLD), lambda: osf.run(N_COLD))
    auto = lambda: sense(model, [LABEL], [D_COLD], controls=PathControls.of(n_inc=2, backend="numba"))  # noqa: E731
    t_co_auto, _ = race(auto, auto, lambda: None, lambda: None)

    # warm: one increment from the equilibrium at 6 mm (OpenSees: back to it, untimed, before every step)
    def os_to_warm_start():
        osf.path(D_WARM0, 6)
        osf.analysis(DD_WARM)

    prev = sense(model, [LABEL], [D_WARM0], controls=PathControls.of(n_inc=2, backend="numba"))
    warm = lambda: sense(model, [LABEL], [D_WARM0 + DD_WARM], start=prev, controls=PathControls.of(n_inc=1, backend="numba"))  # noqa: E731
    t_co_warm, t_os_warm = race(warm, warm, os_to_warm_start, lambda: osf.run(1))
    f_os_w = ops.getLoadFactor(1)
    w = sense(model, [LABEL], [D_WARM0 + DD_WARM], start=prev, controls=PathControls.of(n_inc=1, backend="numba"))
    rel = abs(f_co - f_os) / abs(f_os)
    rel_w = abs(w.forces_N[0] - f_os_w) / abs(f_os_w)
    print(f"{model.n_dof:>5} DOFs | F = {f_co:.9f} N, OpenSees {f_os:.9f} N (rel. diff. {rel:.1e}; warm {rel_w:.1e}) | "
          f"cold {t_co_cold * 1e3:6.2f} ms vs {t_os_cold * 1e3:6.2f} ms: {t_os_cold / t_co_cold:4.1f}x "
          f"(corot's own 2 increments {t_co_auto * 1e3:5.2f} ms: {t_os_cold / t_co_auto:4.1f}x) | "
          f"warm {t_co_warm * 1e3:6.3f} ms vs {t_os_warm * 1e3:6.3f} ms: {t_os_warm / t_co_warm:4.1f}x")


def main():
    try:
        import openseespy.opensees as ops
    except ImportError:
        print("OpenSeesPy is not installed: pip install -e \".[opensees]\" (or pip install openseespy); skipped")
        return
    try:
        import numba  # noqa: F401
    except ImportError:
        print("numba is not installed (pip install -e \".[fast]\"): corot's numpy backend is not the one compared; skipped")
        return
    from corot import from_design as _fd

    sense(_fd(FinRayDesign(), mesh="dense"), [LABEL], [1e-3], controls=PathControls.of(n_inc=2, backend="numba"))  # compile or load the cache
    print(f"corot vs OpenSeesPy, plain frame, node {LABEL}: cold 0 -> {D_COLD * 1e3:g} mm in {N_COLD} increments, "
          f"warm one increment of {DD_WARM * 1e3:g} mm from {D_WARM0 * 1e3:g} mm (ratio = OpenSees / corot)")
    for mesh in ("dense", 8, 16):
        compare(ops, mesh)


if __name__ == "__main__":
    main()
