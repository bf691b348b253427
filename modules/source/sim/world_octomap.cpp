// map:PATH worlds: a point cloud turned into an OctoMap, ray-cast voxel by voxel.
#include "rng.hpp"
#include "world.hpp"

#include <tether/io.hpp>

#include <octomap/OcTree.h>

#include <dlfcn.h>

#include <algorithm>
#include <limits>
#include <sstream>

namespace tether::sim {

namespace {

// OctoMap allocates prototype trees in static registries when it is loaded and never frees them.
// Unloaded together with this module (the host dlcloses it), they would show up as leaks; keep the
// library resident instead (it is loaded already: this only marks it RTLD_NODELETE).
[[maybe_unused]] const bool octomap_pinned = [] {
  return dlopen(TETHER_OCTOMAP_SONAME, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE) != nullptr;
}();

class OctoMapWorld : public World {
 public:
  OctoMapWorld(std::string path, const PointCloud& cloud, double resolution, double ground_z)
      : path_(std::move(path)), tree_(resolution), resolution_(resolution), ground_z_(ground_z) {
    bounds_ = Rect{std::numeric_limits<double>::max(), std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest(),
                   std::numeric_limits<double>::lowest()};
    for (const Eigen::Vector3f& p : cloud.points) {
      tree_.updateNode(octomap::point3d(p.x(), p.y(), p.z()), true, true);
      bounds_.min_x = std::min(bounds_.min_x, static_cast<double>(p.x()));
      bounds_.min_y = std::min(bounds_.min_y, static_cast<double>(p.y()));
      bounds_.max_x = std::max(bounds_.max_x, static_cast<double>(p.x()));
      bounds_.max_y = std::max(bounds_.max_y, static_cast<double>(p.y()));
    }
    tree_.updateInnerOccupancy();
    num_points_ = cloud.size();
  }

  bool cast(const Vector3& origin, const Vector3& dir, double max_range, Hit& hit) const override {
    const octomap::point3d o(static_cast<float>(origin.x()), static_cast<float>(origin.y()), static_cast<float>(origin.z()));
    const octomap::point3d d(static_cast<float>(dir.x()), static_cast<float>(dir.y()), static_cast<float>(dir.z()));
    octomap::point3d end;
    // Unknown space counts as free: the cloud only says where surfaces are.
    if (!tree_.castRay(o, d, end, true, max_range)) return false;
    octomap::point3d surface;
    double range = (end - o).norm();
    if (tree_.getRayIntersection(o, d, end, surface, 0.0)) {
      // A surface lies anywhere inside its voxel: take the voxel's mid-plane behind the face the
      // ray entered through, which halves the quantization error of the face itself.
      int axis = 0;
      double best = -1.0;
      for (int i = 0; i < 3; ++i) {
        const double off = std::abs(surface(i) - end(i));
        if (off > best) {
          best = off;
          axis = i;
        }
      }
      const double da = static_cast<double>(d(axis));
      range = std::abs(da) > 1e-6 ? (static_cast<double>(end(axis)) - origin[axis]) / da : (surface - o).norm();
    }
    if (range > max_range || range <= 0.0) return false;
    hit.range = range;
    // Voxels have no useful normal; face the ray so that the intensity model sees a head-on hit.
    hit.normal = -dir;
    hit.reflectivity = 0.5f;
    return true;
  }

  double ground_height(double, double) const override { return ground_z_; }

  void sample_surfaces(double spacing, std::uint64_t seed, const std::unordered_set<std::uint32_t>&,
                       std::vector<SurfacePoint>& out) const override {
    // The prior map of a point-cloud world is that cloud, thinned to one point per `spacing` voxel.
    Rng rng(hash_key(seed, static_cast<std::uint64_t>(Stream::kMap)));
    octomap::OcTree thin(std::max(spacing, resolution_));
    for (auto it = tree_.begin_leafs(), end = tree_.end_leafs(); it != end; ++it) {
      if (!tree_.isNodeOccupied(*it)) continue;
      const octomap::point3d c = it.getCoordinate();
      const double size = it.getSize();
      const int n = std::max(1, static_cast<int>(std::lround(size / std::max(spacing, resolution_))));
      for (int k = 0; k < n * n * n; ++k) {
        const octomap::point3d p(static_cast<float>(c.x() + (rng.uniform() - 0.5) * size),
                                 static_cast<float>(c.y() + (rng.uniform() - 0.5) * size),
                                 static_cast<float>(c.z() + (rng.uniform() - 0.5) * size));
        if (thin.search(p) != nullptr) continue;
        thin.updateNode(p, true, true);
        out.push_back({Eigen::Vector3f(p.x(), p.y(), p.z()), 0});
      }
    }
  }

  Rect bounds() const override { return bounds_; }

  std::string describe() const override {
    std::ostringstream s;
    s << "map " << path_ << " (" << num_points_ << " points, octomap " << resolution_ << " m, " << tree_.getNumLeafNodes()
      << " leaves)";
    return s.str();
  }

 private:
  std::string path_;
  octomap::OcTree tree_;
  double resolution_;
  double ground_z_;
  Rect bounds_;
  std::size_t num_points_ = 0;
};

}  // namespace

Result<std::unique_ptr<World>> make_octomap_world(const std::string& path, double resolution, double ground_z) {
  Result<PointCloud> cloud = read_point_cloud(path);
  if (!cloud) return cloud.status();
  if (cloud->empty()) return Status::error(Status::Code::kInsufficientData, path + ": the point cloud has no points");
  std::unique_ptr<World> world = std::make_unique<OctoMapWorld>(path, *cloud, resolution, ground_z);
  return world;
}

}  // namespace tether::sim
