// decode_packed_cloud on layouts that do not fit their bytes and values no float holds (each a
// clear error or a counted drop, never a read outside the data), and on the per-point time fields
// of real drivers; describe_packed_cloud's account of them.
#include <tether/point_fields.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

namespace tether {
namespace {

/// Two points of x y z float64 and a ring uint16: 26 bytes each.
struct Layout {
  PackedCloud packed;
  std::vector<std::uint8_t> bytes;

  Layout() {
    packed.height = 1;
    packed.width = 2;
    packed.point_step = 26;
    packed.row_step = 52;
    packed.fields = {{"x", 0, PointFieldSpec::kFloat64, 1},
                     {"y", 8, PointFieldSpec::kFloat64, 1},
                     {"z", 16, PointFieldSpec::kFloat64, 1},
                     {"ring", 24, PointFieldSpec::kUint16, 1}};
    bytes.resize(52);
    set(0, 1.0, 2.0, 3.0);
    set(1, 4.0, 5.0, 6.0);
  }
  void set(int point, double x, double y, double z) {
    std::memcpy(&bytes[26 * point], &x, 8);
    std::memcpy(&bytes[26 * point + 8], &y, 8);
    std::memcpy(&bytes[26 * point + 16], &z, 8);
  }
  Status decode(PointCloud& cloud, std::size_t& dropped) {
    packed.data = bytes.data();
    packed.data_size = bytes.size();
    return decode_packed_cloud(packed, PointTimeOptions{}, "run.bag: /points message 3", cloud, dropped);
  }
};

TEST(DecodePackedCloud, ALayoutThatDoesNotFitItsBytesIsAnErrorThatSaysWhy) {
  PointCloud cloud;
  std::size_t dropped = 0;
  Layout a;
  a.packed.point_step = 30;
  EXPECT_EQ(a.decode(cloud, dropped).message(), "run.bag: /points message 3: row_step 52 is less than width 2 x point_step 30");
  Layout b;
  b.packed.row_step = 60;
  EXPECT_EQ(b.decode(cloud, dropped).message(),
            "run.bag: /points message 3: 2 x 1 points of row_step 60 need 60 bytes; the data has 52");
  Layout c;
  c.packed.fields[3].offset = 25;
  EXPECT_EQ(c.decode(cloud, dropped).message(),
            "run.bag: /points message 3: field 'ring' (uint16 at byte 25) does not fit in point_step 26");
  Layout d;
  d.packed.fields[1].name = "w";
  EXPECT_EQ(d.decode(cloud, dropped).message(), "run.bag: /points message 3: no 'y' field (the fields: x w z ring)");
  Layout e;
  e.packed.fields[0].datatype = 9;
  EXPECT_EQ(e.decode(cloud, dropped).message(), "run.bag: /points message 3: field 'x' has datatype 9, not 1 to 8");
  Layout f;
  f.packed.point_step = 0;
  EXPECT_EQ(f.decode(cloud, dropped).message(), "run.bag: /points message 3: 2 x 1 points of point_step 0");
  EXPECT_EQ(dropped, 0u);
}

TEST(DecodePackedCloud, ValuesThatAFloatCannotHoldDropTheirPoint) {
  for (const double bad : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(), 1e300}) {
    SCOPED_TRACE(bad);
    Layout a;
    a.set(0, 1.0, bad, 3.0);
    PointCloud cloud;
    std::size_t dropped = 0;
    ASSERT_TRUE(a.decode(cloud, dropped));
    EXPECT_EQ(dropped, 1u);
    ASSERT_EQ(cloud.size(), 1u);
    EXPECT_EQ(cloud.points[0], Eigen::Vector3f(4, 5, 6));
  }
  Layout b;  // a ring that is not a uint16 (read from a float field)
  b.packed.fields[3] = {"ring", 16, PointFieldSpec::kFloat64, 1};
  b.set(0, 1.0, 2.0, -1.0);
  PointCloud cloud;
  std::size_t dropped = 0;
  ASSERT_TRUE(b.decode(cloud, dropped));
  EXPECT_EQ(dropped, 1u);
  ASSERT_EQ(cloud.rings.size(), 1u);
  EXPECT_EQ(cloud.rings[0], 6);
}

/// A packed cloud of `n` points: x y z float32, then one time field of `type` at offset 12.
struct Packed {
  std::vector<std::uint8_t> bytes;
  PackedCloud cloud;

  template <typename T>
  Packed(const std::string& time_name, std::uint8_t type, const std::vector<T>& times, double stamp) {
    const std::uint32_t step = 12 + sizeof(T);
    bytes.resize(times.size() * step);
    for (std::size_t i = 0; i < times.size(); ++i) {
      const float xyz[3] = {static_cast<float>(i) + 1.0f, 2.0f, 3.0f};
      std::memcpy(&bytes[i * step], xyz, sizeof(xyz));
      std::memcpy(&bytes[i * step + 12], &times[i], sizeof(T));
    }
    cloud.stamp = stamp;
    cloud.height = 1;
    cloud.width = static_cast<std::uint32_t>(times.size());
    cloud.point_step = step;
    cloud.row_step = step * cloud.width;
    cloud.fields = {{"x", 0, PointFieldSpec::kFloat32, 1},
                    {"y", 4, PointFieldSpec::kFloat32, 1},
                    {"z", 8, PointFieldSpec::kFloat32, 1},
                    {time_name, 12, type, 1}};
    cloud.data = bytes.data();
    cloud.data_size = bytes.size();
  }
};

std::vector<float> times_of(const PackedCloud& packed, const PointTimeOptions& options) {
  PointCloud cloud;
  std::size_t dropped = 0;
  const Status s = decode_packed_cloud(packed, options, "test", cloud, dropped);
  EXPECT_TRUE(s) << s.message();
  return cloud.times;
}

TEST(DecodePackedCloud, OusterNanosecondsFromTheStamp) {
  const Packed p("t", PointFieldSpec::kUint32, std::vector<std::uint32_t>{0, 50'000'000, 99'000'000}, 100.0);
  const std::vector<float> t = times_of(p.cloud, {});
  ASSERT_EQ(t.size(), 3u);
  EXPECT_FLOAT_EQ(t[1], 0.05f);
  EXPECT_FLOAT_EQ(t[2], 0.099f);
  const std::vector<std::string> lines = describe_packed_cloud(p.cloud, {});
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_NE(lines[0].find("t(uint32)"), std::string::npos) << lines[0];
  EXPECT_NE(lines[1].find("nanoseconds relative to the header stamp; 0.0 .. 99.0 ms"), std::string::npos) << lines[1];
}

TEST(DecodePackedCloud, AStampAtTheSweepsEndPutsTheLatestPointAtZero) {
  // The ROS 1 Velodyne driver: `time` counts from the sweep's start, the stamp is its end.
  const Packed p("time", PointFieldSpec::kFloat32, std::vector<float>{0.0f, 0.04f, 0.1f}, 100.0);
  PointTimeOptions end;
  end.stamp_at = "end";
  const std::vector<float> t = times_of(p.cloud, end);
  ASSERT_EQ(t.size(), 3u);
  EXPECT_FLOAT_EQ(t[0], -0.1f);
  EXPECT_FLOAT_EQ(t[1], 0.04f - 0.1f);
  EXPECT_FLOAT_EQ(t[2], 0.0f);
  end.stamp_at = "middle";
  PointCloud cloud;
  std::size_t dropped = 0;
  const Status s = decode_packed_cloud(p.cloud, end, "bag.bag: /points message 3", cloud, dropped);
  EXPECT_EQ(s.code(), Status::Code::kInvalidArgument);
  EXPECT_NE(s.message().find("bag.bag: /points message 3: stamp_at must be auto, start or end"), std::string::npos);
}

TEST(DecodePackedCloud, AbsoluteTimesAreMadeRelativeWhateverTheSetting) {
  // Hesai: float64 epoch seconds; this driver stamps the sweep at its end.
  const double stamp = 1.7e9 + 0.1;
  const Packed p("timestamp", PointFieldSpec::kFloat64, std::vector<double>{1.7e9, 1.7e9 + 0.05, 1.7e9 + 0.1}, stamp);
  for (const char* at : {"auto", "end"}) {
    PointTimeOptions options;
    options.stamp_at = at;
    const std::vector<float> t = times_of(p.cloud, options);
    ASSERT_EQ(t.size(), 3u);
    EXPECT_NEAR(t[0], -0.1, 1e-6) << at;
    EXPECT_NEAR(t[2], 0.0, 1e-6) << at;
  }
  const std::vector<std::string> lines = describe_packed_cloud(p.cloud, {});
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_NE(lines[1].find("float64 absolute seconds; -100.0 .. 0.0 ms from the header stamp (the stamp marks the sweep's end)"),
            std::string::npos)
      << lines[1];
}

TEST(DescribePackedCloud, NoTimeAndALayoutThatDoesNotFit) {
  Packed p("intensity", PointFieldSpec::kFloat32, std::vector<float>{1.0f, 2.0f}, 5.0);
  std::vector<std::string> lines = describe_packed_cloud(p.cloud, {});
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_NE(lines[1].find("no per-point time"), std::string::npos) << lines[1];
  p.cloud.data_size -= 1;
  lines = describe_packed_cloud(p.cloud, {});
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_NE(lines[1].find("does not fit"), std::string::npos) << lines[1];
}

TEST(DecodePackedCloud, LivoxFloat64AbsoluteNanoseconds) {
  // The Livox ROS driver 2 `timestamp`: float64 nanoseconds since the epoch.
  const double stamp = 1700000000.25;
  const Packed p("timestamp", PointFieldSpec::kFloat64,
                 std::vector<double>{1700000000.25e9, 1700000000.25e9 + 50e6, 1700000000.25e9 + 99e6}, stamp);
  const std::vector<float> t = times_of(p.cloud, {});
  ASSERT_EQ(t.size(), 3u);
  EXPECT_NEAR(t[0], 0.0, 1e-6);
  EXPECT_NEAR(t[1], 0.05, 1e-6);
  EXPECT_NEAR(t[2], 0.099, 1e-6);
  const std::vector<std::string> lines = describe_packed_cloud(p.cloud, {});
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_NE(lines[1].find("timestamp, float64 absolute nanoseconds; 0.0 .. 99.0 ms from the header stamp"), std::string::npos)
      << lines[1];
}

/// What a recorder writes, decode_packed_cloud reads back: in the compact layout exactly, in the
/// drivers' layouts with the times they can hold (Ouster: whole nanoseconds) and the ranges in mm.
TEST(PackPoints, EveryLayoutReadsBackAsTheCloud) {
  PointCloud cloud;
  cloud.stamp = 12.5;
  for (int i = 0; i < 100; ++i) {
    cloud.points.emplace_back(0.37f * i - 10.0f, 5.0f - 0.11f * i, 0.013f * i);
    cloud.times.push_back(0.000987654f * static_cast<float>(i));
    cloud.intensities.push_back(0.5f * static_cast<float>(i));
    cloud.rings.push_back(static_cast<std::uint16_t>(i % 128));
  }
  for (const char* name : {"compact", "ouster", "velodyne"}) {
    SCOPED_TRACE(name);
    const PointLayout layout = *point_layout_named(name);
    PackedCloud packed = packed_layout(cloud, layout);
    EXPECT_EQ(packed.width, 100u);
    EXPECT_EQ(packed.point_step, layout == PointLayout::kOuster ? 48u : layout == PointLayout::kVelodyne ? 32u : 24u);
    std::vector<std::uint8_t> bytes(packed.row_step);
    ASSERT_TRUE(pack_points(cloud, layout, packed, bytes.data(), "test"));
    packed.data = bytes.data();
    packed.data_size = bytes.size();
    PointCloud back;
    std::size_t dropped = 0;
    ASSERT_TRUE(decode_packed_cloud(packed, {}, "test", back, dropped));
    EXPECT_EQ(dropped, 0u);
    ASSERT_EQ(back.size(), cloud.size());
    EXPECT_EQ(back.stamp, cloud.stamp);
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      EXPECT_EQ(back.points[i], cloud.points[i]) << i;
      EXPECT_EQ(back.intensities[i], cloud.intensities[i]) << i;
      EXPECT_EQ(back.rings[i], cloud.rings[i]) << i;
      if (layout == PointLayout::kOuster)
        EXPECT_NEAR(back.times[i], cloud.times[i], 1e-9) << i;
      else
        EXPECT_EQ(back.times[i], cloud.times[i]) << i;
    }
    if (layout == PointLayout::kOuster) {
      std::uint32_t mm = 0;
      std::memcpy(&mm, bytes.data() + 48 * 99 + 32, 4);
      EXPECT_EQ(mm, static_cast<std::uint32_t>(std::lround(1e3 * cloud.points[99].cast<double>().norm())));
    }
  }
  EXPECT_FALSE(point_layout_named("livox"));
}

TEST(PackPoints, TheOusterLayoutCannotHoldAPointBeforeTheStamp) {
  PointCloud cloud;
  cloud.points = {Eigen::Vector3f(1, 2, 3), Eigen::Vector3f(4, 5, 6)};
  cloud.times = {0.0f, -0.01f};
  const PackedCloud packed = packed_layout(cloud, PointLayout::kOuster);
  std::vector<std::uint8_t> bytes(packed.row_step);
  const Status s = pack_points(cloud, PointLayout::kOuster, packed, bytes.data(), "bag.bag");
  EXPECT_EQ(s.code(), Status::Code::kInvalidArgument);
  EXPECT_NE(s.message().find("bag.bag: point 1 is -0.010000 s from the stamp"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace tether
