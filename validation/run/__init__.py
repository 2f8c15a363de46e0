"""How a study is computed: jobs, keys, the one cache, the claims and the executors.

A study says *what* to compute (cases × beam models, ``validation.studies``); this room says *how*:
``jobs.py`` (the reference job and its key), ``cache.py`` (the disk cache and its claims),
``reference.py`` (a job to ``reference_fem``), ``executor.py`` (the :class:`Runner`, local processes
or Dask), ``pipeline.py`` (rows × models → beam forces, force jobs and error records).
"""
