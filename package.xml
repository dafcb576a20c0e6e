<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bt_learner_ros</name>
  <version>0.1.0</version>
  <description>Learn reactive Behavior Trees from human demonstrations and run them: ArUco perception of
    hand-object distance features, a demonstration recorder, a learner (Decision-Tree or Kendall-tau
    feature pre-selection; VAD, K-means SSD or VCA condition selection; backchaining), and an executor
    that ticks the learned tree and dispatches the robot's skills.</description>
  <maintainer email="maintainers@bt-learner-ros.org">bt_learner_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_python</buildtool_depend>

  <depend>bt_learner_msgs</depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-sklearn</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>py_trees</exec_depend>
  <exec_depend>rosbags</exec_depend>
  <!-- the BehaviorTree.CPP engine: bt-learn evaluate (the engine comparison), bt-learn run with the btcpp engine -->
  <exec_depend>behaviortreepy</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>ament_flake8</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
