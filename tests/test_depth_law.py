"""The depth-aware idealisation is the mixed energy (1 − f)·W_stress + f·W_strain, in every code path.

Checked against independent computations in the test: the stress is the
finite-difference gradient of the mixed strain energy written out here (the
plane-stress stretch λ₃ found by bracketing, not by the code's Newton), the
tangent the finite-difference derivative of the stress, the limits f → 0 and
f → 1 the two plane laws, the compiled kernel the numpy path, and the
small-strain modulus of a member in uniaxial stress E·[(1 − f) + f/(1 − ν²)]
(geometry.depth.modulus_factor) against the law's own uniaxial response.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from geometry import FinRayDesign
from geometry.depth import DEPTH_LAW, DepthLaw, modulus_factor, plane_label, strain_weight
from reference_fem import kernels
from reference_fem.material import blend, lame, stress_and_tangent

E, NU = 2e7, 0.4
LAM, MU = lame(E, NU)


def _w3(F2, lam3):
    """3D compressible neo-Hookean energy density [J/m³] of diag(F2, λ₃)."""
    I1 = np.sum(F2 * F2) + lam3 * lam3
    lnJ = math.log(np.linalg.det(F2) * lam3)
    return MU / 2 * (I1 - 3) - MU * lnJ + LAM / 2 * lnJ**2


def _w_stress(F2):
    """Plane stress: W at the λ₃ where ∂W/∂λ₃ = 0, i.e. μ(λ₃² − 1) + λ ln(J₂ λ₃) = 0."""
    J2 = np.linalg.det(F2)
    lam3 = brentq(lambda t: MU * (t * t - 1) + LAM * math.log(J2 * t), 1e-3, 1e3, xtol=1e-15, rtol=1e-15)
    return _w3(F2, lam3)


def _w_depth(F2, f):
    return (1 - f) * _w_stress(F2) + f * _w3(F2, 1.0)


F_TEST = np.array([[1.18, 0.21], [-0.13, 0.86]])  # a finite deformation: stretch, shear and rotation


@pytest.mark.parametrize("f", [0.0, 0.3, 0.7853, 1.0])
def test_stress_is_the_gradient_of_the_mixed_energy(f):
    P = stress_and_tangent(F_TEST, E, NU, "neo-hookean", "depth", tangent=False, f=f).P
    h = 1e-6  # central differences: truncation ~h²·W''' ~ 1e-12·E, round-off ~1e-16·E/h
    Pfd = np.empty((2, 2))
    for i in range(2):
        for J in range(2):
            dF = np.zeros((2, 2))
            dF[i, J] = h
            Pfd[i, J] = (_w_depth(F_TEST + dF, f) - _w_depth(F_TEST - dF, f)) / (2 * h)
    np.testing.assert_allclose(P, Pfd, rtol=0, atol=1e-7 * E)


@pytest.mark.parametrize("material", ["neo-hookean", "svk"])
def test_tangent_is_the_derivative_of_the_stress(material):
    st = stress_and_tangent(F_TEST, E, NU, material, "depth", f=0.42)
    h = 1e-7
    for k in range(2):
        for L in range(2):
            dF = np.zeros((2, 2))
            dF[k, L] = h
            Pp = stress_and_tangent(F_TEST + dF, E, NU, material, "depth", tangent=False, f=0.42).P
            Pm = stress_and_tangent(F_TEST - dF, E, NU, material, "depth", tangent=False, f=0.42).P
            np.testing.assert_allclose(st.A[:, :, k, L], (Pp - Pm) / (2 * h), rtol=0, atol=1e-6 * E)


@pytest.mark.parametrize("material", ["neo-hookean", "svk"])
def test_the_limits_are_plane_stress_and_plane_strain(material):
    rng = np.random.default_rng(3)
    F = np.eye(2) + 0.2 * rng.standard_normal((50, 2, 2))
    F = F[np.linalg.det(F) > 0.3]
    s = stress_and_tangent(F, E, NU, material, "stress")
    e = stress_and_tangent(F, E, NU, material, "strain")
    for f, ref in ((0.0, s), (1.0, e)):
        mixed = blend(s, e, f)  # the mixing formula itself at its ends, to round-off
        np.testing.assert_allclose(mixed.P, ref.P, rtol=0, atol=1e-15 * np.abs(ref.P).max())
        np.testing.assert_allclose(mixed.A, ref.A, rtol=0, atol=1e-15 * np.abs(ref.A).max())
    eps = 1e-10  # the depth law's path just inside its ends: within eps of the plane laws
    near0 = stress_and_tangent(F, E, NU, material, "depth", f=eps)
    near1 = stress_and_tangent(F, E, NU, material, "depth", f=1 - eps)
    scale = np.abs(e.P - s.P).max()
    assert np.abs(near0.P - s.P).max() <= 2 * eps * scale
    assert np.abs(near1.P - e.P).max() <= 2 * eps * scale


def test_the_uniaxial_small_strain_modulus_is_the_beams():
    """A member stretched along x with its in-plane transverse stress free: P_xx/ε → E·modulus_factor(f)."""
    eps = 1e-7
    for f in (0.0, 0.25, 0.6, 1.0):
        def pyy(fy):
            F = np.diag([1 + eps, fy])
            return stress_and_tangent(F, E, NU, "neo-hookean", "depth", tangent=False, f=f).P[1, 1]
        fy = brentq(pyy, 1 - 10 * eps, 1 + eps, xtol=1e-18)
        Pxx = stress_and_tangent(np.diag([1 + eps, fy]), E, NU, "neo-hookean", "depth", tangent=False, f=f).P[0, 0]
        assert Pxx / eps == pytest.approx(E * modulus_factor(f, NU), rel=1e-5)  # O(ε) nonlinearity


def test_plane_depth_needs_a_weight_in_range():
    for bad in (None, -0.1, 1.5, float("nan"), True):
        with pytest.raises(ValueError, match="plane-strain weight f"):
            stress_and_tangent(F_TEST, E, NU, "neo-hookean", "depth", f=bad)


@pytest.mark.skipif(not kernels.available(), reason="numba not installed")
def test_the_compiled_kernel_computes_the_mixed_law():
    from reference_fem import build_mesh
    from reference_fem.assembly import discretise, evaluate

    disc = discretise(build_mesh(quick=True))
    x, y = disc.doflocs[:, 0], disc.doflocs[:, 1]
    u = np.empty(disc.n_dof)
    u[0::2] = 0.12 * y * np.sin(40 * x) + 0.05 * x
    u[1::2] = -0.08 * x * np.cos(30 * y) + 0.03 * y
    F0, s0, f0, K0 = evaluate(disc, u, E, NU, "neo-hookean", "depth", kernel="numpy", f=0.37)
    F1, s1, f1, K1 = evaluate(disc, u, E, NU, "neo-hookean", "depth", kernel="numba", f=0.37)
    np.testing.assert_allclose(s1.P, s0.P, rtol=0, atol=1e-12 * np.abs(s0.P).max())
    np.testing.assert_allclose(f1, f0, rtol=0, atol=1e-11 * np.abs(f0).max())
    np.testing.assert_allclose(K1, K0, rtol=0, atol=1e-11 * np.abs(K0).max())
    np.testing.assert_allclose(s1.lam3, s0.lam3, rtol=1e-13)  # the free face's stretch, for the validity check
    np.testing.assert_allclose(s1.S33, s0.S33, rtol=1e-10, atol=1e-6)


def test_the_depth_law_goes_from_plane_stress_to_plane_strain():
    ds = [FinRayDesign(b=b) for b in (1e-4, 5e-3, 20e-3, 40e-3, 10.0)]
    f = [strain_weight("depth", d) for d in ds]
    assert f[0] < 0.02 and f[-1] > 0.999  # b → 0: plane stress; b → ∞: plane strain
    assert all(a < b for a, b in zip(f, f[1:]))
    assert strain_weight("stress", ds[2]) == 0.0 and strain_weight("strain", ds[2]) == 1.0
    law = DepthLaw(c=2.0, p=1.5)  # ℓ = c·√(h̄·s): thicker walls or a wider spacing, a longer edge zone
    d = FinRayDesign()
    ell = 2.0 * math.sqrt(1e-3 * d.height / (d.n_crossbeams + 1))
    assert law.weight(d) == pytest.approx(1 / (1 + (ell / d.b) ** 1.5), rel=1e-14)
    thick = FinRayDesign(h_front=1.5e-3, h_back=1.5e-3, h_cross=1.5e-3)
    assert law.weight(thick) < law.weight(d)
    with pytest.raises(ValueError, match="positive"):
        DepthLaw(c=0.0, p=1.0)
    assert "f = 0.5" in plane_label("depth", 0.5) and DEPTH_LAW.c > 0
    with pytest.raises(ValueError, match="plane"):
        strain_weight("membrane", d)


def test_the_packaged_law_is_the_fit_on_the_3d_training_cases():
    import json
    from importlib import resources

    fit = json.loads(resources.files("validation").joinpath("data/depth_law.json").read_text())
    assert (DEPTH_LAW.c, DEPTH_LAW.p) == (fit["c"], fit["p"])
    # the held-out 3D set the fit never saw: the targets at nodes 2-8
    held = fit["sets"]["held-out"]
    assert held["n"] >= 60 and held["max_abs_pct"] <= 2.0 and held["mean_abs_pct"] <= 1.0


@pytest.mark.parametrize("label", ["b = 30 mm node 4", "walls 1.5 mm node 7", "default nodes 3 + 6"])
def test_the_law_holds_on_held_out_3d_cells_recomputed_here(label):
    """The depth-aware 2D reference at the law's f, solved here, against the 3D solid's forces of the packaged
    dataset on held-out cells the fit never saw (another depth, other walls, two pads): within the 2 % target
    (the law's stated held-out maximum) at every waypoint, and closer than both plane stress and plane strain."""
    import json
    from importlib import resources

    from reference_fem import build_mesh, solve_reference

    data = json.loads(resources.files("validation").joinpath("data/depth_3d.json").read_text())
    rec = next(r for r in data["cases"] if r["label"] == label)
    assert rec["set"] == "held-out"
    design = FinRayDesign.from_dict(rec["design"])
    mesh = build_mesh(design, mesh_size=rec["mesh"]["in_plane_size_m"])
    disp = np.repeat(np.asarray(rec["disps_m"])[:, None], len(rec["nodes"]), axis=1)
    res = solve_reference(mesh, list(rec["nodes"]), disp=disp, plane="depth", keep_field=False,
                          max_step=rec["mesh"]["max_step_m"])
    assert res.converged, res.message
    F2, F3 = np.asarray(res.forces_N), np.asarray(rec["3d"]["forces_N"])
    err = np.abs(F2 / F3 - 1)
    assert err.max() <= 0.02, err
    for bound in ("stress", "strain"):  # the law does better than either idealisation it blends
        assert err.mean() < np.abs(np.asarray(rec[bound]["forces_N"]) / F3 - 1).mean(), bound
