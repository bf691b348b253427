// The messages tether shows Foxglove: the channels, their schemas (schemas.hpp) and the JSON of
// each message, built frame by frame. Shared by sink/foxglove (live, over its WebSocket server)
// and sink/mcap (recorded to an MCAP file), compiled into each, so that both publish exactly the
// same messages:
//
//   /map         foxglove.PointCloud      the prior map, voxel-downsampled to map_leaf; once, before
//                                         the first frame's messages (its stamp is the first frame's)
//   /scan        foxglove.PointCloud      the frame's preprocessed scan (FrameOutput::cloud), points in
//                                         the IMU frame placed in map_frame by the cloud's pose
//                                         (T_world_imu), at most scan_max_points of them
//   /pose        foxglove.PoseInFrame     T_world_imu in map_frame
//   /trajectory  foxglove.PosesInFrame    the path so far, one pose per trajectory_step metres, every
//                                         trajectory_period seconds of data, and once more at the end
//   /tf          foxglove.FrameTransform  map_frame -> base_frame (the IMU frame): T_world_imu
//   /status      tether.Status            status, points, covariance (and its sigmas), timings
//   /covariance  foxglove.SceneUpdate     the position's 3-sigma ellipsoid at the pose (frames with a
//                                         covariance)
//
// /pose, /tf and /scan carry the frames with a new estimate (not initializing, not no_scans), as
// the trajectory file does; /status carries every frame. Message encoding `json`, schema encoding
// `jsonschema`; a message's time is its frame's stamp in nanoseconds.
#pragma once

#include "schemas.hpp"

#include <tether/settings_table.hpp>
#include <tether/sink.hpp>

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace tether::foxglove {

using Json = nlohmann::json;

enum Channel : int { kMap = 0, kScan, kPose, kTrajectory, kTf, kStatus, kCovariance, kNumChannels };

struct ChannelInfo {
  const char* topic;
  const char* schema_name;
  const char* schema;  ///< JSON Schema (schema encoding `jsonschema`)
  bool droppable;      ///< a live viewer may lose old ones (scans, paths): a newer one replaces them
};

/// The channels, indexed by Channel.
const std::array<ChannelInfo, kNumChannels>& channels();

/// What the messages look like: the keys that sink/foxglove and sink/mcap share.
struct MessageSettings {
  std::string map_frame = "map";         ///< frame of the map, poses and the trajectory
  std::string base_frame = "base_link";  ///< name of the IMU frame in /tf
  double map_leaf = 0.2;                 ///< [m] voxel edge for the /map downsampling; 0: every point
  int scan_max_points = 50000;           ///< /scan keeps at most this many points (evenly spread)
  double trajectory_step = 0.05;         ///< [m] a path pose every this far
  double trajectory_period = 1.0;        ///< [s] data time between /trajectory messages
};

/// Adds MessageSettings' keys to a sink's table; `messages` is the sink settings' member.
template <class S>
void add_message_keys(SettingsTable<S>& t, MessageSettings S::*messages) {
  using M = MessageSettings;
  t.add("map_frame", "", "frame of the map, the poses and the trajectory", messages, &M::map_frame);
  t.add("base_frame", "", "name given to the IMU frame in /tf (map_frame -> base_frame)", messages, &M::base_frame);
  t.add("map_leaf", "m", "voxel edge the map is downsampled to for /map (0: every point)", messages, &M::map_leaf)
      .range(0.0, 100.0);
  t.add("scan_max_points", "", "most points of a /scan message (evenly spread over the scan)", messages, &M::scan_max_points)
      .at_least(1);
  t.add("trajectory_step", "m", "distance between the poses of /trajectory", messages, &M::trajectory_step).range(0.0, 1000.0);
  t.add("trajectory_period", "s", "data time between /trajectory messages (0: every frame)", messages, &M::trajectory_period)
      .range(0.0, 3600.0);
}

/// A frame's stamp [s] in nanoseconds (0 for a stamp at or before 0).
std::uint64_t to_ns(double stamp);

/// Makes the messages of a run, in order, and hands each to `emit`. Not thread-safe: one thread
/// (the pipeline's) calls it.
class Publisher {
 public:
  /// Called with each message: its channel, time [ns] and JSON.
  using Emit = std::function<void(Channel channel, std::uint64_t ns, const Json& message)>;
  /// Whether anyone takes a channel's messages now (a live viewer may not): the scan and the
  /// path, the costly ones, are only made when it says so. Empty: always.
  using Wanted = std::function<bool(Channel channel)>;

  Publisher(MessageSettings settings, Emit emit, Wanted wanted = {});

  /// Keeps the map (downsampled to map_leaf) for its one message; returns its point count.
  std::size_t set_map(const PointCloudConstPtr& map);
  /// Emits /map now, stamped `ns`, if it has not been (a run without a map: nothing).
  void publish_map(std::uint64_t ns);
  /// Emits a frame's messages (the map first, if it has not been published yet).
  void write(const FrameOutput& frame);
  /// The end of the run: the map if no frame came, and the whole path once more.
  void finish();

 private:
  void publish_path(std::uint64_t ns);
  void add_to_path(const Isometry3& T);
  bool wanted(Channel channel) const { return !wanted_ || wanted_(channel); }
  Json scan_json(std::uint64_t ns, const FrameOutput& frame) const;

  MessageSettings s_;
  Emit emit_;
  Wanted wanted_;
  PointCloudConstPtr map_;  ///< downsampled, until its message is made
  bool map_published_ = false;
  std::vector<Isometry3> path_;
  Isometry3 last_pose_ = Isometry3::Identity();
  bool last_pose_valid_ = false;
  bool path_published_ = false;
  double path_stamp_ = 0.0, last_stamp_ = 0.0;
};

}  // namespace tether::foxglove
