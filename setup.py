"""Packaging for fuzzy_hdc_ros (ament_python; also installs with pip)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "fuzzy_hdc_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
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
