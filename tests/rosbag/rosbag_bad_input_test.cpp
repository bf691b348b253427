// source/rosbag on broken bags, each made from a valid one that ROS's own Python rosbag wrote from
// a short simulated dataset: with one message broken by dataset_to_bag.py --break, or with bytes
// of the file changed here. Broken data ends the stream with an error that names the file, the
// byte offset or the message, and the topic; recoverable oddities (a NaN IMU sample, a message
// stamped too far back) are dropped, warned about once and counted (tether/source.hpp).
#include "common/run_command.hpp"
#include "modules/module_fixture.hpp"

#include <tether/source.hpp>

#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace tether {
namespace {

using test::make_configured;
namespace fs = std::filesystem;

fs::path work_dir() { return fs::temp_directory_path() / ("tether_rosbag_bad_test_" + std::to_string(::getpid())); }
int run(const std::string& cmd) { return std::system((cmd + " > /dev/null 2>&1").c_str()); }

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}
void write_file(const std::string& path, const std::string& bytes) { std::ofstream(path, std::ios::binary) << bytes; }

/// What reading a source to its end gave: the events, the status it ended with (configure's when
/// that failed) and what it logged.
struct Outcome {
  std::size_t events = 0;
  Status end;
  std::string log;
};

Outcome read_all(const std::string& yaml) {
  std::ostringstream log;
  auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(log);
  spdlog::default_logger()->sinks().push_back(sink);
  Outcome out;
  auto source = make_configured<Source>("rosbag", yaml);
  if (!source) {
    out.end = source.status();
  } else {
    for (;;) {
      Event e;
      out.end = (*source)->next(e);
      if (!out.end) break;
      ++out.events;
    }
  }
  source = Status::error(Status::Code::kInternal, "closed");  // its last warnings go to the sink too
  spdlog::default_logger()->sinks().pop_back();
  out.log = log.str();
  return out;
}

constexpr std::size_t kVersionLine = 13;  // "#ROSBAG V2.0\n"

/// One record of a ROS 1 bag: <u32 header length><header fields><u32 data length><data>.
struct Record {
  std::size_t at = 0, header_size = 0, data_at = 0, data_size = 0;
  std::map<std::string, std::string> fields;
};

std::vector<Record> records(const std::string& bytes, std::size_t from, std::size_t to) {
  std::vector<Record> out;
  for (std::size_t at = from; at + 8 <= to;) {
    Record r;
    r.at = at;
    std::uint32_t n = 0;
    std::memcpy(&n, bytes.data() + at, 4);
    r.header_size = n;
    for (std::size_t f = at + 4; f < at + 4 + n;) {
      std::uint32_t len = 0;
      std::memcpy(&len, bytes.data() + f, 4);
      const std::string field = bytes.substr(f + 4, len);
      r.fields[field.substr(0, field.find('='))] = field.substr(field.find('=') + 1);
      f += 4 + len;
    }
    std::memcpy(&n, bytes.data() + at + 4 + r.header_size, 4);
    r.data_at = at + 8 + r.header_size;
    r.data_size = n;
    out.push_back(r);
    at = r.data_at + r.data_size;
  }
  return out;
}

const Record& first_of(const std::vector<Record>& records, char op) {
  for (const Record& r : records) {
    if (r.fields.at("op") == std::string(1, op)) return r;
  }
  throw std::runtime_error("no record of op " + std::to_string(op));
}

void put_u32(std::string& bytes, std::size_t at, std::uint32_t v) { std::memcpy(&bytes[at], &v, 4); }
std::uint32_t get_u32(const std::string& bytes, std::size_t at) {
  std::uint32_t v = 0;
  std::memcpy(&v, bytes.data() + at, 4);
  return v;
}

/// The first message on `topic` in an uncompressed bag (its connection from the index section's
/// connection records, its record from the chunks).
Record first_message(const std::string& bytes, const std::string& topic) {
  const std::vector<Record> top = records(bytes, kVersionLine, bytes.size());
  std::string conn;
  for (const Record& r : top) {
    if (r.fields.at("op") == "\x07" && r.fields.at("topic") == topic) conn = r.fields.at("conn");
  }
  for (const Record& chunk : top) {
    if (chunk.fields.at("op") != "\x05") continue;
    for (const Record& r : records(bytes, chunk.data_at, chunk.data_at + chunk.data_size)) {
      if (r.fields.at("op") == "\x02" && r.fields.at("conn") == conn) return r;
    }
  }
  throw std::runtime_error("no message on " + topic);
}

class RosbagBadInput : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fs::create_directories(work_dir());
    const std::string tether = std::string(TETHER_BINARY_DIR) + "/bin/tether";
    ASSERT_EQ(run(tether + " sim outdoor_01 --duration 1.5 --threads 1 --no-progress --out " + dataset()), 0);
  }
  static void TearDownTestSuite() { fs::remove_all(work_dir()); }

  static std::string dataset() { return (work_dir() / "dataset").string(); }

  /// A bag of `compression` chunks, with `broken` (dataset_to_bag.py --break) if not empty.
  static std::string bag(const std::string& compression, const std::string& broken = "") {
    return written(compression + (broken.empty() ? "" : "_" + broken),
                   "--compression " + compression + (broken.empty() ? "" : " --break " + broken));
  }

  /// The bag `name`, written by dataset_to_bag.py with `options`.
  static std::string written(const std::string& name, const std::string& options) {
    const std::string path = (work_dir() / (name + ".bag")).string();
    if (!fs::exists(path)) {
      const std::string writer = std::string("/usr/bin/python3 ") + TETHER_SOURCE_DIR + "/tests/rosbag/dataset_to_bag.py " +
                                 dataset() + " " + path + " --max-points 200 ";
      EXPECT_EQ(run(writer + options), 0) << options;
    }
    return path;
  }

  /// `bag` copied to `name`, with `change` applied to its bytes.
  template <typename Change>
  static std::string changed(const std::string& bag, const std::string& name, Change change) {
    std::string bytes = read_file(bag);
    change(bytes);
    const std::string path = (work_dir() / name).string();
    write_file(path, bytes);
    return path;
  }

  static std::size_t valid_events() {
    static const std::size_t n = read_all("path: " + bag("none") + "\n").events;
    return n;
  }
};

void expect_error(const Outcome& out, const std::string& expected) {
  EXPECT_NE(out.end.code(), Status::Code::kOk);
  EXPECT_NE(out.end.code(), Status::Code::kEndOfStream) << "no error after " << out.events << " events";
  EXPECT_NE(out.end.message().find(expected), std::string::npos) << out.end.message() << "\n  expected: " << expected;
}

/// The error's message matches `pattern` (ECMAScript); returns its groups.
std::vector<std::string> expect_error_matching(const Outcome& out, const std::string& pattern) {
  EXPECT_NE(out.end.code(), Status::Code::kEndOfStream) << "no error after " << out.events << " events";
  std::smatch match;
  const std::string& message = out.end.message();
  EXPECT_TRUE(std::regex_search(message, match, std::regex(pattern))) << message << "\n  expected: " << pattern;
  std::vector<std::string> groups;
  for (std::size_t i = 0; i < 4; ++i) groups.push_back(i < match.size() ? match[i].str() : "0");
  return groups;
}

std::string regex_escaped(const std::string& path) {
  return std::regex_replace(path, std::regex(R"([.^$|()\[\]{}*+?\\])"), R"(\$&)");
}

TEST_F(RosbagBadInput, ABagCutShortIsAnError) {
  const std::string cut = changed(bag("none"), "cut.bag", [](std::string& b) { b.resize(b.size() * 2 / 3); });
  const Outcome out = read_all("path: " + cut + "\n");
  expect_error(out, cut + ": the file header puts the index at byte ");
  EXPECT_NE(out.end.message().find("a bag cut short (`rosbag reindex` rebuilds the index)"), std::string::npos)
      << out.end.message();
}

TEST_F(RosbagBadInput, ACorruptCompressedChunkIsAnError) {
  for (const std::string c : {"bz2", "lz4"}) {
    SCOPED_TRACE(c);
    std::size_t chunk_at = 0;
    const std::string corrupt = changed(bag(c), "corrupt_" + c + ".bag", [&](std::string& b) {
      const Record chunk = first_of(records(b, kVersionLine, b.size()), '\x05');
      chunk_at = chunk.at;
      for (std::size_t i = 0; i < 64; ++i) b[chunk.data_at + chunk.data_size / 2 + i] ^= 0x5a;
    });
    const Outcome out = read_all("path: " + corrupt + "\n");
    expect_error(out, corrupt + ": malformed ROS 1 bag at byte " + std::to_string(chunk_at) + ": a" + (c == "lz4" ? "n " : " ") +
                          c + " chunk (");
    EXPECT_NE(out.end.message().find(") does not decompress: "), std::string::npos) << out.end.message();
  }
}

TEST_F(RosbagBadInput, ARecordThatLiesAboutItsLengthIsAnError) {
  // The first chunk's header, in the file.
  std::size_t chunk_at = 0;
  const std::string outer = changed(bag("none"), "lying_chunk.bag", [&](std::string& b) {
    chunk_at = first_of(records(b, kVersionLine, b.size()), '\x05').at;
    put_u32(b, chunk_at, 0x7fffffff);
  });
  expect_error(read_all("path: " + outer + "\n"), outer + ": malformed ROS 1 bag at byte " + std::to_string(chunk_at) +
                                                      ": a record header claims 2147483647 bytes, past the end of the file");
  // A message's header and data length, inside the chunk.
  for (const bool header : {true, false}) {
    SCOPED_TRACE(header ? "header" : "data");
    std::size_t in_chunk = 0;
    const std::string inner = changed(bag("none"), header ? "lying_header.bag" : "lying_data.bag", [&](std::string& b) {
      const Record chunk = first_of(records(b, kVersionLine, b.size()), '\x05');
      chunk_at = chunk.at;
      const Record message = first_of(records(b, chunk.data_at, chunk.data_at + chunk.data_size), '\x02');
      in_chunk = message.at - chunk.data_at;
      put_u32(b, header ? message.at : message.at + 4 + message.header_size, 0x00ffffff);
    });
    expect_error(read_all("path: " + inner + "\n"), inner + ": malformed ROS 1 bag at byte " + std::to_string(chunk_at) + ": " +
                                                        (header ? "the record at byte " : "the message at byte ") +
                                                        std::to_string(in_chunk) + " of the chunk (uncompressed) claims " +
                                                        (header ? "a header of " : "") + "16777215 bytes, past the chunk's end");
  }
}

TEST_F(RosbagBadInput, APointCloudWhoseLayoutDoesNotFitItsDataIsAnError) {
  // The second scan: 16-byte points (x y z t) with point_step 20, or a row_step 16 bytes too long.
  const std::string point_step = bag("lz4", "point_step");
  std::vector<std::string> m = expect_error_matching(
      read_all("path: " + point_step + "\n"),
      regex_escaped(point_step) + R"(: /points message \d+: row_step (\d+) is less than width (\d+) x point_step 20$)");
  EXPECT_EQ(std::stoul(m[1]), 16 * std::stoul(m[2]));
  const std::string row_step = bag("lz4", "row_step");
  m = expect_error_matching(
      read_all("path: " + row_step + "\n"),
      regex_escaped(row_step) +
          R"(: /points message \d+: (\d+) x 1 points of row_step (\d+) need \2 bytes; the data has (\d+)$)");
  EXPECT_EQ(std::stoul(m[2]), 16 * std::stoul(m[1]) + 16);
  EXPECT_EQ(std::stoul(m[3]), 16 * std::stoul(m[1]));
  const std::string no_xyz = bag("lz4", "no_xyz");
  expect_error_matching(read_all("path: " + no_xyz + "\n"),
                        regex_escaped(no_xyz) + R"(: /points message \d+: no 'z' field \(the fields: x y w t\)$)");
}

TEST_F(RosbagBadInput, AMessageOfAnotherTypeOnATopicIsAnError) {
  // A connection of std_msgs/String on /imu (recorded as /imx, renamed here: Python's rosbag would
  // put it in the Imu connection), after the Imu one.
  const std::string foreign = changed(bag("none", "foreign"), "foreign.bag", [](std::string& b) {
    for (std::size_t at = b.find("topic=/imx"); at != std::string::npos; at = b.find("topic=/imx", at)) b[at + 9] = 'u';
  });
  expect_error(read_all("path: " + foreign + "\n"), foreign + ": /imu message 11 is a std_msgs/String, not a sensor_msgs/Imu");
  // A String in the Imu connection: its bytes do not deserialize as an Imu.
  const std::string garbled = bag("bz2", "garbled");
  expect_error(read_all("path: " + garbled + "\n"),
               garbled + ": /imu message 11 does not deserialize as a sensor_msgs/Imu: Buffer Overrun");
}

TEST_F(RosbagBadInput, ANanImuSampleIsDroppedWarnedAndCounted) {
  const Outcome out = read_all("path: " + bag("none", "imu_nan") + "\n");
  EXPECT_EQ(out.end.code(), Status::Code::kEndOfStream) << out.end.message();
  EXPECT_EQ(out.events + 1, valid_events());
  EXPECT_NE(out.log.find(bag("none", "imu_nan") + ": /imu message 10: non-finite IMU sample dropped"), std::string::npos)
      << out.log;
  EXPECT_NE(out.log.find("dropped 1 non-finite IMU samples in all"), std::string::npos) << out.log;
}

TEST_F(RosbagBadInput, AMessageStampedTooFarBackIsDroppedWarnedAndCounted) {
  const Outcome out = read_all("path: " + bag("none", "backwards") + "\n");
  EXPECT_EQ(out.end.code(), Status::Code::kEndOfStream) << out.end.message();
  EXPECT_EQ(out.events + 1, valid_events());
  EXPECT_TRUE(std::regex_search(
      out.log, std::regex(regex_escaped(bag("none", "backwards")) + R"(: /imu message \d+: stamped 999\.99\d+ s)")))
      << out.log;
  EXPECT_NE(out.log.find("more than reorder_window 0.50 s before what was already emitted: dropped"), std::string::npos)
      << out.log;
  EXPECT_NE(out.log.find("dropped 1 messages whose header stamps came more than reorder_window"), std::string::npos) << out.log;
}

// The reader's own checks, where roscpp's deserializer and rosbag_storage's lz4 stream did them.

TEST_F(RosbagBadInput, APointCloudWhoseDataClaimsMoreThanItsRecordIsAnError) {
  const std::string lying = changed(bag("none"), "cloud_data.bag", [](std::string& b) {
    const Record m = first_message(b, "/points");
    // seq, stamp, frame_id, height, width, then the fields: name, offset, datatype, count.
    std::size_t at = m.data_at + 12;
    at += 4 + get_u32(b, at) + 8;
    const std::uint32_t fields = get_u32(b, at);
    at += 4;
    for (std::uint32_t i = 0; i < fields; ++i) at += 4 + get_u32(b, at) + 9;
    at += 9;  // is_bigendian, point_step, row_step: then the data's length
    put_u32(b, at, static_cast<std::uint32_t>(m.data_size));
  });
  expect_error_matching(
      read_all("path: " + lying + "\n"),
      regex_escaped(lying) +
          R"(: /points message \d+ does not deserialize as a sensor_msgs/PointCloud2: Buffer Overrun: \d+ bytes)"
          R"( needed at byte \d+ of \d+$)");
}

TEST_F(RosbagBadInput, AnImuMessageCutShortIsAnError) {
  const std::string cut = changed(bag("none"), "imu_cut.bag", [](std::string& b) {
    const Record m = first_message(b, "/imu");
    put_u32(b, m.at + 4 + m.header_size, 100);  // of its 331: seq, stamp and frame_id 'imu' take 19
  });
  expect_error_matching(read_all("path: " + cut + "\n"),
                        regex_escaped(cut) + R"(: /imu message \d+ does not deserialize as a sensor_msgs/Imu: Buffer Overrun: )"
                                             R"(104 bytes needed at byte 19 of 100$)");
}

TEST_F(RosbagBadInput, AnImuOfAnotherDefinitionIsAnError) {
  // The md5sum of each /imu connection record (in the chunk and in the index) changed.
  const std::string md5 = "6a62c6daae103f4ff57a132d6f95cec2";  // sensor_msgs/Imu's
  const std::string other = changed(bag("none"), "imu_md5.bag", [&](std::string& b) {
    for (std::size_t at = b.find("md5sum=" + md5); at != std::string::npos; at = b.find("md5sum=" + md5, at)) b[at + 7] = '0';
  });
  expect_error(
      read_all("path: " + other + "\n"),
      other + ": /imu message 1 is a sensor_msgs/Imu of another definition (md5sum 0" + md5.substr(1) + ", not " + md5 + ")");
}

TEST_F(RosbagBadInput, ChunksThatDoNotHoldWhatTheyClaimAreErrors) {
  for (const std::string c : {"bz2", "lz4"}) {
    SCOPED_TRACE(c);
    std::size_t chunk_at = 0;
    std::uint32_t claimed = 0;
    const std::string fewer = changed(bag(c), "fewer_" + c + ".bag", [&](std::string& b) {
      const Record chunk = first_of(records(b, kVersionLine, b.size()), '\x05');
      chunk_at = chunk.at;
      const std::size_t size_at = b.find("size=", chunk.at + 4) + 5;
      claimed = get_u32(b, size_at) - 1000;
      put_u32(b, size_at, claimed);
    });
    const std::string prefix = fewer + ": malformed ROS 1 bag at byte " + std::to_string(chunk_at) + ": ";
    const Outcome out = read_all("path: " + fewer + "\n");
    if (c == "bz2") {
      expect_error(out, prefix + "a bz2 chunk (");
      EXPECT_NE(out.end.message().find(" bytes to " + std::to_string(claimed) +
                                       ") does not decompress: it holds more than the chunk claims"),
                std::string::npos)
          << out.end.message();
    } else {
      expect_error(out, prefix + "an lz4 chunk claims " + std::to_string(claimed) + " bytes uncompressed and holds " +
                            std::to_string(claimed + 1000));
    }
  }
  // An lz4 frame whose content checksum (its last 4 bytes) does not match what it decodes to.
  std::size_t chunk_at = 0;
  const std::string checksum = changed(bag("lz4"), "checksum_lz4.bag", [&](std::string& b) {
    const Record chunk = first_of(records(b, kVersionLine, b.size()), '\x05');
    chunk_at = chunk.at;
    b[chunk.data_at + chunk.data_size - 1] ^= 0x01;
  });
  const Outcome out = read_all("path: " + checksum + "\n");
  expect_error(out, checksum + ": malformed ROS 1 bag at byte " + std::to_string(chunk_at) + ": an lz4 chunk (");
  EXPECT_NE(out.end.message().find(") does not decompress: its content checksum does not match"), std::string::npos)
      << out.end.message();
}

TEST_F(RosbagBadInput, MessagesRecordedAtTimeZeroAreLeftOutAsRosbagLeavesThem) {
  // Without --stamp-offset the first IMU sample and the first reference pose are recorded at 0,
  // before ros::TIME_MIN; the first scan, recorded 0.05 s after its stamp, is not.
  const std::string zero = written("zero", "--stamp-offset 0");
  const Outcome out = read_all("path: " + zero + "\n");
  EXPECT_EQ(out.end.code(), Status::Code::kEndOfStream) << out.end.message();
  EXPECT_EQ(out.events + 1, valid_events());
  EXPECT_NE(out.log.find(zero + ": 2 messages recorded at time 0 (before ros::TIME_MIN) left out, as rosbag leaves them out"),
            std::string::npos)
      << out.log;
  const testing::CommandResult inspect = testing::run_command(std::string(TETHER_BINARY_DIR) + "/bin/tether inspect " + zero);
  EXPECT_NE(inspect.out.find("2 messages recorded at time 0 (before ros::TIME_MIN) are left out"), std::string::npos)
      << inspect.out;
}

}  // namespace
}  // namespace tether
