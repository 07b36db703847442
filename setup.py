"""Packaging for fuzzy_hdc_ros (ament_python; also installs with pip)."""

import os
import subprocess
import sys
from glob import glob

from setuptools import find_packages, setup
from setuptools.command.build_py import build_py

PACKAGE = "fuzzy_hdc_ros"

#: runtime dependencies: the names of requirements.txt (which pins the tested versions),
#: as ranges; test/unit/test_dependencies.py checks that the two agree. colcon installs none of
#: them (it passes --single-version-externally-managed): under ROS they come from rosdep
#: (package.xml), except the pip-only ones listed there.
INSTALL_REQUIRES = [
    "ros-jazzy-rclpy>=7.1,<8",
    "ros-jazzy-common-interfaces>=5.3,<6",
    "ros-jazzy-rmw-fastrtps-cpp>=8.4,<9",
    "numpy>=1.26,<3",
    "numba>=0.60,<1",
    "mcap>=1.2,<2",
    "rosbags>=0.11,<0.12",
    "zstandard>=0.22",
    "lz4>=4.3,<5",
    "matplotlib>=3.8,<4",
    "PyYAML>=6,<7",
    "tqdm>=4.66,<5",
    "argcomplete>=3.1,<4",
    "scipy>=1.11,<2",
    "dask>=2024.8",
    "distributed>=2024.8",
    "pyarrow>=15",
]


class BuildPyWithJitCache(build_py):
    """build_py, then the numba kernels compiled into the built tree's ``__pycache__``.

    numba validates a cache entry by the source's content hash, the numba version and the
    CPU, so the entries stay valid when pip or colcon copy the tree into the install prefix
    (test/integration/test_fresh_install.py checks it). Skipped for editable installs, with
    ``FUZZY_HDC_JIT_CACHE=0``, or when numba is not importable (a warning; the first start
    or ``fuzzy-hdc warmup`` compiles then).
    """

    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False) or os.environ.get("FUZZY_HDC_JIT_CACHE") == "0":
            return
        env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
        lib = os.path.abspath(self.build_lib)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (lib, env.get("PYTHONPATH")) if p)
        cmd = [sys.executable, "-m", f"{PACKAGE}.offline.warmup"]
        try:
            res = subprocess.run(
                cmd, cwd=lib, env=env, capture_output=True, text=True, timeout=1800
            )
            message = (res.stdout if res.returncode == 0 else res.stderr).strip()
        except (OSError, subprocess.SubprocessError) as exc:
            res, message = None, str(exc)
        if res is not None and res.returncode == 0:
            print(message)
        else:
            last = message.splitlines()[-1] if message else "no output"
            print(f"warning: numba kernels not precompiled ({last}); run `fuzzy-hdc warmup`")


setup(
    name=PACKAGE,
    cmdclass={"build_py": BuildPyWithJitCache},
    version="0.1.0",
    # the product only: tools/ (benchmarks, investigation harnesses) and test/ stay in the
    # repository (test/integration/test_package_build.py checks the wheel)
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/config/foxglove", glob("config/foxglove/*.json")),
        (f"share/{PACKAGE}/config/plotjuggler", glob("config/plotjuggler/*.xml")),
        (f"share/{PACKAGE}/config/fastdds", glob("config/fastdds/*.xml")),
        (f"share/{PACKAGE}/config/sweeps", glob("config/sweeps/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    python_requires=">=3.11",
    install_requires=INSTALL_REQUIRES,
    zip_safe=False,
    maintainer="fuzzy_hdc_ros developers",
    maintainer_email="dev@fuzzy-hdc.invalid",
    description="Fuzzy hydraulic differential servo cylinder as a virtual ROS 2 device",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "fuzzy-hdc = fuzzy_hdc_ros.cli.main:main",
            "hdc_node = fuzzy_hdc_ros.node.main:main",
            "hdc_position_controller = fuzzy_hdc_ros.node.controller_main:main",
            "hdc_multi = fuzzy_hdc_ros.node.multi:main",
        ],
    },
)
