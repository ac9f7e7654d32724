"""Build script of liepc_guidance (ament_python).

Works both for a colcon workspace (``colcon build`` runs ``setup.py install`` with the
options in setup.cfg, so the console scripts land in ``lib/liepc_guidance`` where
``ros2 run`` looks) and for ``pip install`` into a virtual environment (console scripts in
the environment's ``bin/``). Versions live in requirements.txt; install_requires names only
the non-ROS runtime packages, so a colcon user is not forced to pip-install ROS.
"""

from glob import glob

from setuptools import find_packages, setup

package_name = "liepc_guidance"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", sorted(glob("config/*.yaml"))),
        ("share/" + package_name + "/config/missions", sorted(glob("config/missions/*.yaml"))),
        ("share/" + package_name + "/config/bench", sorted(glob("config/bench/*.yaml"))),
        ("share/" + package_name + "/config/dds", sorted(glob("config/dds/*.xml"))),
        ("share/" + package_name + "/launch", sorted(glob("launch/*.launch.py"))),
        ("share/" + package_name + "/config/airframes",
         sorted(glob("config/airframes/*.yaml"))),
    ],
    install_requires=["numpy", "pyyaml", "rosbags", "matplotlib", "tqdm", "pymap3d", "pymavlink"],
    python_requires=">=3.10",
    zip_safe=True,
    maintainer="liepc_guidance maintainers",
    maintainer_email="maintainers@liepc-guidance.invalid",
    description=(
        "ROS 2 guidance for fixed-wing UAVs: Lu's nonlinear predictive control based on Lie "
        "derivatives with an adaptive prediction interval and variable-range waypoint switching."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "guidance_node = liepc_guidance.ros.guidance_node:main",
            "sim_node = sim_node.sim_node:main",
            "recorder = liepc_guidance.ros.recorder:main",
            "mavlink_bridge = liepc_guidance.ros.mavlink_bridge:main",
            "liepc-mission = liepc_guidance.ros.mission_cli:main",
            "liepc-bringup = liepc_guidance.ros.bringup:main",
            "liepc-analyze = liepc_guidance.bags.analysis:main",
            "liepc-bench = liepc_guidance.tools.bench:main",
            "liepc-reproduce = liepc_guidance.tools.reproduce:main",
            "liepc-tune = liepc_guidance.tools.tuner:main",
            "liepc-step-response = sim_node.step_response:main",
        ],
    },
)
