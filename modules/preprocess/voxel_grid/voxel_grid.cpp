// preprocess/voxel_grid: replaces the points of every voxel by their centroid.
//
// One pass with an open-addressing hash table keyed by the packed voxel coordinates: O(n), no
// sort, output in the order voxels are first seen (deterministic for a given input).
#include <tether/preprocessor.hpp>
#include <tether/settings_table.hpp>

#include <cmath>
#include <cstdint>
#include <limits>

namespace tether {
namespace {

/// Parameters of preprocess/voxel_grid.
struct VoxelGridSettings {
  double leaf = 0.25;  ///< [m] voxel edge length
  int min_points = 1;  ///< voxels with fewer points are dropped
};

// Voxel coordinates are packed 21 bits per axis: +-2^20 voxels around the origin.
constexpr std::int64_t kCoordBias = 1 << 20;
constexpr std::int64_t kCoordMax = (1 << 21) - 1;
constexpr std::uint64_t kEmpty = std::numeric_limits<std::uint64_t>::max();

struct Accumulator {
  double x = 0.0, y = 0.0, z = 0.0;
  double t = 0.0, intensity = 0.0;
  std::uint32_t count = 0;
  std::uint32_t first = 0;  ///< index of the first point (ring is taken from it)
};

class VoxelGrid : public Preprocessor {
 public:
  static const SettingsTable<VoxelGridSettings>& settings_table() {
    using S = VoxelGridSettings;
    static const SettingsTable<S> table = [] {
      SettingsTable<S> t;
      t.add("leaf", "m", "voxel edge length", &S::leaf).range(1e-3, 100.0);
      t.add("min_points", "", "voxels with fewer points are dropped", &S::min_points).range(1, 1000000);
      return t;
    }();
    return table;
  }

  Status configure(const Config& params, const ModuleContext&) override {
    if (Status s = settings_table().read(params, s_); !s) return s;
    inv_leaf_ = 1.0 / s_.leaf;
    return Status::ok();
  }

  Status process(PointCloud& cloud, const PreprocessContext&) override {
    const std::size_t n = cloud.size();
    if (n == 0) return Status::ok();
    if (n >= std::numeric_limits<std::uint32_t>::max()) {
      return Status::error(Status::Code::kUnsupported, "more than 2^32 points in one cloud");
    }
    // Capacity: a power of two at least twice the number of points keeps probes short.
    std::size_t capacity = 16;
    while (capacity < 2 * n) capacity <<= 1;
    const std::size_t mask = capacity - 1;
    // The table holds keys and indices into a compact accumulator array, in first-seen order:
    // 12 bytes a slot keeps it in cache; the accumulators are only touched once per point.
    table_.assign(capacity, Slot{kEmpty, 0});
    voxels_.clear();

    const bool with_t = cloud.has_times(), with_i = cloud.has_intensities();
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3f& p = cloud.points[i];
      const std::int64_t cx = static_cast<std::int64_t>(std::floor(p.x() * inv_leaf_)) + kCoordBias;
      const std::int64_t cy = static_cast<std::int64_t>(std::floor(p.y() * inv_leaf_)) + kCoordBias;
      const std::int64_t cz = static_cast<std::int64_t>(std::floor(p.z() * inv_leaf_)) + kCoordBias;
      if (cx < 0 || cy < 0 || cz < 0 || cx > kCoordMax || cy > kCoordMax || cz > kCoordMax) {
        return Status::error(Status::Code::kInvalidArgument, "a point lies beyond the voxel grid's range (" +
                                                                 std::to_string(kCoordBias * s_.leaf) + " m from the origin)");
      }
      const std::uint64_t key =
          (static_cast<std::uint64_t>(cx) << 42) | (static_cast<std::uint64_t>(cy) << 21) | static_cast<std::uint64_t>(cz);
      std::size_t slot = hash(key) & mask;
      while (table_[slot].key != kEmpty && table_[slot].key != key) slot = (slot + 1) & mask;
      if (table_[slot].key == kEmpty) {
        table_[slot] = Slot{key, static_cast<std::uint32_t>(voxels_.size())};
        voxels_.emplace_back();
        voxels_.back().first = static_cast<std::uint32_t>(i);
      }
      Accumulator& a = voxels_[table_[slot].index];
      a.x += p.x();
      a.y += p.y();
      a.z += p.z();
      if (with_t) a.t += cloud.times[i];
      if (with_i) a.intensity += cloud.intensities[i];
      ++a.count;
    }

    PointCloud out = cloud.empty_like();
    out.points.reserve(voxels_.size());
    if (with_t) out.times.reserve(voxels_.size());
    if (with_i) out.intensities.reserve(voxels_.size());
    if (cloud.has_rings()) out.rings.reserve(voxels_.size());
    for (const Accumulator& a : voxels_) {
      if (static_cast<int>(a.count) < s_.min_points) continue;
      const double inv = 1.0 / a.count;
      out.points.emplace_back(static_cast<float>(a.x * inv), static_cast<float>(a.y * inv), static_cast<float>(a.z * inv));
      if (with_t) out.times.push_back(static_cast<float>(a.t * inv));
      if (with_i) out.intensities.push_back(static_cast<float>(a.intensity * inv));
      if (cloud.has_rings()) out.rings.push_back(cloud.rings[a.first]);
    }
    cloud = std::move(out);
    return Status::ok();
  }

 private:
  static std::uint64_t hash(std::uint64_t key) {
    // splitmix64 finalizer: spreads neighbouring voxels over the table.
    key ^= key >> 30;
    key *= 0xbf58476d1ce4e5b9ULL;
    key ^= key >> 27;
    key *= 0x94d049bb133111ebULL;
    key ^= key >> 31;
    return key;
  }

  VoxelGridSettings s_;
  double inv_leaf_ = 4.0;
  // Reused between frames to avoid reallocating.
  struct Slot {
    std::uint64_t key;
    std::uint32_t index;
  };
  std::vector<Slot> table_;
  std::vector<Accumulator> voxels_;
};

}  // namespace
}  // namespace tether

TETHER_MODULE(tether::Preprocessor, tether::VoxelGrid, "voxel_grid", "0.1.0",
              "replaces the points of each voxel by their centroid")
