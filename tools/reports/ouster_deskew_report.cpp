// Deskewing on a real recording: Ouster frames raw and deskewed with their IMU (gyro only, and
// full state with the velocity from consecutive reference poses), each registered to the map with
// preprocess/voxel_grid + registration/vgicp through the module host. Prints the inlier fraction
// and the pose difference to the reference poses.
//
//   tether-ouster-deskew-report FOLDER
//
// FOLDER holds the layout of the shared data's sequences/ouster_os1_128: frame_*.pcd (the sensor
// frame, t = seconds since the frame's first column, the frame's sensor time in the header
// comment "sensor ts <ns>"), imu.csv (accel_ts in ns, g, deg/s, in the IMU frame), the metadata
// *.json (imu_to_sensor_transform, translation in mm: p_sensor = T * p_imu), map.ply and
// poses_kitti.txt (a pose of the sensor per frame).
// Full state: gravity is not known in the map frame, so it is taken as the negated mean specific
// force over the frame (fine when the platform moves nearly uniformly, as in that recording).
// Caveat for that recording: map.ply and poses_kitti.txt were made from the same frames (how is
// not documented), so they are a reference, not independent ground truth; the frame-to-frame
// registration printed first checks the direction and size of the motion from the frames alone.
#include "report_util.hpp"

#include <tether/engine/estimator/imu_motion.hpp>
#include <tether/engine/host.hpp>
#include <tether/io.hpp>
#include <tether/lie.hpp>
#include <tether/preprocessor.hpp>
#include <tether/registration.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <unordered_map>
#include <vector>

namespace {

using namespace tether;
using reports::fail;

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail("cannot read " + path, 2);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// "(sensor ts 991587364520 ns)" in the PCD's first line.
double frame_stamp(const std::string& path) {
  const std::string text = slurp(path).substr(0, 512);
  const std::size_t at = text.find("sensor ts ");
  if (at == std::string::npos) fail(path + ": no \"sensor ts\" in the header", 2);
  return std::stod(text.substr(at + 10)) * 1e-9;
}

Isometry3 imu_to_sensor(const std::string& json_path) {
  const std::string text = slurp(json_path);
  std::size_t at = text.find("\"imu_to_sensor_transform\"");
  if (at == std::string::npos) fail(json_path + ": no imu_to_sensor_transform", 2);
  at = text.find('[', at);
  std::istringstream in(text.substr(at + 1, text.find(']', at) - at - 1));
  double m[16];
  for (double& v : m) {
    in >> v;
    in.ignore(8, ',');
  }
  Isometry3 T = Isometry3::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = m[4 * r + c];
    T.translation()[r] = m[4 * r + 3] * 1e-3;
  }
  return T;
}

// Distances of points to their nearest point of a cloud (up to 1 m), on a hash grid.
class NearestMap {
 public:
  explicit NearestMap(std::vector<Eigen::Vector3f> points) : points_(std::move(points)) {
    for (std::size_t i = 0; i < points_.size(); ++i) cells_[key(cell(points_[i]))].push_back(static_cast<std::uint32_t>(i));
  }
  double distance(const Eigen::Vector3f& p) const {
    const Eigen::Vector3i c = cell(p);
    float best = kCell * kCell;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find(key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (const std::uint32_t j : it->second) best = std::min(best, (points_[j] - p).squaredNorm());
        }
    return std::sqrt(best);
  }

 private:
  static constexpr float kCell = 1.0f;
  static Eigen::Vector3i cell(const Eigen::Vector3f& p) { return (p / kCell).array().floor().cast<int>(); }
  static std::int64_t key(const Eigen::Vector3i& c) {
    return (static_cast<std::int64_t>(c.x() + 100000) << 40) ^ (static_cast<std::int64_t>(c.y() + 100000) << 20) ^
           static_cast<std::int64_t>(c.z() + 100000);
  }
  std::vector<Eigen::Vector3f> points_;
  std::unordered_map<std::int64_t, std::vector<std::uint32_t>> cells_;
};

// The folder's files matching `prefix`*`suffix`, sorted by name.
std::vector<std::string> files_like(const std::string& dir, const std::string& prefix, const std::string& suffix) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.size() >= prefix.size() + suffix.size() && name.compare(0, prefix.size(), prefix) == 0 &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
      out.push_back(entry.path().string());
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    std::fprintf(stderr, "usage: %s FOLDER   (the layout of ../shared/data/sequences/ouster_os1_128)\n", argv[0]);
    return argc == 2 ? 0 : 2;
  }
  const std::string dir = argv[1];
  if (!std::filesystem::is_directory(dir)) fail(dir + ": not a folder", 2);
  ImuCsvFormat format;
  format.columns = {1, 3, 4, 5, 6, 7, 8};
  format.stamp_scale = 1e-9;
  format.acc_scale = 9.80665;
  format.gyro_scale = M_PI / 180.0;
  auto imu = read_imu_csv(dir + "/imu.csv", format);
  if (!imu) fail(imu.status().to_string(), 2);
  auto poses = read_kitti(dir + "/poses_kitti.txt");
  if (!poses) fail(poses.status().to_string(), 2);
  auto map = read_point_cloud(dir + "/map.ply");
  if (!map) fail(map.status().to_string(), 2);
  const std::vector<std::string> metadata = files_like(dir, "", ".json");
  if (metadata.size() != 1) fail(dir + ": needs exactly one metadata .json, found " + std::to_string(metadata.size()), 2);
  const Isometry3 T_sensor_imu = imu_to_sensor(metadata.front());
  const Isometry3 T_imu_sensor = T_sensor_imu.inverse();

  const std::vector<std::string> frame_files = files_like(dir, "frame_", ".pcd");
  if (frame_files.size() < 2) fail(dir + ": needs at least two frame_*.pcd", 2);
  if (poses->size() < frame_files.size()) {
    fail(dir + "/poses_kitti.txt: " + std::to_string(poses->size()) + " poses for " + std::to_string(frame_files.size()) +
             " frames",
         2);
  }
  const int num_frames = static_cast<int>(frame_files.size());
  std::vector<PointCloud> frames;
  std::vector<double> stamps;
  for (const std::string& path : frame_files) {
    auto cloud = read_point_cloud(path);
    if (!cloud) fail(cloud.status().to_string(), 2);
    cloud->stamp = frame_stamp(path);
    stamps.push_back(cloud->stamp);
    frames.push_back(std::move(*cloud));
  }
  std::printf("IMU %zu samples [%.4f, %.4f] s; %d frames from %.4f s to %.4f s; T_sensor_imu t = [%.4f %.4f %.4f] m\n",
              imu->size(), imu->front().stamp, imu->back().stamp, num_frames, stamps.front(), stamps.back(),
              T_sensor_imu.translation().x(), T_sensor_imu.translation().y(), T_sensor_imu.translation().z());

  auto crop = reports::configured_module<Preprocessor>("crop", "{min_range: 1.0, max_range: 120.0}");
  auto grid = reports::configured_module<Preprocessor>("voxel_grid", "leaf: 0.25");
  auto vgicp = reports::configured_module<RegistrationBackend>("vgicp", "resolution: 1.0");
  auto target = vgicp->build_target(*map);
  if (!target) fail(target.status().to_string());
  const NearestMap nearest(map->points);

  // The motion between frames from the frames alone (raw frame k to raw frame 0, from identity),
  // against the reference poses.
  for (int k = 1; k < num_frames; ++k) {
    PointCloud t0 = frames[0], tk = frames[static_cast<std::size_t>(k)];
    if (!crop->process(t0, {}) || !grid->process(t0, {}) || !crop->process(tk, {}) || !grid->process(tk, {}))
      fail("preprocessing failed");
    auto frame_target = vgicp->build_target(t0);
    auto frame_source = vgicp->build_source(tk);
    if (!frame_target || !frame_source) fail("frame models failed");
    auto r = vgicp->align(**frame_target, **frame_source, Isometry3::Identity(), AlignSettings{});
    if (!r) fail(r.status().to_string());
    const Vector3 t = r->T_target_source.translation(), ref = (*poses)[static_cast<std::size_t>(k)].T_world_imu.translation();
    std::printf("raw frame %d to raw frame 0: t = [%.3f %.3f %.3f] m; poses_kitti: [%.3f %.3f %.3f] m\n", k, t.x(), t.y(), t.z(),
                ref.x(), ref.y(), ref.z());
  }

  // A fixed perturbation of the reference pose as the initial guess: 0.3 m and about 1.5 deg.
  Vector6 xi;
  xi << 0.01, -0.015, 0.02, 0.3, -0.2, 0.1;
  const Isometry3 perturbation = se3_exp(xi);

  std::printf(
      "\n| frame | deskew | reference | vgicp inliers | points < 0.1 m of map | median dist [m] | dt to poses_kitti [m] | dR "
      "[deg] |\n"
      "|---|---|---|---|---|---|---|---|\n");
  for (int k = 0; k < num_frames; ++k) {
    const Isometry3 T_map_sensor = (*poses)[static_cast<std::size_t>(k)].T_world_imu;  // poses are of the sensor
    // Velocity from the neighbouring reference poses (central difference where there are two).
    const int a = std::max(0, k - 1), b = std::min(num_frames - 1, k + 1);
    const Isometry3 T_map_imu = T_map_sensor * T_sensor_imu;
    const Vector3 p_a = ((*poses)[static_cast<std::size_t>(a)].T_world_imu * T_sensor_imu).translation();
    const Vector3 p_b = ((*poses)[static_cast<std::size_t>(b)].T_world_imu * T_sensor_imu).translation();
    NavState state;
    state.T_world_imu = T_map_imu;
    state.v_world = (p_b - p_a) / (stamps[static_cast<std::size_t>(b)] - stamps[static_cast<std::size_t>(a)]);
    Vector3 mean_f = Vector3::Zero();
    int count = 0;
    for (const ImuSample& s : *imu) {
      if (s.stamp >= stamps[static_cast<std::size_t>(k)] - 0.02 && s.stamp <= stamps[static_cast<std::size_t>(k)] + 0.12) {
        mean_f += s.acc;
        ++count;
      }
    }
    mean_f /= std::max(1, count);
    ImuMotionSettings settings;
    settings.gravity_world = -(T_map_imu.linear() * mean_f);
    ImuMotionPrediction full(settings), gyro(settings);
    const double stamp = stamps[static_cast<std::size_t>(k)];
    if (!full.reset(*imu, stamp + 0.05, state, {}, stamp, stamp + 0.1) ||
        !gyro.reset_gyro_only(*imu, Vector3::Zero(), stamp, stamp + 0.1)) {
      fail("motion prediction failed for frame " + std::to_string(k));
    }

    struct Variant {
      const char* name;
      const MotionPrediction* motion;
      const char* reference;
    };
    for (const Variant& v : {Variant{"none", nullptr, "-"}, Variant{"gyro", &gyro, "start"}, Variant{"gyro", &gyro, "middle"},
                             Variant{"full", &full, "start"}, Variant{"full", &full, "middle"}, Variant{"full", &full, "end"}}) {
      PointCloud cloud = frames[static_cast<std::size_t>(k)];
      PreprocessContext context;
      context.motion = v.motion;
      if (v.motion) {
        const std::string ref = v.reference;
        auto deskew = reports::configured_module<Preprocessor>(
            "deskew", ref == "middle" ? "{reference: offset, offset: 0.05}" : "reference: " + ref);
        for (Eigen::Vector3f& p : cloud.points) p = (T_imu_sensor * p.cast<double>()).cast<float>();
        if (const Status s = deskew->process(cloud, context); !s) fail(s.to_string());
        for (Eigen::Vector3f& p : cloud.points) p = (T_sensor_imu * p.cast<double>()).cast<float>();
      }
      if (!crop->process(cloud, {}) || !grid->process(cloud, {})) fail("preprocessing failed");
      auto source = vgicp->build_source(cloud);
      if (!source) fail(source.status().to_string());
      auto result = vgicp->align(**target, **source, T_map_sensor * perturbation, AlignSettings{});
      if (!result) fail(result.status().to_string());
      const Isometry3 d = T_map_sensor.inverse() * result->T_target_source;
      std::vector<double> dist;
      std::size_t close = 0;
      for (const Eigen::Vector3f& p : cloud.points) {
        dist.push_back(nearest.distance((result->T_target_source * p.cast<double>()).cast<float>()));
        close += dist.back() < 0.1 ? 1 : 0;
      }
      std::nth_element(dist.begin(), dist.begin() + static_cast<std::ptrdiff_t>(dist.size() / 2), dist.end());
      std::printf(
          "| %d | %s | %s | %.4f | %.4f | %.4f | %.4f | %.3f |\n", k, v.name, v.reference,
          static_cast<double>(result->terms.inliers) / static_cast<double>(std::max<std::size_t>(1, result->terms.num_points)),
          static_cast<double>(close) / static_cast<double>(cloud.size()), dist[dist.size() / 2], d.translation().norm(),
          Eigen::AngleAxisd(d.linear()).angle() * 180.0 / M_PI);
    }
  }
  return 0;
}
