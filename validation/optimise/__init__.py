"""Design optimisation on the validated beam model (``finray optimise``, docs/optimise.md).

``problem`` (the variables' box, the grasp task, the question), ``grip`` (the grip objective behind one
interface: the paper's way of a grasp on the beam model), ``objectives`` (one design evaluated:
grip, sensing bounds, strain, volume, constraints), ``engine`` (cached, parallel evaluations: local
processes or Dask), ``nsga`` (pymoo's NSGA-II on any batch evaluation), ``study`` (the optimisation
and its front), ``checks`` (every reported design against the continuum reference, through the one
runner), ``figures``, ``report`` and ``outputs`` (what ``--out`` holds).
"""
