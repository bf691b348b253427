// Fuzzes a ROS 1 bag read as source/rosbag reads it: BagReader (bag_reader.cpp) opens it and reads
// every message in time order, each read as the type its connection says (ros1_messages.hpp:
// PointCloud2, Imu, Odometry, PoseStamped, TFMessage), clouds decoded by decode_packed_cloud; then
// one topic again from the middle of the bag, as configure's look-ahead reads before the main read.
// A Status error and MessageError are the reader's answers to broken data; anything else is a
// finding. This build does not check lz4 content checksums (FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION):
// mutated chunks reach the records behind them.
#include "bag_reader.hpp"
#include "fuzz_file.hpp"
#include "ros1_messages.hpp"

#include <tether/point_fields.hpp>

namespace {

using namespace tether;

void decode(const ros1::MessageView& m) {
  const ros1::Connection& c = *m.connection;
  ros1::MessageReader r(m.data, m.size);
  try {
    if (ros1::is_a(c.type, c.md5sum, ros1::kPointCloud2)) {
      PackedCloud packed;
      std::string frame;
      ros1::read_point_cloud(r, packed, &frame);
      PointCloud out;
      std::size_t dropped = 0;
      (void)decode_packed_cloud(packed, PointTimeOptions{}, "fuzz", out, dropped);
    } else if (ros1::is_a(c.type, c.md5sum, ros1::kImu)) {
      std::string frame;
      (void)ros1::read_imu(r, &frame);
    } else if (ros1::is_a(c.type, c.md5sum, ros1::kOdometry)) {
      std::string child;
      (void)ros1::read_reference(r, true, &child);
    } else if (ros1::is_a(c.type, c.md5sum, ros1::kPoseStamped)) {
      (void)ros1::read_reference(r, false);
    } else if (ros1::is_a(c.type, c.md5sum, ros1::kTfMessage)) {
      (void)ros1::read_transforms(r);
    }
  } catch (const ros1::MessageError&) {  // bytes that do not deserialize as their connection's type
  }
}

/// Reads the query to its end or the first error.
void read(ros1::BagReader& bag, ros1::BagReader::Query query) {
  for (ros1::MessageView m; bag.next(query, m);) decode(m);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = fuzz::as_file(data, size, ".bag");
  ros1::BagReader bag;
  if (!bag.open(path)) return 0;
  std::vector<std::string> topics;
  for (const ros1::Connection& c : bag.connections()) topics.push_back(c.topic);
  read(bag, bag.query(topics));
  if (!topics.empty()) read(bag, bag.query({topics.front()}, bag.first_ns() + (bag.last_ns() - bag.first_ns()) / 2));
  return 0;
}
