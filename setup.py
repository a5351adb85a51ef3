from glob import glob

from setuptools import find_packages, setup

package_name = "tether_capture"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=["tether_capture", "tether_capture.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/config/scenarios", glob("config/scenarios/*.yaml")),
    ],
    python_requires=">=3.10",
    install_requires=["numpy", "scipy", "numba", "pyyaml", "matplotlib"],
    zip_safe=False,
    maintainer="tether_capture developers",
    description="Tethered planetary capture: physics core and ROS 2 node suite",
    license="Apache-2.0",
    entry_points={"console_scripts": ["tether-capture = tether_capture.cli:main"]},
)
