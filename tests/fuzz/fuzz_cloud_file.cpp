// Fuzzes read_point_cloud, the SDK's point-cloud file readers. The first byte picks the format
// (0 .pcd: ascii, binary, binary_compressed; 1 .ply: ascii, binary little and big endian; 2 .bin:
// KITTI), the rest is the file. A cloud read without error must be consistent.
#include "fuzz_file.hpp"

#include <tether/io.hpp>

#include <cmath>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static const char* const kExtensions[] = {".pcd", ".ply", ".bin"};
  const std::string path = tether::fuzz::as_file(data + 1, size - 1, kExtensions[data[0] % 3]);
  tether::CloudReadReport report;
  auto cloud = tether::read_point_cloud(path, &report);
  if (cloud) {
    if (!cloud->consistent()) std::abort();
    for (const Eigen::Vector3f& p : cloud->points) {
      if (!p.allFinite()) std::abort();
    }
  } else if (cloud.status().message().rfind(path, 0) != 0) {
    std::abort();  // every error names the file
  }
  return 0;
}
