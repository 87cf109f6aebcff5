<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pointing_teach</name>
  <version>0.1.0</version>
  <description>
    Teach a robot cell a new object by pointing a hand at it, find the object again in a new
    scene with an attention-modulated Siamese network, and pick it with a Dobot Magician.
  </description>
  <maintainer email="maintainers@pointing-teach.invalid">pointing_teach maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <exec_depend>python3-torch</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-fonttools</exec_depend>
  <!-- The synthetic scenes draw Noto Color Emoji, which has no rosdep key: fonts-noto
       recommends fonts-noto-color-emoji; without recommends, install it by hand (README). -->
  <exec_depend>fonts-noto</exec_depend>
  <exec_depend>python3-aiohttp</exec_depend>

  <test_depend>python3-flake8</test_depend>
  <test_depend>python3-flake8-quotes</test_depend>
  <test_depend>pydocstyle</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <!-- The training tools (setup.py's train extra) but tensorboard, which has no apt rule:
       its tests skip without it (README). -->
  <test_depend>python3-tqdm</test_depend>
  <test_depend>python3-matplotlib</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
