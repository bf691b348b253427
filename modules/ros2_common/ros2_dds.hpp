// ROS 2's conventions on DDS, for the modules that speak it through Cyclone DDS's C API without a
// ROS 2 installation (sink/ros2, source/ros2). What ROS 2 Humble and Jazzy (rmw_cyclonedds_cpp)
// put on the wire:
//  - a topic `/a/b` is the DDS topic `rt/a/b` (a service's: rq/a/bRequest, rr/a/bReply, each
//    sample led by the request's identity, as rmw_cyclonedds writes them), its type
//    `<package>::msg::dds_::<Name>_` (ros2_messages.idl), serialized as XCDR1 little-endian;
//  - QoS profiles: the default (reliable, keep last 10, volatile), sensor data (best effort, keep
//    last 5), the map's (reliable, transient local);
//  - the domain id from ROS_DOMAIN_ID (0 without it);
//  - the participant's USER_DATA `enclave=/;`, which ROS 2's graph code reads to tell ROS 2
//    participants from others;
//  - the node on the graph: the participant's ParticipantEntitiesInfo on ros_discovery_info
//    (reliable, transient local, keep last 1), naming the node and its readers and writers, which
//    `ros2 node list` and `ros2 node info` read (GIDs of 16 bytes since Iron, 24 in Humble).
//  - since Iron (Jazzy), every reader's and writer's USER_DATA `typehash=RIHS01_<hex>;`, the
//    type's REP 2011 hash (type_hash.hpp); Humble sends none.
// Private to the modules that include it: not SDK API.
#pragma once

#include <tether/settings_table.hpp>
#include <tether/status.hpp>

#include <dds/dds.h>
#include <ros2_messages.h>
#include <type_hash.hpp>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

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

/// A ROS 2 name resolved in node `node_name`'s namespace (/): "~/a" is /<node_name>/a, "a" and
/// "/a" are /a.
inline std::string resolve_name(const std::string& name, const std::string& node_name) {
  if (name.rfind("~/", 0) == 0) return "/" + node_name + "/" + name.substr(2);
  return name.empty() || name[0] == '/' ? name : "/" + name;
}

/// The DDS topics of ROS 2 service `service` (a resolved name): rq/<name>Request and
/// rr/<name>Reply; both "" when it is no valid ROS 2 name.
inline std::pair<std::string, std::string> dds_service_topics(const std::string& service) {
  const std::string topic = dds_topic_name(service);
  if (topic.empty()) return {"", ""};
  const std::string base = topic.substr(3);  // without rt/
  return {"rq/" + base + "Request", "rr/" + base + "Reply"};
}

/// The USER_DATA by which rmw_cyclonedds pairs a service's request reader and reply writer
/// ("serviceid=<id>;", 16 octets in hex joined by dots, the first padded with a space to two
/// characters) or a client's ("clientid=...;"): `id` is any 16 octets unique on the network.
inline std::string service_user_data(const char* key, const std::uint8_t (&id)[16]) {
  std::string out = key;
  char hex[4];
  for (int i = 0; i < 16; ++i) {
    std::snprintf(hex, sizeof(hex), i == 0 ? "%2x" : "%x", id[i]);
    if (i > 0) out += '.';
    out += hex;
  }
  return out + ";";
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

/// The ROS 2 distribution whose conventions to follow: Humble's, or Iron's and later (Jazzy's),
/// which differ in the graph's GIDs (24 bytes, 16) and in type hashes (none, in USER_DATA).
enum class Distro { kHumble, kJazzy };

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

/// ros_qos for a reader or writer of `type` as rmw_cyclonedds makes it: for Jazzy with USER_DATA
/// "typehash=RIHS01_...;" (none for a type type_hash.cpp does not describe), for Humble without.
/// The caller deletes it (dds_delete_qos).
inline dds_qos_t* endpoint_qos(const dds_topic_descriptor_t* type, Distro distro, Reliability reliability, Durability durability,
                               int depth) {
  dds_qos_t* qos = ros_qos(reliability, durability, depth);
  if (distro == Distro::kJazzy) {
    const std::string user_data = type_hash_user_data(ros_type_name(type->m_typename));
    if (!user_data.empty()) dds_qset_userdata(qos, user_data.data(), user_data.size());
  }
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

namespace detail {

template <class Info, class Node, class Gid>
dds_entity_t announce(dds_entity_t participant, const dds_topic_descriptor_t* type, const std::string& node_name,
                      const std::vector<dds_entity_t>& readers, const std::vector<dds_entity_t>& writers, Distro distro) {
  const auto gid_of = [](dds_entity_t e) {
    Gid gid{};
    dds_guid_t guid{};
    if (dds_get_guid(e, &guid) == DDS_RETCODE_OK) std::memcpy(gid.data, guid.v, sizeof(guid.v));
    return gid;
  };
  std::vector<Gid> reader_gids, writer_gids;
  for (const dds_entity_t r : readers)
    if (r > 0) reader_gids.push_back(gid_of(r));
  for (const dds_entity_t w : writers)
    if (w > 0) writer_gids.push_back(gid_of(w));
  Node node{};
  std::strncpy(node.node_namespace, "/", sizeof(node.node_namespace) - 1);
  std::strncpy(node.node_name, node_name.c_str(), sizeof(node.node_name) - 1);
  node.reader_gid_seq = {static_cast<std::uint32_t>(reader_gids.size()), static_cast<std::uint32_t>(reader_gids.size()),
                         reader_gids.data(), false};
  node.writer_gid_seq = {static_cast<std::uint32_t>(writer_gids.size()), static_cast<std::uint32_t>(writer_gids.size()),
                         writer_gids.data(), false};
  Info info{};
  info.gid = gid_of(participant);
  info.node_entities_info_seq = {1, 1, &node, false};
  const dds_entity_t topic = dds_create_topic(participant, type, "ros_discovery_info", nullptr, nullptr);
  if (topic < 0) return topic;
  dds_qos_t* qos = endpoint_qos(type, distro, Reliability::kReliable, Durability::kTransientLocal, 1);
  const dds_entity_t writer = dds_create_writer(participant, topic, qos, nullptr);
  dds_delete_qos(qos);
  if (writer < 0) return writer;
  const dds_return_t rc = dds_write(writer, &info);
  return rc < 0 ? rc : writer;
}

}  // namespace detail

/// Puts the participant's node `node_name` (namespace /) on the ROS 2 graph with its `readers`
/// and `writers`: ros_discovery_info's writer (kept: transient local, late joiners get it), or a
/// negative Cyclone error code.
inline dds_entity_t announce_node(dds_entity_t participant, const std::string& node_name,
                                  const std::vector<dds_entity_t>& readers, const std::vector<dds_entity_t>& writers,
                                  Distro distro) {
  if (distro == Distro::kJazzy)
    return detail::announce<rmw_dds_common_msg_dds__ParticipantEntitiesInfo_, rmw_dds_common_msg_dds__NodeEntitiesInfo_,
                            rmw_dds_common_msg_dds__Gid_>(participant, &rmw_dds_common_msg_dds__ParticipantEntitiesInfo__desc,
                                                          node_name, readers, writers, distro);
  // Humble's layout under rmw_dds_common's type name.
  static const dds_topic_descriptor_t humble = [] {
    dds_topic_descriptor_t d = rmw_dds_common_humble_msg_dds__ParticipantEntitiesInfo__desc;
    d.m_typename = "rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_";
    return d;
  }();
  return detail::announce<rmw_dds_common_humble_msg_dds__ParticipantEntitiesInfo_,
                          rmw_dds_common_humble_msg_dds__NodeEntitiesInfo_, rmw_dds_common_humble_msg_dds__Gid_>(
      participant, &humble, node_name, readers, writers, distro);
}

/// The keys every ROS 2 node of tether has: its domain, its name and the graph's layout.
struct NodeSettings {
  int domain_id = -1;  ///< -1: ROS_DOMAIN_ID, else 0
  std::string node_name = "tether";
  std::string ros_distro = "jazzy";  ///< humble | jazzy: the GIDs' layout, type hashes or none

  Distro distro() const { return ros_distro == "humble" ? Distro::kHumble : Distro::kJazzy; }
};

/// Declares NodeSettings's keys in the table of a struct derived from it; `node_name_also` adds
/// to the name's description what else the module uses it for.
template <class S>
void add_node_keys(SettingsTable<S>& t, const std::string& node_name_also = "") {
  static_assert(std::is_base_of_v<NodeSettings, S>, "the settings must derive from ros2::NodeSettings");
  t.add("domain_id", "", "the DDS domain (-1: ROS_DOMAIN_ID, 0 without it)", &NodeSettings::domain_id).range(-1, 232);
  t.add("node_name", "", "the ROS 2 node's name on the graph (ros2 node list)" + node_name_also, &NodeSettings::node_name);
  t.add_enum("ros_distro", {"humble", "jazzy"},
             "the ROS 2 distribution's conventions (humble: 24-byte GIDs, no type hashes; jazzy and since Iron: 16-byte "
             "GIDs, the types' RIHS01 hashes in the readers' and writers' USER_DATA)",
             &NodeSettings::ros_distro);
}

/// The node's participant, on the domain the settings name (`domain` gets it): errors name the key
/// (domain_id's location in `params`) or Cyclone's error, after `module` ("sink/ros2").
inline Status create_node_participant(const NodeSettings& settings, const Config& params, const std::string& module,
                                      dds_entity_t& participant, int& domain) {
  domain = domain_id(settings.domain_id);
  if (domain < 0)
    return Status::error(Status::Code::kInvalidArgument,
                         params["domain_id"].location().to_string() + ": -1 takes ROS_DOMAIN_ID, which is '" +
                             std::string(std::getenv("ROS_DOMAIN_ID")) + "', no domain id (0..232)");
  participant = create_ros_participant(domain);
  if (participant < 0)
    return Status::error(Status::Code::kIoError, module + ": no DDS participant on domain " + std::to_string(domain) + ": " +
                                                     dds_strretcode(participant) + " (CYCLONEDDS_URI's configuration?)");
  return Status::ok();
}

}  // namespace tether::ros2
