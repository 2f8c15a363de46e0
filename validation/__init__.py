"""Validation of the co-rotational model against the continuum reference: the paper's error metric,
Tables II–IV and the two parameter studies, calibration, CI gates, the ``finray`` CLI.

The only package that knows both models. Its rooms follow the data flow (``docs/architecture.md``):

- at the top, the layer's vocabulary: ``cases`` (the case tables as data), ``family`` (the design
  family), ``records`` (the frozen results and their CSV/JSON), ``metric``, ``gates`` and ``paper``
  (the published values);
- ``run/``: jobs, keys, the one cache, claims, executors and the pipeline (``evaluate``);
- ``fit/``: calibration, the joint rule, the depth law;
- ``studies/``: tables, designs, snap, markers, idealisation, each a plan over the runner;
- ``report/``: layout, Markdown, LaTeX, the report and the figures;
- ``cli/``: the front door, ``finray``.

Glossary: D prescribed contact displacement [m]; F contact force [N];
u_ref reference pad displacement [m]; e = (u_ref − D)/D × 100 error ratio
[%]; F_ref(D) reference force under displacement loading [N]; μ node-radius
modification factor [-].
"""
