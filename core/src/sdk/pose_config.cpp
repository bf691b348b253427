#include <tether/pose_config.hpp>

#include <cmath>
#include <string>
#include <vector>

namespace tether {

Isometry3 pose_from_config(const Config& node) { return pose_from_numbers(node.as<std::vector<double>>(), node.location()); }

Isometry3 pose_from_numbers(const std::vector<double>& v, const SourceLocation& where) {
  Isometry3 T = Isometry3::Identity();
  if (v.size() == 7) {
    const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
    if (!(std::abs(q.norm() - 1.0) <= 1e-3)) {
      throw ConfigError(where, "the quaternion [qx qy qz qw] is not unit length (norm " + std::to_string(q.norm()) + ")");
    }
    T.linear() = q.normalized().toRotationMatrix();
  } else if (v.size() == 6) {
    T.linear() = (Eigen::AngleAxisd(v[5], Vector3::UnitZ()) * Eigen::AngleAxisd(v[4], Vector3::UnitY()) *
                  Eigen::AngleAxisd(v[3], Vector3::UnitX()))
                     .toRotationMatrix();
  } else {
    throw ConfigError(where,
                      "expected 6 ([x y z roll pitch yaw]) or 7 ([x y z qx qy qz qw]) numbers, got " + std::to_string(v.size()));
  }
  T.translation() = Vector3(v[0], v[1], v[2]);
  return T;
}

Status pose_parameter(const Config& params, const std::string& key, const std::vector<double>& values, Isometry3& out) {
  try {
    out = pose_from_numbers(values, params[key].location());
    return Status::ok();
  } catch (const ConfigError& e) {
    return Status::error(Status::Code::kInvalidArgument, e.what());
  }
}

}  // namespace tether
