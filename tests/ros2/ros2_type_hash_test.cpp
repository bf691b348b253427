// ros2_common/type_hash.hpp: REP 2011 type hashes of the messages tether speaks, against hashes
// that ROS 2's own generator (rosidl_generator_type_description, through rosidl_generator_c's
// <type>__description.c) computed, as published in public repositories; and the USER_DATA that
// ros2_dds.hpp's endpoint QoS carries for Jazzy and not for Humble.
#include <ros2_dds.hpp>
#include <type_hash.hpp>

#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

namespace tether::ros2 {
namespace {

struct PublishedHash {
  const char* type_name;
  const char* hash;
  const char* source;  ///< repository @ commit: path of the generated file that holds it
};

// Every hash below was copied from generated code (rosidl_generator_c's idl__description.c.em
// output: a type's own get_type_hash, or the EXPECTED_HASH of the types it refers to), not
// computed here. The first repository was built against /opt/ros/jazzy (its CMakeCache.txt).
constexpr const char* kOdometry =
    "Wankeur/blipbloup @ fdc4619982e3548e1744f04f8e5d3cd222fd55d5: "
    "build/nav_msgs/rosidl_generator_c/nav_msgs/msg/detail/odometry__description.c";
constexpr const char* kPoseStamped =
    "Wankeur/blipbloup @ fdc4619982e3548e1744f04f8e5d3cd222fd55d5: "
    "build/geometry_msgs/rosidl_generator_c/geometry_msgs/msg/detail/pose_with_covariance_stamped__description.c";
constexpr const char* kTf =
    "kuenem/Group-12_MotionPlanning-New @ e45e9e5abd5e23ce7fbe568cae54560365db606b: "
    "build/tf2_msgs/rosidl_generator_c/tf2_msgs/msg/detail/tf_message__description.c";
constexpr const char* kImu =
    "kenshin-wht/rust_ros_len @ 207b2b2404f6918664dc7c4133e2a290d21036ab: "
    "build/sensor_msgs/rosidl_generator_c/sensor_msgs/msg/detail/imu__description.c";
constexpr const char* kCloud =
    "zhaohuajing/compare_flexbe_ws @ 97363a30237146e43f264fece2f5feba6906370e: "
    "build/gpd_ros/rosidl_generator_c/gpd_ros/msg/detail/cloud_sources__description.c";
// The public-code index holds these files by content without naming their repository: the
// generated diagnostic_msgs/msg/detail/diagnostic_array__description.c ("with input from
// diagnostic_msgs:msg/DiagnosticArray.idl") and rmw_dds_common/msg/detail/
// participant_entities_info__description.c ("with input from rmw_dds_common:msg\\ParticipantEntitiesInfo.idl").
constexpr const char* kDiagnostics = "generated diagnostic_msgs/msg/detail/diagnostic_array__description.c";
constexpr const char* kGraph = "generated rmw_dds_common/msg/detail/participant_entities_info__description.c";

const std::vector<PublishedHash>& published() {
  static const std::vector<PublishedHash> v = {
      {"nav_msgs/msg/Odometry", "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0", kOdometry},
      {"builtin_interfaces/msg/Time", "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197", kOdometry},
      {"std_msgs/msg/Header", "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01", kOdometry},
      {"geometry_msgs/msg/Point", "RIHS01_6963084842a9b04494d6b2941d11444708d892da2f4b09843b9c43f42a7f6881", kOdometry},
      {"geometry_msgs/msg/Quaternion", "RIHS01_8a765f66778c8ff7c8ab94afcc590a2ed5325a1d9a076ffff38fbce36f458684", kOdometry},
      {"geometry_msgs/msg/Vector3", "RIHS01_cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d", kOdometry},
      {"geometry_msgs/msg/Pose", "RIHS01_d501954e9476cea2996984e812054b68026ae0bfae789d9a10b23daf35cc90fa", kOdometry},
      {"geometry_msgs/msg/PoseWithCovariance", "RIHS01_9a7c0fd234b7f45c6098745ecccd773ca1085670e64107135397aee31c02e1bb",
       kOdometry},
      {"geometry_msgs/msg/Twist", "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a", kOdometry},
      {"geometry_msgs/msg/TwistWithCovariance", "RIHS01_49f574f033f095d8b6cd1beaca5ca7925e296e84af1716d16c89d38b059c8c18",
       kOdometry},
      {"geometry_msgs/msg/PoseWithCovarianceStamped", "RIHS01_26432f9803e43727d3c8f668d1fdb3c630f548af631e2f4e31382371bfea3b6e",
       kPoseStamped},
      {"tf2_msgs/msg/TFMessage", "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087", kTf},
      {"geometry_msgs/msg/TransformStamped", "RIHS01_0a241f87d04668d94099cbb5ba11691d5ad32c2f29682e4eb5653424bd275206", kTf},
      {"geometry_msgs/msg/Transform", "RIHS01_beb83fbe698636351461f6f35d1abb20010c43d55374d81bd041f1ba2581fddc", kTf},
      {"sensor_msgs/msg/Imu", "RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b", kImu},
      {"sensor_msgs/msg/PointCloud2", "RIHS01_9198cabf7da3796ae6fe19c4cb3bdd3525492988c70522628af5daa124bae2b5", kCloud},
      {"sensor_msgs/msg/PointField", "RIHS01_5c6a4750728c2bcfbbf7037225b20b02d4429634732146b742dee1726637ef01", kCloud},
      {"diagnostic_msgs/msg/DiagnosticArray", "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e",
       kDiagnostics},
      {"diagnostic_msgs/msg/DiagnosticStatus", "RIHS01_b0e3e692ea2d54a8af2f4ef1930e81556a2db55216b771f8a7d2724ed47bf0e4",
       kDiagnostics},
      {"diagnostic_msgs/msg/KeyValue", "RIHS01_d68081eaa540288c5440753baecef0c4e16e81a5f78ad68902ded5100413bb42", kDiagnostics},
      {"rmw_dds_common/msg/ParticipantEntitiesInfo", "RIHS01_91a0593bacdcc50ea9bdcf849a938b128412cc1ea821245c663bcd26f83c295e",
       kGraph},
      {"rmw_dds_common/msg/NodeEntitiesInfo", "RIHS01_8ffef65ee2d088c63b1e8fcd31e800ba9fc8dbe0ee15ca60d1676de5218087a7", kGraph},
      {"rmw_dds_common/msg/Gid", "RIHS01_ab6f21cfbb0a6dbb837161e1110c2051a2850ed9f9c53944d7115d9bcebedf71", kGraph},
  };
  return v;
}

TEST(Ros2TypeHash, Sha256MatchesFips180Vectors) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha256_hex(std::string(1000000, 'a')), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Ros2TypeHash, EveryHashMatchesTheOneRosidlPublished) {
  std::set<std::string> covered;
  for (const PublishedHash& p : published()) {
    EXPECT_EQ(type_hash(p.type_name), p.hash) << p.type_name << " (published in " << p.source << ")";
    covered.insert(p.type_name);
  }
  // All the types the task's messages need, the graph's too.
  EXPECT_EQ(covered.size(), 23u);
}

TEST(Ros2TypeHash, TheHashedJsonIsRosidlsCanonicalForm) {
  // Python's json.dumps(separators=(", ", ": ")) of the description without default values.
  EXPECT_EQ(hashable_type_description("builtin_interfaces/msg/Time"),
            "{\"type_description\": {\"type_name\": \"builtin_interfaces/msg/Time\", \"fields\": ["
            "{\"name\": \"sec\", \"type\": {\"type_id\": 6, \"capacity\": 0, \"string_capacity\": 0, "
            "\"nested_type_name\": \"\"}}, "
            "{\"name\": \"nanosec\", \"type\": {\"type_id\": 7, \"capacity\": 0, \"string_capacity\": 0, "
            "\"nested_type_name\": \"\"}}]}, \"referenced_type_descriptions\": []}");
  // Referenced types sorted by name, each once: Header's Time, then Header itself.
  const std::string imu = hashable_type_description("sensor_msgs/msg/Imu");
  const std::size_t time = imu.find("{\"type_name\": \"builtin_interfaces/msg/Time\"");
  const std::size_t quaternion = imu.find("{\"type_name\": \"geometry_msgs/msg/Quaternion\"");
  const std::size_t vector = imu.find("{\"type_name\": \"geometry_msgs/msg/Vector3\"");
  const std::size_t header = imu.find("{\"type_name\": \"std_msgs/msg/Header\"");
  ASSERT_NE(header, std::string::npos);
  EXPECT_LT(time, quaternion);
  EXPECT_LT(quaternion, vector);
  EXPECT_LT(vector, header);
  EXPECT_EQ(imu.find("{\"type_name\": \"geometry_msgs/msg/Vector3\"", vector + 1), std::string::npos);
  EXPECT_NE(imu.find("\"type_id\": 59, \"capacity\": 9"), std::string::npos);  // float64[9]: DOUBLE_ARRAY
  EXPECT_EQ(type_hash("sensor_msgs/msg/Image"), "");                           // not one of tether's
}

TEST(Ros2TypeHash, EveryTypeOfTheIdlHasItsRos2NameAndAHash) {
  for (const dds_topic_descriptor_t* d : {&builtin_interfaces_msg_dds__Time__desc,
                                          &std_msgs_msg_dds__Header__desc,
                                          &geometry_msgs_msg_dds__Vector3__desc,
                                          &geometry_msgs_msg_dds__Point__desc,
                                          &geometry_msgs_msg_dds__Quaternion__desc,
                                          &geometry_msgs_msg_dds__Pose__desc,
                                          &geometry_msgs_msg_dds__PoseWithCovariance__desc,
                                          &geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc,
                                          &geometry_msgs_msg_dds__Twist__desc,
                                          &geometry_msgs_msg_dds__TwistWithCovariance__desc,
                                          &geometry_msgs_msg_dds__Transform__desc,
                                          &geometry_msgs_msg_dds__TransformStamped__desc,
                                          &nav_msgs_msg_dds__Odometry__desc,
                                          &tf2_msgs_msg_dds__TFMessage__desc,
                                          &diagnostic_msgs_msg_dds__KeyValue__desc,
                                          &diagnostic_msgs_msg_dds__DiagnosticStatus__desc,
                                          &diagnostic_msgs_msg_dds__DiagnosticArray__desc,
                                          &sensor_msgs_msg_dds__PointField__desc,
                                          &sensor_msgs_msg_dds__PointCloud2__desc,
                                          &sensor_msgs_msg_dds__Imu__desc,
                                          &rmw_dds_common_msg_dds__Gid__desc,
                                          &rmw_dds_common_msg_dds__NodeEntitiesInfo__desc,
                                          &rmw_dds_common_msg_dds__ParticipantEntitiesInfo__desc}) {
    const std::string name = ros_type_name(d->m_typename);
    EXPECT_FALSE(name.empty()) << d->m_typename;
    EXPECT_EQ(type_hash(name).size(), 7u + 64u) << name;
  }
  EXPECT_EQ(ros_type_name("nav_msgs::msg::dds_::Odometry_"), "nav_msgs/msg/Odometry");
  for (const char* bad :
       {"", "Odometry_", "nav_msgs::msg::dds_::Odometry", "::msg::dds_::Odometry_", "a::msg::dds_::_", "a::msg::dds_::b::c_"})
    EXPECT_EQ(ros_type_name(bad), "") << bad;
}

std::string user_data_of(const dds_qos_t* qos) {
  void* value = nullptr;
  std::size_t size = 0;
  if (!dds_qget_userdata(qos, &value, &size)) return "<none>";
  const std::string s(static_cast<const char*>(value), size);
  dds_free(value);
  return s;
}

TEST(Ros2TypeHash, JazzyEndpointsCarryTheHashInUserDataAndHumbleOnesNothing) {
  dds_qos_t* jazzy =
      endpoint_qos(&nav_msgs_msg_dds__Odometry__desc, Distro::kJazzy, Reliability::kReliable, Durability::kVolatile, 10);
  // rmw_dds_common's encode_type_hash_for_user_data_qos: "typehash=" + the RIHS string + ";".
  EXPECT_EQ(user_data_of(jazzy), "typehash=RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0;");
  dds_delete_qos(jazzy);
  dds_qos_t* humble =
      endpoint_qos(&nav_msgs_msg_dds__Odometry__desc, Distro::kHumble, Reliability::kReliable, Durability::kVolatile, 10);
  EXPECT_EQ(user_data_of(humble), "<none>");
  dds_delete_qos(humble);
}

}  // namespace
}  // namespace tether::ros2
