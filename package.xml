<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>desk_ros</name>
  <version>0.1.0</version>
  <description>Online surgeme recognition from robot kinematics after the DESK peg-transfer study: readers for every DESK robot, a feature core, training, rosbag2 conversion and a live recognizer node.</description>
  <maintainer email="desk-ros@example.com">desk_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!-- desk_ros/core/_windows.c and _task_filter.c (the windows' interpolation and calibration,
       the task decoder's filter), compiled by colcon build: Python's headers and a C compiler -->
  <build_depend>python3-dev</build_depend>

  <!-- the node, replay and evaluate: rclpy, the messages, numpy, onnxruntime, rosbags, tqdm -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-onnxruntime-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- progress bars and the live view of a replay -->
  <exec_depend>python3-tqdm</exec_depend>
  <!-- launch/recognizer.launch.py -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- train (scikit-learn brings scipy; joblib runs the nested-selection grid) and the figures of
       its report and of evaluate; the ONNX export also needs skl2onnx and LightGBM models need
       lightgbm, which have no rosdep key (pip, see the README) -->
  <exec_depend>python3-sklearn</exec_depend>
  <exec_depend>python3-joblib</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <!-- make test runs each leg in two processes (the suite also runs in one) -->
  <test_depend>python3-pytest-xdist</test_depend>
  <test_depend>python3-yaml</test_depend>
  <!-- the ros2 command line's own dependency; the tests find the node ros2 run starts -->
  <test_depend>python3-psutil</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
