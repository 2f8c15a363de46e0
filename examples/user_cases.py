"""A case file of your own through the validation pipeline (quick reference mesh).

``cases_small.json`` pushes node 5 by 0.5 and 1 mm. For each case the beam model's force F is
applied to the continuum reference, which gives the paper's error ratio e = (u_ref − D)/D, and the
reference pushed by D itself gives the force error (F − F_ref(D))/F_ref(D). The same file runs on
the command line: ``finray tables --cases examples/cases_small.json --quick --out OUT``.

Run: python examples/user_cases.py
"""

from pathlib import Path

from corot import BeamSpec
from validation.cases import load_cases
from validation.run.pipeline import ModelRun, RunConfig, evaluate

CASES = Path(__file__).with_name("cases_small.json")


def main(cache_dir=None):
    cases = load_cases(CASES)
    config = RunConfig(quick=True, progress=False, cache_dir=cache_dir)
    model = BeamSpec(name="rigid zones, mu = 0.387", mesh="dense", length_model="rigid", mu=0.387, shear=True)
    records = evaluate(config, cases.tables, [ModelRun(model)])
    for r in records:
        print(f"node {r.node} at {r.case} mm: F = {r.F_corot_N:.4f} N, e = {r.error_pct:+.3f} %, "
              f"force error {r.force_error_pct:+.3f} %")
    return records


if __name__ == "__main__":
    main()
