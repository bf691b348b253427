// Worlds the simulated sensors look at: analytic primitives (boxes, vertical cylinders,
// ellipsoids) over a triangulated height field, ray-cast through a uniform 2D grid; or any point
// cloud ray-cast through an OctoMap. Both can sample their surfaces into a prior map.
#pragma once

#include <tether/status.hpp>
#include <tether/types.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <unordered_set>
#include <vector>

namespace tether::sim {

/// The first surface a ray meets.
struct Hit {
  double range = 0.0;                 ///< [m] along the (unit) ray direction
  Vector3 normal = Vector3::UnitZ();  ///< surface normal, world frame, facing the ray origin
  float reflectivity = 0.5f;          ///< [0, 1]
};

/// One analytic solid.
struct Primitive {
  enum class Type : std::uint8_t { kBox, kCylinder, kEllipsoid };
  Type type = Type::kBox;
  Vector3 center = Vector3::Zero();  ///< [m] world frame
  Vector3 half =
      Vector3::Ones();        ///< [m] box half extents in its own frame; cylinder (radius, radius, half height); ellipsoid radii
  double yaw = 0.0;           ///< [rad] rotation of a box about z
  float reflectivity = 0.5f;  ///< [0, 1]
  std::uint32_t object = 0;   ///< primitives of one object (a tree: trunk and crown) share it; 0 = none
  bool structural = false;    ///< walls and buildings: never removed as a map defect
};

/// Axis-aligned rectangle in the xy plane.
struct Rect {
  double min_x = 0.0, min_y = 0.0, max_x = 0.0, max_y = 0.0;  ///< [m]
  bool contains(double x, double y) const { return x >= min_x && x <= max_x && y >= min_y && y <= max_y; }
};

/// A surface sample of the prior map and the object it came from (0 = ground, ceiling).
struct SurfacePoint {
  Eigen::Vector3f p;
  std::uint32_t object;
};

/// Something to ray-cast. Implementations are immutable after construction, so cast() may be
/// called from many threads at once.
class World {
 public:
  virtual ~World() = default;
  /// First hit of the ray origin + t dir (|dir| = 1) for t in (0, max_range]. False when nothing.
  virtual bool cast(const Vector3& origin, const Vector3& dir, double max_range, Hit& hit) const = 0;
  /// Height of the walkable ground under (x, y) [m].
  virtual double ground_height(double x, double y) const = 0;
  /// Samples the visible surfaces about every `spacing` metres; objects in `excluded` are left out
  /// (and do not hide the surfaces under them).
  virtual void sample_surfaces(double spacing, std::uint64_t seed, const std::unordered_set<std::uint32_t>& excluded,
                               std::vector<SurfacePoint>& out) const = 0;
  /// Extent of the world in xy.
  virtual Rect bounds() const = 0;
  /// The objects that a map defect may remove (non-structural).
  virtual std::vector<std::uint32_t> removable_objects() const { return {}; }
  virtual std::string describe() const = 0;
};

/// Analytic primitives over a height field (or a flat floor), with an optional ceiling.
class AnalyticWorld : public World {
 public:
  struct Settings {
    Rect bounds;             ///< [m] extent of the ground (and the ceiling)
    double cell = 2.0;       ///< [m] grid cell of the acceleration structure and the height field
    bool has_ground = true;  ///< false for a world of loose objects (map defects)
    bool has_ceiling = false;
    double ceiling_z = 3.0;  ///< [m]
    float ground_reflectivity = 0.35f;
    float ceiling_reflectivity = 0.7f;
    std::string name = "analytic";
  };

  /// `heights` holds (nx + 1) x (ny + 1) node heights row-major in x (empty = flat at 0), where
  /// nx, ny are the grid's cell counts over `settings.bounds`.
  AnalyticWorld(Settings settings, std::vector<Primitive> primitives, std::vector<double> heights);

  bool cast(const Vector3& origin, const Vector3& dir, double max_range, Hit& hit) const override;
  double ground_height(double x, double y) const override;
  void sample_surfaces(double spacing, std::uint64_t seed, const std::unordered_set<std::uint32_t>& excluded,
                       std::vector<SurfacePoint>& out) const override;
  Rect bounds() const override { return settings_.bounds; }
  std::vector<std::uint32_t> removable_objects() const override;
  std::string describe() const override;

  const std::vector<Primitive>& primitives() const { return primitives_; }
  int cells_x() const { return nx_; }
  int cells_y() const { return ny_; }
  /// True when p is inside a primitive that is not excluded.
  bool inside(const Vector3& p, const std::unordered_set<std::uint32_t>* excluded = nullptr) const;

 private:
  bool cast_ground_cell(int ix, int iy, const Vector3& o, const Vector3& d, double& best, Hit& hit) const;
  double node(int ix, int iy) const { return heights_.empty() ? 0.0 : heights_[static_cast<std::size_t>(iy) * (nx_ + 1) + ix]; }

  Settings settings_;
  std::vector<Primitive> primitives_;
  std::vector<double> cos_yaw_, sin_yaw_;
  std::vector<double> heights_;
  int nx_ = 0, ny_ = 0;
  std::vector<std::uint32_t> cell_start_;  ///< CSR: primitives of cell (ix, iy) = cell_items_[start[c], start[c+1])
  std::vector<std::uint32_t> cell_items_;
  std::vector<double> cell_top_;  ///< highest surface in each cell [m]: rays above it skip the cell
};

/// Ray/solid intersection of one primitive: smallest t > 0 below `best`; updates best and hit.
bool intersect(const Primitive& prim, double cos_yaw, double sin_yaw, const Vector3& o, const Vector3& d, double& best, Hit& hit);

/// Indoor floor (~40 x 25 m): rooms with doors, a hall with furniture-sized boxes, a 30 m
/// featureless corridor, a 3 m ceiling.
std::unique_ptr<AnalyticWorld> make_indoor_world();

/// Outdoor campus over `extent`: a road grid, buildings, walls, trees (trunk and crown), poles,
/// parked cars, an open field, gently uneven ground. The layout depends on `layout_seed` only.
std::unique_ptr<AnalyticWorld> make_campus_world(const Rect& extent, std::uint64_t layout_seed, double ground_amplitude);

/// Any point cloud ray-cast through an OctoMap of `resolution`; the ground for the trajectory is
/// the plane z = ground_z. Fails when the file does not read.
Result<std::unique_ptr<World>> make_octomap_world(const std::string& path, double resolution, double ground_z);

}  // namespace tether::sim
