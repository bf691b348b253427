// Support for sources that replay recorded middleware topics (ROS 1 and ROS 2 bags, and the live
// topics to come): choosing the topic of a message type, and putting events that arrive in receive
// order into header-stamp order.
#pragma once

#include <tether/status.hpp>
#include <tether/types.hpp>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <queue>
#include <string>
#include <vector>

namespace tether {

/// Chooses the topic for `key` among `topics` (name -> type) of one of `types`. A configured
/// `topic` is checked (in the recording, of a right type); an empty one becomes the recording's
/// only topic of those types. Several such topics, or none when `required`, are errors that list
/// the candidates (or every topic) and name `key`; every message starts with `where` (the file).
/// Not required and absent: ok, `topic` stays empty.
Status choose_topic(const std::map<std::string, std::string>& topics, const std::vector<std::string>& types,
                    const std::string& key, const std::string& where, std::string& topic, bool required);

/// True when the file at `path` begins with `magic` (false when it cannot be read).
bool file_starts_with(const std::string& path, const std::string& magic);
/// Bytes of the file or folder at `path` (a folder: its files, not recursively); 0 when unreadable.
std::uint64_t file_size(const std::string& path);

/// What `tether inspect` tells a user about a recording's topics: which ones a source would take,
/// and the keys to set when there are several, or none, of a kind.
std::vector<std::string> recording_notes(const std::vector<std::string>& clouds, const std::vector<std::string>& imus,
                                         const std::vector<std::string>& references);

/// A pose as ROS messages carry it (geometry_msgs Pose and Transform alike): the position, then the
/// orientation's quaternion x y z w, normalized here.
inline Isometry3 ros_pose(double x, double y, double z, double qx, double qy, double qz, double qw) {
  Isometry3 T = Isometry3::Identity();
  T.translation() = Vector3(x, y, z);
  T.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
  return T;
}

/// The static transforms of a recording (ROS's /tf_static): a tree of frames, looked up along any
/// path between two of them (base_link -> imu and base_link -> os_sensor give imu -> os_sensor).
/// One geometry_msgs/TransformStamped (ROS 1 and ROS 2 alike): T_parent_child at `stamp`.
struct StampedTransform {
  double stamp = 0.0;
  std::string parent, child;
  Isometry3 T_parent_child = Isometry3::Identity();
};

class StaticTransforms {
 public:
  /// T_parent_child: p_parent = T * p_child. A later transform between the same two frames replaces it.
  void add(const std::string& parent, const std::string& child, const Isometry3& T_parent_child);
  /// T_target_source (p_target = T * p_source) along the tree; nothing when the frames are not connected.
  std::optional<Isometry3> lookup(const std::string& target, const std::string& source) const;
  bool empty() const { return edges_.empty(); }
  /// "parent -> child" for each transform, for inspect.
  std::vector<std::string> describe() const;

 private:
  struct Edge {
    std::string parent, child;
    Isometry3 T_parent_child;
  };
  std::vector<Edge> edges_;
};

/// T_child_imu for a reference pose of frame `child` (an Odometry's child_frame_id, a /tf child):
/// the reference is the IMU's pose, so the recording's static transforms carry it there. Identity
/// when `child` is empty or the IMU's frame, and when `tf` does not connect them: then a warning
/// naming `where` and `tf_topic`, once (`warned`).
Isometry3 child_to_imu(const StaticTransforms& tf, const std::string& child, const std::string& imu_frame,
                       const std::string& where, const std::string& tf_topic, bool& warned);

/// Standard gravity [m/s^2], the unit of accelerometers that publish in g.
constexpr double kStandardGravity = 9.80665;
/// How many samples accelerometer_scale looks at.
constexpr std::size_t kAccelerometerUnitSamples = 200;

/// The factor that takes a recording's accelerometer readings to m/s^2, from the magnitudes of its
/// first samples (at most kAccelerometerUnitSamples are used): kStandardGravity when their median
/// is about 1 (a driver that publishes in g, Livox's among them, at rest or moving gently), 1
/// otherwise and when there are none.
double accelerometer_scale(std::vector<double> norms);

/// Events in, events out in (stamp, IMU before scan before reference, arrival) order. Recordings
/// keep messages in receive order, and a driver publishes a sweep after its last point, so a scan
/// comes after IMU samples stamped later than it: an event is released once one stamped `window`
/// seconds later has arrived, or at the end. What arrives later than that (stamps that go back by
/// more than the window) is dropped and counted: a recoverable oddity, which the source warns about.
/// Scans get their index (0, 1, ...) as they leave.
class StampOrderedEvents {
 public:
  explicit StampOrderedEvents(double window) : window_(window) {}

  /// False when `event` is stamped before one already popped: it is dropped (and counted) at once.
  bool push(Event event);
  /// True when the earliest event cannot be overtaken any more (or `at_end`): then it can be popped.
  bool ready(bool at_end = false) const;
  bool empty() const { return pending_.empty(); }
  /// The earliest event; false when none is left.
  bool pop(Event& event);
  std::size_t late() const { return late_; }
  double window() const { return window_; }

 private:
  struct Pending {
    double stamp;
    int rank;
    std::uint64_t sequence;
    Event event;
    bool operator>(const Pending& o) const;
  };
  double window_;
  std::priority_queue<Pending, std::vector<Pending>, std::greater<Pending>> pending_;
  double newest_ = -std::numeric_limits<double>::infinity();
  double last_out_ = -std::numeric_limits<double>::infinity();
  std::uint64_t sequence_ = 0;
  std::uint64_t scans_out_ = 0;
  std::size_t late_ = 0;
};

}  // namespace tether
