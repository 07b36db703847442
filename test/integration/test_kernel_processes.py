"""The kernels in another process: as plain Python with the JIT disabled (dry friction; the
cylinder with valve dynamics and leakage), and compiled without the numba internals, each
compared with this process's run."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fuzzy_hdc_ros.solver.factory import make_stepper
from fuzzy_hdc_ros.solver.signals import parse

REPO = Path(__file__).resolve().parents[2]


def test_kernel_runs_as_plain_python_with_jit_disabled():
    code = (
        "from fuzzy_hdc_ros.solver.factory import make_stepper\n"
        "from fuzzy_hdc_ros.solver.signals import parse\n"
        "s = make_stepper('dry_friction', 3, 'friction', 1e-3)\n"
        "s.advance(300, [parse('sin')])\n"
        "print(repr(s.x.ravel().tolist()))\n"
    )
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run(
        [sys.executable, "-c", code],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        cwd=REPO,
    )
    st = make_stepper("dry_friction", 3, "friction", 1e-3)
    st.advance(300, [parse("sin")])
    np.testing.assert_allclose(eval(out.stdout), st.x.ravel(), rtol=1e-13, atol=1e-15)


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_public_numba_path_is_bitwise_the_internal_one(tmp_path):
    """With the numba internals switched off (no borrowed views; a fresh JIT cache so the
    kernels are compiled without them) every result is bit-identical."""
    from fuzzy_hdc_ros.solver import numba_internals

    assert numba_internals.ENABLED  # this machine's numba is a checked version
    code = (
        "import numpy as np\n"
        "from fuzzy_hdc_ros.solver import numba_internals\n"
        "from fuzzy_hdc_ros.solver.factory import make_stepper\n"
        "from fuzzy_hdc_ros.solver.signals import parse\n"
        "assert not numba_internals.ENABLED and numba_internals.borrowed(1) == 1\n"
        "a = make_stepper('hdc', 5, 'floor')\n"
        "for _ in range(20):\n"
        "    a.advance_held(50, [0.4, 50.0])\n"
        "b = make_stepper('dry_friction', 5, 'friction', 1e-4)\n"
        "b.advance(3000, [parse('sin')])\n"
        "print(repr(np.concatenate([a.x.ravel(), b.x.ravel()]).tolist()))\n"
    )
    env = {
        **os.environ,
        "FUZZY_HDC_NUMBA_INTERNALS": "0",
        "NUMBA_CACHE_DIR": str(tmp_path / "numba-cache"),
    }
    out = subprocess.run(
        [sys.executable, "-c", code],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,  # a cold compile of both models' kernels
        cwd=REPO,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    a = make_stepper("hdc", 5, "floor")
    for _ in range(20):
        a.advance_held(50, [0.4, 50.0])
    b = make_stepper("dry_friction", 5, "friction", 1e-4)
    b.advance(3000, [parse("sin")])
    np.testing.assert_array_equal(
        np.array(eval(out.stdout)), np.concatenate([a.x.ravel(), b.x.ravel()])
    )


def test_hdc_with_valve_and_leakage_runs_as_plain_python_with_jit_disabled():
    values = {"valve_order": 2.0, "valve_leakage": 1e-12, "piston_leakage": 1e-13}
    code = (
        "from fuzzy_hdc_ros.solver.factory import make_stepper\n"
        f"s = make_stepper('hdc', 3, dt=1e-5, params={values!r})\n"
        "s.advance_held(300, [1.0, 0.0])\n"
        "print(s.x.ravel().tolist() + s.aux.tolist())\n"
    )
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True, cwd=REPO)  # fmt: skip
    from fuzzy_hdc_ros.solver.factory import make_stepper

    st = make_stepper("hdc", 3, dt=1e-5, params=values)
    st.advance_held(300, [1.0, 0.0])
    want = np.concatenate([st.x.ravel(), st.aux])
    np.testing.assert_allclose(eval(out.stdout), want, rtol=1e-12, atol=1e-12)
