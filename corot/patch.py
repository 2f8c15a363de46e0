"""A contact patch on the front face as a distributed load, and its fit to markers (issue #30).

The load (stated choice): Hertz's elliptic pressure of a line contact,

    p(s) = 2F/(π a) · √(1 − ((s − y_c)/a)²),   |s − y_c| <= a,

with resultant F [N], centroid y_c [m] and half-width a [m]; with friction a tangential traction (T/F)·p
(one ratio over the patch, T the tangential resultant). a → 0 is a point contact. Why this one: to leading
order the markers see a symmetric patch only through its resultant, centroid and second moment (a²/4 here):
a profile's shape enters at a⁴, below a camera's noise on the finger's 1.3 mm elements. The fitted extent
is therefore e = a² [mm²] (the load is linear in e to leading order, so its column is not zero at a point),
and the profile is the one a cylinder on an elastic face presses (docs/grasp.md measures the choice).

The load follows the deformed face: at a face point rotated by φ (the outer-face material line's turn) the
normal force acts along n = (cos φ, sin φ) (into the finger) and the tangential one along t = (−sin φ, cos φ).
A frictionless object pushes along the deformed normal; a dead x load would read the normal's turn (2–3 % of
F_n on the grasps) as a tangential force, and a frictionless fit would be biased by it. Each forward solve
iterates the directions to 1e-7 rad (two or three warm solves); the Jacobian holds them fixed (it drops the
load's turn with the face, a relative error of the order of φ in the covariance).

The patch is integrated by :data:`N_QUAD` Gauss–Chebyshev points of the second kind, exact for the elliptic
weight times a polynomial of degree 2·N_QUAD − 1 in s, each a point load on its element (the consistent
Hermite load vector, :func:`corot.markers.point_load`).

:class:`PatchEstimator` fits F, y_c, e (and T) to one frame of markers by Levenberg–Marquardt on χ² (the
whitened residual of ``corot.estimate``), with the bounds F >= 0, y_c on the face, 0 <= e <= pitch², |T| <= F;
``patch=False`` fixes e = 0 (a point contact with the follower direction). The covariance is (JᵀJ)⁻¹ over the
unknowns off their bounds (the noise as stated): at e = 0 it is the point contact's.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from geometry import FinRayDesign

from .assembly import SingularTangent, evaluate
from .control import solve_path
from .markers import MarkerMap, MarkerSet, beam_ends, check_on_design, locate, marker_kinematics, member_elements, \
    point_load
from .model import FrameModel, ModelError
from .path import Loading, PathProblem
from .controls import PathControls, WarmStart

__all__ = ["N_QUAD", "PatchLoad", "PatchFit", "PatchEstimator", "patch_points", "chi2_sf", "chi2_ppf"]

N_QUAD = 8  # Gauss–Chebyshev points over a patch
CONVERGED_DECREMENT = 1e-10  # Gauss–Newton χ² decrement at which a fit has converged (as corot.estimate)
PHI_TOL = 1e-7  # the load directions' fixed point [rad]: a turn δ moves the load by F·δ, 1e-7 of it
STALL_DECREMENT = 1e-3  # a stalled fit is accepted below it: its remaining step is under 0.03 standard deviations
# (the forward solves' round-off and the Jacobian's fixed directions stop the line search there)
E_STEP = 0.02  # finite-difference step of the extent e [mm²] (the load is linear in e to leading order)


def chi2_sf(x: float, dof: int) -> float:
    """P(χ²_dof > x)."""
    from scipy.special import chdtrc

    return float(chdtrc(dof, x)) if dof > 0 else float("nan")


def chi2_ppf(q: float, dof: int) -> float:
    """The q quantile of χ²_dof."""
    from scipy.special import chdtri

    return float(chdtri(dof, 1.0 - q))


def patch_points(centroid_m: float, half_width_m: float, n: int = N_QUAD):
    """Heights (n,) [m] and weights (n,) (sum 1) of the elliptic patch's Gauss–Chebyshev (second kind) rule."""
    i = np.arange(1, n + 1)
    th = i * np.pi / (n + 1)
    w = np.sin(th) ** 2
    return centroid_m + half_width_m * np.cos(th), w / w.sum()


@dataclass(frozen=True)
class PatchLoad:
    """A distributed contact on the front face: resultant ``force_N`` (+x into the finger) [N], ``centroid_m``
    [m] and ``half_width_m`` [m] of the elliptic pressure, ``tangential_N`` (+y) [N]."""

    force_N: float
    centroid_m: float
    half_width_m: float = 0.0
    tangential_N: float = 0.0

    def __post_init__(self) -> None:
        for name, lo in (("force_N", None), ("centroid_m", 0.0), ("half_width_m", 0.0), ("tangential_N", None)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or not math.isfinite(v) or \
                    (lo is not None and v < lo):
                unit = "N" if name.endswith("_N") else "m"
                raise ModelError(f"{name} must be a finite {'non-negative ' if lo is not None else ''}number "
                                 f"({unit}), got {v!r}")
            object.__setattr__(self, name, float(v))


@dataclass(frozen=True)
class PatchFit:
    """One fit of a patch (or a point contact) to a frame of markers.

    status : "ok", "undetermined" or "not converged" (``message`` says why)
    load : the fitted PatchLoad (None unless ok)
    patch, friction : the model fitted (extent free; tangential force free)
    covariance : (n_q, n_q) of the unknowns off their bounds, in ``names`` order [N, m, m², N]
    names : the unknowns of ``covariance`` ("force", "centroid", "extent", "tangential")
    chi2, dof, p_value : χ² of the fit, 2n − (unknowns), P(χ²_dof > chi2)
    force_sigma_N, tangential_sigma_N : 1σ of F and T (T's is 0 without friction)
    resultant_N, resultant_cov : (2,) the load's resultant in the finger's undeformed axes (x across the face into
        the finger, y along it) [N] (F and T turned with the face), and its (2, 2) covariance [N²] (through F
        and T at the fitted turn)
    """

    status: str
    message: str
    patch: bool
    friction: bool
    load: PatchLoad | None
    covariance: np.ndarray
    names: tuple
    chi2: float
    dof: int
    p_value: float
    force_sigma_N: float
    tangential_sigma_N: float
    n_iter: int
    u: np.ndarray = field(repr=False)
    wall_time_s: float = 0.0
    resultant_N: np.ndarray = field(default_factory=lambda: np.full(2, np.nan), repr=False)
    resultant_cov: np.ndarray = field(default_factory=lambda: np.full((2, 2), np.nan), repr=False)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def n_unknowns(self) -> int:
        return 2 + int(self.patch) + int(self.friction)


class _Face:
    """The front face's outer material points at heights y: their MarkerMaps (face and centre line)."""

    def __init__(self, model: FrameModel, design):
        es = member_elements(model, "front")
        ends = beam_ends(model)[es]
        order = np.argsort(ends[:, 0, 1])
        self.elem, self.ya, self.yb = es[order], ends[order, 0, 1], ends[order, 1, 1]
        self.model, self.off = model, design.h_front / 2

    def maps(self, y):
        y = np.asarray(y, float)
        j = np.clip(np.searchsorted(self.yb, y), 0, len(self.elem) - 1)
        e, L = self.elem[j], self.yb[j] - self.ya[j]
        xi = np.clip((y - self.ya[j]) / L, 0.0, 1.0)
        o = np.column_stack([np.full(len(y), -self.off), np.zeros(len(y))])
        dofs = self.model.dofs[e]
        return MarkerMap(e, xi, o, dofs), MarkerMap(e, xi, np.zeros_like(o), dofs), 1.0 / L


class PatchEstimator:
    """Fit a :class:`PatchLoad` to frames of marker displacements (module docstring), warm-started.

    Parameters
    ----------
    model : the finger's FrameModel; markers : MarkerSet; design : its FinRayDesign (default the paper's)
    patch : fit the extent (False: a point contact); friction : fit the tangential force
    backend, max_iter : as :class:`corot.estimate.MarkerEstimator`
    """

    def __init__(self, model: FrameModel, markers: MarkerSet, design=None, patch: bool = True,
                 friction: bool = False, backend: str = "auto", max_iter: int = 40):
        self.model, self.design = model, FinRayDesign() if design is None else design
        self.markers = check_on_design(markers, self.design)
        self.mm = locate(model, self.markers, self.design)
        self.X = self.markers.material_points(self.design)
        self.patch, self.friction = bool(patch), bool(friction)
        self.backend, self.max_iter = backend, int(max_iter)
        d = self.design
        self.y_range = (float(d.R_node), float(d.height - d.R_node))
        self.e_max = (float(d.crossbeam_spacing) * 1e3) ** 2
        self._face = _Face(model, d)
        self._system = PathProblem.of(model).system
        self._warm = None

    def reset(self) -> None:
        self._warm = None

    # ------------------------------------------------------------------ the load
    def _free(self) -> np.ndarray:
        return np.array([True, True, self.patch, self.friction])

    def _geometry(self, p):
        y, w = patch_points(p[1] * 1e-3, math.sqrt(max(p[2], 0.0)) * 1e-3)
        y = np.clip(y, *self.y_range)
        face, centre, dxi = self._face.maps(y)
        B, dB = point_load(self.model, face)
        return y, w, face, centre, dxi, B, dB

    def _phi(self, geo, u):
        """The face's rotation at the patch points (the outer-face offset's turn) [rad]."""
        _, _, face, centre, *_ = geo
        both = MarkerMap(np.r_[face.elem, centre.elem], np.r_[face.xi, centre.xi], np.r_[face.o, centre.o],
                         np.r_[face.dofs, centre.dofs])
        x, _ = marker_kinematics(self.model, both, u, jacobian=False)
        n = len(face.xi)
        v = x[:n] - x[n:]  # was (−h/2, 0)
        return np.arctan2(-v[:, 1], -v[:, 0])

    def _load(self, p, phi, geo=None):
        """F_ext (n_dof,) of unknowns p = [F, y_c (mm), e (mm²), T] with the directions phi (n_q,)."""
        _, w, face, _, _, B, _ = self._geometry(p) if geo is None else geo
        n = np.column_stack([np.cos(phi), np.sin(phi)])
        t = np.column_stack([-np.sin(phi), np.cos(phi)])
        f = w[:, None] * (p[0] * n + p[3] * t)
        out = np.zeros(self.model.n_dof)
        np.add.at(out, face.dofs, np.einsum("kij,ki->kj", B, f))
        return out

    def _dload(self, p, phi, geo):
        """∂F_ext/∂p (n_dof, 4) at fixed directions [per N, per mm, per mm², per N]."""
        _, w, face, _, dxi, B, dB = geo
        n = np.column_stack([np.cos(phi), np.sin(phi)])
        t = np.column_stack([-np.sin(phi), np.cos(phi)])
        f = w[:, None] * (p[0] * n + p[3] * t)
        D = np.zeros((self.model.n_dof, 4))
        for c, v in ((0, w[:, None] * n), (3, w[:, None] * t)):
            np.add.at(D[:, c], face.dofs, np.einsum("kij,ki->kj", B, v))
        np.add.at(D[:, 1], face.dofs, np.einsum("kij,ki->kj", dB, f) * (dxi * 1e-3)[:, None])
        if self.patch:
            q = p.copy()
            q[2] = p[2] + E_STEP
            g2 = self._geometry(q)
            # the directions held fixed across the finite difference (the same points, moved apart)
            D[:, 2] = (self._load(q, phi, g2) - self._load(p, phi, geo)) / E_STEP
        return D

    # ------------------------------------------------------------------ forward solve and residual
    def _solve(self, p, start):
        """Equilibrium under p with follower directions, from ``start`` (u, F_ext, factor) or the unloaded finger."""
        geo = self._geometry(p)
        u0, F0, fac = (None, None, None) if start is None else start
        phi = np.zeros(len(geo[0])) if u0 is None else self._phi(geo, u0)
        for _ in range(8):
            F1 = self._load(p, phi, geo)
            res = solve_path(self.model, Loading.of(self.model, loads=F1, loads0=F0),
                             PathControls.of(n_inc=1 if u0 is not None else 4, backend=self.backend, max_cutbacks=4),
                             None if u0 is None else WarmStart(u0, fac))
            if not res.converged or res.snaps:
                return None
            u0, F0, fac = res.u, F1, res.factor
            new = self._phi(geo, u0)
            done = np.max(np.abs(new - phi)) < PHI_TOL
            phi = new
            if done:
                break
        return u0, F0, fac, phi, geo

    def _residual(self, u, disp, sigma):
        x, Jx = marker_kinematics(self.model, self.mm, u, jacobian=True)
        return ((x - self.X - disp) / sigma).ravel(), Jx

    def _jacobian(self, sol, p, Jx, sigma):
        u, _, _, phi, geo = sol
        try:
            du = self._system.solve(evaluate(self.model, u).K_t, self._dload(p, phi, geo))
        except SingularTangent:
            return None
        dx = np.einsum("nij,njp->nip", Jx, du[self.mm.dofs])
        return (dx / sigma[:, :, None]).reshape(2 * self.markers.n, 4)

    def _clip(self, p):
        p = p.copy()
        p[0] = max(p[0], 0.0)
        p[1] = float(np.clip(p[1], self.y_range[0] * 1e3, self.y_range[1] * 1e3))
        p[2] = float(np.clip(p[2], 0.0, self.e_max)) if self.patch else 0.0
        p[3] = float(np.clip(p[3], -p[0], p[0])) if self.friction else 0.0
        return p

    def _active(self, p, A, g):
        """The free unknowns that are not held at a bound by the Gauss–Newton step."""
        free = self._free()
        idx = np.flatnonzero(free)
        step = np.zeros(4)
        try:
            step[idx] = np.linalg.lstsq(A[np.ix_(idx, idx)], -g[idx], rcond=None)[0]
        except np.linalg.LinAlgError:
            return free
        keep = free.copy()
        if p[0] <= 0 and step[0] < 0:
            keep[0] = keep[3] = False
        lo, hi = self.y_range[0] * 1e3, self.y_range[1] * 1e3
        if (p[1] <= lo and step[1] < 0) or (p[1] >= hi and step[1] > 0):
            keep[1] = False
        if self.patch and ((p[2] <= 0 and step[2] < 0) or (p[2] >= self.e_max and step[2] > 0)):
            keep[2] = False
        if self.friction and abs(p[3]) >= p[0] > 0 and np.sign(p[3]) * step[3] > 0:
            keep[3] = False
        return keep

    def displacements(self, load: PatchLoad) -> np.ndarray:
        """The markers' displacements (n, 2) [m] under ``load`` in this model (follower directions): noise-free
        data of the model itself, e.g. for a Monte Carlo of the fit."""
        sol = self._solve(self._clip(self._params(load)), None)
        if sol is None:
            raise ModelError(f"the beam model does not reach {load}")
        x, _ = marker_kinematics(self.model, self.mm, sol[0], jacobian=False)
        return x - self.X

    def bound(self, load: PatchLoad, sigma_m) -> np.ndarray:
        """The Cramér–Rao bound (JᵀJ)⁻¹ of this model's free unknowns at ``load`` [N, m, m², N] (free: F, y_c, and
        e with ``patch``, T with ``friction``), markers of deviations ``sigma_m`` (n, 2) [m]."""
        p = self._clip(self._params(load))
        sol = self._solve(p, None)
        if sol is None:
            raise ModelError(f"the beam model does not reach {load}")
        sigma = np.broadcast_to(np.asarray(sigma_m, float), (self.markers.n, 2))
        _, Jx = self._residual(sol[0], np.zeros((self.markers.n, 2)), sigma)
        J = self._jacobian(sol, p, Jx, sigma)[:, self._free()]
        scale = np.array([1.0, 1e-3, 1e-6, 1.0])[self._free()]
        return np.linalg.inv(J.T @ J) * np.outer(scale, scale)

    @staticmethod
    def _params(load: PatchLoad) -> np.ndarray:
        return np.array([load.force_N, load.centroid_m * 1e3, (load.half_width_m * 1e3) ** 2, load.tangential_N])

    # ------------------------------------------------------------------ the fit
    def fit(self, disp_m, sigma_m, start: PatchLoad | None = None) -> PatchFit:
        """Fit one frame (displacements (n, 2) [m], deviations (n, 2) [m]) from ``start`` (default: the last
        frame's fit; one of them is needed)."""
        t0 = time.perf_counter()
        disp, sigma = np.asarray(disp_m, float), np.broadcast_to(np.asarray(sigma_m, float), (self.markers.n, 2))
        if disp.shape != (self.markers.n, 2) or not np.all(np.isfinite(disp)) or np.any(sigma <= 0):
            raise ModelError(f"a frame needs finite displacements (m) of the {self.markers.n} markers and positive "
                             "deviations (m)")
        warm = None if self._warm is None else self._warm[1]  # the last equilibrium, whatever the start
        if start is not None:
            p = self._params(start)
        elif self._warm is not None:
            p = self._warm[0].copy()
        else:
            raise ModelError("the first frame of a PatchEstimator needs a start (a PatchLoad)")
        if self.patch and p[2] <= 0:
            p[2] = 0.25  # off the bound: a 0.5 mm half-width
        p = self._clip(p)
        sol = self._solve(p, warm)
        if sol is None:
            return self._failed("not converged", "the beam model under the start load did not converge", t0)
        state = self._state(sol, p, disp, sigma)
        lam = 1e-3
        for it in range(1, self.max_iter + 1):
            if state[3] is None:
                return self._failed("not converged", "the tangent is singular at the fit's equilibrium", t0)
            sol, p, r, J = state
            A, g = J.T @ J, J.T @ r
            keep = self._active(p, A, g)
            ix = np.flatnonzero(keep)
            Ar, gr = A[np.ix_(ix, ix)], g[ix]
            try:
                dec = float(gr @ np.linalg.lstsq(Ar, gr, rcond=None)[0])
            except np.linalg.LinAlgError:
                dec = 0.0
            if dec < CONVERGED_DECREMENT:
                return self._result(state, keep, it - 1, t0)
            chi2, accepted = float(r @ r), False
            for _ in range(12):
                step = np.zeros(4)
                try:
                    step[ix] = np.linalg.solve(Ar + lam * np.diag(np.maximum(np.diag(Ar), 1e-12)), -gr)
                except np.linalg.LinAlgError:
                    lam *= 10
                    continue
                pt = self._clip(p + step)
                st = self._solve(pt, sol[:3])
                if st is not None:
                    rt, _ = self._residual(st[0], disp, sigma)
                    if float(rt @ rt) < chi2:
                        state = self._state(st, pt, disp, sigma)
                        lam, accepted = max(lam / 5, 1e-9), True
                        break
                lam *= 8
            if not accepted:  # no step lowers χ²: converged to round-off when the decrement is negligible
                if dec < STALL_DECREMENT:
                    return self._result(state, keep, it, t0)
                return self._failed("not converged", f"the fit stalled with a decrement of {dec:.3g}", t0)
        return self._failed("not converged", f"no convergence in {self.max_iter} iterations", t0)

    def _state(self, sol, p, disp, sigma):
        r, Jx = self._residual(sol[0], disp, sigma)
        return sol, p, r, self._jacobian(sol, p, Jx, sigma)

    def _names(self, keep):
        return tuple(n for n, k in zip(("force", "centroid", "extent", "tangential"), keep) if k)

    def _result(self, state, keep, n_iter, t0) -> PatchFit:
        sol, p, r, J = state
        ix = np.flatnonzero(keep)
        Jk = J[:, ix]
        C = np.linalg.inv(Jk.T @ Jk)
        scale = np.array([1.0, 1e-3, 1e-6, 1.0])[ix]  # to N, m, m², N
        C = C * np.outer(scale, scale)
        names = self._names(keep)
        sd = dict(zip(names, np.sqrt(np.diag(C))))
        n_p = int(self._free().sum())
        dof = 2 * self.markers.n - n_p
        chi2 = float(r @ r)
        self._warm = (p.copy(), sol[:3])
        load = PatchLoad(float(p[0]), float(p[1] * 1e-3), float(math.sqrt(max(p[2], 0.0)) * 1e-3), float(p[3]))
        status, msg = "ok", f"chi2 = {chi2:.4g} for {dof} dof"
        if "force" not in sd or not load.force_N > 3.0 * sd["force"]:
            status, msg = "undetermined", f"the force {load.force_N:.4g} N is not significant (3 sigma)"
        w, phi = sol[4][1], sol[3]
        c, s = float(w @ np.cos(phi)), float(w @ np.sin(phi))
        G = np.zeros((2, len(ix)))  # ∂(R_x, R_y)/∂(free unknowns) through F and T
        for j, name in enumerate(names):
            if name == "force":
                G[:, j] = (c, s)
            elif name == "tangential":
                G[:, j] = (-s, c)
        R = np.array([c * p[0] - s * p[3], s * p[0] + c * p[3]])
        return PatchFit(status, msg, self.patch, self.friction, load if status == "ok" else None, C, names, chi2,
                        dof, chi2_sf(chi2, dof), float(sd.get("force", np.inf)), float(sd.get("tangential", 0.0)),
                        n_iter, sol[0], time.perf_counter() - t0, R, G @ C @ G.T)

    def _failed(self, status, message, t0) -> PatchFit:
        self._warm = None
        dof = 2 * self.markers.n - int(self._free().sum())
        return PatchFit(status, message, self.patch, self.friction, None, np.zeros((0, 0)), (), float("inf"), dof,
                        float("nan"), float("nan"), float("nan"), 0, np.zeros(self.model.n_dof),
                        time.perf_counter() - t0)
