// Decoding a packed point record layout (ROS's sensor_msgs/PointCloud2, in ROS 1 and ROS 2 alike)
// into a PointCloud: x y z, intensity, ring and the per-point time of the common drivers. One
// implementation for every source that reads such clouds (bags, live middleware).
#pragma once

#include <tether/status.hpp>
#include <tether/types.hpp>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace tether {

/// One field of a packed point record, as sensor_msgs/PointField describes it.
struct PointFieldSpec {
  /// The datatype codes of sensor_msgs/PointField.
  enum Type : std::uint8_t { kInt8 = 1, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };
  std::string name;
  std::uint32_t offset = 0;  ///< [bytes] from the start of the point
  std::uint8_t datatype = 0;
  std::uint32_t count = 1;
};

/// A packed cloud's layout and bytes (sensor_msgs/PointCloud2 without its header).
struct PackedCloud {
  double stamp = 0.0;  ///< [s] the header stamp
  std::uint32_t height = 0, width = 0;
  std::uint32_t point_step = 0, row_step = 0;
  bool is_bigendian = false;
  std::vector<PointFieldSpec> fields;
  const std::uint8_t* data = nullptr;
  std::size_t data_size = 0;
};

/// How the per-point time is found.
struct PointTimeOptions {
  /// "auto": the drivers' names in order: t (Ouster, uint32 ns), time (Velodyne, float32 s),
  /// offset_time (Livox, uint32 ns), timestamp (Hesai, Livox: float64 s), time_offset; "none"; or
  /// a field name (integers read as nanoseconds, floats as seconds).
  std::string field = "auto";
  /// What the header stamp marks: "start" (the time field counts from it), "end" (a driver that
  /// stamps a sweep when it is complete, while its time field counts from the sweep's start, as
  /// the ROS 1 Velodyne driver does: times are shifted so that the latest point is at 0), or
  /// "auto": "start". Absolute time fields are made relative to the stamp whatever it marks, so
  /// for them the data tells and this setting is not used.
  std::string stamp_at = "auto";
};

/// Fills `cloud` (stamp, points, and intensities, rings and times when the layout has them) from
/// `packed`. Times become seconds relative to the stamp; times that are absolute (epoch seconds)
/// are made relative. Points with non-finite coordinates (or an intensity, ring or time that is
/// non-finite or out of its type's range) are skipped and added to `dropped`: a recoverable oddity.
/// Errors, the data being broken (a layout that does not fit its bytes, a field outside point_step,
/// no x y z, big-endian data), say what is wrong and start with `where`.
Status decode_packed_cloud(const PackedCloud& packed, const PointTimeOptions& options, const std::string& where,
                           PointCloud& cloud, std::size_t& dropped);

/// The point layouts that recorders write.
///  - compact: x y z float32, then `time` float32 (seconds from the stamp), `intensity` float32
///    and `ring` uint16, each when the cloud has it, padded to 4 bytes: tether's clouds exactly.
///  - ouster: the ROS Ouster driver's 48-byte point: x y z float32 at 0, 4, 8, intensity float32
///    at 16, t uint32 (nanoseconds from the stamp) at 20, reflectivity uint16 at 24 (0), ring
///    uint16 at 26, ambient uint16 at 28 (0), range uint32 (mm) at 32. Times are rounded to the
///    nanosecond.
///  - velodyne: the ROS Velodyne driver's 32-byte point: x y z float32, intensity float32 at 16,
///    ring uint16 at 20, time float32 (seconds from the stamp) at 24.
/// A channel that the cloud lacks is written as zeros in the drivers' layouts.
enum class PointLayout { kCompact, kOuster, kVelodyne };

/// "compact", "ouster", "velodyne"; nullopt for another name.
std::optional<PointLayout> point_layout_named(const std::string& name);

/// The fields, point_step and row_step that `layout` gives `cloud`: one row of cloud.size()
/// points, little-endian, no data yet.
PackedCloud packed_layout(const PointCloud& cloud, PointLayout layout);

/// Writes the points of `cloud` to `out` (packed.row_step bytes) as packed_layout() laid them out.
/// The Ouster layout's unsigned `t` cannot hold a point before the stamp: kInvalidArgument, saying
/// so, starting with `where`.
Status pack_points(const PointCloud& cloud, PointLayout layout, const PackedCloud& packed, std::uint8_t* out,
                   const std::string& where);

/// What `tether inspect` says about a layout, one line each: the fields with their types, and the
/// per-point time: which field, its unit, absolute or relative, and the span it covers in this
/// cloud (which tells whether the header stamp is at the sweep's start or end).
std::vector<std::string> describe_packed_cloud(const PackedCloud& packed, const PointTimeOptions& options);

}  // namespace tether
