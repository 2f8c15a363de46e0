"""Frames in, contact forces out: detection, tracking and the marker estimator, warm-started frame to frame.

Per frame (:meth:`See.update`):

1. the dots (:func:`corot.camera.detect.detect_dots`, the closing's disc sized to the dots at this
   camera's scale);
2. their identities (:class:`corot.camera.track.Tracker`: the previous estimate's deformed finger
   predicts, the assignment matches, the gate and the area test drop what is not a whole dot);
3. the matched dots' positions in the finger plane, X = camera⁻¹(u, v) [mm], their displacements
   from the layout's material points, and standard deviations per component
   σ = sqrt(σ_layout² + (σ_px / s)²), σ_layout the layout file's (what the beam model cannot explain:
   its own error, the print) and σ_px the centroid's, s the camera's scale at the dot [px/mm];
4. the contacts: :class:`corot.estimate.MarkerEstimator` on the visible dots (one estimator per set
   of visible dots, the last few kept, each warm-started from its own last frame: a hidden dot is
   dropped, never guessed);
5. the outlier test: a dot whose residual against the fit has χ² (two components, whitened) above
   the 99.9 % quantile of χ² with 2 degrees of freedom (13.8) is dropped and the frame estimated
   again, at most ``max_outliers`` times;
6. the dots are matched again on the estimate's prediction until no more are matched (at most
   three rounds; in a steady stream the second match finds the same dots and costs only the
   match): a loaded first frame, or a jump between frames, is found from the dots that moved least.

A frame with fewer than ``min_dots`` dots is a reading with status "too few dots" and no numbers.
:meth:`See.tare` takes an image of the unloaded finger as the dots' printed places (their displacements are
then measured from there, not from the layout's points).
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from corot.estimate import MarkerEstimator
from corot.markers import front_face_point, marker_kinematics
from corot.model import ModelError
from corot.spec import Finger

from .detect import detect_dots, to_gray
from .model import Camera
from .track import Tracker

__all__ = ["See", "SeeOptions", "CameraReading", "OUTLIER_CHI2"]

OUTLIER_CHI2 = 13.8155  # chi-square with 2 degrees of freedom at 99.9 %: -2 ln(0.001)


@dataclass(frozen=True)
class SeeOptions:
    """radius_mm: the printed dots' radius [mm]; min_dots: the fewest dots a frame is estimated from; max_contacts,
    friction: the estimator's; gate, area_tolerance: the tracker's tests; max_outliers: dots the outlier test may
    drop per frame; estimators: how many estimators (sets of visible dots) are kept warm."""

    radius_mm: float = 0.35
    min_dots: int = 6
    max_contacts: int = 1
    friction: bool = False
    gate: float = 0.45
    area_tolerance: float = 0.35
    max_outliers: int = 2
    estimators: int = 8

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius_mm) and 0.05 <= self.radius_mm <= 5):
            raise ModelError(f"--dot-radius must lie in 0.05..5 mm, got {self.radius_mm!r} mm")
        if not (isinstance(self.min_dots, int) and self.min_dots >= 3):
            raise ModelError(f"--min-dots must be an integer >= 3, got {self.min_dots!r}")
        if not 0 < self.gate < 0.5:
            raise ModelError(f"gate must lie in (0, 0.5) of the distance to the nearest dot, got {self.gate!r}")


@dataclass(frozen=True)
class CameraReading:
    """One frame's contacts: ``status`` ("ok", "undetermined", "not converged", "too few dots"), ``message``, the
    estimate (:class:`corot.estimate.Estimate`, None without one), the dots used / hidden / rejected, the observed
    positions ``x_mm`` (n, 2) and ``sigma_mm`` (n, 2) in the estimator's marker format (nan where not used), the
    image positions ``uv`` (n, 2) [px] and the time of the frame [s]."""

    frame: int
    status: str
    message: str
    estimate: object
    n_dots: int
    n_hidden: int
    n_rejected: int
    x_mm: np.ndarray = field(repr=False)
    sigma_mm: np.ndarray = field(repr=False)
    uv: np.ndarray = field(repr=False)
    wall_time_s: float = float("nan")

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def to_json(self) -> dict:
        """JSON-ready (no NaN): the estimate's fields when there is one, nulls with the status's reason if not."""
        e = self.estimate
        out = {"frame": self.frame, "status": self.status, "message": self.message, "dots_used": self.n_dots,
               "dots_hidden": self.n_hidden, "dots_rejected": self.n_rejected}
        keys = ("n_contacts", "forces_N", "force_sigma_N", "heights_m", "height_sigma_m", "tangential_N",
                "tangential_sigma_N", "covariance", "chi2", "dof", "p_value", "consistent")
        ej = e.to_json() if e is not None else {}
        for k in keys:
            out[k] = ej.get(k)
        def pairs(a):
            return [None if not np.all(np.isfinite(p)) else [round(float(p[0]), 5), round(float(p[1]), 5)] for p in a]

        out["pos_mm"] = pairs(self.x_mm)  # the observed positions in the finger plane, null where not used
        out["sigma_mm"] = pairs(self.sigma_mm)
        out["wall_time_s"] = float(self.wall_time_s)
        return out


class See:
    """The streaming pipeline: ``update(image)`` -> :class:`CameraReading`, ``run(frames)`` -> readings.

    Parameters
    ----------
    camera : Camera with its finger plane (``corot.camera.load_camera``)
    markers : the layout (MarkerSet, its ``sigma_m`` the stated σ per marker)
    model : the beam model (FrameModel) of ``design``
    design : FinRayDesign
    options : SeeOptions
    backend : the beam model's backend (as in :func:`corot.solve_path`)
    """

    def __init__(self, camera: Camera, markers, model, design, options: SeeOptions = SeeOptions(),
                 backend: str = "auto"):
        if not camera.has_plane:
            raise ModelError("the camera file has no finger plane (\"plane\": null): calibrate with --plane-image")
        self.camera, self.markers, self.model, self.design = camera, markers, model, design
        self.options, self.backend = options, backend
        self.tracker = Tracker(camera, model, markers, design, options.radius_mm, options.gate,
                               options.area_tolerance)
        r_px = options.radius_mm * float(np.median(self.tracker.px_per_mm))
        self.kernel_px = max(5, int(math.ceil(4.0 * r_px + 2)) | 1)  # twice a dot's diameter and a pixel each side
        self.max_area_px = 4.0 * float(np.max(self.tracker.expected_area)) + 20.0
        self.X_m = markers.material_points(design)
        self.offset_mm = np.zeros((markers.n, 2))  # each dot's printed place minus the layout's (:meth:`tare`)
        self._estimators: OrderedDict = OrderedDict()
        self.n_frame = 0

    def tare(self, image) -> int:
        """Take ``image`` as the unloaded finger: each dot found there is where it was printed, and later frames'
        displacements are measured from there (removing the print's misplacement and a slightly wrong plane pose
        at once; a dot not found keeps the layout's point). Returns the dots found."""
        g = to_gray(image)
        self.camera.check_image(g.shape, "the tare image")
        self.tracker.reset()
        m = self.tracker.match(detect_dots(g, kernel_px=self.kernel_px, max_area_px=self.max_area_px))
        x, _ = self._observe(m)
        vis = m.visible
        self.offset_mm[:] = 0.0
        self.offset_mm[vis] = x[vis] - self.X_m[vis] * 1e3
        self.reset()
        return int(vis.sum())

    def reset(self) -> None:
        self.tracker.reset()
        self._estimators.clear()

    def _estimator(self, visible: np.ndarray) -> MarkerEstimator:
        """The one place the pipeline makes a MarkerEstimator: on the visible dots, the last few kept warm."""
        key = visible.tobytes()
        est = self._estimators.get(key)
        if est is None:
            sub = self.markers.__class__(member=tuple(m for m, v in zip(self.markers.member, visible) if v),
                                         s_m=self.markers.s_m[visible], offset_m=self.markers.offset_m[visible],
                                         disp_m=np.zeros((int(visible.sum()), 2)),
                                         sigma_m=self.markers.sigma_m[visible], name=self.markers.name)
            est = MarkerEstimator(Finger.of(self.model), sub, max_contacts=self.options.max_contacts,
                                  friction=self.options.friction, backend=self.backend)
            self._estimators[key] = est
            while len(self._estimators) > self.options.estimators:
                self._estimators.popitem(last=False)
        else:
            self._estimators.move_to_end(key)
        return est

    def _observe(self, m):
        """Plane positions (n, 2) [mm] and σ (n, 2) [mm] of the matched dots (nan elsewhere)."""
        vis = m.visible
        x = np.full((self.markers.n, 2), np.nan)
        s = np.full((self.markers.n, 2), np.nan)
        if vis.any():
            x[vis] = self.camera.to_plane(m.uv[vis])
            det = m.sigma_px[vis] / self.tracker.px_per_mm[vis, None]
            s[vis] = np.sqrt((self.markers.sigma_m[vis] * 1e3) ** 2 + det**2)
        return x, s

    def _fit(self, x_mm, s_mm, visible):
        """The estimate on the visible dots, with the outlier test (module docstring): (estimate, visible)."""
        vis = visible.copy()
        for _ in range(self.options.max_outliers + 1):
            est = self._estimator(vis)
            d_mm = x_mm[vis] - self.X_m[vis] * 1e3 - self.offset_mm[vis]
            e = est.update(d_mm * 1e-3, s_mm[vis] * 1e-3)
            if not e.ok or vis.sum() <= self.options.min_dots:
                return e, vis
            r = (d_mm * 1e-3 - e.fitted_disp_m) / (s_mm[vis] * 1e-3)
            chi = (r**2).sum(axis=1)
            worst = int(np.argmax(chi))
            if chi[worst] <= OUTLIER_CHI2:
                return e, vis
            vis[np.flatnonzero(vis)[worst]] = False
        return e, vis

    def update(self, image) -> CameraReading:
        """One frame (an image of the camera's size) -> its reading; ModelError if the image is not the camera's."""
        t0 = time.perf_counter()
        self.n_frame += 1
        g = to_gray(image)
        self.camera.check_image(g.shape, f"frame {self.n_frame}")
        dots = detect_dots(g, kernel_px=self.kernel_px, max_area_px=self.max_area_px)
        rounds = 3  # a round after the first costs a match unless the new prediction finds more dots
        e, m, vis = None, None, None
        for _ in range(rounds):
            mt = self.tracker.match(dots)
            n_vis = int(mt.visible.sum())
            if m is not None and n_vis <= int(m.visible.sum()):
                break  # no more dots on the new prediction: the last round's estimate stands
            m = mt
            x, s = self._observe(m)
            if n_vis < self.options.min_dots:
                e, vis = None, m.visible
                break
            e, vis = self._fit(x, s, m.visible)
            if not e.ok:
                break
            self.tracker.predict_from(e.u)
        if not (e is not None and e.ok):
            self.tracker.keep(m.uv, m.visible)
        x, s = self._observe(m)
        x[~vis], s[~vis] = np.nan, np.nan
        n_used = int(vis.sum())
        hidden = int((~m.visible).sum()) - m.n_rejected
        if e is None:
            status, msg = "too few dots", (f"{n_used} of {self.markers.n} dots found and matched, fewer than "
                                           f"{self.options.min_dots} (--min-dots)")
        else:
            status, msg = e.status, e.message
        return CameraReading(self.n_frame, status, msg, e, n_used, hidden, int(self.markers.n - n_used - hidden),
                             x, s, m.uv, time.perf_counter() - t0)

    def contact_points_mm(self, estimate) -> np.ndarray:
        """The estimate's contact points on the deformed front face (k, 2) [mm] (the beam model's equilibrium)."""
        if estimate is None or not estimate.ok or estimate.n_contacts == 0:
            return np.zeros((0, 2))
        mm = front_face_point(self.model, self.design, estimate.heights_m)
        x, _ = marker_kinematics(self.model, mm, estimate.u, jacobian=False)
        return x * 1e3

    def run(self, frames):
        """Readings of an iterable of images, one after another (warm)."""
        for im in frames:
            yield self.update(im)
