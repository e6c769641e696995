<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pg_sim_ros</name>
  <version>0.1.0</version>
  <description>Virtual vibration sensor for planetary gearboxes: potential-energy mesh stiffness with fractal
    rough-surface contact and a macro-pit, an 18-DOF lumped-parameter model, streamed at 12.8 kHz.</description>
  <maintainer email="maintainers@users.noreply.pgsimros.example">pg_sim_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-threadpoolctl</exec_depend>
  <!-- rosbags, mcap and backports.zstd have no rosdep key: pip install them (setup.py's install_requires) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
