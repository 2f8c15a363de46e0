"""What is fitted, and how: the calibration of μ (``calibration.py``), the joint rule over the design
family (``joint_fit.py``) and the depth law's constants on the 3D dataset (``depth_fit.py``)."""
