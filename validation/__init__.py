"""Validation of the co-rotational model against the continuum reference: the paper's error metric,
Tables II–IV and the two parameter studies, calibration, CI gates, the ``finray`` CLI.

Glossary: D prescribed contact displacement [m]; F contact force [N];
u_ref reference pad displacement [m]; e = (u_ref − D)/D × 100 error ratio
[%]; F_ref(D) reference force under displacement loading [N]; μ node-radius
modification factor [-].

The only package that knows both models.
"""
