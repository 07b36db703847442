"""The first start without a JIT cache says that it compiles and how long it took; a start
with the cache says nothing and compiles nothing. ``fuzzy-hdc warmup`` fills the cache: after
it, neither ``hdc_node`` (each model, gH and extension, both methods, several rules) nor
``fuzzy-hdc simulate`` compiles anything (numba's compile event, seen by
``test/support/jit_probe.py``), and the node imports no scipy.linalg, matplotlib or dask."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import jit_probe
import pytest
from bag_helpers import probe_graph, ros_env, spin_until

from fuzzy_hdc_ros.offline import warmup
from fuzzy_hdc_ros.solver import numba_internals

PROBE = str(Path(jit_probe.__file__).resolve())
CLI = "import sys; from fuzzy_hdc_ros.cli.main import main; sys.exit(main())"


def _env(cache) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["NUMBA_CACHE_DIR"] = str(cache)
    return env


def test_kernel_cached_reads_numbas_cache(tmp_path):
    import fuzzy_hdc_ros.solver.kernel  # noqa: F401 - compiled or loaded into the default cache

    code = "from fuzzy_hdc_ros.solver.numba_internals import kernel_cached as k; print(k())"
    empty = subprocess.run([sys.executable, "-c", code], env=_env(tmp_path), capture_output=True,
                           text=True, timeout=120)  # fmt: skip
    if numba_internals.kernel_cached() is None:
        pytest.skip("numba version not checked by numba_internals: public fallback in use")
    assert empty.stdout.startswith("(False, ") and str(tmp_path) in empty.stdout, (
        empty.stdout + empty.stderr
    )
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    warm = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    assert warm.stdout.startswith("(True, "), warm.stdout + warm.stderr


def test_the_probe_sees_a_compile_and_not_a_cache_load(tmp_path):
    """The control of the checks below: the probe reports a function numba compiles, and
    not the same function loaded from the cache by the next process."""
    src = tmp_path / "jitted.py"
    src.write_text("from numba import njit\n\n@njit(cache=True)\ndef twice(x):\n    return 2 * x\n")
    code = "import sys, jitted; sys.exit(0 if jitted.twice(2) == 4 else 1)"
    (tmp_path / "run.py").write_text(code)
    env = _env(tmp_path / "cache") | {"PYTHONPATH": str(tmp_path)}
    cmd = [sys.executable, PROBE, "run"]
    runs = [
        subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=tmp_path, timeout=300)
        for _ in range(2)
    ]
    assert [r.returncode for r in runs] == [0, 0], runs[0].stderr + runs[1].stderr
    assert jit_probe.report(runs[0].stderr)["compiled"] == ["jitted.twice"]
    assert jit_probe.report(runs[1].stderr)["compiled"] == []


@pytest.fixture(scope="module")
def warm_cache(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    """A fresh NUMBA_CACHE_DIR filled by ``fuzzy-hdc warmup``, and that run."""
    cache = tmp_path_factory.mktemp("jit")
    run = subprocess.run([sys.executable, "-c", CLI, "warmup"], env=_env(cache),
                         capture_output=True, text=True, timeout=1100)  # fmt: skip
    assert run.returncode == 0, run.stderr
    return cache, run


@pytest.mark.slow
@pytest.mark.timeout(1200)
def test_warmup_compiles_once_and_says_so(warm_cache, tmp_path):
    cache, first = warm_cache
    said = first.stderr.replace("\r", "\n").splitlines()
    assert any("compiling the numba kernels" in ln for ln in said), first.stderr
    assert any("numba kernels compiled in" in ln for ln in said), first.stderr
    # the progress bar names each step and ends full
    steps = [name for name, _ in warmup.steps(bag=True, bytecode=True)]
    assert all(any(name in ln for ln in said) for name in steps), first.stderr
    assert any(f"{len(steps)}/{len(steps)}" in ln for ln in said), first.stderr
    env = _env(cache) | {"NUMBA_DEBUG_CACHE": "1"}
    for extra in ([], ["--solution", "extension", "--samples", "4", "--model", "hdc"]):
        out = tmp_path / "run.csv"
        again = subprocess.run(
            [sys.executable, PROBE, "fuzzy_hdc_ros.cli.main", "simulate", "--t-end", "0.01",
             "-K", "3", "-o", str(out), "-q", *extra],
            env=env, capture_output=True, text=True, timeout=600,
        )  # fmt: skip
        assert again.returncode == 0, again.stderr
        assert "compiling" not in again.stderr and "compiled in" not in again.stderr
        assert "[cache] data saved" not in again.stdout + again.stderr
        assert jit_probe.report(again.stderr)["compiled"] == [], extra


#: node configurations a start can take: both models, gH and the extension method, both
#: integrators, built-in rules with and without the kernel's probes
NODE_STARTS = [
    {},
    {"model": "dry_friction", "method": "semi-implicit", "choice": "linear_width"},
    {"model": "hdc", "method": "semi-implicit", "choice": "friction"},
    {"model": "hdc", "solution": "extension", "extension_samples": "4"},
    {"model": "dry_friction", "solution": "extension", "extension_samples": "4"},
]


@pytest.mark.slow
@pytest.mark.timeout(1200)
@pytest.mark.parametrize("params", NODE_STARTS, ids=lambda p: ",".join(p.values()) or "defaults")
def test_node_start_after_warmup_compiles_nothing(warm_cache, params):
    """``hdc_node`` run to its first state and stopped: no function compiled (everything
    came from the cache ``fuzzy-hdc warmup`` filled), and, for the gH method, neither
    scipy.linalg nor a plotting or sweep package nor the attainable set's engine imported."""
    from std_msgs.msg import Float64MultiArray

    cache, _ = warm_cache
    domain = random.randint(1, 200)
    env = ros_env(domain) | {"NUMBA_CACHE_DIR": str(cache)}
    env = {k: v for k, v in env.items() if not k.startswith("NUMBA_") or k == "NUMBA_CACHE_DIR"}
    sets = [a for k, v in params.items() for a in ("-p", f"{k}:={v}")]
    cmd = [sys.executable, PROBE, "fuzzy_hdc_ros.node.main", "--ros-args", "-r", "__ns:=/fs",
           *sets]  # fmt: skip
    with probe_graph(domain) as (probe, executor):
        got: list = []
        probe.create_subscription(Float64MultiArray, "/fs/position", got.append, 10)
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                text=True)  # fmt: skip
        try:
            started = spin_until(executor, lambda: bool(got) or proc.poll() is not None, 300)
        finally:
            proc.send_signal(signal.SIGINT)
            _, err = proc.communicate(timeout=120)
    assert started and got, err
    assert proc.returncode == 0, err
    probed = jit_probe.report(err)
    assert probed["compiled"] == [], err
    if params.get("solution") != "extension":  # its Sobol design needs scipy.stats
        assert probed["modules"] == [], probed["modules"]


def test_load_target_hides_scipy_linalg_only_while_numba_imports():
    """numba's arraymath imported without scipy.linalg; scipy.linalg imports afterwards,
    and a jitted np.dot (BLAS through scipy) still works."""
    if not numba_internals.ENABLED:
        pytest.skip("numba version not checked by numba_internals: nothing is hidden")
    code = (
        "import sys\n"
        "from fuzzy_hdc_ros.solver import numba_internals as ni\n"
        "did = ni.load_target()\n"
        "before = 'scipy.linalg' in sys.modules\n"
        "import numpy as np, numba, scipy.linalg\n"
        "dot = numba.njit(lambda a, b: np.dot(a, b))\n"
        "print(did, before, dot(np.ones(3), np.arange(3.0)), ni.load_target())\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_DISABLE_JIT"}
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=300)  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["True", "False", "3.0", "False"], run.stdout + run.stderr


def test_numba_imports_without_scipy_and_coverage_which_import_afterwards():
    """The package's first import of numba leaves out scipy and coverage (numba's import
    loads them for a version check and its coverage plugin); both import normally after it,
    and numba compiles and runs a function."""
    code = (
        "import sys\n"
        "from fuzzy_hdc_ros.solver import numba_internals as ni\n"
        "ni.load_target()\n"
        "left_out = [m for m in ('scipy', 'coverage') if m not in sys.modules]\n"
        "import numpy as np, numba, scipy.linalg, coverage\n"
        "total = numba.njit(lambda a: np.sum(a * a))\n"
        "print(*left_out, total(np.arange(4.0)), scipy.linalg.norm([3.0, 4.0]))\n"
    )
    hidden = {"NUMBA_DISABLE_JIT", *numba_internals.COVERAGE_ENV}
    env = {k: v for k, v in os.environ.items() if k not in hidden}
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=300)  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["scipy", "coverage", "14.0", "5.0"], run.stdout + run.stderr


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_node_stopped_while_compiling_exits_cleanly(sig, tmp_path):
    """SIGINT or SIGTERM during the first-start compile: exit code 0, no traceback."""
    env = _env(tmp_path)  # an empty cache: the node compiles for many seconds
    cmd = [sys.executable, "-m", "fuzzy_hdc_ros.node.main"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    first = proc.stderr.readline()  # the notice, printed before the compile starts
    assert "compiling the numba kernels" in first, first
    time.sleep(1.0)  # now compiling
    proc.send_signal(sig)
    _out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert "Traceback" not in err and "stopped while compiling the numba kernels" in err
    assert "compiled in" not in err


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_a_start_after_a_stopped_compile_says_it_compiles(tmp_path):
    """A node killed (SIGKILL) once the first cache entry of its compile was written: the
    cache holds some of its functions and not the rest. The next start compiles the rest and
    says so (it used to be silent when what was cached looked complete), then runs."""
    env = _env(tmp_path)
    cmd = [sys.executable, "-m", "fuzzy_hdc_ros.node.main"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    try:
        end = time.monotonic() + 600
        while not list(tmp_path.rglob("*.nbi")) and proc.poll() is None:
            assert time.monotonic() < end, "nothing was ever cached"
            time.sleep(0.05)
    finally:
        proc.kill()
        err = proc.communicate(timeout=60)[1]
    assert "compiling the numba kernels" in err, err
    assert "compiled in" not in err, err  # it stopped halfway
    again = subprocess.run(
        [sys.executable, "-c", CLI, "simulate", "--model", "hdc", "--t-end", "0.001", "-K", "3",
         "-o", str(tmp_path / "run.csv"), "-q"],
        env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert again.returncode == 0, again.stderr
    lines = again.stderr.splitlines()
    assert lines[0].startswith("fuzzy-hdc simulate: compiling the numba kernels"), again.stderr
    assert lines[-1].startswith("fuzzy-hdc simulate: numba kernels compiled in"), again.stderr
