"""A generic planar frame from a JSON file: a steel cantilever, 1 m, under a 1 N tip load.

The same file runs on the command line: ``finray solve examples/cantilever.json``.

Run: python examples/solve_frame_file.py
"""

from pathlib import Path

from corot import load_frame, solve_frame

FRAME = Path(__file__).with_name("cantilever.json")


def main():
    spec = load_frame(FRAME)
    res = solve_frame(spec)
    if not res.converged:
        raise RuntimeError(res.message)
    tip = res.u.reshape(-1, 3)[-1]
    print(f"tip: ux = {tip[0]:.4e} m, uy = {tip[1]:.6e} m, rotation {tip[2]:.6e} rad")
    return tip


if __name__ == "__main__":
    main()
