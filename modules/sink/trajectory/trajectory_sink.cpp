// sink/trajectory: writes T_world_imu per frame as TUM or KITTI lines, or the whole state
// (pose, velocity, biases, status) as CSV. A no_scans report (the lidar silent) is not a pose:
// only the CSV of states has a line for it (the last frame's state, status no_scans).
//
// Every line goes to the kernel as soon as it is formatted (tether/line_file.hpp), so a SIGINT,
// SIGTERM, SIGKILL or crash of the process loses nothing already written (fsync: true also
// survives a power loss, at a cost per frame).
#include <tether/io.hpp>
#include <tether/line_file.hpp>
#include <tether/settings_table.hpp>
#include <tether/sink.hpp>

#include <cstdio>

namespace tether {
namespace {

/// Parameters of sink/trajectory.
struct TrajectorySettings {
  std::string path = "trajectory.tum";  ///< relative paths go into the run's output folder
  std::string format = "tum";           ///< tum | kitti | states
  bool include_initializing = false;    ///< also write frames before the first pose
  bool fsync = false;                   ///< fsync(2) after every line
};

class TrajectorySink : public Sink {
 public:
  static const SettingsTable<TrajectorySettings>& settings_table() {
    using S = TrajectorySettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      // Relative to the run's output folder (LineFile::create), not to the pipeline file.
      t.add_output_path_as_written("path", "output file; relative paths go into the run's output folder (--out)", &S::path);
      t.add_enum("format", {"tum", "kitti", "states"},
                 "TUM: stamp x y z qx qy qz qw; KITTI: 3x4 matrix rows; states: CSV of pose, velocity, biases and status",
                 &S::format);
      t.add("include_initializing", "", "also write frames that have no pose yet", &S::include_initializing);
      t.add("fsync", "", "fsync after every line (survives power loss; slower)", &S::fsync);
      return t;
    }();
    return table;
  }

  Status configure(const Config& params, const ModuleContext& context) override {
    if (Status s = settings_table().read(params, s_); !s) return s;
    auto file = LineFile::create(s_.path, context.output_dir);
    if (!file) return file.status();
    file_ = std::move(*file);
    if (s_.format == "states") return write_line(kStatesHeader);
    return Status::ok();
  }

  Status write(const FrameOutput& frame) override {
    if (frame.status == TrackingStatus::kInitializing && !s_.include_initializing) return Status::ok();
    if (s_.format == "states") return write_line(format_state(frame));
    if (frame.status == TrackingStatus::kNoScans) return Status::ok();
    return write_line(s_.format == "kitti" ? format_kitti(frame.T_world_imu) : format_tum(frame.stamp, frame.T_world_imu));
  }

  Status finish() override { return file_.close(); }

 private:
  static constexpr const char* kStatesHeader =
      "stamp,status,x,y,z,qx,qy,qz,qw,vx,vy,vz,acc_bias_x,acc_bias_y,acc_bias_z,gyro_bias_x,gyro_bias_y,gyro_bias_z,"
      "sigma_rx,sigma_ry,sigma_rz,sigma_x,sigma_y,sigma_z";

  static std::string format_state(const FrameOutput& frame) {
    const Eigen::Quaterniond q(frame.T_world_imu.linear());
    const Vector3 p = frame.T_world_imu.translation();
    // Standard deviations of the pose in its tangent [rotation; translation] (rad, m); 0: unknown.
    const Vector6 sigma = frame.covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
    char buffer[768];
    int n = std::snprintf(buffer, sizeof(buffer),
                          "%.9f,%s,%.6f,%.6f,%.6f,%.9f,%.9f,%.9f,%.9f,%.6f,%.6f,%.6f,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g", frame.stamp,
                          to_string(frame.status), p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w(), frame.v_world.x(),
                          frame.v_world.y(), frame.v_world.z(), frame.acc_bias.x(), frame.acc_bias.y(), frame.acc_bias.z(),
                          frame.gyro_bias.x(), frame.gyro_bias.y(), frame.gyro_bias.z());
    for (int k = 0; k < 6 && n > 0 && n < static_cast<int>(sizeof(buffer)); ++k)
      n += std::snprintf(buffer + n, sizeof(buffer) - static_cast<std::size_t>(n), ",%.4g", sigma(k));
    return buffer;
  }

  Status write_line(std::string line) { return file_.write_line(std::move(line), s_.fsync); }

  TrajectorySettings s_;
  LineFile file_;
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::Sink, tether::TrajectorySink, "trajectory", "0.1.0",
              "writes the trajectory as TUM, KITTI or a CSV of states, durable per frame")
