"""colcon builds the package in a scratch workspace: no manifest warnings, files installed."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from repo_files import tracked_files

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.slow
@pytest.mark.timeout(1500)  # the build (600 s) and the installed import (600 s)
def test_colcon_build_installs_scripts_and_share_files(tmp_path):
    colcon = Path(sys.executable).with_name("colcon")
    if not colcon.exists():
        pytest.skip("colcon is not installed in this environment")
    src = tmp_path / "ws" / "src" / "fuzzy_hdc_ros"
    for f in tracked_files():
        (src / f).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / f, src / f)
    env = {**os.environ, "PATH": f"{colcon.parent}{os.pathsep}{os.environ['PATH']}"}
    proc = subprocess.run(
        [str(colcon), "build", "--event-handlers", "console_direct+"],
        cwd=tmp_path / "ws",
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-3000:]
    assert "Finished <<< fuzzy_hdc_ros" in log
    bad = [ln for ln in log.splitlines() if "warning" in ln.lower() and "package" in ln.lower()]
    assert not bad, bad
    prefix = tmp_path / "ws" / "install" / "fuzzy_hdc_ros"
    for rel in (
        "lib/fuzzy_hdc_ros/hdc_node",
        "lib/fuzzy_hdc_ros/hdc_position_controller",
        "lib/fuzzy_hdc_ros/hdc_multi",
        "lib/fuzzy_hdc_ros/fuzzy-hdc",
        "share/fuzzy_hdc_ros/package.xml",
        "share/ament_index/resource_index/packages/fuzzy_hdc_ros",
    ):
        assert (prefix / rel).exists(), rel
    share = prefix / "share/fuzzy_hdc_ros"
    for pattern in ("config/*.yaml", "config/foxglove/*.json", "config/plotjuggler/*.xml",
                    "config/fastdds/*.xml", "config/sweeps/*.yaml",
                    "launch/*.launch.py"):  # fmt: skip
        installed = sorted(p.name for p in share.glob(pattern))
        assert installed == sorted(p.name for p in REPO.glob(pattern)), pattern
    assert (share / "launch" / "hdc.launch.py").exists()
    # the kernels were compiled during the build: the installed package loads, not compiles
    site = next(prefix.glob("lib/python3*/site-packages"))
    assert (site / "fuzzy_hdc_ros" / "node").is_dir()  # the product, without the repo's tools
    assert not (site / "tools").exists() and not (site / "fuzzy_hdc_ros" / "bench").exists()
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(PYTHONPATH=str(site), NUMBA_DEBUG_CACHE="1")
    # a tick of the cylinder's gH stepper: its kernel copy (kernel.integrate_<model>_<hash>)
    code = ("from fuzzy_hdc_ros.solver.factory import make_stepper; "
            "make_stepper('hdc', 3).advance_held(1, [0.0, 0.0]); "
            "import fuzzy_hdc_ros.solver.kernel as k; print(k.__file__)")  # fmt: skip
    res = subprocess.run([sys.executable, "-c", code], env=env, cwd=tmp_path, capture_output=True,
                         text=True, timeout=600)  # fmt: skip
    lines = res.stdout.splitlines()
    assert res.returncode == 0 and lines[-1].startswith(str(site)), res.stderr[-2000:]
    cache_log = lines[:-1]
    assert any("data loaded" in ln and "kernel.integrate_" in ln for ln in cache_log), cache_log
    assert not [ln for ln in cache_log if "data saved" in ln], cache_log


def test_setup_installs_the_product_only(monkeypatch):
    """setup.py's packages are exactly fuzzy_hdc_ros and its subpackages on disk: nothing of
    the repository's tools/ (benchmarks, investigation harnesses) or test/."""
    import setuptools

    monkeypatch.chdir(REPO)  # setup.py's globs are relative to the repository
    dist = setuptools.distutils.core.run_setup(str(REPO / "setup.py"), stop_after="config")
    on_disk = sorted(
        ".".join(p.parent.relative_to(REPO).parts)
        for p in (REPO / "fuzzy_hdc_ros").rglob("__init__.py")
    )
    assert sorted(dist.packages) == on_disk
    assert (REPO / "tools" / "bench" / "__init__.py").exists()  # a package, yet not installed
