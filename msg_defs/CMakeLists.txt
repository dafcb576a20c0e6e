cmake_minimum_required(VERSION 3.8)
project(bt_learner_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/FeatureFrame.msg"
  "msg/Condition.msg"
  "msg/ActionConditions.msg"
  "msg/ConditionSet.msg"
  "msg/LearnedTree.msg"
  "msg/NodeStatus.msg"
  "msg/ExecutorStatus.msg"
  "msg/RecorderStatus.msg"
  "srv/Learn.srv"
  "srv/StartDemonstration.srv"
  "srv/StopDemonstration.srv"
  "srv/Replay.srv"
  "srv/Correct.srv"
  "action/ExecuteSkill.action"
  DEPENDENCIES builtin_interfaces std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
