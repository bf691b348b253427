// What the ROS 1 modules (source/ros1, sink/ros1) share: joining the ROS 1 graph. Header-only and
// compiled into each module, so that neither depends on the other.
#pragma once

#include <tether/status.hpp>

#include <ros/ros.h>

#include <mutex>
#include <string>

namespace tether::ros1 {

/// ros::init once per process, as `node_name` (whichever ROS 1 module is configured first names
/// the node), then checks that a master answers.
inline Status init_ros(const std::string& node_name) {
  static std::mutex mutex;
  const std::lock_guard<std::mutex> lock(mutex);
  if (!ros::isInitialized()) {
    int argc = 0;
    ros::init(argc, nullptr, node_name, ros::init_options::NoSigintHandler | ros::init_options::NoRosout);
  }
  if (!ros::master::check())
    return Status::error(Status::Code::kIoError,
                         "no ROS master at " + ros::master::getURI() + " (start roscore, or set ROS_MASTER_URI)");
  return Status::ok();
}

}  // namespace tether::ros1
