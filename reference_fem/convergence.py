"""Mesh convergence of the pad force (placeholder, filled below)."""
ConvergenceStudy = None
def mesh_convergence(*a, **k):
    raise NotImplementedError
