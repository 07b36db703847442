<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fuzzy_hdc_ros</name>
  <version>0.1.0</version>
  <description>Fuzzy-differential-equation model of a hydraulic differential servo cylinder as a virtual ROS 2 device.</description>
  <maintainer email="dev@fuzzy-hdc.invalid">fuzzy_hdc_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every module the package imports has a key here (test/test_dependencies.py checks it).
       No rosdep key exists for these Python packages, so they come from pip
       (`pip install -r requirements.txt`, or `pip install .`): mcap, zstandard, lz4, dask,
       distributed, pyarrow. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- the bag layer's definitions and QoS parsing; resolves to pip through its rosdep key -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-argcomplete</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- dask.distributed needs it (and tools/bench/sweep.py reads the Dask processes' CPU times) -->
  <exec_depend>python3-psutil</exec_depend>
  <exec_depend>python3-setuptools</exec_depend>
  <!-- launch/*.launch.py -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <!-- test-only; mcap-ros2-support resolves to pip through its rosdep key -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>mcap-ros2-support</test_depend>
  <test_depend>python3-packaging</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
