"""Level-wise fuzzy numbers: a fuzzy number is a (K, 2) float64 array of alpha-cuts.

Row k holds ``[lower, upper]`` of the cut at level ``r_k``; ``r_0 = 0`` (support) up to
``r_{K-1} = 1`` (core). The kernels in :mod:`.kernels` and :mod:`.signum` are numba-compiled
and also run as plain Python with ``NUMBA_DISABLE_JIT=1``; :class:`.number.FuzzyNumber` is the
friendly Python face of the same functions.
"""
