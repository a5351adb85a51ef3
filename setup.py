from glob import glob

from setuptools import find_packages, setup

package_name = "tether_capture"

# Node executables (`ros2 run tether_capture <name>`); setup.cfg puts them in lib/tether_capture/.
NODES = {
    "tether_dynamics": "tether_capture.ros.nodes.dynamics:main",
    "tether_controller": "tether_capture.ros.nodes.controller:main",
    "length_profile": "tether_capture.ros.nodes.length_profile:main",
    "release_monitor": "tether_capture.ros.nodes.release:main",
    "bag_recorder": "tether_capture.ros.nodes.recorder:main",
}

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=["tether_capture", "tether_capture.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/config/scenarios", glob("config/scenarios/*.yaml")),
        ("share/" + package_name + "/config/control", glob("config/control/*.yaml")),
    ],
    python_requires=">=3.10",
    # the runtime Python dependencies (package.xml lists them and the ROS ones for rosdep/colcon)
    install_requires=["numpy", "scipy", "numba", "llvmlite", "pyyaml", "matplotlib", "tqdm", "rosbags>=0.11",
                      "mcap>=1.6"],
    extras_require={"test": ["pytest", "hypothesis", "websockets", "mkdocs>=1.6", "mkdocs-material>=9.5"], "distributed": ["dask[distributed]"],
                    "foxglove": ["foxglove-sdk>=0.30,<0.31"]},    # run --foxglove (the live view)
    zip_safe=False,
    maintainer="tether_capture developers",
    maintainer_email="dev@tether-capture.invalid",
    description="Tethered planetary capture: physics core and ROS 2 node suite",
    license="Apache-2.0",
    entry_points={"console_scripts": ["tether-capture = tether_capture.cli:main"]
                  + [f"{name} = {target}" for name, target in NODES.items()]},
)
