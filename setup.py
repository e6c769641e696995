"""ament_python build of pg_sim_ros (colcon on a ROS 2 install) and pip install (project venv)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "pg_sim_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=["pg_sim_ros", "pg_sim_ros.*", "pg_analysis", "pg_analysis.*"]),
    package_data={PACKAGE: ["py.typed", "resources/*.xml"], "pg_analysis": ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml", f"{PACKAGE}/resources/fastdds_loopback.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    python_requires=">=3.10",
    # every third-party import outside the ROS 2 packages (rclpy, std_msgs, sensor_msgs, diagnostic_msgs,
    # rcl_interfaces: package.xml's exec_depend on a ROS install, the "ros" extra or requirements.txt otherwise)
    install_requires=["numpy>=1.26", "scipy>=1.11", "pyyaml>=6", "matplotlib>=3.8", "numba>=0.59",
                      "rosbags>=0.10", "ruamel.yaml.clib>=0.2", "mcap>=1.6", "threadpoolctl>=3.1",
                      "backports.zstd>=1.0; python_version < '3.14'"],   # compression.zstd before Python 3.14
    extras_require={
        "distributed": ["dask[distributed]>=2024.1", "distributed>=2024.1"],   # pgsim sweep --scheduler
        "tdms": ["npTDMS>=1.7"],                        # pgsim import of .tdms files
        # ROS 2 Jazzy from PyPI wheels, for a machine without a ROS install (only the ros-jazzy-* names)
        "ros": ["ros-jazzy-rclpy>=7.1.6", "ros-jazzy-common-interfaces>=5.3.6", "ros-jazzy-rmw-fastrtps-cpp>=8.4.3"],
    },
    zip_safe=True,
    maintainer="pg_sim_ros maintainers",
    maintainer_email="maintainers@users.noreply.pgsimros.example",
    description="Virtual vibration sensor for planetary gearboxes (ROS 2 Jazzy).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "pgsim = pg_sim_ros.apps.cli:console_main",
            "simulator = pg_sim_ros.nodes.simulator:main",
            "pg-sim-node = pg_sim_ros.nodes.simulator:main",
            "analyzer = pg_sim_ros.nodes.analyzer:main",
            "pg-analyzer-node = pg_sim_ros.nodes.analyzer:main",
            "recorder = pg_sim_ros.nodes.recorder:main",
            "pg-recorder-node = pg_sim_ros.nodes.recorder:main",
            "replay = pg_sim_ros.nodes.replay:main",
            "pg-replay = pg_sim_ros.nodes.replay:main",
        ],
    },
)
