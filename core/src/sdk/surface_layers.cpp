#include <tether/surface_layers.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace tether {

namespace {

constexpr std::size_t kMaxOrientations = 6;

struct Orientation {
  Eigen::Vector3d seed;                             ///< the first member's normal
  Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();  ///< sum of n n^T (sign-free)
  std::vector<std::size_t> members;
};

struct Layer {
  std::size_t begin;  ///< into the orientation's members, sorted by offset
  std::size_t end;
};

}  // namespace

bool may_hold_layers(const Eigen::Matrix3d& scatter, const SurfaceLayerSettings& settings) {
  if (!(settings.min_gap > 0.0) || !scatter.allFinite()) return false;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
  solver.computeDirect(scatter, Eigen::EigenvaluesOnly);
  // Two equal layers min_gap apart spread min_gap / 2 about their middle; a single surface spreads
  // only by its noise.
  const double half_gap = 0.5 * settings.min_gap;
  return solver.eigenvalues()[0] > 0.25 * half_gap * half_gap;
}

std::size_t label_surface_layers(const std::vector<Eigen::Vector3d>& positions, const std::vector<Eigen::Vector3d>& normals,
                                 const SurfaceLayerSettings& settings, std::vector<std::uint32_t>& labels) {
  const std::size_t n = positions.size();
  labels.assign(n, 0);
  if (!(settings.min_gap > 0.0) || normals.size() != n || n < 2 * settings.min_samples) return 1;
  const double min_cos = std::cos(settings.max_normal_angle);

  std::vector<Orientation> orientations;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d& normal = normals[i];
    if (!(normal.squaredNorm() > 0.5)) continue;  // unknown
    std::size_t best = orientations.size();
    double best_cos = min_cos;
    for (std::size_t k = 0; k < orientations.size(); ++k) {
      const double c = std::abs(normal.dot(orientations[k].seed));
      if (c >= best_cos) {
        best_cos = c;
        best = k;
      }
    }
    if (best == orientations.size()) {
      if (orientations.size() == kMaxOrientations) continue;
      orientations.push_back(Orientation{normal, Eigen::Matrix3d::Zero(), {}});
    }
    orientations[best].outer += normal * normal.transpose();
    orientations[best].members.push_back(i);
  }

  // Per orientation: members sorted along the mean normal, cut where the gap exceeds min_gap.
  struct Split {
    std::size_t orientation;
    std::vector<std::size_t> sorted;
    std::vector<Layer> layers;
  };
  std::vector<Split> splits;
  bool any_split = false;
  for (std::size_t k = 0; k < orientations.size(); ++k) {
    Orientation& o = orientations[k];
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
    solver.computeDirect(o.outer);
    const Eigen::Vector3d axis = solver.eigenvectors().col(2);
    std::vector<std::pair<double, std::size_t>> offsets;
    offsets.reserve(o.members.size());
    for (const std::size_t i : o.members) offsets.emplace_back(axis.dot(positions[i]), i);
    std::sort(offsets.begin(), offsets.end());
    Split split{k, {}, {}};
    split.sorted.reserve(offsets.size());
    std::vector<double> gaps;  // gap before each layer but the first
    std::size_t begin = 0;
    for (std::size_t j = 0; j < offsets.size(); ++j) {
      split.sorted.push_back(offsets[j].second);
      if (j > 0 && offsets[j].first - offsets[j - 1].first > settings.min_gap) {
        split.layers.push_back(Layer{begin, j});
        gaps.push_back(offsets[j].first - offsets[j - 1].first);
        begin = j;
      }
    }
    split.layers.push_back(Layer{begin, offsets.size()});
    // Layers too small to stand alone join the neighbour across the smaller gap.
    while (split.layers.size() > 1) {
      std::size_t smallest = 0;
      for (std::size_t l = 1; l < split.layers.size(); ++l) {
        const auto size = [&](std::size_t m) { return split.layers[m].end - split.layers[m].begin; };
        if (size(l) < size(smallest)) smallest = l;
      }
      const Layer& s = split.layers[smallest];
      if (s.end - s.begin >= settings.min_samples) break;
      std::size_t into;
      if (smallest == 0) {
        into = 1;
      } else if (smallest + 1 == split.layers.size()) {
        into = smallest - 1;
      } else {
        into = gaps[smallest - 1] <= gaps[smallest] ? smallest - 1 : smallest + 1;
      }
      const std::size_t lo = std::min(smallest, into);
      split.layers[lo].end = split.layers[lo + 1].end;
      split.layers.erase(split.layers.begin() + static_cast<std::ptrdiff_t>(lo + 1));
      gaps.erase(gaps.begin() + static_cast<std::ptrdiff_t>(lo));
    }
    if (split.layers.size() > 1) any_split = true;
    splits.push_back(std::move(split));
  }
  if (!any_split) return 1;

  constexpr std::uint32_t kUnlabelled = std::numeric_limits<std::uint32_t>::max();
  labels.assign(n, kUnlabelled);
  std::uint32_t count = 0;
  for (const Split& split : splits) {
    for (const Layer& layer : split.layers) {
      for (std::size_t j = layer.begin; j < layer.end; ++j) labels[split.sorted[j]] = count;
      ++count;
    }
  }
  // Samples without a normal (or beyond the orientation cap) join the nearest labelled sample.
  std::vector<std::size_t> labelled;
  for (std::size_t i = 0; i < n; ++i) {
    if (labels[i] != kUnlabelled) labelled.push_back(i);
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (labels[i] != kUnlabelled) continue;
    double best = std::numeric_limits<double>::infinity();
    std::uint32_t label = 0;
    for (const std::size_t j : labelled) {
      const double d = (positions[i] - positions[j]).squaredNorm();
      if (d < best) {
        best = d;
        label = labels[j];
      }
    }
    labels[i] = label;
  }
  return count;
}

VoxelMembers voxel_members(const std::vector<Eigen::Vector3d>& points, const VoxelIndex& index, std::size_t num_slots,
                           double inv_resolution) {
  std::vector<std::int32_t> slot_of(points.size(), -1);
  VoxelMembers out;
  out.start.assign(num_slots + 1, 0);
  for (std::size_t i = 0; i < points.size(); ++i) {
    std::uint64_t key;
    if (!voxel_key(points[i], inv_resolution, key)) continue;
    slot_of[i] = index.find(key);
    if (slot_of[i] >= 0) ++out.start[static_cast<std::size_t>(slot_of[i]) + 1];
  }
  std::partial_sum(out.start.begin(), out.start.end(), out.start.begin());
  out.members.resize(out.start.back());
  std::vector<std::uint32_t> fill(out.start.begin(), out.start.end() - 1);
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (slot_of[i] >= 0) out.members[fill[static_cast<std::size_t>(slot_of[i])]++] = static_cast<std::uint32_t>(i);
  }
  return out;
}

}  // namespace tether
