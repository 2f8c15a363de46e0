"""``finray estimate``: contacts on the front face from marker observations (one frame, or ``--stream``), and
``--place N``: a marker layout chosen by the estimator's information.
"""

from __future__ import annotations

import logging
import sys

from validation.cli.beam import backend_of, beam_model, load_design, model_json
from validation.cli.guard import CliError, ready, stdin_lines

log = logging.getLogger(__name__)


def run_estimate(args) -> int:
    """``estimate``: one frame from the marker file, or ``--stream`` frames from stdin (exit 1 if one failed);
    ``--place N``: a marker layout."""
    if args.place is not None:
        return _run_place(args)
    if args.markers is None:
        raise CliError("give --markers FILE (a marker file to estimate from) or --place N --layout FILE.csv")
    if args.layout is not None:
        raise CliError("--layout goes with --place N (a marker layout to write)")
    from corot import Finger
    from corot.estimate import MarkerEstimator
    from corot.markers import read_markers
    from geometry.outputs import dumps_strict

    design = load_design(args.design)
    markers = read_markers(args.markers, design)
    model = beam_model(args, design)
    est = MarkerEstimator(Finger.of(model), markers, max_contacts=args.max_contacts, friction=args.friction,
                          backend=backend_of(args, stream=args.stream))
    if args.stream:
        return _run_estimate_stream(est, markers, design)
    res = est.update(markers.disp_m, markers.sigma_m)
    if args.json:
        out = res.to_json()
        out.update(model_json(model))
        out["markers"] = markers.n
        print(dumps_strict(out, indent=2))
    elif res.ok:
        print(f"model: {model.description}; {markers.n} markers ({markers.name})")
        print(f"{'contact':>7} {'force [N]':>10} {'± 1σ':>8} {'height [mm]':>12} {'± 1σ':>8}"
              + (f" {'tangential [N]':>15} {'± 1σ':>8}" if args.friction else ""))
        for i in range(res.n_contacts):
            line = (f"{i + 1:>7} {res.forces_N[i]:>10.5f} {res.force_sigma_N[i]:>8.5f} {res.heights_m[i] * 1e3:>12.3f}"
                    f" {res.height_sigma_m[i] * 1e3:>8.3f}")
            if args.friction:
                line += f" {res.tangential_N[i]:>15.5f} {res.tangential_sigma_N[i]:>8.5f}"
            print(line)
        print(res.message)
    else:
        print(f"{res.status.upper()}: {res.message}")
    return 0 if res.ok else 1


def _run_place(args) -> int:
    """``estimate --place N --layout FILE.csv``: the layout of :func:`corot.placement.place_markers`."""
    import numpy as np

    from corot.markers import SIGMA_MM_RANGE, write_markers
    from corot.placement import place_markers
    from geometry import parse_quantity

    if args.markers is not None or args.stream:
        raise CliError("--place N writes a marker layout: it takes no --markers or --stream")
    if args.layout is None:
        raise CliError("--place N needs --layout FILE.csv (the marker file to write)")
    sigma = parse_quantity(args.sigma, "m", "--sigma")
    lo, hi = SIGMA_MM_RANGE
    if not lo <= sigma * 1e3 <= hi:
        raise CliError(f"--sigma (a standard deviation) must lie in {lo:g}..{hi:g} mm, got {args.sigma}")
    design = load_design(args.design)
    model = beam_model(args, design)
    pl = place_markers(model, design, args.place, sigma=sigma, friction=args.friction)
    write_markers(pl.markers, args.layout)
    per = ", ".join(f"{m} {k}" for m, k in pl.members().items())
    print(f"wrote {args.layout}: {args.place} markers ({per}); criterion {pl.criterion:.4g} (mean squared standard "
          f"deviation in units of the targets); at sigma = {sigma * 1e3:g} mm the largest force deviation over "
          f"{len(pl.loads)} representative loads is {100 * float(np.nanmax(pl.force_sigma)):.2f} % (Cramér-Rao)")
    return 0


def _frame(line: str, markers, design):
    """(disp (n, 2) [m], sigma (n, 2) [m] or None) of one stream line (see ``finray estimate --help``)."""
    import numpy as np

    from corot.markers import check_mm
    from geometry.inputs import InputError, loads_json

    n = markers.n
    try:
        d = loads_json(line, "the line")
    except InputError as exc:
        raise CliError(str(exc)) from None
    if not isinstance(d, dict) or (("disp_mm" in d) == ("pos_mm" in d)):
        raise CliError("a frame must be a JSON object with disp_mm or pos_mm: [[ux, uy], ...] in mm, one pair per "
                       "marker")
    key = "disp_mm" if "disp_mm" in d else "pos_mm"
    v = d[key]
    if not (isinstance(v, list) and len(v) == n and all(isinstance(p, list) and len(p) == 2 for p in v)):
        raise CliError(f"{key} must be a list of {n} [x, y] pairs of numbers (mm), one per marker of {markers.name}")
    v = np.array([[check_mm(x, key, f"marker {i + 1}") for x in p] for i, p in enumerate(v)], dtype=float) * 1e-3
    if v.shape != (n, 2) or not np.all(np.isfinite(v)):
        raise CliError(f"{key} must be {n} finite [x, y] pairs (mm), one per marker of {markers.name}, got shape "
                       f"{v.shape}")
    if key == "pos_mm":
        v = v - markers.material_points(design)
    sigma = None
    if "sigma_mm" in d:
        s = d["sigma_mm"]
        flat = s if isinstance(s, list) else [s]
        flat = [y for x in flat for y in (x if isinstance(x, list) else [x])]
        vals = [check_mm(x, "sigma_mm", "the frame") for x in flat]
        try:
            sigma = np.broadcast_to(np.reshape(np.array(vals, dtype=float), np.shape(s)) * 1e-3, (n, 2)).copy()
        except ValueError:
            raise CliError(f"sigma_mm must be a number, or one or two per marker (mm), for {n} markers") from None
    return v, sigma


def _run_estimate_stream(est, markers, design) -> int:
    from corot import ModelError
    from geometry.outputs import dumps_strict

    code = 0
    ready("stdin")
    for k, line, too_long in stdin_lines():
        if too_long:
            sys.stdout.write(dumps_strict({"frame": k, "status": "bad input", "error": too_long}) + "\n")
            return 2
        if not line.strip():
            continue
        ready(f"frame {k}")
        try:
            disp, sigma = _frame(line, markers, design)
            out = est.update(disp, sigma).to_json()
            code = max(code, 0 if out["status"] == "ok" else 1)
        except (CliError, ModelError) as exc:
            out = {"frame": k, "status": "bad input", "error": str(exc)}
            code = 2
        out["frame"] = k
        sys.stdout.write(dumps_strict(out) + "\n")
        sys.stdout.flush()
    return code
