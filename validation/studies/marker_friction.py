"""Friction in the marker estimator: the tangential force per contact, measured on frames with known loads.

:func:`friction_frames` is the measurement: given a displaced finger (a callable that returns the
displacements of a :class:`corot.markers.MarkerSet`'s material points) and the true contacts, it adds
Gaussian noise to the markers' displacements, runs :class:`corot.estimate.MarkerEstimator` with
``friction=True`` frame after frame (warm-started) and scores the normal force, the height and the
tangential force of each contact. It does not care where the displaced finger comes from:

- the frictional continuum reference of issue #24 (``reference_fem/contact/``, a rigid object pressed
  with Coulomb friction): wrap its sampler of displacements at member centre-line points with
  :func:`points_sampler`, and pass the resultant normal and tangential forces and their points of
  action as the truth;
- the beam model itself (:func:`beam_model_sampler`): oblique point forces at face points, solved under
  force control. The reference's pads are frictionless (their tangential DOFs are free), so until the
  frictional reference lands this is the only source of frames with tangential loads: a consistency
  check of the estimator on its own model (noise, identifiability, the count criterion), not a
  validation against an independent solution.

:func:`friction_study` runs the consistency check on single contacts along the face and on pairs 20–36 mm
apart, with tangential forces at the sliding limit of μ_f = 0.5 (T = ±0.5 F); the issue's target is a
tangential force error of at most 0.1 × the normal force.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from corot import from_design, solve_path
from corot.estimate import MarkerEstimator
from corot.spec import Finger
from corot.markers import (
    MarkerSet,
    front_face_point,
    locate,
    marker_kinematics,
    point_load,
)
from corot.model import ModelError
from corot.placement import place_markers
from corot import Loading, PathControls
from geometry import FinRayDesign

__all__ = ["ContactTruth", "FrictionFrames", "friction_frames", "points_sampler", "beam_model_sampler",
           "friction_on_grasp", "friction_study", "T_TARGET"]

#: The issue's target: the tangential force's error at most this fraction of the normal force.
T_TARGET = 0.1


@dataclass(frozen=True)
class ContactTruth:
    """True contacts: normal forces (k,) [N] (+x into the finger), tangential forces (k,) [N] (+y) and the
    heights of their points of action on the front face (k,) [m]."""

    normal_N: tuple
    tangential_N: tuple
    heights_m: tuple

    def __post_init__(self) -> None:
        k = len(self.normal_N)
        if k < 1 or len(self.tangential_N) != k or len(self.heights_m) != k:
            raise ModelError(f"a contact truth needs k >= 1 normal forces (N), tangential forces (N) and heights "
                             f"(m) of one length, got {len(self.normal_N)}, {len(self.tangential_N)}, "
                             f"{len(self.heights_m)}")


@dataclass(frozen=True)
class FrictionFrames:
    """Scores of noisy frames of one displaced finger.

    Attributes
    ----------
    truth : ContactTruth
    count_ok : (n_frames,) the estimate was "ok" with the true number of contacts
    t_err : (n_frames, k) (T_est − T) / F per contact, contacts matched by height [-] (NaN where the count is wrong)
    f_err : (n_frames, k) (F_est − F) / F [-]
    y_err : (n_frames, k) y_est − y [m]
    t_cov : (n_frames, k) the reported 1σ of T covers the truth
    t_sig : (n_frames, k) the reported standard deviation of T over F [-]
    messages : the estimates' messages
    """

    truth: ContactTruth
    count_ok: np.ndarray
    t_err: np.ndarray
    f_err: np.ndarray
    y_err: np.ndarray
    t_cov: np.ndarray
    t_sig: np.ndarray
    messages: tuple = field(repr=False)

    def within(self, limit: float = T_TARGET) -> float:
        """Share of frames with the right count and every |T error| <= ``limit`` × its normal force."""
        ok = self.count_ok & np.all(np.abs(np.nan_to_num(self.t_err, nan=np.inf)) <= limit, axis=1)
        return float(np.mean(ok))


def points_sampler(displacement_at, design):
    """A sampler of :func:`friction_frames` from ``displacement_at(points (n, 2) [m]) -> (n, 2) [m]``, a displaced
    finger sampled at undeformed material points (the frictional reference's, for instance)."""

    def sample(markers: MarkerSet) -> np.ndarray:
        return np.asarray(displacement_at(markers.material_points(design)), float)

    return sample


def beam_model_sampler(model, design, truth: ContactTruth, n_inc: int = 10):
    """The beam model under the true contacts as dead point forces at the front face's material points (the
    consistent load of :func:`corot.markers.point_load`), and a sampler of its marker displacements.

    Raises ModelError if the force-controlled path does not converge or snaps (a frame past a snap is not the
    loaded finger's connected state).
    """
    fm = front_face_point(model, design, truth.heights_m)
    B, _ = point_load(model, fm)
    F = np.zeros(model.n_dof)
    f = np.column_stack([truth.normal_N, truth.tangential_N])
    np.add.at(F, fm.dofs, np.einsum("kij,ki->kj", B, f))
    res = solve_path(model, Loading.of(model, loads=F), PathControls.of(n_inc=n_inc))
    if not res.converged or res.snaps:
        raise ModelError(f"the beam model under {truth} {'snaps' if res.converged else 'does not converge'}: "
                         f"{res.message}")

    def sample(markers: MarkerSet) -> np.ndarray:
        x, _ = marker_kinematics(model, locate(model, markers, design), res.u, jacobian=False)
        return x - markers.material_points(design)

    return sample


def friction_frames(sample, truth: ContactTruth, markers: MarkerSet, model, design, n_frames: int = 10,
                    sigma: float = 0.05e-3, seed=0, estimator: MarkerEstimator | None = None) -> FrictionFrames:
    """``n_frames`` noisy frames of the displaced finger ``sample`` (see the module docstring), estimated with
    friction, one after another (warm-started from the first, noise-free, frame), scored against ``truth``."""
    est = MarkerEstimator(Finger.of(model), markers, friction=True) if estimator is None else estimator
    est.reset()
    clean = np.asarray(sample(markers), float)
    if clean.shape != (markers.n, 2) or not np.all(np.isfinite(clean)):
        raise ModelError(f"the sampler must return finite (n, 2) displacements of the {markers.n} markers (m), "
                         f"got shape {clean.shape}")
    rng = np.random.default_rng(seed)
    sig = np.full(clean.shape, sigma)
    est.update(clean, sig)
    k = len(truth.normal_N)
    order_t = np.argsort(truth.heights_m)
    Ft, Tt, yt = (np.asarray(v, float)[order_t] for v in (truth.normal_N, truth.tangential_N, truth.heights_m))
    rows = {n: np.full((n_frames, k), np.nan) for n in ("t", "f", "y", "s")}
    cov = np.zeros((n_frames, k), bool)
    ok = np.zeros(n_frames, bool)
    msgs = []
    for i in range(n_frames):
        e = est.update(clean + rng.normal(0.0, sigma, clean.shape), sig)
        msgs.append(e.message)
        if not (e.ok and e.n_contacts == k):
            continue
        o = np.argsort(e.heights_m)
        ok[i] = True
        rows["t"][i] = (e.tangential_N[o] - Tt) / Ft
        rows["f"][i] = (e.forces_N[o] - Ft) / Ft
        rows["y"][i] = e.heights_m[o] - yt
        rows["s"][i] = e.tangential_sigma_N[o] / Ft
        cov[i] = np.abs(e.tangential_N[o] - Tt) <= e.tangential_sigma_N[o]
    return FrictionFrames(truth, ok, rows["t"], rows["f"], rows["y"], cov, rows["s"], tuple(msgs))


def friction_on_grasp(displacement_at, truth: ContactTruth, design=None, n_markers: int = 24,
                      sigma: float = 0.05e-3, n_frames: int = 10, seed=0) -> FrictionFrames:
    """The hook for the frictional reference: its displaced finger, sampled at undeformed points
    (``displacement_at(points (n, 2) [m]) -> (n, 2) [m]``), seen by ``n_markers`` side-face markers placed with
    friction (:func:`corot.placement.place_markers`), ``n_frames`` noisy frames at ``sigma`` [m], scored against
    the reference's resultant normal and tangential forces and their points of action (``truth``).

    ``result.within()`` is the share of frames meeting the issue's target (|T error| <= 0.1 F).
    """

    design = FinRayDesign() if design is None else design
    model = from_design(design)
    markers = place_markers(model, design, n_markers, sigma=sigma, friction=True).markers
    return friction_frames(points_sampler(displacement_at, design), truth, markers, model, design, n_frames, sigma,
                           seed)


def friction_cases(design, mu: float = 0.5) -> list[ContactTruth]:
    """Single contacts at nodes 2–8 and midway, 0.3 and 0.6 N, T = ±μ·F (alternating), and pairs 20–36 mm
    apart (0.4/0.3 and 0.6/0.45 N) with T = +μ·F at the lower contact and −μ·F at the upper one."""
    pitch = design.crossbeam_spacing
    out = []
    for i, y in enumerate(np.arange(2, 8.01, 0.5) * pitch):
        for F in (0.3, 0.6):
            sgn = 1.0 if i % 2 == 0 else -1.0
            out.append(ContactTruth((F,), (sgn * mu * F,), (float(y),)))
    for a, b in ((2 * pitch, 5 * pitch), (3 * pitch, 6.5 * pitch), (2.5 * pitch, 7 * pitch), (4 * pitch, 6.5 * pitch)):
        for F in ((0.4, 0.3), (0.6, 0.45)):
            out.append(ContactTruth(F, (mu * F[0], -mu * F[1]), (float(a), float(b))))
    return out


def friction_study(model, design, layouts: dict, mu: float = 0.5, n_frames: int = 10, sigma: float = 0.05e-3,
                   seed: int = 0, cases=None) -> dict:
    """The beam-model consistency check of ``cases`` (default :func:`friction_cases`) per layout (name ->
    MarkerSet): per layout and contact count, the RMS and largest |T error| / F, the share of frames within
    ``T_TARGET`` and the 1σ coverage of T."""
    cases = friction_cases(design, mu) if cases is None else list(cases)
    out = {}
    for name, ms in layouts.items():
        ms = ms.with_observations(np.zeros((ms.n, 2)), np.full((ms.n, 2), sigma))
        est = MarkerEstimator(Finger.of(model), ms, friction=True)
        res = [friction_frames(beam_model_sampler(model, design, c), c, ms, model, design, n_frames, sigma,
                               [seed, i], est) for i, c in enumerate(cases)]
        for k in (1, 2):
            sel = [r for r in res if len(r.truth.normal_N) == k]
            if not sel:
                continue
            t = np.concatenate([r.t_err[r.count_ok].ravel() for r in sel])
            out[(name, k)] = {
                "frames": int(sum(len(r.count_ok) for r in sel)),
                "count_rate": float(np.mean(np.concatenate([r.count_ok for r in sel]))),
                "t_rms": float(np.sqrt(np.mean(t**2))) if len(t) else float("nan"),
                "t_max": float(np.abs(t).max()) if len(t) else float("nan"),
                "within": float(np.mean([r.within() for r in sel])),
                "t_cov": float(np.mean(np.concatenate([r.t_cov[r.count_ok].ravel() for r in sel]))),
                "f_rms": float(np.sqrt(np.nanmean(np.concatenate([r.f_err[r.count_ok].ravel() for r in sel])**2))),
            }
    return out
