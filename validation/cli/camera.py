"""``finray see`` (frames in, contact forces out) and ``finray camera calibrate|render``.

    finray see VIDEO|IMAGES...|CAMERA_INDEX --camera CAM.json --layout L.csv [--design D] [--annotate OUT.mp4]
    finray camera calibrate IMAGES... --board 9x6 --square 5mm [--plane-image P.png --plane-origin X,Y
                                      --plane-axes +x,-y] --write CAM.json
    finray camera render --out DIR [--size 640x480] [--frames 60] [--case grasp|pad] [--occlude 0.3]

``see`` writes one JSON line per frame (docs/camera.md): the status, the forces, heights (and tangential
forces with ``--friction``) with their standard deviations and covariance, the dots used, hidden and
rejected, the frame's time. Exit 0 when every frame is "ok", 1 when one is not, 2 on bad input (checked
before the first line: the sources, the camera file, its size against the first frame, the layout).
"""

from __future__ import annotations

import json
import sys

from validation.cli.guard import CliError


def _size(text: str, option: str):
    try:
        w, h = (int(v) for v in str(text).lower().split("x"))
    except ValueError:
        raise CliError(f"{option} must be WIDTHxHEIGHT in px, e.g. 640x480, got {text!r}") from None
    if not (64 <= w <= 8192 and 48 <= h <= 8192):
        raise CliError(f"{option} must be 64..8192 x 48..8192 px, got {text!r}")
    return w, h


def _read_inputs(args):
    """The camera, design and layout of ``see`` (bad input: ModelError / CliError, exit 2)."""
    from corot.camera import load_camera
    from corot.markers import read_markers
    from geometry.inputs import InputError, read_text
    from validation.cli.beam import load_design

    for opt, path, what in (("--camera", args.camera_file, "camera file"), ("--layout", args.see_layout,
                                                                             "marker layout")):
        try:
            read_text(path, what)
        except InputError as exc:
            raise CliError(f"{opt}: {exc}") from None
    design = load_design(args.design)
    return load_camera(args.camera_file), design, read_markers(args.see_layout, design)


def run_see(args) -> int:
    """``see``: stream the sources' frames through :class:`corot.camera.pipeline.See`."""
    from corot.camera.frames import Annotator, open_frames
    from corot.camera.pipeline import See, SeeOptions
    from geometry import parse_quantity
    from validation.cli.beam import backend_of, beam_model

    camera, design, layout = _read_inputs(args)
    opts = SeeOptions(radius_mm=parse_quantity(args.dot_radius, "m", "--dot-radius") * 1e3, min_dots=args.min_dots,
                      max_contacts=args.max_contacts, friction=args.friction)
    first, frames = open_frames(args.sources)
    camera.check_image(first.shape, f"the first frame of {args.sources[0]}")
    see = See(camera, layout, beam_model(args, design), design, opts, backend=backend_of(args, stream=True))
    if args.tare is not None:
        tare, _ = open_frames([args.tare])
        see.tare(tare)
    ann = None if args.annotate is None else Annotator(args.annotate, camera, design, fps=args.fps)
    code, done = 0, False
    try:
        for im in frames:
            pred = see.tracker.predicted_uv.copy()
            r = see.update(im)
            if ann is not None:
                ann.add(im, r, pred, see.contact_points_mm(r.estimate))
            sys.stdout.write(json.dumps(r.to_json()) + "\n")
            sys.stdout.flush()
            code = max(code, 0 if r.ok else 1)
        done = True
    finally:
        if ann is not None:
            ann.close(keep=done)
    return code


def _board(args):
    from corot.camera.calibrate import Board
    from geometry import parse_quantity

    try:
        cols, rows = (int(v) for v in str(args.board).lower().split("x"))
    except ValueError:
        raise CliError(f"--board must be COLSxROWS inner corners, e.g. 9x6, got {args.board!r}") from None
    return Board(cols, rows, parse_quantity(args.square, "m", "--square") * 1e3)


def run_calibrate(args) -> int:
    """``camera calibrate``: intrinsics from the views, the plane from --plane-image, the camera file."""
    from corot.camera import save_camera
    from corot.camera.calibrate import calibrate, plane_pose
    from corot.camera.frames import open_frames

    board = _board(args)
    images = []
    for s in args.images:
        first, _ = open_frames([s])
        images.append(first)
    cal = calibrate(images, board)
    if not cal.converged:
        print(f"NOT CALIBRATED: {cal.message}")
        return 1
    cam = cal.camera
    if args.plane_image is not None:
        try:
            x, y = (float(v) for v in str(args.plane_origin).split(","))
        except ValueError:
            raise CliError(f"--plane-origin must be X,Y in mm (the board's first inner corner in the finger's "
                           f"frame), got {args.plane_origin!r}") from None
        plane, _ = open_frames([args.plane_image])
        cam = plane_pose(cam, plane, board, (x, y), args.plane_axes)
    save_camera(cam, args.write)
    per = ", ".join("–" if v != v else f"{v:.3f}" for v in cal.view_rms_px)
    plane_txt = (f"; plane from {args.plane_image}: {cam.plane_rms_px:.4f} px RMS" if cam.has_plane
                 else "; no plane (give --plane-image for finray see)")
    print(f"wrote {args.write}: {cal.message} (per view {per} px); fx = {cam.K[0, 0]:.2f}, fy = {cam.K[1, 1]:.2f}, "
          f"cx = {cam.K[0, 2]:.2f}, cy = {cam.K[1, 2]:.2f} px{plane_txt}")
    return 0


def run_render(args) -> int:
    """``camera render``: the synthetic data set of docs/camera.md (validation.studies.camera_data)."""
    from validation.studies.camera_data import write_dataset

    size = _size(args.size, "--size")
    if not 2 <= args.frames <= 2000:
        raise CliError(f"--frames must lie in 2..2000, got {args.frames}")
    if not 3 <= args.views <= 60:
        raise CliError(f"--views must lie in 3..60, got {args.views}")
    if not 0 <= args.occlude <= 0.6:
        raise CliError(f"--occlude must be a fraction of the dots in 0..0.6, got {args.occlude}")
    out = write_dataset(args.out, size=size, n_frames=args.frames, case=args.case, occlude=args.occlude,
                        n_views=args.views, cache_dir=args.cache)
    print(f"wrote {out['dir']}: {out['views']} calibration views, the plane view, {out['layout']}, "
          f"{out['video']} ({args.frames} frames of {out['label']}), {out['truth']}")
    return 0


def register(sub) -> None:
    from geometry.inputs import Count
    from validation.cli.beam import model_options

    s = sub.add_parser("see", help="contact forces from camera frames (a video, images or a camera index)")
    s.add_argument("sources", nargs="+", metavar="VIDEO|IMAGES|INDEX")
    s.add_argument("--camera", dest="camera_file", required=True, metavar="CAM.json",
                   help="camera file (finray camera calibrate), with its finger plane")
    s.add_argument("--layout", dest="see_layout", required=True, metavar="L.csv",
                   help="the printed dots' marker file (finray estimate --place N --layout L.csv)")
    s.add_argument("--annotate", metavar="OUT.mp4", help="write the frames with the dots and the force arrows")
    s.add_argument("--tare", metavar="IMAGE", help="an image of the unloaded finger: the dots' printed places, "
                   "from which displacements are measured (default: the layout's points)")
    s.add_argument("--fps", type=float, default=30.0, help="frame rate of --annotate (default 30)")
    s.add_argument("--dot-radius", default="0.35mm", help="the printed dots' radius (default 0.35mm)")
    s.add_argument("--min-dots", type=Count("--min-dots", 3, 60), default=6,
                   help="the fewest dots a frame is estimated from (default 6)")
    s.add_argument("--max-contacts", type=int, default=1, choices=[0, 1, 2, 3])
    s.add_argument("--friction", action="store_true", help="also estimate a tangential force per contact")
    model_options(s)
    s.set_defaults(func=run_see)

    c = sub.add_parser("camera", help="camera calibration and synthetic camera data")
    cs = c.add_subparsers(dest="camera_command", required=True)
    k = cs.add_parser("calibrate", help="intrinsics, distortion and the finger plane from chessboard images")
    k.add_argument("images", nargs="+", metavar="IMAGES")
    k.add_argument("--board", default="9x6", help="inner corners COLSxROWS (default 9x6)")
    k.add_argument("--square", default="5mm", help="the squares' side (default 5mm)")
    k.add_argument("--plane-image", help="an image of the board lying in the finger's side plane")
    k.add_argument("--plane-origin", default="0,0", help="X,Y [mm]: the board's first inner corner in the finger's "
                   "frame (the corner whose outer diagonal square is black)")
    k.add_argument("--plane-axes", default="+x,-y", help="the finger's directions of the board's x and y axes "
                   "(default +x,-y)")
    k.add_argument("--write", required=True, metavar="CAM.json", help="the camera file to write")
    k.set_defaults(func=run_calibrate)

    r = cs.add_parser("render", help="a synthetic data set: calibration views, a layout, a grasp video, its truth")
    r.add_argument("--out", required=True, metavar="DIR")
    r.add_argument("--size", default="640x480", help="image size WIDTHxHEIGHT (default 640x480)")
    r.add_argument("--frames", type=int, default=60, help="frames of the sequence (default 60)")
    r.add_argument("--views", type=int, default=24, help="calibration views (default 24: with 12 the principal point "
                   "is found within about 0.55 %%, with 24 within 0.45 %%, docs/camera.md)")
    r.add_argument("--case", default="grasp", choices=["grasp", "pad"],
                   help="a cylinder r = 15 mm pressed 6 mm at node 4, or a pad at node 4.5 pushed 4 mm")
    r.add_argument("--occlude", type=float, default=0.0, help="fraction of the dots an object in front hides")
    r.add_argument("--cache", help="reference cache folder (default: $FINRAY_CACHE or ~/.cache/finray)")
    r.set_defaults(func=run_render)
