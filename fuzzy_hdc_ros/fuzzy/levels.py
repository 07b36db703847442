"""The alpha levels r_0 = 0 < ... < r_{K-1} = 1."""

from __future__ import annotations

import numpy as np

from fuzzy_hdc_ros.errors import InvalidInputError


def check_levels(k: int) -> int:
    """Return K as int, or raise InvalidInputError when K is not an integer >= 2."""
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or int(k) < 2:
        raise InvalidInputError(f"the number of alpha levels K must be an integer >= 2, got {k!r}")
    return int(k)


def alpha_levels(k: int) -> np.ndarray:
    """K equally spaced levels from 0 (support) to 1 (core), ascending."""
    return np.linspace(0.0, 1.0, check_levels(k))
