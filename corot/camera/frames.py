"""Frames from files or a camera (OpenCV), and the annotated video.

:func:`open_frames` takes a video (MP4, AVI, MOV, MKV: anything OpenCV's FFmpeg reads), a list of
images (PNG, JPEG, ...) or a camera index ("0", or "cam:0"), reads the first frame at once (a source
that cannot be opened, or holds no frame, is a ``ModelError`` before anything is written) and yields
grey frames. :class:`Annotator` draws each frame's dots and force arrows and writes the video to a
temporary file renamed at the end, so that a run that fails leaves no partial video.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from corot.model import ModelError

__all__ = ["open_frames", "Annotator", "VIDEO_ENDINGS"]

VIDEO_ENDINGS = (".mp4", ".avi", ".mov", ".mkv", ".m4v", ".webm")


def _camera_index(source: str):
    s = str(source).strip().lower()
    s = s[4:] if s.startswith("cam:") else s
    return int(s) if s.isdigit() else None


def _video(cap, name):
    try:
        while True:
            ok, im = cap.read()
            if not ok:
                return
            yield im
    finally:
        cap.release()


def open_frames(sources):
    """(first frame (h, w[, 3]) uint8, iterator over all frames including the first) of ``sources`` (module
    docstring); ModelError naming the source when it cannot be read or holds no frame."""
    import cv2

    sources = [str(s) for s in sources]
    if not sources:
        raise ModelError("give a video, images or a camera index (e.g. 0)")
    one = sources[0]
    if len(sources) == 1 and (_camera_index(one) is not None or Path(one).suffix.lower() in VIDEO_ENDINGS):
        idx = _camera_index(one)
        if idx is None and not Path(one).is_file():
            raise ModelError(f"video {one}: does not exist or is not a file")
        cap = cv2.VideoCapture(idx if idx is not None else one)
        if not cap.isOpened():
            raise ModelError(f"{'camera ' + str(idx) if idx is not None else 'video ' + one}: cannot be opened "
                             f"(not a video OpenCV reads, or no such camera)")
        ok, first = cap.read()
        if not ok or first is None:
            cap.release()
            raise ModelError(f"video {one}: holds no frame (empty or unreadable)")

        def frames():
            yield first
            yield from _video(cap, one)
        return first, frames()
    for s in sources:
        if not Path(s).is_file():
            raise ModelError(f"image {s}: does not exist or is not a file")
    first = cv2.imread(sources[0], cv2.IMREAD_UNCHANGED)
    if first is None:
        raise ModelError(f"image {sources[0]}: not an image OpenCV reads (PNG, JPEG, TIFF, ...)")

    def images():
        yield first
        for s in sources[1:]:
            im = cv2.imread(s, cv2.IMREAD_UNCHANGED)
            if im is None:
                raise ModelError(f"image {s}: not an image OpenCV reads (PNG, JPEG, TIFF, ...)")
            yield im
    return first, images()


class Annotator:
    """Writes frames with the matched dots (green), the dots not used (red crosses at their predictions) and each
    contact's force as an arrow onto the front face (``mm_per_N`` long per newton), to ``path`` (MP4)."""

    def __init__(self, path, camera, design, fps: float = 30.0, mm_per_N: float = 20.0):
        self.path, self.camera, self.design = Path(path), camera, design
        self.tmp = self.path.with_name(self.path.stem + ".partial" + self.path.suffix)
        self.fps, self.mm_per_N = float(fps), float(mm_per_N)
        self.writer = None

    def _open(self, size):
        import cv2

        fourcc = cv2.VideoWriter_fourcc(*("mp4v" if self.path.suffix.lower() != ".avi" else "MJPG"))
        self.writer = cv2.VideoWriter(str(self.tmp), fourcc, self.fps, size)
        if not self.writer.isOpened():
            raise ModelError(f"--annotate {self.path}: OpenCV cannot write this video")

    def add(self, image, reading, predicted_uv, contacts_mm=None) -> None:
        """One frame: the image, its reading, the predictions it was matched to, the contact points on the deformed
        face (k, 2) [mm] (default: on the undeformed face)."""
        import cv2

        g = np.asarray(image)
        bgr = cv2.cvtColor(g, cv2.COLOR_GRAY2BGR) if g.ndim == 2 else g[..., :3].copy()
        if bgr.dtype != np.uint8:
            bgr = np.clip(bgr, 0, 255).astype(np.uint8)
        if self.writer is None:
            self._open((bgr.shape[1], bgr.shape[0]))
        used = np.isfinite(reading.x_mm[:, 0])
        for i in range(len(used)):
            if used[i]:
                u, v = reading.uv[i]
                cv2.circle(bgr, (int(round(u)), int(round(v))), 5, (0, 200, 0), 1, cv2.LINE_AA)
            else:
                u, v = predicted_uv[i]
                cv2.drawMarker(bgr, (int(round(u)), int(round(v))), (0, 0, 230), cv2.MARKER_TILTED_CROSS, 8, 1)
        e = reading.estimate
        text = f"frame {reading.frame}: {reading.status}, {reading.n_dots} dots"
        if e is not None and e.ok:
            if contacts_mm is None:
                contacts_mm = np.column_stack([np.full(e.n_contacts, -self.design.h_front / 2 * 1e3),
                                               e.heights_m * 1e3])
            for F, p in zip(e.forces_N, contacts_mm):
                tip = self.camera.project([p])[0]
                tail = self.camera.project([[p[0] - self.mm_per_N * F, p[1]]])[0]
                cv2.arrowedLine(bgr, tuple(int(round(c)) for c in tail), tuple(int(round(c)) for c in tip),
                                (0, 140, 255), 2, cv2.LINE_AA, tipLength=0.2)
            text += "; " + ", ".join(f"{F:.3f} N at {y * 1e3:.1f} mm" for F, y in zip(e.forces_N, e.heights_m))
        cv2.putText(bgr, text, (8, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
        self.writer.write(bgr)

    def close(self, keep: bool = True) -> None:
        if self.writer is not None:
            self.writer.release()
        if keep and self.tmp.exists():
            os.replace(self.tmp, self.path)
        else:
            self.tmp.unlink(missing_ok=True)
