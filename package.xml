<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ebf_identifier</name>
  <version>0.1.0</version>
  <description>
    Online identification of the varying coefficients of the linearized equations of a
    nonlinear plant (Narendra's Lyapunov model-reference scheme), after the thesis
    "A Scheme for Identification of a Set of Nonlinear Equations": plant simulator,
    identifier, MCAP recorder and replayer nodes for a nonlinear spring and an externally
    blown flap STOL aircraft.
  </description>
  <maintainer email="ebf-identifier-maintainers@example.org">ebf_identifier maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ebf_identifier_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
