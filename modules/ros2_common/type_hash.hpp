// ROS 2 type hashes (REP 2011, "RIHS01"), as ROS 2 since Iron computes them and rmw_cyclonedds
// puts them in every reader's and writer's USER_DATA ("typehash=RIHS01_<64 hex>;"): SHA-256
// over a canonical JSON of the type's description, that is the type and every type it refers to
// (sorted by name), each with its fields' names, type ids, capacities, string capacities and
// nested type names; default values and constants are not part of it.
// The descriptions are written down here for the messages tether speaks (ros2_messages.idl) as
// their .msg files define them in ROS 2 Jazzy: ROS 2's own types (uint8 and byte differ here,
// though both are an octet on the wire), not the DDS ones.
// Private to the modules that speak ROS 2 (sink/ros2, source/ros2): not SDK API.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace tether::ros2 {

/// type_description_interfaces/msg/FieldType's ids: a value type, plus kArray (fixed size
/// `capacity`), kBoundedSequence (at most `capacity`) or kUnboundedSequence for a collection.
namespace field_type {
constexpr std::uint8_t kNestedType = 1;
constexpr std::uint8_t kInt8 = 2;
constexpr std::uint8_t kUint8 = 3;
constexpr std::uint8_t kInt16 = 4;
constexpr std::uint8_t kUint16 = 5;
constexpr std::uint8_t kInt32 = 6;
constexpr std::uint8_t kUint32 = 7;
constexpr std::uint8_t kInt64 = 8;
constexpr std::uint8_t kUint64 = 9;
constexpr std::uint8_t kFloat = 10;
constexpr std::uint8_t kDouble = 11;
constexpr std::uint8_t kBoolean = 15;
constexpr std::uint8_t kByte = 16;
constexpr std::uint8_t kString = 17;
constexpr std::uint8_t kBoundedString = 21;
constexpr std::uint8_t kArray = 48;
constexpr std::uint8_t kBoundedSequence = 96;
constexpr std::uint8_t kUnboundedSequence = 144;
}  // namespace field_type

/// A field's type as REP 2011 describes it.
struct FieldType {
  std::uint8_t type_id = 0;           ///< field_type:: value type + collection offset
  std::uint64_t capacity = 0;         ///< an array's size, a bounded sequence's bound; else 0
  std::uint64_t string_capacity = 0;  ///< a bounded string's bound; else 0
  std::string nested_type_name;       ///< "geometry_msgs/msg/Pose" for a nested type; else ""
};

struct Field {
  std::string name;
  FieldType type;
};

/// One type's own fields, in the .msg file's order ("individual type description").
struct TypeDescription {
  std::string type_name;  ///< "nav_msgs/msg/Odometry"
  std::vector<Field> fields;
};

/// The description of `type_name` ("nav_msgs/msg/Odometry"), or nullptr when it is not one of the
/// types tether knows.
const TypeDescription* find_type_description(const std::string& type_name);

/// The JSON that REP 2011 hashes for `type_name`: {"type_description": ..., "referenced_type_descriptions":
/// [...]} with Python's separators (", " and ": "), keys in the message's order, the referenced
/// types sorted by name; "" when the type or one it refers to is unknown.
std::string hashable_type_description(const std::string& type_name);

/// "RIHS01_" and the lowercase hex SHA-256 of hashable_type_description(type_name); "" when unknown.
std::string type_hash(const std::string& type_name);

/// The ROS 2 name of a DDS type name: "nav_msgs::msg::dds_::Odometry_" -> "nav_msgs/msg/Odometry";
/// "" when it is not of that form.
std::string ros_type_name(const std::string& dds_type_name);

/// What rmw_cyclonedds (rmw_dds_common) puts in an endpoint's USER_DATA for `type_name`:
/// "typehash=RIHS01_...;"; "" when the type is unknown.
std::string type_hash_user_data(const std::string& type_name);

/// The SHA-256 digest of `bytes` as 64 lowercase hex digits (FIPS 180-4).
std::string sha256_hex(const std::string& bytes);

}  // namespace tether::ros2
