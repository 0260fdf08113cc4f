"""The numerics every stage may use: DTW (``kernels.dtw``), EM for Gaussian mixtures (``kernels.em``, compiled
in ``kernels.em_compiled``), GMR (``kernels.gmr``), k-means (``kernels.kmeans``), mixture helpers and BIC
(``kernels.mixture``, ``kernels.time_floor``) and the DMP (``kernels.dmp``).

Kernels import numpy, numba and scipy only: no stage, no runner, no pydantic, rerun or pybullet (a test
imports each in a fresh interpreter to keep it so). They take arrays and plain numbers and return arrays.
"""
