"""The studies, each a plan over the runner: the paper's tables (``tables.py``), the design family
(``designs.py``), the snap cases (``snap.py``), the marker study (``markers.py``), the idealisation
study (``idealisation.py``) and the 3D dataset of the depth law (``depth_cases.py``)."""
