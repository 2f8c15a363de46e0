"""Validation of the co-rotational model against the continuum reference: the paper's error metric,
Tables II–IV and the two parameter studies, calibration, CI gates, the ``finray`` CLI.

The only package that knows both models. One module per step (``docs/architecture.md``):
``cases`` (the case tables as data), ``pipeline`` (``evaluate``: beam forces, reference jobs,
records), ``runner`` (cached, parallel reference jobs), ``records`` (the frozen results and their
CSV/JSON), ``metric``, ``calibration``, ``gates``, ``paper`` (the published values), ``layout``
(the table layout) with its renderers ``markdown``, ``latex`` and ``report``, ``figures``, and the
CLI in ``cli`` and ``cli_tables``.

Glossary: D prescribed contact displacement [m]; F contact force [N];
u_ref reference pad displacement [m]; e = (u_ref − D)/D × 100 error ratio
[%]; F_ref(D) reference force under displacement loading [N]; μ node-radius
modification factor [-].
"""
