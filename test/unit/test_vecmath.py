"""The vectorizable exp against the C library's, and that a loop of it is vector code."""

import math
import re

import numpy as np
from numba import njit

from fuzzy_hdc_ros.fuzzy.vecmath import FLOOR, exp_neg


@njit(error_model="numpy")
def _many(x, out):
    for s in range(np.uint64(0), np.uint64(x.shape[0])):
        out[s] = exp_neg(x[s])


def test_within_two_units_in_the_last_place_over_the_whole_range():
    rng = np.random.default_rng(1)
    edges = [0.0, 5e-324, 0.5 * math.log(2), 708.0]
    x = -np.concatenate([rng.uniform(0, 1, 50_000), rng.uniform(0, 50, 50_000),
                         rng.uniform(0, 708, 50_000), edges])  # fmt: skip
    out = np.empty_like(x)
    _many(x, out)
    ref = np.exp(x)
    assert np.all(np.abs(out - ref) <= 2 * np.spacing(ref))
    assert exp_neg(0.0) == 1.0


def test_out_of_range_arguments_are_clamped():
    assert exp_neg(3.0) == 1.0
    assert abs(exp_neg(-1000.0) / math.exp(FLOOR) - 1) < 1e-15


def test_a_loop_over_it_compiles_to_vector_code():
    """No call to the C library's exp and packed double arithmetic on 256- or 512-bit registers (the
    reason this function exists); skipped where the CPU has no AVX."""
    x = -np.linspace(0, 10, 64)
    _many(x, np.empty_like(x))
    llvm = _many.inspect_llvm(_many.signatures[0])
    assert re.search(r"call [^\n]*@(llvm\.)?exp", llvm) is None
    asm = _many.inspect_asm(_many.signatures[0])
    if "ymm" in asm or "zmm" in asm:
        assert len(re.findall(r"\tv\w+pd\t.*%[yz]mm", asm)) > 20
