// Fuzzes the SDK's text readers: the first byte picks the reader (0 IMU CSV with the default
// columns, 1 IMU CSV with the columns of a 10-column file in ns and g, 2 TUM, 3 KITTI), the
// rest is the file. What a reader accepts must hold what its header promises.
#include "fuzz_file.hpp"

#include <tether/io.hpp>

#include <cmath>

namespace {

void check(bool condition) {
  if (!condition) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const int reader = data[0] % 4;
  const std::string path = tether::fuzz::as_file(data + 1, size - 1, reader < 2 ? ".csv" : ".txt");
  if (reader < 2) {
    tether::ImuCsvFormat format;
    if (reader == 1) {
      format.columns = {0, 3, 4, 5, 6, 7, 8};
      format.stamp_scale = 1e-9;
      format.acc_scale = 9.80665;
      format.gyro_scale = M_PI / 180.0;
    }
    auto samples = tether::read_imu_csv(path, format);
    if (!samples) {
      check(samples.status().message().rfind(path, 0) == 0);
      return 0;
    }
    check(!samples->empty());
    for (std::size_t i = 0; i < samples->size(); ++i) {
      const tether::ImuSample& s = (*samples)[i];
      check(std::isfinite(s.stamp) && s.acc.allFinite() && s.gyro.allFinite());
      if (i > 0) check(s.stamp > (*samples)[i - 1].stamp);
    }
    return 0;
  }
  auto poses = reader == 2 ? tether::read_tum(path) : tether::read_kitti(path);
  if (!poses) {
    check(poses.status().message().rfind(path, 0) == 0);
    return 0;
  }
  for (std::size_t i = 0; i < poses->size(); ++i) {
    const tether::ReferencePose& p = (*poses)[i];
    check(std::isfinite(p.stamp) && p.T_world_imu.matrix().allFinite());
    if (reader == 2) {
      check(p.T_world_imu.matrix().allFinite());
      check(std::abs(p.T_world_imu.linear().determinant() - 1.0) < 1e-6);
      if (i > 0) check(p.stamp > (*poses)[i - 1].stamp);
    }
  }
  return 0;
}
