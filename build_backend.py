"""PEP 517 build backend: setuptools', plus numba and what the warm-up imports for wheels.

``pip install .`` builds a wheel in an isolated environment; with numba there, setup.py's
``build_py`` compiles the numba kernels into the wheel's ``__pycache__`` (see
``fuzzy_hdc_ros/offline/warmup.py``), so the first start of the installed package loads
them instead of compiling. Editable installs and sdists need none of it.
"""

from setuptools import build_meta as _setuptools
from setuptools.build_meta import *  # noqa: F403 - the backend's hooks

#: what ``python -m fuzzy_hdc_ros.offline.warmup`` imports (ranges as in setup.py)
JIT_REQUIRES = ["numba>=0.60,<1", "numpy>=1.26,<3", "mcap>=1.2,<2", "PyYAML>=6,<7"]


def get_requires_for_build_wheel(config_settings=None):
    return _setuptools.get_requires_for_build_wheel(config_settings) + JIT_REQUIRES
