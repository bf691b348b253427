// ROS 2's conventions on DDS, for the modules that speak it through Cyclone DDS's C API without a
// ROS 2 installation (sink/ros2, source/ros2). What ROS 2 Humble and Jazzy (rmw_cyclonedds_cpp)
// put on the wire:
//  - a topic `/a/b` is the DDS topic `rt/a/b` (services: rq/, rr/), its type
//    `<package>::msg::dds_::<Name>_` (ros2_messages.idl), serialized as XCDR1 little-endian;
//  - QoS profiles: the default (reliable, keep last 10, volatile), sensor data (best effort, keep
//    last 5), the map's (reliable, transient local);
//  - the domain id from ROS_DOMAIN_ID (0 without it);
//  - the participant's USER_DATA `enclave=/;`, which ROS 2's graph code reads to tell ROS 2
//    participants from others.
// Private to the modules that include it: not SDK API.
#pragma once

#include <dds/dds.h>
#include <ros2_messages.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

namespace tether::ros2 {

/// The DDS topic name of a ROS 2 topic name ("/odom" or "odom" -> "rt/odom"); "" when `name` is
/// not a valid absolute or relative ROS 2 name (empty, a '//' or trailing '/', characters
/// outside [A-Za-z0-9_/], a token starting with a digit).
inline std::string dds_topic_name(const std::string& name) {
  std::string n = name;
  if (!n.empty() && n[0] == '/') n.erase(0, 1);
  if (n.empty() || n.back() == '/') return "";
  bool token_start = true;
  for (const char c : n) {
    const bool alpha = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_';
    const bool digit = c >= '0' && c <= '9';
    if (c == '/') {
      if (token_start) return "";
      token_start = true;
      continue;
    }
    if (!alpha && !digit) return "";
    if (token_start && digit) return "";
    token_start = false;
  }
  return "rt/" + n;
}

/// The domain: `parameter` when it is >= 0, else ROS_DOMAIN_ID, else 0; -1 when ROS_DOMAIN_ID is
/// set but no number in 0..232 (the range whose RTPS ports fit in 16 bits).
inline int domain_id(int parameter) {
  if (parameter >= 0) return parameter;
  const char* env = std::getenv("ROS_DOMAIN_ID");
  if (env == nullptr || *env == '\0') return 0;
  char* end = nullptr;
  const long v = std::strtol(env, &end, 10);
  if (*end != '\0' || v < 0 || v > 232) return -1;
  return static_cast<int>(v);
}

/// A stamp in seconds as builtin_interfaces/Time (nanoseconds rounded, never 1e9).
inline builtin_interfaces_msg_dds__Time_ ros_time(double stamp) {
  builtin_interfaces_msg_dds__Time_ t{};
  double sec = std::floor(stamp);
  double ns = std::round((stamp - sec) * 1e9);
  if (ns >= 1e9) {
    sec += 1.0;
    ns -= 1e9;
  }
  t.sec = static_cast<std::int32_t>(sec);
  t.nanosec = static_cast<std::uint32_t>(ns);
  return t;
}

inline double seconds(const builtin_interfaces_msg_dds__Time_& t) { return t.sec + 1e-9 * t.nanosec; }

enum class Reliability { kReliable, kBestEffort };
enum class Durability { kVolatile, kTransientLocal };

/// The QoS of a ROS 2 profile: history keep last `depth`; XCDR1, as ROS 2 serializes. The caller
/// deletes it (dds_delete_qos).
inline dds_qos_t* ros_qos(Reliability reliability, Durability durability, int depth) {
  dds_qos_t* qos = dds_create_qos();
  if (reliability == Reliability::kReliable)
    dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  else
    dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_durability(qos, durability == Durability::kTransientLocal ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, depth);
  const dds_data_representation_id_t xcdr1[] = {DDS_DATA_REPRESENTATION_XCDR1};
  dds_qset_data_representation(qos, 1, xcdr1);
  return qos;
}

/// A participant as a ROS 2 node's context makes it: USER_DATA "enclave=/;". A negative value is
/// Cyclone's error code (dds_strretcode).
inline dds_entity_t create_ros_participant(int domain) {
  dds_qos_t* qos = dds_create_qos();
  static const char kUserData[] = "enclave=/;";
  dds_qset_userdata(qos, kUserData, sizeof(kUserData) - 1);
  const dds_entity_t participant = dds_create_participant(static_cast<dds_domainid_t>(domain), qos, nullptr);
  dds_delete_qos(qos);
  return participant;
}

/// A std::string as the char* that Cyclone's generated structs hold: read only, by dds_write.
inline char* c_str(const std::string& s) { return const_cast<char*>(s.c_str()); }

}  // namespace tether::ros2
