// REP 2011 type descriptions and their RIHS01 hashes for the messages tether speaks (type_hash.hpp).
#include <type_hash.hpp>

#include <array>
#include <cstdio>
#include <map>
#include <set>

namespace tether::ros2 {
namespace {

using namespace field_type;

Field value(const char* name, std::uint8_t id) { return {name, {id, 0, 0, ""}}; }
Field nested(const char* name, const char* type) { return {name, {kNestedType, 0, 0, type}}; }
Field array(const char* name, std::uint8_t id, std::uint64_t size) {
  return {name, {static_cast<std::uint8_t>(id + kArray), size, 0, ""}};
}
Field sequence(const char* name, std::uint8_t id) {
  return {name, {static_cast<std::uint8_t>(id + kUnboundedSequence), 0, 0, ""}};
}
Field nested_sequence(const char* name, const char* type) {
  return {name, {static_cast<std::uint8_t>(kNestedType + kUnboundedSequence), 0, 0, type}};
}
Field bounded_string(const char* name, std::uint64_t bound) { return {name, {kBoundedString, 0, bound, ""}}; }

constexpr const char* kTime = "builtin_interfaces/msg/Time";
constexpr const char* kHeader = "std_msgs/msg/Header";
constexpr const char* kPoint = "geometry_msgs/msg/Point";
constexpr const char* kQuaternion = "geometry_msgs/msg/Quaternion";
constexpr const char* kVector3 = "geometry_msgs/msg/Vector3";
constexpr const char* kPose = "geometry_msgs/msg/Pose";
constexpr const char* kPoseWithCovariance = "geometry_msgs/msg/PoseWithCovariance";
constexpr const char* kTwist = "geometry_msgs/msg/Twist";
constexpr const char* kTwistWithCovariance = "geometry_msgs/msg/TwistWithCovariance";
constexpr const char* kTransform = "geometry_msgs/msg/Transform";
constexpr const char* kTransformStamped = "geometry_msgs/msg/TransformStamped";
constexpr const char* kKeyValue = "diagnostic_msgs/msg/KeyValue";
constexpr const char* kDiagnosticStatus = "diagnostic_msgs/msg/DiagnosticStatus";
constexpr const char* kPointField = "sensor_msgs/msg/PointField";
constexpr const char* kGid = "rmw_dds_common/msg/Gid";
constexpr const char* kNodeEntitiesInfo = "rmw_dds_common/msg/NodeEntitiesInfo";

// The .msg files of ROS 2 Jazzy (common_interfaces, rcl_interfaces, geometry2, rmw_dds_common),
// their fields in order; `byte` is kByte, `uint8` and `char` are kUint8, `bool` kBoolean.
const std::map<std::string, TypeDescription>& registry() {
  static const std::map<std::string, TypeDescription> types = [] {
    const std::vector<TypeDescription> list = {
        {kTime, {value("sec", kInt32), value("nanosec", kUint32)}},
        {kHeader, {nested("stamp", kTime), value("frame_id", kString)}},
        {kPoint, {value("x", kDouble), value("y", kDouble), value("z", kDouble)}},
        {kQuaternion, {value("x", kDouble), value("y", kDouble), value("z", kDouble), value("w", kDouble)}},
        {kVector3, {value("x", kDouble), value("y", kDouble), value("z", kDouble)}},
        {kPose, {nested("position", kPoint), nested("orientation", kQuaternion)}},
        {kPoseWithCovariance, {nested("pose", kPose), array("covariance", kDouble, 36)}},
        {"geometry_msgs/msg/PoseWithCovarianceStamped", {nested("header", kHeader), nested("pose", kPoseWithCovariance)}},
        {kTwist, {nested("linear", kVector3), nested("angular", kVector3)}},
        {kTwistWithCovariance, {nested("twist", kTwist), array("covariance", kDouble, 36)}},
        {kTransform, {nested("translation", kVector3), nested("rotation", kQuaternion)}},
        {kTransformStamped, {nested("header", kHeader), value("child_frame_id", kString), nested("transform", kTransform)}},
        {"nav_msgs/msg/Odometry",
         {nested("header", kHeader), value("child_frame_id", kString), nested("pose", kPoseWithCovariance),
          nested("twist", kTwistWithCovariance)}},
        {"tf2_msgs/msg/TFMessage", {nested_sequence("transforms", kTransformStamped)}},
        {kKeyValue, {value("key", kString), value("value", kString)}},
        {kDiagnosticStatus,
         {value("level", kByte), value("name", kString), value("message", kString), value("hardware_id", kString),
          nested_sequence("values", kKeyValue)}},
        {"diagnostic_msgs/msg/DiagnosticArray", {nested("header", kHeader), nested_sequence("status", kDiagnosticStatus)}},
        {kPointField, {value("name", kString), value("offset", kUint32), value("datatype", kUint8), value("count", kUint32)}},
        {"sensor_msgs/msg/PointCloud2",
         {nested("header", kHeader), value("height", kUint32), value("width", kUint32), nested_sequence("fields", kPointField),
          value("is_bigendian", kBoolean), value("point_step", kUint32), value("row_step", kUint32), sequence("data", kUint8),
          value("is_dense", kBoolean)}},
        {"sensor_msgs/msg/Imu",
         {nested("header", kHeader), nested("orientation", kQuaternion), array("orientation_covariance", kDouble, 9),
          nested("angular_velocity", kVector3), array("angular_velocity_covariance", kDouble, 9),
          nested("linear_acceleration", kVector3), array("linear_acceleration_covariance", kDouble, 9)}},
        // ros_discovery_info's (the graph's) types; Gid is `char[16] data` since Iron.
        {kGid, {array("data", kUint8, 16)}},
        {kNodeEntitiesInfo,
         {bounded_string("node_namespace", 256), bounded_string("node_name", 256), nested_sequence("reader_gid_seq", kGid),
          nested_sequence("writer_gid_seq", kGid)}},
        {"rmw_dds_common/msg/ParticipantEntitiesInfo",
         {nested("gid", kGid), nested_sequence("node_entities_info_seq", kNodeEntitiesInfo)}},
    };
    std::map<std::string, TypeDescription> m;
    for (const TypeDescription& t : list) m.emplace(t.type_name, t);
    return m;
  }();
  return types;
}

// The names are ROS 2 identifiers ([A-Za-z0-9_/]): nothing to escape.
void append_json(std::string& out, const TypeDescription& t) {
  out += "{\"type_name\": \"" + t.type_name + "\", \"fields\": [";
  for (std::size_t i = 0; i < t.fields.size(); ++i) {
    const Field& f = t.fields[i];
    if (i > 0) out += ", ";
    out += "{\"name\": \"" + f.name + "\", \"type\": {\"type_id\": " + std::to_string(f.type.type_id) +
           ", \"capacity\": " + std::to_string(f.type.capacity) +
           ", \"string_capacity\": " + std::to_string(f.type.string_capacity) + ", \"nested_type_name\": \"" +
           f.type.nested_type_name + "\"}}";
  }
  out += "]}";
}

// FIPS 180-4 SHA-256.
constexpr std::array<std::uint32_t, 64> kRoundConstants = {
    0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5, 0xd807aa98, 0x12835b01,
    0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174, 0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc,
    0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da, 0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147,
    0x06ca6351, 0x14292967, 0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85,
    0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070, 0x19a4c116, 0x1e376c08,
    0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3, 0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208,
    0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2};

std::uint32_t rotr(std::uint32_t x, int n) { return (x >> n) | (x << (32 - n)); }

void compress(std::array<std::uint32_t, 8>& h, const unsigned char* block) {
  std::array<std::uint32_t, 64> w{};
  for (int i = 0; i < 16; ++i)
    w[i] = (std::uint32_t{block[4 * i]} << 24) | (std::uint32_t{block[4 * i + 1]} << 16) |
           (std::uint32_t{block[4 * i + 2]} << 8) | std::uint32_t{block[4 * i + 3]};
  for (int i = 16; i < 64; ++i) {
    const std::uint32_t s0 = rotr(w[i - 15], 7) ^ rotr(w[i - 15], 18) ^ (w[i - 15] >> 3);
    const std::uint32_t s1 = rotr(w[i - 2], 17) ^ rotr(w[i - 2], 19) ^ (w[i - 2] >> 10);
    w[i] = w[i - 16] + s0 + w[i - 7] + s1;
  }
  std::uint32_t a = h[0], b = h[1], c = h[2], d = h[3], e = h[4], f = h[5], g = h[6], k = h[7];
  for (int i = 0; i < 64; ++i) {
    const std::uint32_t t1 = k + (rotr(e, 6) ^ rotr(e, 11) ^ rotr(e, 25)) + ((e & f) ^ (~e & g)) + kRoundConstants[i] + w[i];
    const std::uint32_t t2 = (rotr(a, 2) ^ rotr(a, 13) ^ rotr(a, 22)) + ((a & b) ^ (a & c) ^ (b & c));
    k = g;
    g = f;
    f = e;
    e = d + t1;
    d = c;
    c = b;
    b = a;
    a = t1 + t2;
  }
  h[0] += a;
  h[1] += b;
  h[2] += c;
  h[3] += d;
  h[4] += e;
  h[5] += f;
  h[6] += g;
  h[7] += k;
}

}  // namespace

const TypeDescription* find_type_description(const std::string& type_name) {
  const auto it = registry().find(type_name);
  return it == registry().end() ? nullptr : &it->second;
}

std::string hashable_type_description(const std::string& type_name) {
  const TypeDescription* top = find_type_description(type_name);
  if (top == nullptr) return "";
  // Every type reachable through nested fields; std::set sorts them as Python's sorted() does.
  std::set<std::string> referenced;
  std::vector<const TypeDescription*> pending = {top};
  while (!pending.empty()) {
    const TypeDescription* t = pending.back();
    pending.pop_back();
    for (const Field& f : t->fields) {
      const std::string& name = f.type.nested_type_name;
      if (name.empty() || !referenced.insert(name).second) continue;
      const TypeDescription* n = find_type_description(name);
      if (n == nullptr) return "";
      pending.push_back(n);
    }
  }
  std::string out = "{\"type_description\": ";
  append_json(out, *top);
  out += ", \"referenced_type_descriptions\": [";
  bool first = true;
  for (const std::string& name : referenced) {
    if (!first) out += ", ";
    first = false;
    append_json(out, *find_type_description(name));
  }
  out += "]}";
  return out;
}

std::string type_hash(const std::string& type_name) {
  const std::string json = hashable_type_description(type_name);
  return json.empty() ? "" : "RIHS01_" + sha256_hex(json);
}

std::string ros_type_name(const std::string& dds_type_name) {
  // <package>::msg::dds_::<Name>_
  static const std::string kMiddle = "::msg::dds_::";
  const std::size_t at = dds_type_name.find(kMiddle);
  if (at == std::string::npos || at == 0 || dds_type_name.size() < at + kMiddle.size() + 2 || dds_type_name.back() != '_')
    return "";
  const std::string name = dds_type_name.substr(at + kMiddle.size(), dds_type_name.size() - at - kMiddle.size() - 1);
  if (name.find(':') != std::string::npos) return "";
  return dds_type_name.substr(0, at) + "/msg/" + name;
}

std::string type_hash_user_data(const std::string& type_name) {
  const std::string hash = type_hash(type_name);
  return hash.empty() ? "" : "typehash=" + hash + ";";
}

std::string sha256_hex(const std::string& bytes) {
  std::array<std::uint32_t, 8> h = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a,
                                    0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
  // The message, a 1 bit, zeros to 56 mod 64 bytes, the bit length big endian.
  std::string padded = bytes;
  padded.push_back(static_cast<char>(0x80));
  while (padded.size() % 64 != 56) padded.push_back('\0');
  const std::uint64_t bits = static_cast<std::uint64_t>(bytes.size()) * 8;
  for (int i = 7; i >= 0; --i) padded.push_back(static_cast<char>((bits >> (8 * i)) & 0xff));
  for (std::size_t at = 0; at < padded.size(); at += 64) compress(h, reinterpret_cast<const unsigned char*>(padded.data() + at));
  std::string hex;
  char word[9];
  for (const std::uint32_t v : h) {
    std::snprintf(word, sizeof(word), "%08x", v);
    hex += word;
  }
  return hex;
}

}  // namespace tether::ros2
