"""The grip force from one finger's markers, the load model chosen by the data; two fingers composed (issue #30).

Per frame, :class:`GraspReader` fits four models of the contact (:class:`corot.patch.PatchEstimator`): a point
or an elliptic patch, frictionless or frictional (the load follows the deformed face in all four), and chooses:

1. **the extent**, by the likelihood-ratio test of the patch against the point in the frictional class (the
   superset): Δχ² = χ²_point − χ²_patch against the (1 − 2α) quantile of χ²₁ (e >= 0 is a bound: under the
   point the statistic is ½χ²₀ + ½χ²₁, Chernoff 1954), α = :data:`ALPHA`;
2. **friction, detected**: Δχ² = χ²_frictionless − χ²_frictional of the chosen load model against the (1 − α)
   quantile of χ²₁ (false-flag rate α on frictionless data, ``tests/test_grasp_reading.py``);
3. **friction, excluded**: where it is not detected, the frictionless reading is taken only if the data exclude
   a friction that would bias it by more than :data:`BIAS_TOLERANCE` (1 %) of the grip force, an equivalence
   test at level α: |F₁ − F₀| + z₁₋α·√(σ₁² − σ₀²) <= 1 % F₀ (F₀, σ₀ the frictionless grip force and its 1σ,
   F₁, σ₁ the frictional; the difference's deviation is Hausman's). Otherwise the frictional reading is the grip force, flagged "friction
   not excluded": a frictional grasp is never read as frictionless unless the markers show its friction does not
   matter. ``friction="none"`` (a contact known frictionless) or ``"always"`` overrides the choice.

The grip force is the x component of the chosen fit's resultant (in the finger's undeformed axes: across the
face, into the finger; the patch's normal and tangential forces turned with the face) [N] with its 1σ from the
fit's covariance (the estimator's own Cramér–Rao bound at the estimate); the tangential force is its y
component (along the fingers). A chosen fit whose χ² is above its (1 − α) quantile is
flagged "not consistent" (a second contact, or a larger noise).

:func:`read_two_fingers` composes two readings (each in its finger's own frame, x into the finger, y along it
to the tip) into the grasp's: the grip force is the inverse-variance mean of the two normal forces, their
difference is tested against zero (without an external load across the gripper the two normal forces balance),
and the load the fingers hold along y is −(T_right + T_left) [N] (the force on the object).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .estimate import MarkerEstimator
from .model import FrameModel, ModelError
from .spec import Finger
from .patch import PatchEstimator, PatchFit, PatchLoad, chi2_ppf, chi2_sf

__all__ = ["ALPHA", "BIAS_TOLERANCE", "FRICTION_MODES", "GraspReading", "GraspReader", "TwoFingerReading",
           "read_two_fingers"]

ALPHA = 0.05  # level of every test of the reading
BIAS_TOLERANCE = 0.01  # friction that biases the frictionless grip force by less than this is negligible
FRICTION_MODES = ("auto", "none", "always")


def _z(q: float) -> float:
    from scipy.special import ndtri

    return float(ndtri(q))


@dataclass(frozen=True)
class GraspReading:
    """One finger's grasp from one frame of markers.

    status : "ok" or why not; model : "point" or "patch"; frictional : the frictional fit was used
    grip_force_N, grip_sigma_N : the resultant on the finger across the undeformed face (+x into it) and its 1σ [N]
    centroid_m, half_width_m : where it acts and the patch's half-width (0 for a point) [m]
    tangential_N, tangential_sigma_N : the resultant along the undeformed face (+y) and its 1σ [N]
    normal_N, along_N : the fitted patch's normal and tangential resultants (turned with the face) [N]
    tests : the statistics of the choice (module docstring): extent_dchi2, extent_threshold, friction_dchi2,
        friction_threshold, friction_detected, equivalence_bound_N (|F₁ − F₀| + z·√(σ₁² − σ₀²)), friction_excluded
    flags : what a user must know ("friction detected", "friction not excluded", "not consistent", ...)
    fits : {"point", "patch", "point+friction", "patch+friction"}: the PatchFit of each model
    """

    status: str
    message: str
    model: str
    frictional: bool
    grip_force_N: float
    grip_sigma_N: float
    centroid_m: float
    half_width_m: float
    tangential_N: float
    tangential_sigma_N: float
    chi2: float
    dof: int
    tests: dict
    flags: tuple
    fits: dict
    normal_N: float = float("nan")
    along_N: float = float("nan")

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def to_json(self) -> dict:
        def num(v):
            return float(v) if isinstance(v, (int, float, np.floating)) and math.isfinite(v) else None

        ok = self.ok
        keys = ("grip_force_N", "grip_sigma_N", "centroid_m", "half_width_m", "tangential_N", "tangential_sigma_N",
                "chi2")
        out = {"status": self.status, "message": self.message, "model": self.model if ok else None,
               "frictional": bool(self.frictional) if ok else None, "dof": int(self.dof),
               "flags": list(self.flags)}
        out.update({k: num(getattr(self, k)) if ok else None for k in keys})
        out["tests"] = {k: (bool(v) if isinstance(v, (bool, np.bool_)) else num(v)) for k, v in self.tests.items()}
        return out


class GraspReader:
    """The grip force on one finger from its markers, frame by frame (module docstring).

    Parameters
    ----------
    model, markers, design : the finger's FrameModel, its MarkerSet and FinRayDesign
    friction : "auto" (chosen by the data), "none" (a contact known frictionless) or "always"
    backend : beam-model backend
    """

    def __init__(self, model: FrameModel, markers, design=None, friction: str = "auto", backend: str = "auto"):
        if friction not in FRICTION_MODES:
            raise ModelError(f"friction must be one of {FRICTION_MODES}, got {friction!r}")
        self.friction = friction
        if design is not None and design != model.design:  # never a finger read with another finger's design
            raise ModelError("design differs from the model's own design: build the model from it (corot.Finger)")
        self._cold = MarkerEstimator(Finger.of(model), markers, max_contacts=1, backend=backend)
        self._est = {(patch, fr): PatchEstimator(model, markers, design, patch=patch, friction=fr, backend=backend)
                     for patch in (False, True) for fr in (False, True)}
        self.markers = self._cold.markers
        self._last: PatchLoad | None = None

    def reset(self) -> None:
        self._last = None
        for e in self._est.values():
            e.reset()

    def update(self, disp_m, sigma_m=None) -> GraspReading:
        """The reading of one frame: marker displacements (n, 2) [m], deviations (n, 2) [m] (default the set's)."""
        sigma = self.markers.sigma_m if sigma_m is None else np.broadcast_to(np.asarray(sigma_m, float),
                                                                              (self.markers.n, 2))
        start = self._last
        if start is None:
            e = self._cold.update(disp_m, sigma)
            if not (e.ok and e.n_contacts == 1):
                return _refused(f"no contact to start from: {e.message}")
            start = PatchLoad(float(e.forces_N[0]), float(e.heights_m[0]))
        fits = {k: est.fit(disp_m, sigma, start) for k, est in self._est.items()}
        reading = self._choose(fits)
        self._last = PatchLoad(reading.normal_N, reading.centroid_m, reading.half_width_m,
                               reading.along_N) if reading.ok else None
        return reading

    def _choose(self, fits: dict) -> GraspReading:
        names = {(False, False): "point", (True, False): "patch", (False, True): "point+friction",
                 (True, True): "patch+friction"}
        named = {names[k]: f for k, f in fits.items()}
        tests = {}
        patch = _lr(fits[(False, True)], fits[(True, True)], chi2_ppf(1 - 2 * ALPHA, 1), tests, "extent")
        if not fits[(patch, True)].ok and not fits[(patch, False)].ok:
            patch = not patch
        f0, f1 = fits[(patch, False)], fits[(patch, True)]
        if not (f0.ok or f1.ok):
            return _refused(f"no model fits: {f0.message}; {f1.message}", named)
        detected = _lr(f0, f1, chi2_ppf(1 - ALPHA, 1), tests, "friction")
        tests["friction_detected"] = bool(detected)
        flags = []
        excluded = False
        if f0.ok and f1.ok:
            bound = abs(f1.resultant_N[0] - f0.resultant_N[0]) + _z(1 - ALPHA) * math.sqrt(
                max(f1.resultant_cov[0, 0] - f0.resultant_cov[0, 0], 0.0))
            tests["equivalence_bound_N"] = bound
            excluded = bool(bound <= BIAS_TOLERANCE * f0.resultant_N[0])
        tests["friction_excluded"] = excluded
        if self.friction == "none":
            use = False
        elif self.friction == "always":
            use = True
        else:
            use = bool(detected or not excluded)
        chosen = f1 if use else f0
        if not chosen.ok:
            chosen, use = (f0, False) if f0.ok else (f1, True)
            flags.append(f"the {'frictional' if not use else 'frictionless'} fit failed: {fits[(patch, not use)].message}")
        if detected:
            flags.append("friction detected")
        elif self.friction == "auto" and use:
            flags.append("friction not excluded: frictional reading (a frictionless one could be biased by up to "
                         f"{100 * tests['equivalence_bound_N'] / max(f0.resultant_N[0], 1e-300):.1f} %)"
                         if f0.ok else "friction not excluded: frictional reading")
        elif self.friction == "none" and not excluded and f1.ok:
            flags.append("friction not excluded (read frictionless as told)")
        if chosen.chi2 > chi2_ppf(1 - ALPHA, chosen.dof):
            flags.append(f"not consistent with the noise (chi2 = {chosen.chi2:.4g} for {chosen.dof} dof)")
        ld = chosen.load
        msg = (f"{'patch' if patch else 'point'}{', frictional' if use else ', frictionless'}: F_x = "
               f"{chosen.resultant_N[0]:.4f} ± {math.sqrt(chosen.resultant_cov[0, 0]):.4f} N at "
               f"{ld.centroid_m * 1e3:.2f} mm")
        R, RC = chosen.resultant_N, chosen.resultant_cov
        return GraspReading("ok", msg, "patch" if patch else "point", use, float(R[0]), math.sqrt(RC[0, 0]),
                            ld.centroid_m, ld.half_width_m, float(R[1]), math.sqrt(RC[1, 1]), chosen.chi2,
                            chosen.dof, tests, tuple(flags), named, ld.force_N, ld.tangential_N)


def _lr(small: PatchFit, big: PatchFit, threshold: float, tests: dict, name: str) -> bool:
    """Likelihood-ratio test of nested fits: True when the bigger model is significant (or the smaller failed)."""
    tests[f"{name}_threshold"] = threshold
    if not (small.ok and big.ok):
        tests[f"{name}_dchi2"] = float("nan")
        return bool(big.ok)
    d = small.chi2 - big.chi2
    tests[f"{name}_dchi2"] = d
    return bool(d > threshold)


def _refused(message: str, fits=None) -> GraspReading:
    nan = float("nan")
    return GraspReading("undetermined", message, "", False, nan, nan, nan, nan, nan, nan, nan, 0, {}, (), fits or {})


@dataclass(frozen=True)
class TwoFingerReading:
    """A two-finger grasp read from both fingers' markers (:func:`read_two_fingers`).

    grip_force_N, grip_sigma_N : inverse-variance mean of the two normal forces and its 1σ [N]
    imbalance_N, imbalance_p : F_right − F_left [N] and P(|Z| > |imbalance|/σ) (small: the normal forces do not
        balance: an external load across the gripper, or a reading to distrust)
    held_load_N, held_sigma_N : −(T_right + T_left): the load the fingers hold on the object along y [N]
    right, left : the two GraspReadings; flags : both fingers' flags, by side
    """

    status: str
    message: str
    grip_force_N: float
    grip_sigma_N: float
    imbalance_N: float
    imbalance_p: float
    held_load_N: float
    held_sigma_N: float
    right: GraspReading
    left: GraspReading
    flags: tuple

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def to_json(self) -> dict:
        ok = self.ok
        vals = {k: (float(getattr(self, k)) if ok else None) for k in
                ("grip_force_N", "grip_sigma_N", "imbalance_N", "imbalance_p", "held_load_N", "held_sigma_N")}
        return {"status": self.status, "message": self.message, **vals, "flags": list(self.flags),
                "right": self.right.to_json(), "left": self.left.to_json()}


def read_two_fingers(right: GraspReading, left: GraspReading) -> TwoFingerReading:
    """The grasp of two fingers from their per-finger readings (module docstring)."""
    flags = tuple(f"{side}: {f}" for side, r in (("right", right), ("left", left)) for f in r.flags)
    if not (right.ok and left.ok):
        bad = [f"{side}: {r.message}" for side, r in (("right", right), ("left", left)) if not r.ok]
        nan = float("nan")
        return TwoFingerReading("undetermined", "; ".join(bad), nan, nan, nan, nan, nan, nan, right, left, flags)
    w = np.array([1 / right.grip_sigma_N**2, 1 / left.grip_sigma_N**2])
    grip = float((w[0] * right.grip_force_N + w[1] * left.grip_force_N) / w.sum())
    d = right.grip_force_N - left.grip_force_N
    sd = math.hypot(right.grip_sigma_N, left.grip_sigma_N)
    p = float(chi2_sf((d / sd) ** 2, 1))
    held = -(right.tangential_N + left.tangential_N)
    held_sd = math.hypot(right.tangential_sigma_N, left.tangential_sigma_N)
    if p < ALPHA:
        flags += (f"the normal forces do not balance: {d:+.4f} ± {sd:.4f} N (p = {p:.3g})",)
    msg = f"grip force {grip:.4f} ± {1 / math.sqrt(w.sum()):.4f} N, held load {held:+.4f} ± {held_sd:.4f} N"
    return TwoFingerReading("ok", msg, grip, float(1 / math.sqrt(w.sum())), d, p, held, held_sd, right, left, flags)
