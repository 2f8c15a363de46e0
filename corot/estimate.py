"""Contact forces and places from markers: nonlinear least squares on the beam model.

The unknowns are k = 0..3 contacts on the front beam's outer face, each a
normal force F (+x, into the finger) [N] and a height y [m] anywhere along
the face (between nodes too), and with ``friction=True`` a tangential force
T (+y) [N]. For trial contacts p the beam model is solved under force
control (the forces as dead loads at the face points, distributed on the
element by the consistent Hermite load vector, :func:`corot.markers.point_load`),
warm-started from the last equilibrium, and the markers' displacements are
compared with the observed ones, weighted by their standard deviations:

    χ²(p) = Σ_i ((x_i(u(p)) − X_i − d_i) / σ_i)².

Levenberg–Marquardt minimises χ² with the exact Jacobian
J = ∂x/∂u · K_t⁻¹ · ∂F_ext/∂p: the converged tangent K_t (free DOFs,
banded Cholesky) applied to the load's derivatives (with respect to the
forces, and to the heights through ∂B/∂ξ), and the markers' co-rotational
kinematics (:func:`corot.markers.marker_kinematics`). It stops when the
Gauss–Newton step would lower χ² by less than 1e-10 (the parameters are then
within 1e-5 standard deviations of the minimum). The covariance of the
estimate is (JᵀJ)⁻¹ at the minimum (noise as stated, not rescaled by χ²).

Number of contacts (stated criterion): k starts at 0 (no contact) and is
raised while the fit with k contacts is not consistent with the noise
(χ² above its 99 % quantile for 2n − n_p degrees of freedom, n markers,
n_p unknowns), and the fit with k + 1 lowers χ² by more than the 99 %
quantile of χ² for the unknowns one contact adds; k stops at ``max_contacts``.
A warm frame first refits the previous frame's contacts, and keeps them if
the fit is determined (below) and consistent; otherwise the frame is
estimated cold by the criterion.

Refusal: a fit is reported as ``status="undetermined"`` with the reason,
never as numbers, when the markers give fewer observations than unknowns,
when its whitened, column-equilibrated Jacobian has a condition number
above ``MAX_CONDITION`` (the markers cannot tell the unknowns apart), when a
contact's force is below ``FORCE_SIGNIFICANCE`` (3) standard deviations, or
when a height's standard deviation exceeds half the crossbeam spacing (the
markers cannot say which segment is touched, e.g. a few markers near the
base). In the contact-count criterion an undetermined fit with k + 1
contacts stops the count at k, and a fit that does not converge is passed
over (the count tries k + 2 against k, with the χ² drop of two contacts); if no contact is inconsistent with the data
and one contact is undetermined, the frame is refused.

Cold starts scan contact heights with the unloaded finger's linear
response (one factorisation; every 1 mm for one contact, pairs every 1 mm and
triples every 2 mm at least ``min_separation`` apart), and run
Levenberg–Marquardt from the three best scans.
"""

from __future__ import annotations

import itertools
import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from .assembly import SingularTangent, evaluate
from .control import solve_path
from .controls import NewtonControls, PathControls, WarmStart
from .markers import (MarkerMap, MarkerSet, beam_ends, check_on_design, locate, marker_kinematics, member_elements,
                      point_load)
from .model import FrameModel, ModelError
from .path import Loading, PathProblem
from .spec import Finger

__all__ = ["Estimate", "MarkerEstimator", "estimate_contacts", "MAX_CONDITION", "ALPHA"]

MAX_CONDITION = 1e6  # of the column-equilibrated Jacobian: beyond it a 1e-6 relative error in the data moves an
# unknown by its own size, i.e. the markers do not determine the unknowns
ALPHA = 0.01  # significance level of the chi-square tests of the contact-count criterion
FORCE_SIGNIFICANCE = 3.0  # a contact's force must exceed this many of its standard deviations
MAX_CUTBACKS = 4  # of a trial's force-control path: a trial that needs more is rejected and the step shortened
CONVERGED_DECREMENT = 1e-10  # Gauss-Newton chi-square decrement at which the fit has converged


def _chi2_sf(x: float, dof: int) -> float:
    from scipy.special import chdtrc

    return float(chdtrc(dof, x)) if dof > 0 else float("nan")


def _chi2_ppf(q: float, dof: int) -> float:
    from scipy.special import chdtri

    return float(chdtri(dof, 1.0 - q))


@dataclass(frozen=True)
class Estimate:
    """Contacts estimated from one frame of markers.

    Attributes
    ----------
    status : "ok", "undetermined" (the markers cannot determine the unknowns: ``message`` says why)
        or "not converged" (the beam model or the fit did not converge: ``message`` says where)
    message : what happened
    n_contacts : contacts of the chosen fit
    forces_N : (k,) normal forces the object exerts on the face, +x into the finger [N]
    heights_m : (k,) contact heights along the front face [m]
    tangential_N : (k,) tangential forces (+y) [N]; zeros without friction
    covariance : (n_p, n_p) covariance of [F_1..F_k, y_1..y_k, (T_1..T_k)] [N², N·m, m²]
    force_sigma_N, height_sigma_m, tangential_sigma_N : (k,) standard deviations
    chi2, dof, p_value : χ² of the fit, its degrees of freedom 2n − n_p, P(χ²_dof > chi2)
    consistent : p_value >= ALPHA: the residuals are what the stated noise explains
    candidates : per contact count tried: dict(k, chi2, dof, p_value, status)
    n_iter : Levenberg-Marquardt iterations of the chosen fit
    n_solves : beam-model solves of the frame (all fits)
    fitted_disp_m : (n, 2) the model's marker displacements at the estimate [m]
    u : (n_dof,) the beam model's equilibrium at the estimate
    wall_time_s : time of the frame
    """

    status: str
    message: str
    n_contacts: int
    forces_N: np.ndarray
    heights_m: np.ndarray
    tangential_N: np.ndarray
    covariance: np.ndarray
    force_sigma_N: np.ndarray
    height_sigma_m: np.ndarray
    tangential_sigma_N: np.ndarray
    chi2: float
    dof: int
    p_value: float
    consistent: bool
    candidates: tuple
    n_iter: int
    n_solves: int
    fitted_disp_m: np.ndarray = field(repr=False)
    u: np.ndarray = field(repr=False)
    wall_time_s: float = float("nan")

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def __repr__(self) -> str:
        if not self.ok:
            return f"Estimate({self.status}: {self.message})"
        c = ", ".join(f"{f:.4f}±{sf:.4f} N at {y * 1e3:.2f}±{sy * 1e3:.2f} mm" for f, sf, y, sy in
                      zip(self.forces_N, self.force_sigma_N, self.heights_m, self.height_sigma_m))
        return (f"Estimate({self.n_contacts} contact(s): {c or 'none'}; chi2 = {self.chi2:.4g} for {self.dof} dof, "
                f"p = {self.p_value:.3g}{'' if self.consistent else ', NOT consistent with the noise'})")

    def to_json(self) -> dict:
        def lst(a):
            return [float(v) for v in a]

        ok = self.ok
        return {
            "status": self.status,
            "message": self.message,
            "n_contacts": int(self.n_contacts) if ok else None,
            "forces_N": lst(self.forces_N) if ok else None,
            "force_sigma_N": lst(self.force_sigma_N) if ok else None,
            "heights_m": lst(self.heights_m) if ok else None,
            "height_sigma_m": lst(self.height_sigma_m) if ok else None,
            "tangential_N": lst(self.tangential_N) if ok else None,
            "tangential_sigma_N": lst(self.tangential_sigma_N) if ok else None,
            "covariance": self.covariance.tolist() if ok else None,
            "chi2": float(self.chi2) if ok else None,
            "dof": int(self.dof) if ok else None,
            "p_value": float(self.p_value) if ok and math.isfinite(self.p_value) else None,
            "consistent": bool(self.consistent) if ok else False,
            "candidates": [{k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in c.items()}
                           for c in self.candidates],
            "iterations": int(self.n_iter),
            "solves": int(self.n_solves),
            "wall_time_s": float(self.wall_time_s),
        }


@dataclass
class _Fit:
    """One least-squares fit with k contacts (internal; p = [F (N), y (mm), T (N)])."""

    k: int
    p: np.ndarray
    chi2: float
    dof: int
    u: np.ndarray
    F_ext: np.ndarray
    J: np.ndarray | None
    r: np.ndarray
    status: str = "ok"
    message: str = ""
    n_iter: int = 0
    factor: object = None

    @property
    def p_value(self) -> float:
        return _chi2_sf(self.chi2, self.dof)


class MarkerEstimator:
    """Contacts on the front face from marker displacements, frame by frame, warm-started.

    Parameters
    ----------
    finger : :class:`corot.Finger` (its design and model travel together, so they cannot mismatch); the
        old form, a FrameModel with ``design=``, is kept for one release with a DeprecationWarning (a
        model built by :func:`corot.from_design` carries its design, which is used; a ``design`` that
        is not the model's is refused)
    markers : MarkerSet: the marker points (their observations are the first frame's, if used)
    design : deprecated (the finger's design)
    max_contacts : 0..3
    friction : also estimate a tangential force per contact
    min_separation : smallest distance between two contacts in the cold scan [m]
    backend : beam-model backend, as in :func:`corot.solve_path`
    max_iter : Levenberg-Marquardt iterations per fit

    The estimator keeps the last frame's contacts and equilibrium (a warm
    start); :meth:`reset` forgets them.
    """

    def __init__(self, finger, markers: MarkerSet, design=None, max_contacts: int = 3,
                 friction: bool = False, min_separation: float = 3e-3, backend: str = "auto", max_iter: int = 60):
        model, design = finger_parts(finger, design)
        if isinstance(max_contacts, bool) or not isinstance(max_contacts, (int, np.integer)) or \
                not 0 <= max_contacts <= 3:
            raise ModelError(f"max_contacts must be 0, 1, 2 or 3, got {max_contacts!r}")
        if not (np.isfinite(min_separation) and min_separation > 0):
            raise ModelError(f"min_separation must be a positive length (m), got {min_separation!r}")
        self.model = model
        self.design = design
        self.markers = check_on_design(markers, self.design)
        self.mm = locate(model, self.markers, self.design)
        self.X = self.markers.material_points(self.design)
        self.max_contacts = int(max_contacts)
        self.friction = bool(friction)
        self.min_separation = float(min_separation)
        self.backend = backend
        self.max_iter = int(max_iter)
        d = self.design
        self.y_range = (float(d.R_node), float(d.height - d.R_node))
        self.max_height_sigma = 0.5 * float(d.crossbeam_spacing)
        self._system = PathProblem.of(model).system
        self._front = _FrontFace(model, self.design)
        self._scan = None
        self._load_cache: dict = {}
        self._kin = (None, None, None)
        self.n_solves = 0
        self.reset()

    def reset(self) -> None:
        """Forget the last frame (the next one starts cold from the unloaded finger)."""
        self._warm: _Fit | None = None

    def __repr__(self) -> str:
        return (f"MarkerEstimator({self.markers.n} markers, up to {self.max_contacts} contacts"
                f"{', friction' if self.friction else ''}, {self.model.n_dof} DOFs)")

    # ------------------------------------------------------------------ the model for trial contacts
    def _n_per(self) -> int:
        return 3 if self.friction else 2

    def _split(self, p: np.ndarray, k: int):
        F, y = p[:k], p[k:2 * k] * 1e-3
        T = p[2 * k:3 * k] if self.friction else np.zeros(k)
        return F, y, T

    def _loads(self, p: np.ndarray, k: int, derivative: bool = False):
        """F_ext (n_dof,) of contacts p, and ∂F_ext/∂p (n_dof, n_p) [N per N, N per mm] (the last few kept)."""
        key = (k, np.asarray(p, float).tobytes())
        hit = self._load_cache.get(key)
        if hit is None:
            if len(self._load_cache) > 8:
                self._load_cache.clear()
            hit = self._load_cache[key] = self._loads_of(np.asarray(p, float), k)
        return hit[0], (hit[1] if derivative else None)

    def _loads_of(self, p: np.ndarray, k: int):
        F, y, T = self._split(p, k)
        n_dof = self.model.n_dof
        Fext = np.zeros(n_dof)
        if k == 0:
            return Fext, np.zeros((n_dof, 0))
        fm, dxi_dy = self._front.points(y)
        B, dB = point_load(self.model, fm)
        f = np.column_stack([F, T])  # (k, 2)
        np.add.at(Fext, fm.dofs, np.einsum("kij,ki->kj", B, f))
        n_p = len(p)
        dF = np.zeros((n_dof, n_p))
        for i in range(k):
            dF[fm.dofs[i], i] += B[i, 0]
            dF[fm.dofs[i], k + i] += (dB[i].T @ f[i]) * dxi_dy[i] * 1e-3
            if self.friction:
                dF[fm.dofs[i], 2 * k + i] += B[i, 1]
        return Fext, dF

    def _solve(self, p, k, start: _Fit | None, n_inc: int):
        """Equilibrium under contacts p from ``start`` (or the unloaded finger); None if it fails."""
        F1, _ = self._loads(p, k)
        u0 = None if start is None else start.u
        F0 = None if start is None else start.F_ext
        self.n_solves += 1
        controls = PathControls(n_inc=n_inc, backend=self.backend, newton=NewtonControls(max_cutbacks=MAX_CUTBACKS))
        res = solve_path(self.model, Loading.of(self.model, loads=F1, loads0=F0), controls,
                         None if start is None else WarmStart(u0, start.factor))
        if not res.converged or res.snaps:
            # a trial that snaps has left the connected equilibrium path: the step is rejected (and shortened)
            return None, res.message
        return (res.u, F1, res.factor), ""

    def _residual(self, u, disp, sigma, jac: bool, p=None, k=0, factor=None):
        """Whitened residual (2n,) at equilibrium u, and its Jacobian (2n, n_p) = ∂x/∂u·K_t⁻¹·∂F_ext/∂p / σ."""
        if self._kin[0] is not u:  # one evaluation per equilibrium (a trial's residual, then its Jacobian)
            self._kin = (u, *marker_kinematics(self.model, self.mm, u, jacobian=True))
        _, x, Jx = self._kin
        r = ((x - self.X - disp) / sigma).ravel()
        if not jac or k == 0:
            return r, (np.zeros((len(r), 0)) if jac else None)
        _, dF = self._loads(p, k, derivative=True)
        K_e = None if factor is None else factor.state_at(u)[0]  # the compiled path's tangent at u, if it has it
        try:
            dudp = self._system.solve(evaluate(self.model, u).K_t if K_e is None else K_e, dF)
        except SingularTangent:
            return r, None
        n = self.markers.n
        dx = np.einsum("nij,njp->nip", Jx, dudp[self.mm.dofs])  # (n, 2, n_p)
        return r, (dx / sigma[:, :, None]).reshape(2 * n, -1)

    def sensitivity(self, forces_N, heights_m, tangential_N=None, sigma_m=None, n_inc: int = 8):
        """The whitened Jacobian of the markers' displacements with respect to the contacts, at their equilibrium.

        Parameters
        ----------
        forces_N, heights_m : (k,) normal forces [N] and heights on the face [m] of k >= 1 contacts
        tangential_N : (k,) tangential forces [N] (with ``friction=True``; default zeros)
        sigma_m : (n, 2) marker standard deviations [m] (default: the marker set's)
        n_inc : load increments of the forward solve from the unloaded finger

        Returns
        -------
        J : (2n, n_p) ∂(x_i/σ_i)/∂p, rows (marker, component) in order, columns [F_1..F_k, y_1..y_k,
            (T_1..T_k)] per [N, m, N]; the Fisher information of the contacts is JᵀJ, the Cramér–Rao
            bound of their covariance (JᵀJ)⁻¹ (the covariance the estimator reports at these contacts)

        Raises
        ------
        ModelError if the beam model does not reach the contacts' equilibrium, or its tangent is singular there.
        """
        F = np.atleast_1d(np.asarray(forces_N, float))
        y = np.atleast_1d(np.asarray(heights_m, float))
        k = len(F)
        T = np.zeros(k) if tangential_N is None else np.atleast_1d(np.asarray(tangential_N, float))
        if k < 1 or y.shape != (k,) or T.shape != (k,) or not np.all(np.isfinite(np.r_[F, y, T])):
            raise ModelError(f"sensitivity needs k >= 1 finite forces (N), heights (m) and tangential forces (N) "
                             f"of one shape, got {F.shape}, {y.shape}, {T.shape}")
        lo, hi = self.y_range
        if np.any((y < lo) | (y > hi)):
            raise ModelError(f"contact heights must lie on the face, {lo * 1e3:g}..{hi * 1e3:g} mm, got "
                             f"{np.round(y * 1e3, 3).tolist()} mm")
        if np.any(T != 0) and not self.friction:
            raise ModelError("tangential forces need an estimator with friction=True")
        p = np.concatenate([F, y * 1e3] + ([T] if self.friction else []))
        sigma = self.markers.sigma_m if sigma_m is None else np.broadcast_to(np.asarray(sigma_m, float),
                                                                              (self.markers.n, 2))
        sol, why = self._solve(p, k, None, n_inc)
        if sol is None:
            raise ModelError(f"the beam model does not reach the contacts {np.round(F, 4).tolist()} N at "
                             f"{np.round(y * 1e3, 2).tolist()} mm: {why}")
        _, J = self._residual(sol[0], np.zeros((self.markers.n, 2)), np.asarray(sigma), True, p, k, sol[2])
        if J is None:
            raise ModelError("the beam model's tangent is singular at the contacts' equilibrium")
        J = J.copy()
        J[:, k:2 * k] *= 1e3  # per mm -> per m
        return J

    # ------------------------------------------------------------------ one fit
    def _fit(self, k, p0, disp, sigma, start: _Fit | None) -> _Fit:
        """Levenberg-Marquardt from p0 (k contacts), the beam model warm-started from ``start``."""
        n_obs = 2 * self.markers.n
        n_p = self._n_per() * k
        if k == 0:
            r, _ = self._residual(np.zeros(self.model.n_dof), disp, sigma, False)
            return _Fit(0, np.zeros(0), float(r @ r), n_obs, np.zeros(self.model.n_dof), np.zeros(self.model.n_dof),
                        np.zeros((n_obs, 0)), r)
        if n_obs - n_p < 1:
            return self._failed(k, p0, "undetermined", f"{self.markers.n} markers give {n_obs} observations for "
                                f"{n_p} unknowns of {k} contact(s): at least {n_p + 1} are needed")
        p = self._clip(np.array(p0, float), k)
        if start is not None and start.k == k and np.array_equal(p, start.p):
            u, Fext, fac = start.u, start.F_ext, start.factor  # the last frame's equilibrium is the start's
        else:
            sol, why = self._solve(p, k, start, 1 if start is not None else 4)
            if sol is None:
                return self._failed(k, p, "not converged", f"the beam model under the start contacts: {why}")
            u, Fext, fac = sol
        r, J = self._residual(u, disp, sigma, True, p, k, fac)
        chi2 = float(r @ r)
        lam, it = 1e-3, 0
        state = _Fit(k, p, chi2, n_obs - n_p, u, Fext, J, r, factor=fac)
        for it in range(1, self.max_iter + 1):
            if state.J is None:
                return self._failed(k, p, "not converged", "the tangent is singular at the fit's equilibrium")
            A, g = state.J.T @ state.J, state.J.T @ state.r
            if self._decrement(state.p, k, A, g) < CONVERGED_DECREMENT:
                state.n_iter = it - 1
                return self._check(state)
            accepted = False
            M = self._active_map(state.p, k, A, g)  # the step moves the unknowns free of their bounds only
            Ar, gr = M.T @ A @ M, M.T @ g
            for _ in range(12):
                D = np.diag(np.maximum(np.diag(Ar), 1e-12))
                try:
                    step = M @ np.linalg.solve(Ar + lam * D, -gr)
                except np.linalg.LinAlgError:
                    lam *= 10
                    continue
                pt = self._clip(state.p + step, k)
                sol, _ = self._solve(pt, k, state, 1)
                if sol is not None:
                    rt, _ = self._residual(sol[0], disp, sigma, False)
                    ct = float(rt @ rt)
                    if ct < state.chi2:
                        rt, Jt = self._residual(sol[0], disp, sigma, True, pt, k, sol[2])
                        state = _Fit(k, pt, ct, n_obs - n_p, sol[0], sol[1], Jt, rt, factor=sol[2])
                        lam = max(lam / 5, 1e-9)
                        accepted = True
                        break
                lam *= 8
            if not accepted:
                state.n_iter = it
                return self._check(state, stalled=True)
        state.n_iter = self.max_iter
        return self._failed(k, state.p, "not converged", f"no convergence in {self.max_iter} Levenberg-Marquardt "
                            f"iterations (chi2 = {state.chi2:.6g})")

    def _active_map(self, p, k, A, g) -> np.ndarray:
        """M (n_p, n_q): the unknowns free of the bounds of :meth:`_clip` that the Gauss-Newton step presses
        on, p = p₀ + M q. A force held at 0 leaves (with its tangential force, then 0 too), a height at an end
        of the face leaves, and a tangential force held at ±F is tied to its force (T = ±F)."""
        n_p = len(p)
        try:
            step = np.linalg.lstsq(A, -g, rcond=None)[0]
        except np.linalg.LinAlgError:
            return np.eye(n_p)
        lo, hi = self.y_range[0] * 1e3, self.y_range[1] * 1e3
        keep, tie = np.ones(n_p, bool), {}
        for i in range(k):
            if p[i] <= 0.0 and step[i] < 0:
                keep[i] = False
                if self.friction:
                    keep[2 * k + i] = False
            y = p[k + i]
            if (y <= lo and step[k + i] < 0) or (y >= hi and step[k + i] > 0):
                keep[k + i] = False
            if self.friction and keep[i]:
                j = 2 * k + i
                sgn = 1.0 if p[j] >= p[i] else -1.0 if p[j] <= -p[i] else 0.0
                if sgn and sgn * (step[j] - sgn * step[i]) > 0:
                    keep[j], tie[i] = False, (j, sgn)
        cols = np.flatnonzero(keep)
        M = np.zeros((n_p, len(cols)))
        for c, i in enumerate(cols):
            M[i, c] = 1.0
            if i in tie:
                M[tie[i][0], c] = tie[i][1]
        return M

    def _decrement(self, p, k, A, g) -> float:
        """The Gauss-Newton χ² decrement over the unknowns free of the bounds (:meth:`_active_map`): at a
        bound the minimum on the bounds is reached when the free unknowns' decrement vanishes."""
        M = self._active_map(p, k, A, g)
        if M.shape[1] == 0:
            return 0.0
        gr = M.T @ g
        try:
            return float(gr @ np.linalg.lstsq(M.T @ A @ M, gr, rcond=None)[0])
        except np.linalg.LinAlgError:
            return 0.0

    def _clip(self, p, k):
        """Project p onto its bounds: heights on the face, normal forces >= 0 (a contact only pushes), |T| <= F."""
        p = p.copy()
        lo, hi = self.y_range
        p[:k] = np.maximum(p[:k], 0.0)
        p[k:2 * k] = np.clip(p[k:2 * k], lo * 1e3, hi * 1e3)
        if self.friction:
            p[2 * k:] = np.clip(p[2 * k:], -p[:k], p[:k])  # |T| <= F: a friction coefficient of at most 1
        return p

    def _failed(self, k, p, status, message) -> _Fit:
        z = np.zeros(self.model.n_dof)
        return _Fit(k, np.asarray(p, float), float("inf"), 2 * self.markers.n - self._n_per() * k, z, z, None,
                    np.zeros(0), status, message)

    def _check(self, fit: _Fit, stalled: bool = False) -> _Fit:
        """Refuse a fit whose unknowns the markers do not determine (conditioning), name the weakest combination."""
        J = fit.J
        norms = np.linalg.norm(J, axis=0)
        names = self._names(fit.k)
        if np.any(norms == 0):
            fit.status, fit.message = "undetermined", f"the markers do not see {names[int(np.argmin(norms))]} at all"
            return fit
        _, s, Vt = np.linalg.svd(J / norms, full_matrices=False)
        cond = s[0] / s[-1] if s[-1] > 0 else np.inf
        if not cond <= MAX_CONDITION:
            v = np.abs(Vt[-1])
            top = [names[i] for i in np.argsort(-v)[:2]]
            fit.status = "undetermined"
            fit.message = (f"the markers cannot determine {fit.k} contact(s): the condition number of the "
                           f"equilibrated Jacobian is {cond:.3g} (> {MAX_CONDITION:g}); the least determined "
                           f"combination is mostly {' and '.join(top)}")
            return fit
        C = np.linalg.inv(J.T @ J)
        sd = np.sqrt(np.diag(C))
        k = fit.k
        F, y_sd = fit.p[:k], sd[k:2 * k] * 1e-3
        weak = [i for i in range(k) if not F[i] >= FORCE_SIGNIFICANCE * sd[i]]
        if weak:
            i = weak[0]
            fit.status = "undetermined"
            fit.message = (f"contact {i + 1} of {k}: its force {F[i]:.4g} ± {sd[i]:.2g} N is not significant "
                           f"(below {FORCE_SIGNIFICANCE:g} standard deviations)")
            return fit
        vague = [i for i in range(k) if y_sd[i] > self.max_height_sigma]
        if vague:
            i = vague[0]
            fit.status = "undetermined"
            fit.message = (f"contact {i + 1} of {k}: its height {fit.p[k + i]:.4g} ± {y_sd[i] * 1e3:.3g} mm is not "
                           f"placed within {self.max_height_sigma * 1e3:.3g} mm (half the crossbeam spacing)")
            return fit
        if stalled:
            # no step lowers chi2 any more although the Gauss-Newton decrement is not yet negligible: accepted
            # only if the decrement is below 1e-6 of chi2 (round-off of the forward solves)
            A, g = J.T @ J, J.T @ fit.r
            dec = self._decrement(fit.p, fit.k, A, g)
            if dec > 1e-6 * max(fit.chi2, 1.0):
                fit.status = "not converged"
                fit.message = f"the fit stalled with a Gauss-Newton decrement of {dec:.3g} (chi2 = {fit.chi2:.6g})"
        return fit

    def _names(self, k):
        names = [f"force {i + 1}" for i in range(k)] + [f"height {i + 1}" for i in range(k)]
        return names + ([f"tangential force {i + 1}" for i in range(k)] if self.friction else [])

    # ------------------------------------------------------------------ cold starts
    def _scan_columns(self):
        """Grid heights [m] and the unloaded finger's marker response to unit normal (and tangential) forces."""
        if self._scan is None:
            lo, hi = self.y_range
            y = np.arange(math.ceil(lo * 1e3), math.floor(hi * 1e3) + 1) * 1e-3
            fm, _ = self._front.points(y)
            B, _ = point_load(self.model, fm)
            m = 2 if self.friction else 1
            rhs = np.zeros((self.model.n_dof, len(y) * m))
            for i in range(len(y)):
                for c in range(m):
                    np.add.at(rhs[:, i * m + c], fm.dofs[i], B[i, c])
            K0 = evaluate(self.model, np.zeros(self.model.n_dof)).K_t
            du = self._system.solve(K0, rhs)
            _, Jx = marker_kinematics(self.model, self.mm, np.zeros(self.model.n_dof))
            G = np.einsum("nij,njc->nic", Jx, du[self.mm.dofs])  # (n, 2, n_grid·m)
            self._scan = (y, G.reshape(2 * self.markers.n, len(y), m))
        return self._scan

    def _cold_starts(self, k, disp, sigma, n_best: int = 3):
        y, G = self._scan_columns()
        w = (1.0 / sigma).ravel()
        obs = disp.ravel() * w
        Gw = G * w[:, None, None]
        step = 1 if k < 3 else 2
        idx = np.arange(0, len(y), step)
        combos = np.array([c for c in itertools.combinations(idx, k)
                           if all(y[c[j + 1]] - y[c[j]] >= self.min_separation - 1e-12 for j in range(k - 1))])
        if not len(combos):
            return []
        A = Gw[:, combos, :].transpose(1, 0, 2, 3).reshape(len(combos), len(obs), -1)  # (n_c, n_obs, k·m)
        M = np.einsum("coi,coj->cij", A, A)
        b = np.einsum("coi,o->ci", A, obs)
        sol = np.linalg.solve(M + 1e-12 * np.trace(M, axis1=1, axis2=2)[:, None, None] * np.eye(M.shape[1]), b[..., None])[..., 0]
        chi2 = obs @ obs - np.einsum("ci,ci->c", b, sol)
        m = 2 if self.friction else 1
        chi2[np.any(sol.reshape(len(combos), k, m)[:, :, 0] < 0, axis=1)] = np.inf  # a contact only pushes
        order = np.argsort(chi2)
        order = order[np.isfinite(chi2[order])]
        starts, used = [], []
        for c in order:
            hs = y[combos[c]]
            if any(np.max(np.abs(hs - h)) < 2e-3 for h in used):
                continue
            used.append(hs)
            f = sol[c].reshape(k, m)
            p = np.concatenate([f[:, 0], hs * 1e3] + ([np.clip(f[:, 1], -f[:, 0], f[:, 0])] if self.friction else []))
            starts.append(p)
            if len(starts) == n_best:
                break
        return starts

    def _cold_fit(self, k, disp, sigma) -> _Fit:
        best = None
        for p0 in self._cold_starts(k, disp, sigma):
            fit = self._fit(k, p0, disp, sigma, None)
            if best is None or _better(fit, best):
                best = fit
        return best if best is not None else self._failed(k, np.zeros(0), "undetermined",
                                                          f"no {k} contact heights {self.min_separation * 1e3:g} mm "
                                                          "apart fit on the face")

    # ------------------------------------------------------------------ the frame
    def update(self, disp_m, sigma_m=None) -> Estimate:
        """Estimate the contacts of one frame: observed marker displacements (n, 2) [m] (deviations (n, 2) [m])."""
        t0 = time.perf_counter()
        self.n_solves = 0
        disp, sigma = self._observations(disp_m, sigma_m)
        tried: dict[int, _Fit] = {}
        chosen = None
        if self._warm is not None and self._warm.k > 0:
            chosen = self._warm_fit(disp, sigma, tried)
        if chosen is None:
            chosen = self._select(disp, sigma, tried)
        self._warm = chosen if chosen.status == "ok" else None
        return self._estimate(chosen, tried, time.perf_counter() - t0, disp, sigma)

    def _observations(self, disp_m, sigma_m):
        n = self.markers.n
        disp = np.asarray(disp_m, float)
        if disp.shape != (n, 2) or not np.all(np.isfinite(disp)):
            raise ModelError(f"a frame needs finite (ux, uy) displacements of the {n} markers (m), got shape "
                             f"{disp.shape}")
        sigma = self.markers.sigma_m if sigma_m is None else np.broadcast_to(np.asarray(sigma_m, float), (n, 2))
        if not np.all(np.isfinite(sigma)) or np.any(sigma <= 0):
            raise ModelError("marker standard deviations must be positive (m)")
        return disp, np.array(sigma)

    def _warm_fit(self, disp, sigma, tried) -> _Fit | None:
        """The last frame's contacts refit from its estimate and equilibrium; None unless determined and consistent."""
        w = self._warm
        fit = self._fit(w.k, w.p, disp, sigma, w)
        tried[w.k] = fit
        return fit if fit.status == "ok" and fit.p_value >= ALPHA else None

    def _select(self, disp, sigma, tried) -> _Fit:
        """The contact-count criterion of the module docstring, from cold starts (and a warm fit if consistent)."""
        current = self._fit(0, np.zeros(0), disp, sigma, None)
        tried[0] = current
        for k in range(1, self.max_contacts + 1):
            if current.p_value >= ALPHA:
                break
            fit = self._cold_fit(k, disp, sigma)
            if k in tried and _better(tried[k], fit):
                fit = tried[k]
            tried[k] = fit
            if fit.status == "not converged" and k < self.max_contacts:
                continue  # no evidence either way (a k-contact model can stall on k + 1 contacts' data): try k + 1
            if fit.status != "ok":
                if current.k == 0 and fit.status == "undetermined":
                    return fit  # there is a load (no contact is inconsistent) but the markers cannot place it
                break
            if current.chi2 - fit.chi2 < _chi2_ppf(1 - ALPHA, self._n_per() * (k - current.k)):
                break
            current = fit
        return current

    def _estimate(self, fit: _Fit, tried, wall, disp, sigma) -> Estimate:
        cands = tuple(dict(k=int(k), chi2=float(f.chi2), dof=int(f.dof), p_value=float(f.p_value), status=f.status)
                      for k, f in sorted(tried.items()))
        k = fit.k
        if fit.status != "ok":
            z = np.zeros(0)
            return Estimate(fit.status, fit.message, k, z, z, z, np.zeros((0, 0)), z, z, z, float("nan"), fit.dof,
                            float("nan"), False, cands, fit.n_iter, self.n_solves, np.zeros((self.markers.n, 2)),
                            fit.u, wall)
        C = np.linalg.inv(fit.J.T @ fit.J) if k else np.zeros((0, 0))
        scale = np.ones(len(fit.p))
        scale[k:2 * k] = 1e-3  # heights from mm to m
        C = C * np.outer(scale, scale)
        sd = np.sqrt(np.diag(C))
        F, y, T = self._split(fit.p, k)
        x, _ = marker_kinematics(self.model, self.mm, fit.u, jacobian=False)
        p_val = fit.p_value
        consistent = bool(p_val >= ALPHA)
        msg = (f"{k} contact(s), chi2 = {fit.chi2:.4g} for {fit.dof} degrees of freedom (p = {p_val:.3g}): "
               + ("consistent with the stated noise" if consistent else
                  "NOT consistent with the stated noise (more contacts, friction or a larger sigma?)"))
        lo, hi = self.y_range
        edge = [i for i in range(k) if min(y[i] - lo, hi - y[i]) < 1e-9]
        if edge:
            msg += f"; contact(s) {[i + 1 for i in edge]} at the end of the face (the bound, not a minimum)"
        return Estimate("ok", msg, k, F.copy(), y.copy(), T.copy(), C, sd[:k], sd[k:2 * k],
                        sd[2 * k:3 * k] if self.friction else np.zeros(k), fit.chi2, fit.dof, p_val, consistent,
                        cands, fit.n_iter, self.n_solves, x - self.X, fit.u, wall)


def _better(a: _Fit, b: _Fit) -> bool:
    if (a.status == "ok") != (b.status == "ok"):
        return a.status == "ok"
    return a.chi2 < b.chi2


class _FrontFace:
    """Fast lookup of the front face's material points at heights y (the contact points)."""

    def __init__(self, model: FrameModel, design):
        es = member_elements(model, "front")
        ends = beam_ends(model)[es]
        order = np.argsort(ends[:, 0, 1])
        self.elem = es[order]
        self.ya, self.yb = ends[order, 0, 1], ends[order, 1, 1]
        self.model = model
        self.offset = design.h_front / 2

    def points(self, y):
        """MarkerMap of the face points at heights y (k,) [m] and dξ/dy (k,) [1/m]."""
        y = np.asarray(y, float)
        j = np.clip(np.searchsorted(self.yb, y), 0, len(self.elem) - 1)
        e = self.elem[j]
        L = self.yb[j] - self.ya[j]
        xi = np.clip((y - self.ya[j]) / L, 0.0, 1.0)
        o = np.column_stack([np.full(len(y), -self.offset), np.zeros(len(y))])  # the outer face at -x
        return MarkerMap(elem=e, xi=xi, o=o, dofs=self.model.dofs[e]), 1.0 / L


def finger_parts(finger, design=None) -> tuple:
    """(model, design) of a :class:`corot.Finger`, or of the old form (a FrameModel and ``design``, with a
    DeprecationWarning): the model's own design unless ``design`` is given, and a ModelError when a given
    design is not the model's or neither has one (never the Table I default in silence)."""
    if isinstance(finger, Finger):
        if design is not None and design != finger.design:
            raise ModelError("design= differs from the finger's design: pass the Finger alone")
        return finger.model, finger.design
    if not isinstance(finger, FrameModel):
        raise ModelError(f"expected a corot.Finger, got {type(finger).__name__}")
    warnings.warn("MarkerEstimator(model, markers, design=...) is deprecated and goes in the next release: pass "
                  "a corot.Finger(design, spec), which carries both", DeprecationWarning, stacklevel=3)
    own = finger.design
    if design is None and own is None:
        raise ModelError("this model carries no design (a generic frame): pass corot.Finger(design, spec)")
    if design is not None and own is not None and design != own:
        raise ModelError("design= is not the design this model was built from: pass corot.Finger(design, spec)")
    return finger, own if design is None else design


def estimate_contacts(finger, markers: MarkerSet, design=None, **kw) -> Estimate:
    """One frame, cold: the contacts that the observed displacements of ``markers`` show (see the module docstring).
    ``finger``: a :class:`corot.Finger` (a FrameModel with ``design=``: deprecated, as :class:`MarkerEstimator`)."""
    est = MarkerEstimator(finger, markers, design=design, **kw)
    return est.update(markers.disp_m, markers.sigma_m)
