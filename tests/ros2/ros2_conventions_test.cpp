// ros2_common/ros2_dds.hpp: ROS 2's names, domain and stamps, as source/ros2 and sink/ros2 use them.
#include <ros2_dds.hpp>

#include <gtest/gtest.h>

#include <cstdlib>

namespace tether::ros2 {
namespace {

TEST(Ros2Conventions, TopicNamesGetTheRtPrefixAndBadNamesNone) {
  EXPECT_EQ(dds_topic_name("/odom"), "rt/odom");
  EXPECT_EQ(dds_topic_name("odom"), "rt/odom");
  EXPECT_EQ(dds_topic_name("/tether/pose_2"), "rt/tether/pose_2");
  for (const char* bad : {"", "/", "/odo m", "/a//b", "/a/", "/2d", "/a/3b", "/é"}) EXPECT_EQ(dds_topic_name(bad), "") << bad;
}

TEST(Ros2Conventions, ServiceNamesResolveInTheNodeAndGetRqRrTopics) {
  EXPECT_EQ(resolve_name("~/relocalize", "tether_source"), "/tether_source/relocalize");
  EXPECT_EQ(resolve_name("relocalize", "tether_source"), "/relocalize");
  EXPECT_EQ(resolve_name("/robot/relocalize", "tether_source"), "/robot/relocalize");
  const auto [request, reply] = dds_service_topics("/tether_source/relocalize");
  EXPECT_EQ(request, "rq/tether_source/relocalizeRequest");
  EXPECT_EQ(reply, "rr/tether_source/relocalizeReply");
  EXPECT_EQ(dds_service_topics("/relo calize").first, "");
  EXPECT_STREQ(std_srvs_srv_dds__Trigger_Request__desc.m_typename, "std_srvs::srv::dds_::Trigger_Request_");
  EXPECT_STREQ(std_srvs_srv_dds__Trigger_Response__desc.m_typename, "std_srvs::srv::dds_::Trigger_Response_");
  // rmw_cyclonedds's csid_to_string: hex octets joined by dots, the first padded with a space.
  const std::uint8_t id[16] = {0x01, 0x10, 0xab, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0xff};
  EXPECT_EQ(service_user_data("serviceid=", id), "serviceid= 1.10.ab.0.0.0.0.0.0.0.0.0.0.0.0.ff;");
}

TEST(Ros2Conventions, TheDomainComesFromTheParameterElseRosDomainId) {
  ::unsetenv("ROS_DOMAIN_ID");
  EXPECT_EQ(domain_id(-1), 0);
  EXPECT_EQ(domain_id(5), 5);
  ::setenv("ROS_DOMAIN_ID", "42", 1);
  EXPECT_EQ(domain_id(-1), 42);
  EXPECT_EQ(domain_id(3), 3);
  for (const char* bad : {"abc", "233", "-1", "4x"}) {
    ::setenv("ROS_DOMAIN_ID", bad, 1);
    EXPECT_EQ(domain_id(-1), -1) << bad;
  }
  ::unsetenv("ROS_DOMAIN_ID");
}

TEST(Ros2Conventions, StampsRoundToTheNanosecondAndCarry) {
  const auto t = ros_time(12.25);
  EXPECT_EQ(t.sec, 12);
  EXPECT_EQ(t.nanosec, 250000000u);
  const auto carried = ros_time(1.9999999999);
  EXPECT_EQ(carried.sec, 2);
  EXPECT_EQ(carried.nanosec, 0u);
  const auto before = ros_time(-0.5);  // builtin_interfaces/Time: sec negative, nanosec forward from it
  EXPECT_EQ(before.sec, -1);
  EXPECT_EQ(before.nanosec, 500000000u);
  EXPECT_NEAR(seconds(ros_time(1700000000.123456789)), 1700000000.123456789, 1e-6);
}

TEST(Ros2Conventions, TypeNamesAreRos2s) {
  EXPECT_STREQ(nav_msgs_msg_dds__Odometry__desc.m_typename, "nav_msgs::msg::dds_::Odometry_");
  EXPECT_STREQ(sensor_msgs_msg_dds__PointCloud2__desc.m_typename, "sensor_msgs::msg::dds_::PointCloud2_");
  EXPECT_STREQ(tf2_msgs_msg_dds__TFMessage__desc.m_typename, "tf2_msgs::msg::dds_::TFMessage_");
  EXPECT_STREQ(diagnostic_msgs_msg_dds__DiagnosticArray__desc.m_typename, "diagnostic_msgs::msg::dds_::DiagnosticArray_");
  EXPECT_STREQ(geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc.m_typename,
               "geometry_msgs::msg::dds_::PoseWithCovarianceStamped_");
  // Keyless, as every ROS 2 topic.
  EXPECT_EQ(nav_msgs_msg_dds__Odometry__desc.m_nkeys, 0u);
}

}  // namespace
}  // namespace tether::ros2
