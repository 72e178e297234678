cmake_minimum_required(VERSION 3.8)
project(mtmb_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Fault.msg"
  "msg/Wall.msg"
  "msg/Situation.msg"
  "msg/ContactTargets.msg"
  "msg/EpisodeResult.msg"
  "msg/ExperimentProgress.msg"
  "msg/ExperimentStatus.msg"
  "msg/EpisodeStart.msg"
  "msg/SimStep.msg"
  "msg/ControllerCommand.msg"
  "srv/ResetScenario.srv"
  "srv/RunEpisode.srv"
  "srv/StartExperiment.srv"
  "srv/StopExperiment.srv"
  "srv/GetStatus.srv"
  "srv/SelectContact.srv"
  DEPENDENCIES builtin_interfaces geometry_msgs std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
