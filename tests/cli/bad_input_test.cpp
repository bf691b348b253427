// The bad-input matrix: malformed files and arguments, each with the exact message tether must
// print (naming the file and the line, byte count or key) and its exit status. Nothing crashes,
// nothing is read silently wrong. The README's "What tether refuses" lists these cases.
//
// Every case writes its file into a fresh folder and runs the installed-layout CLI
// (build/bin/tether) as a user would; `{f}` in the command is the file, `{d}` the folder.
#include "common/run_command.hpp"
#include "common/test_data.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace tether {
namespace {

namespace fs = std::filesystem;

struct BadInput {
  const char* name;     ///< the test's name
  const char* file;     ///< written into the case's folder ("" for none)
  std::string content;  ///< its bytes
  const char* command;  ///< tether's arguments; {f}: the file's path, {d}: the folder
  int exit_code;        ///< 2: refused input
  const char* message;  ///< must appear in what tether prints; {f} and {d} as in the command
};

std::ostream& operator<<(std::ostream& out, const BadInput& c) { return out << c.name; }

const std::string kPcdHeader =
    "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";
const std::string kPlyHeader = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n";
const std::string kDatasetSource = std::string("source:\n  module: dataset\n  path: ") + TETHER_TEST_DATA_DIR +
                                   "/ouster_os1_128_small\n  scans: \"frame_*.pcd\"\n  imu_columns: [1, 3, 4, 5, 6, 7, 8]\n"
                                   "  imu_stamp_unit: ns\n  acc_unit: g\n  gyro_unit: deg/s\n";

// clang-format off
const BadInput kCases[] = {
  // ---- point clouds (tether inspect reads them with tether's readers)
  {"PcdWidthTimesHeightIsNotPoints", "a.pcd", kPcdHeader + "WIDTH 3\nHEIGHT 2\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n", "inspect {f}", 2,
   "{f}: PCD header: WIDTH x HEIGHT (3 x 2 = 6) disagrees with POINTS 2"},
  {"PcdNegativePoints", "a.pcd", kPcdHeader + "WIDTH 2\nHEIGHT 1\nPOINTS -5\nDATA ascii\n1 2 3\n", "inspect {f}", 2,
   "{f}:9: POINTS must be one non-negative integer: 'POINTS -5'"},
  {"PcdWithoutData", "a.pcd", kPcdHeader + "WIDTH 2\nHEIGHT 1\nPOINTS 2\n", "inspect {f}", 2,
   "{f}: not a PCD file, or its header is truncated (no DATA line)"},
  {"PcdUnknownHeaderLine", "a.pcd", kPcdHeader + "WIDTH 2\nHEIGHT 1\nFOO 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n", "inspect {f}", 2,
   "{f}:9: unknown PCD header line 'FOO'"},
  {"PcdFieldsAndSizesDisagree", "a.pcd",
   "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n", "inspect {f}", 2,
   "{f}: PCD header: FIELDS, SIZE and TYPE have different lengths"},
  {"PcdWithoutXyz", "a.pcd",
   "# .PCD v0.7\nVERSION 0.7\nFIELDS a b c\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n", "inspect {f}", 2,
   "{f}: no x y z fields (fields: a b c)"},
  {"PcdAsciiNotANumber", "a.pcd", kPcdHeader + "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 five 6\n", "inspect {f}", 2,
   "{f}:12: not a number: 'five'"},
  {"PcdAsciiTruncated", "a.pcd", kPcdHeader + "WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3\n", "inspect {f}", 2,
   "{f}: truncated: expected 2 points, found 1"},
  {"PcdBinaryTruncated", "a.pcd", kPcdHeader + "WIDTH 4\nHEIGHT 1\nPOINTS 4\nDATA binary\n0123456789", "inspect {f}", 2,
   "{f}: truncated: 4 points need 48 bytes of data, the file has 10"},
  {"PcdCompressedCorrupt", "a.pcd",
   kPcdHeader + "WIDTH 4\nHEIGHT 1\nPOINTS 4\nDATA binary_compressed\n" + std::string("\x05\x00\x00\x00\x30\x00\x00\x00", 8) + "abcde",
   "inspect {f}", 2, "{f}: binary_compressed: corrupt LZF data"},
  {"PcdUnknownEncoding", "a.pcd", kPcdHeader + "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA bogus\n1 2 3\n", "inspect {f}", 2,
   "{f}: unsupported PCD DATA encoding 'bogus' (ascii, binary, binary_compressed)"},
  {"PcdEmpty", "a.pcd", "", "inspect {f}", 2, "{f}: empty file"},
  {"PlyNegativeVertexCount", "a.ply",
   "ply\nformat ascii 1.0\nelement vertex -5\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n",
   "inspect {f}", 2, "{f}:3: element 'vertex': the count must be one non-negative integer: 'element vertex -5'"},
  {"PlyWithoutMagic", "a.ply", "plx\n", "inspect {f}", 2, "{f}:1: not a PLY file (no 'ply' magic)"},
  {"PlyFacesBeforeVertices", "a.ply",
   "ply\nformat ascii 1.0\nelement face 3\nproperty list uchar int vertex_indices\nend_header\n", "inspect {f}", 2,
   "{f}:3: element 'face' before the vertices is not supported"},
  {"PlyBinaryTruncated", "a.ply",
   "ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
   "0123456789",
   "inspect {f}", 2, "{f}: truncated: 10 vertices need 120 bytes, the file has 10"},
  {"PlyAsciiTooFewNumbers", "a.ply", kPlyHeader + "end_header\n1 2 3\n4 x 6\n", "inspect {f}", 2, "{f}:9: expected 3 numbers"},
  {"PlyUnknownFormat", "a.ply",
   "ply\nformat foo 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n", "inspect {f}",
   2, "{f}: unsupported PLY format 'foo'"},
  {"PlyWithoutZ", "a.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n",
   "inspect {f}", 2, "{f}: no x y z fields (fields: x y)"},
  {"KittiBinSizeNotAMultipleOf16", "a.bin", "0123456789", "inspect {f}", 2,
   "{f}: size 10 is not a multiple of 16 bytes (float32 x y z intensity)"},
  // ---- IMU
  {"ImuTooFewColumns", "imu.csv", "# t ax ay az gx gy gz\n0.0 0 0 9.8 0 0 0\n0.01 0 0 9.8 0 0\n", "inspect {f}", 2,
   "{f}:3: expected at least 7 columns, got 6"},
  {"ImuStampGoesBack", "imu.csv", "0.0 0 0 9.8 0 0 0\n0.01 0 0 9.8 0 0 0\n0.005 0 0 9.8 0 0 0\n", "inspect {f}", 2,
   "{f}:3: stamp 0.005 does not increase (line 2 has 0.01)"},
  {"ImuNotANumber", "imu.csv", "0.0 0 0 9.8 0 0 0\n0.01 0 zero 9.8 0 0 0\n", "inspect {f}", 2, "{f}:2: not a number: 'zero'"},
  {"ImuNonFinite", "imu.csv", "0.0 0 0 9.8 0 0 0\n0.01 0 0 inf 0 0 0\n", "inspect {f}", 2, "{f}:2: non-finite value"},
  {"ImuEmpty", "imu.csv", "# stamp ax ay az gx gy gz\n", "inspect {f}", 2,
   "{f}: no IMU samples (only comments, a header or blank lines)"},
  // ---- trajectories
  {"TumSevenNumbers", "t.tum", "0.0 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 1\n", "inspect {f}", 2,
   "{f}:2: expected 8 numbers (stamp x y z qx qy qz qw), got 7"},
  {"TumZeroQuaternion", "t.tum", "0.0 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 0 0\n", "inspect {f}", 2,
   "{f}:2: the quaternion is not unit length (norm 0)"},
  {"TumStampGoesBack", "t.tum", "0.0 0 0 0 0 0 0 1\n-0.1 0 0 0 0 0 0 1\n", "inspect {f}", 2,
   "{f}:2: stamp -0.1 does not increase (line 1 has 0)"},
  {"TumNotANumber", "t.tum", "0.0 0 0 0 0 0 0 1\nabc 0 0 0 0 0 0 1\n", "inspect {f}", 2, "{f}:2: not a number: 'abc'"},
  {"TumEmpty", "t.tum", "# nothing\n", "inspect {f}", 2, "{f}: no poses (only comments or blank lines)"},
  // ---- pipelines (tether check; tether run refuses the same before running anything)
  {"YamlSyntax", "p.yaml", kDatasetSource + "sinks:\n  - { module: trajectory, path: out.tum\n", "check {f}", 2,
   "{f}:11: malformed YAML: end of map flow not found"},
  {"UnknownModule", "p.yaml", kDatasetSource + "preprocess:\n  - { module: blur }\n", "check {f}", 2,
   "{f}:10: preprocess[0].module: unknown preprocess module 'blur'; available: crop deskew voxel_grid"},
  {"UnknownModuleKey", "p.yaml", kDatasetSource + "preprocess:\n  - { module: voxel_grid, leef: 0.2 }\n", "check {f}", 2,
   "{f}:10: preprocess[0].leef: unknown key 'leef' (did you mean 'leaf'?)"},
  {"ValueOutOfRange", "p.yaml", kDatasetSource + "preprocess:\n  - { module: voxel_grid, leaf: -1 }\n", "check {f}", 2,
   "{f}:10: preprocess[0].leaf: must be in [0.001, 100] m, got -1"},
  {"TextForANumber", "p.yaml", kDatasetSource + "preprocess:\n  - { module: voxel_grid, leaf: big }\n", "check {f}", 2,
   "{f}:10: preprocess[0].leaf: expected a number, got 'big'"},
  {"ListForANumber", "p.yaml", kDatasetSource + "registration:\n  module: ndt\n  resolution: [1, 2]\n", "check {f}", 2,
   "{f}:11: registration.resolution: expected a number, got a list"},
  {"NoSource", "p.yaml", "sinks:\n  - { module: trajectory, path: out.tum }\n", "check {f}", 2,
   "{f}: source: missing required section (where scans and IMU samples come from)"},
  {"MisspelledSection", "p.yaml", kDatasetSource + "estimatr:\n  window: 5\n", "check {f}", 2,
   "{f}:10: estimatr: unknown section 'estimatr' (did you mean 'estimator'?)"},
  {"UnknownEstimatorMode", "p.yaml", kDatasetSource + "estimator:\n  mode: loose\n", "check {f}", 2,
   "{f}:10: estimator.mode: 'loose' is not one of: tight, odometry, decoupled"},
  {"NegativeWindow", "p.yaml", kDatasetSource + "estimator:\n  window: -3\n", "check {f}", 2,
   "{f}:10: estimator.window: must be in [0, 60] s, got -3"},
  {"ExtrinsicOfFiveNumbers", "p.yaml", kDatasetSource + "extrinsics:\n  T_imu_lidar: [0, 0, 0, 0, 0]\n", "check {f}", 2,
   "{f}:10: extrinsics.T_imu_lidar: expected 6 ([x y z roll pitch yaw]) or 7 ([x y z qx qy qz qw]) numbers, got 5"},
  {"InitialPoseOfTwoNumbers", "p.yaml", kDatasetSource + "init:\n  pose: [1, 2]\n", "check {f}", 2,
   "{f}:10: init.pose: expected 6 ([x y z roll pitch yaw]) or 7 ([x y z qx qy qz qw]) numbers, got 2"},
  {"UnknownSinkFormat", "p.yaml", kDatasetSource + "sinks:\n  - { module: trajectory, path: out.tum, format: csv }\n", "check {f}",
   2, "{f}:10: sinks[0].format: 'csv' is not one of: tum, kitti, states"},
  {"MissingDatasetFolder", "p.yaml", "source:\n  module: dataset\n  path: /nonexistent/folder\n", "check {f}", 2,
   "{f}:3: source.path: no such file or folder: /nonexistent/folder"},
  {"MissingMap", "p.yaml", kDatasetSource + "map:\n  path: /nonexistent/map.pcd\n", "check {f}", 2,
   "{f}:10: map.path: no such file or folder: /nonexistent/map.pcd"},
  {"AFolderForAPipeline", "", "", "check {d}", 2, "{d}: is a folder, not a YAML file"},
  {"MissingPipeline", "", "", "run {d}/none.yaml", 2, "{d}/none.yaml: no such file"},
  // ---- the command line
  {"SetWithoutValue", "p.yaml", kDatasetSource, "check {f} --set estimator.window", 2,
   "<command line>: estimator.window: expected key.path=value"},
  {"SetUnknownKey", "p.yaml", kDatasetSource, "check {f} --set estimator.windw=3", 2,
   "<command line>: estimator.windw: unknown key 'windw' (did you mean 'window'?)"},
  {"SetTextForANumber", "p.yaml", kDatasetSource, "run {f} --set estimator.window=abc", 2,
   "<command line>: estimator.window: expected a number, got 'abc'"},
  {"NegativeMaxFrames", "p.yaml", kDatasetSource, "run {f} --max-frames -3", 2, "--max-frames: a count of scans, 0 or more; got -3"},
  {"UnknownBenchMode", "", "", "bench --modes loose", 2, "--modes: loose not in {tight,odometry,decoupled}"},
  {"UnknownAlignment", "t.tum", "0.0 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 0 1\n", "eval {f} {f} --align bogus", 2,
   "tether eval: --align: 'bogus' is not one of none, se3, sim3"},
  {"EvalMissingEstimate", "t.tum", "0.0 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 0 1\n", "eval {f} {d}/none.tum", 2,
   "tether eval: {d}/none.tum: no such file"},
  {"EvalMalformedEstimate", "t.tum", "0.0 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 1\n", "eval {f} {f}", 2,
   "{f}:2: expected 8 numbers (stamp x y z qx qy qz qw), got 7"},
  {"EvalNoCommonStamps", "t.tum", "5.0 0 0 0 0 0 0 1\n5.1 0 0 0 0 0 0 1\n", "eval {f} {f} --t-offset 100", 2,
   "tether eval: no matching stamps between the reference (5 .. 5.1 s) and the estimate (5 .. 5.1 s) within 0.01 s (offset 100 s)"},
  {"NoSubcommand", "", "", "", 2, "A subcommand is required"},
};
// clang-format on

class BadInputMatrix : public ::testing::TestWithParam<BadInput> {};

std::string substitute(std::string text, const std::string& file, const std::string& dir) {
  for (const auto& [key, value] : {std::pair<std::string, std::string>{"{f}", file}, {"{d}", dir}}) {
    for (std::size_t at = text.find(key); at != std::string::npos; at = text.find(key, at + value.size()))
      text.replace(at, key.size(), value);
  }
  return text;
}

TEST_P(BadInputMatrix, IsRefusedWithItsMessage) {
  const BadInput& c = GetParam();
  const fs::path dir = fs::temp_directory_path() / ("tether_bad_input_" + std::to_string(::getpid()) + "_" + c.name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string file = std::string(c.file).empty() ? std::string() : (dir / c.file).string();
  if (!file.empty()) {
    std::ofstream out(file, std::ios::binary);
    out.write(c.content.data(), static_cast<std::streamsize>(c.content.size()));
  }
  // Under the sanitizers: memory errors still abort, but what a refused run leaves allocated at its
  // early exit is not what this test is about.
  const std::string command = "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 " + std::string(TETHER_BINARY_DIR) + "/bin/tether " +
                              substitute(c.command, file, dir.string());
  const testing::CommandResult r = testing::run_command(command);
  EXPECT_EQ(r.exit_code, c.exit_code) << command << "\n" << r.out;
  const std::string expected = substitute(c.message, file, dir.string());
  EXPECT_NE(r.out.find(expected), std::string::npos) << command << "\nexpected: " << expected << "\ngot: " << r.out;
  EXPECT_EQ(r.out.find("terminate called"), std::string::npos) << r.out;
  fs::remove_all(dir);
}

// The README's "What tether refuses" table lists every case, with FILE and DIR for the paths.
TEST(BadInputMatrixReadme, ListsEveryCaseWithItsMessage) {
  std::ifstream in(std::string(TETHER_SOURCE_DIR) + "/README.md");
  ASSERT_TRUE(in) << "README.md";
  const std::string readme((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t section = readme.find("## What tether refuses");
  ASSERT_NE(section, std::string::npos);
  const std::string table = readme.substr(section, readme.find("\n## ", section + 1) - section);
  for (const BadInput& c : kCases) {
    const std::string message = "`" + substitute(c.message, "FILE", "DIR") + "`";
    EXPECT_NE(table.find(message), std::string::npos) << c.name << ": the README does not list " << message;
  }
}

INSTANTIATE_TEST_SUITE_P(Cases, BadInputMatrix, ::testing::ValuesIn(kCases),
                         [](const ::testing::TestParamInfo<BadInput>& p) { return std::string(p.param.name); });

}  // namespace
}  // namespace tether
