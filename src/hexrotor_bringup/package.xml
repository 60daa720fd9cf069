<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hexrotor_bringup</name>
  <version>0.1.0</version>
  <description>The hexrotor node set and its launch file, the hexrotor command-line tool (run, up, setpoint, airframe info, allocate), the node-set flight driver, and offline analysis (step metrics, linear theory, attainable set, airframe reports, the paper's maneuvers, the airframe-file generator).</description>
  <maintainer email="maintainers@hexrotor.dev">hexrotor maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>hexrotor_control</exec_depend>
  <exec_depend>hexrotor_sim</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
